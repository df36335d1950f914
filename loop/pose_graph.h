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

/// How a new node follows the one before it.
enum class NodeLink {
  kOdometry,  ///< the same odometry: edges to the odometry_neighbors nodes before it
  kGap,       ///< the odometry carried the pose across a gap (the IMU alone, over a reset)
  /// The odometry started a new frame (a reset it did not bridge): no edge. The node starts a
  /// new segment, a graph of its own until a loop ties it to an older segment.
  kNewSegment,
};

/// Keyframe poses (body in world) linked by odometry and loop edges, in segments (a new one at
/// each kNewSegment node). Segments tied by a loop form a component; each component holds its
/// oldest node fixed.
class PoseGraph {
 public:
  explicit PoseGraph(const PoseGraphOptions& options = {});

  /// Appends a keyframe with its odometry pose T_w_b. kOdometry: odometry edges to the
  /// options.odometry_neighbors nodes before it (not before a gap or a segment's start). kGap:
  /// one edge to the node before, with the gap sigmas. kNewSegment (or the first node): none.
  /// Its corrected pose starts as the odometry pose moved by the node before's drift (its
  /// odometry pose in a new segment). Returns its index.
  int add_node(const Eigen::Isometry3d& T_w_b_odometry, NodeLink link = NodeLink::kOdometry);

  /// Node k keeps its corrected pose in every solve (a keyframe of a loaded map).
  void hold(int k) { nodes_.at(static_cast<std::size_t>(k)).held = true; }

  /// Adds a loop edge: T_i_j is the measured pose of node j in the body frame of node i
  /// (i < j, both existing). Throws std::out_of_range otherwise. When i and j are in different
  /// components, the two become one: the newer component (the one whose oldest node is newer)
  /// is moved by a yaw and a translation to put node j where the loop measures it, and from
  /// then on its nodes are in the older one's frame.
  void add_loop(int i, int j, const Eigen::Isometry3d& T_i_j);

  /// Solves for every node's position and yaw with the oldest node of each component held
  /// fixed. Returns false (and keeps the previous corrected poses) if an edge is not finite or
  /// the solver does not report a usable solution.
  bool optimize();

  int size() const { return static_cast<int>(nodes_.size()); }
  int num_loops() const { return static_cast<int>(loops_.size()); }

  /// Node k's segment (0 for the first node, one more at each kNewSegment node).
  int segment(int k) const { return nodes_.at(static_cast<std::size_t>(k)).segment; }
  /// Nodes a and b are in the same component (a chain of loops ties their segments).
  bool connected(int a, int b) const;
  /// Components of the graph (0 without nodes).
  int components() const;
  /// An id of node k's component (its root segment; it changes when components join).
  int component_of(int k) const { return component(segment(k)); }
  /// Node k's component holds a loop edge (its corrected poses may differ from the odometry).
  bool has_loop(int k) const;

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
    int segment = 0;
    bool held = false;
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
  /// Root of a segment's component (union-find over segments).
  int component(int segment) const;
  /// The oldest node of node k's component.
  int oldest_node(int k) const;

  int chain_from_ = 0;                 ///< the first node after the newest gap or segment start
  std::vector<int> segment_start_;     ///< per segment: its first node
  std::vector<int> segment_parent_;    ///< union-find parent per segment
  std::vector<bool> component_loops_;  ///< per component root: it holds a loop edge
};

}  // namespace vins::loop
