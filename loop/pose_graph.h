// The 4-DOF pose graph of loop closure: keyframe positions and yaws, roll and pitch held at the
// odometry's (gravity makes them observable to the VIO, so they do not drift). Angles in the
// ZYX convention of factors/rotation.h (yaw_of, yaw_pitch_roll, pitch_roll_of).
//
// Node k: position p_k (world) and yaw psi_k; its rotation R_k = Rz(psi_k) * Ry(theta_k) *
// Rx(phi_k), theta_k and phi_k the pitch and roll of its odometry pose. An edge (i, j) measures
// the position of j in the yaw-pitch-roll frame of i and the yaw from i to j:
//   r_t   = (R_i^T (p_j - p_i) - t_ij) / sigma_t          (3 values)
//   r_psi = wrap(psi_j - psi_i - psi_ij) / sigma_psi      (1 value, wrapped to (-pi, pi])
// Odometry edges take t_ij, psi_ij from the odometry poses; a loop edge from a measured relative
// pose T_i_j, in the odometry's roll and pitch of i: psi_ij = yaw(R_i^odo R_ij) - yaw(R_i^odo);
// its sigmas are loop_sigma_* times 1 + loop_sigma_per_m |t_ij| / loop_sigma_m.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vins::loop {

/// Weights of the graph's edges.
struct PoseGraphOptions {
  int odometry_neighbors = 4;          ///< each node has odometry edges to this many before it
  double odometry_sigma_m = 0.002;     ///< sigma of an odometry edge's translation [m]
  double odometry_sigma_rad = 0.0005;  ///< sigma of an odometry edge's yaw [rad]
  double loop_sigma_m = 0.01;          ///< sigma of a loop edge's translation [m]
  double loop_sigma_rad = 0.002;       ///< sigma of a loop edge's yaw [rad]
  /// A loop edge's translation sigma grows by this per metre between its keyframes [m/m]; its
  /// yaw sigma in proportion.
  double loop_sigma_per_m = 0.025;
  double loop_huber = 3.0;  ///< Huber scale of a loop edge's whitened residual
  /// Sigmas of the odometry edge across a gap (a pose the IMU alone carried over a reset).
  double gap_sigma_m = 0.5;
  double gap_sigma_rad = 0.05;
  int max_iterations = 50;  ///< solver iterations per optimize()
};

/// Keyframe poses (body in world) linked by odometry and loop edges.
class PoseGraph {
 public:
  explicit PoseGraph(const PoseGraphOptions& options = {});

  /// Appends a keyframe with its odometry pose T_w_b; adds odometry edges to the
  /// options.odometry_neighbors nodes before it (not before a gap). after_gap: the odometry
  /// carried the pose from the node before across a gap (the IMU alone, over a reset): one edge
  /// to that node, with the gap sigmas. Its corrected pose starts as the odometry pose moved by
  /// the newest node's drift (drift(size() - 1) before the call). Returns its index.
  int add_node(const Eigen::Isometry3d& T_w_b_odometry, bool after_gap = false);

  /// Adds a loop edge: T_i_j is the measured pose of node j in the body frame of node i
  /// (i < j, both existing). Throws std::out_of_range otherwise.
  void add_loop(int i, int j, const Eigen::Isometry3d& T_i_j);

  /// Solves for every node's position and yaw with node 0 held fixed. Returns false (and keeps
  /// the previous corrected poses) if an edge is not finite or the solver does not report a
  /// usable solution.
  bool optimize();

  int size() const { return static_cast<int>(nodes_.size()); }
  int num_loops() const { return static_cast<int>(loops_.size()); }

  /// The odometry pose of node k, as given to add_node.
  const Eigen::Isometry3d& odometry(int k) const;

  /// The corrected pose of node k: position p_k, rotation Rz(psi_k) Ry(theta_k) Rx(phi_k).
  Eigen::Isometry3d corrected(int k) const;

  /// The correction at node k: corrected(k) * odometry(k)^-1, a rotation about z and a
  /// translation. Applied to an odometry pose newer than node k, it gives that pose corrected.
  Eigen::Isometry3d drift(int k) const;

 private:
  struct Node {
    Eigen::Isometry3d odometry;
    double roll = 0.0, pitch = 0.0;  ///< held at the odometry's
    double p[3] = {0.0, 0.0, 0.0};   ///< corrected position
    double yaw = 0.0;                ///< corrected yaw
  };
  struct Edge {
    int i = 0, j = 0;
    Eigen::Vector3d t_ij = Eigen::Vector3d::Zero();
    double yaw_ij = 0.0;
    bool gap = false;  ///< an odometry edge across a gap
  };
  PoseGraphOptions options_;
  std::vector<Node> nodes_;
  std::vector<Edge> odometry_edges_;
  std::vector<Edge> loops_;
  int bridge_from_ = 0;  ///< the first node after the newest gap
};

}  // namespace vins::loop
