#include "loop/pose_graph.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <ceres/autodiff_cost_function.h>
#include <ceres/jet.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "factors/rotation.h"

namespace vins::loop {

namespace {

constexpr double kTwoPi = 2.0 * M_PI;

/// The value of a scalar without its derivatives, so that a branch or a rounding decision can be
/// made on it without breaking autodiff.
double value_of(double x) { return x; }
template <typename T, int N>
double value_of(const ceres::Jet<T, N>& x) {
  return x.a;
}

/// An angle moved into (-pi, pi] by a whole number of turns. The number of turns is chosen on the
/// plain value and added as a constant, so the derivative passes through unchanged (d wrap(a) / da
/// = 1), which atan2(sin, cos) would also give but at the cost of two trig calls per Jet.
template <typename T>
T wrap_angle(const T& a) {
  const double turns = std::floor((M_PI - value_of(a)) / kTwoPi);
  return a + T(turns * kTwoPi);
}

/// The whitened 4-DOF residual of an edge (i, j) of the header's top comment, over the blocks
/// (p_i[3], yaw_i[1], p_j[3], yaw_j[1]). Roll and pitch of node i are not estimated, so they are
/// folded into a constant matrix: R_i^T = (Ry Rx)^T Rz(yaw_i)^T.
struct EdgeResidual {
  EdgeResidual(const Eigen::Vector3d& t_ij, double yaw_ij, double roll_i, double pitch_i,
               double sigma_t, double sigma_yaw)
      : t_ij_(t_ij),
        yaw_ij_(yaw_ij),
        tilt_i_transposed_(factors::yaw_pitch_roll(0.0, pitch_i, roll_i).transpose()),
        inv_sigma_t_(1.0 / sigma_t),
        inv_sigma_yaw_(1.0 / sigma_yaw) {}

  template <typename T>
  bool operator()(const T* p_i, const T* yaw_i, const T* p_j, const T* yaw_j, T* r) const {
    const T c = cos(yaw_i[0]);
    const T s = sin(yaw_i[0]);
    const T dx = p_j[0] - p_i[0];
    const T dy = p_j[1] - p_i[1];
    const Eigen::Matrix<T, 3, 1> d_yawed(c * dx + s * dy, -s * dx + c * dy, p_j[2] - p_i[2]);
    const Eigen::Matrix<T, 3, 1> d_body = tilt_i_transposed_.cast<T>() * d_yawed;
    for (int k = 0; k < 3; ++k) r[k] = (d_body[k] - T(t_ij_[k])) * T(inv_sigma_t_);
    r[3] = wrap_angle(yaw_j[0] - yaw_i[0] - T(yaw_ij_)) * T(inv_sigma_yaw_);
    return true;
  }

  Eigen::Vector3d t_ij_;
  double yaw_ij_;
  Eigen::Matrix3d tilt_i_transposed_;
  double inv_sigma_t_;
  double inv_sigma_yaw_;
};

bool all_finite(const double* p, double yaw) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]) && std::isfinite(yaw);
}

template <typename Edge>
bool all_finite(const std::vector<Edge>& edges) {
  return std::all_of(edges.begin(), edges.end(),
                     [](const Edge& e) { return e.t_ij.allFinite() && std::isfinite(e.yaw_ij); });
}

}  // namespace

PoseGraph::PoseGraph(const PoseGraphOptions& options) : options_(options) {}

int PoseGraph::add_node(const Eigen::Isometry3d& T_w_b_odometry, NodeLink link) {
  const int k = size();
  const bool new_segment = k == 0 || link == NodeLink::kNewSegment;
  const bool after_gap = !new_segment && link == NodeLink::kGap;
  if (new_segment || after_gap) chain_from_ = k;
  const Eigen::Isometry3d start =
      new_segment ? T_w_b_odometry : Eigen::Isometry3d(drift(k - 1) * T_w_b_odometry);

  Node node;
  node.odometry = T_w_b_odometry;
  factors::pitch_roll_of(T_w_b_odometry.linear(), &node.pitch, &node.roll);
  for (int a = 0; a < 3; ++a) node.p[a] = start.translation()[a];
  node.yaw = factors::yaw_of(start.linear());
  if (new_segment) {
    node.segment = static_cast<int>(segment_start_.size());
    segment_start_.push_back(k);
    segment_parent_.push_back(node.segment);
    component_loops_.push_back(false);
  } else {
    node.segment = nodes_.back().segment;
  }
  nodes_.push_back(node);
  if (new_segment) return k;

  const Eigen::Matrix3d R_j = T_w_b_odometry.linear();
  // Across a gap one loose edge; otherwise edges to the neighbours since the last gap.
  const int first = after_gap ? k - 1 : std::max(chain_from_, k - options_.odometry_neighbors);
  for (int i = std::max(0, first); i < k; ++i) {
    const Eigen::Isometry3d& T_i = nodes_[i].odometry;
    Edge edge;
    edge.i = i;
    edge.j = k;
    edge.t_ij = T_i.linear().transpose() * (T_w_b_odometry.translation() - T_i.translation());
    edge.yaw_ij = wrap_angle(factors::yaw_of(R_j) - factors::yaw_of(T_i.linear()));
    edge.gap = after_gap;
    odometry_edges_.push_back(edge);
  }
  return k;
}

int PoseGraph::component(int segment) const {
  while (segment_parent_[static_cast<std::size_t>(segment)] != segment)
    segment = segment_parent_[static_cast<std::size_t>(segment)];
  return segment;
}

bool PoseGraph::connected(int a, int b) const {
  return component(segment(a)) == component(segment(b));
}

int PoseGraph::components() const {
  int n = 0;
  for (std::size_t s = 0; s < segment_parent_.size(); ++s)
    n += component(static_cast<int>(s)) == static_cast<int>(s) ? 1 : 0;
  return n;
}

bool PoseGraph::has_loop(int k) const {
  return component_loops_[static_cast<std::size_t>(component(segment(k)))];
}

int PoseGraph::oldest_node(int k) const {
  const int c = component(segment(k));
  int oldest = k;
  for (std::size_t s = 0; s < segment_start_.size(); ++s)
    if (component(static_cast<int>(s)) == c) oldest = std::min(oldest, segment_start_[s]);
  return oldest;
}

void PoseGraph::add_loop(int i, int j, const Eigen::Isometry3d& T_i_j) {
  if (!(0 <= i && i < j && j < size())) {
    throw std::out_of_range(
        "PoseGraph::add_loop: need 0 <= i < j < size() = " + std::to_string(size()) +
        ", got i = " + std::to_string(i) + ", j = " + std::to_string(j));
  }
  const Eigen::Matrix3d R_i = nodes_[i].odometry.linear();
  Edge edge;
  edge.i = i;
  edge.j = j;
  edge.t_ij = T_i_j.translation();
  edge.yaw_ij = wrap_angle(factors::yaw_of(R_i * T_i_j.linear()) - factors::yaw_of(R_i));
  loops_.push_back(edge);

  const int ci = component(nodes_[i].segment);
  const int cj = component(nodes_[j].segment);
  if (ci != cj) {
    // The move D (a yaw psi about z, then a translation) that puts node j where the edge has it
    // from node i: yaw_j + psi = yaw_i + yaw_ij, p_j moved = p_i + R_i t_ij.
    const Node& a = nodes_[i];
    const Node& b = nodes_[j];
    const double psi = wrap_angle(a.yaw + edge.yaw_ij - b.yaw);
    const Eigen::Vector3d p_j_loop = corrected(i) * edge.t_ij;
    Eigen::Matrix3d Rz = factors::yaw_pitch_roll(psi, 0.0, 0.0);
    Eigen::Vector3d t = p_j_loop - Rz * Eigen::Vector3d(b.p[0], b.p[1], b.p[2]);
    // The newer component moves into the older one's frame: D, or D^-1 applied to i's side.
    int moved = cj;
    if (oldest_node(j) < oldest_node(i)) {
      moved = ci;
      Rz.transposeInPlace();
      t = -Rz * t;
    }
    const double moved_yaw = moved == cj ? psi : -psi;
    for (Node& n : nodes_) {
      if (component(n.segment) != moved) continue;
      const Eigen::Vector3d p = Rz * Eigen::Vector3d(n.p[0], n.p[1], n.p[2]) + t;
      for (int q = 0; q < 3; ++q) n.p[q] = p[q];
      n.yaw = wrap_angle(n.yaw + moved_yaw);
    }
    const int kept = moved == cj ? ci : cj;
    segment_parent_[static_cast<std::size_t>(moved)] = kept;
  }
  component_loops_[static_cast<std::size_t>(component(nodes_[i].segment))] = true;
}

bool PoseGraph::optimize() {
  if (size() < 2) return true;  // node 0 is fixed, so there is nothing to solve
  // Ceres would fail on the first evaluation too, but only after logging every residual.
  if (!all_finite(odometry_edges_) || !all_finite(loops_)) return false;

  ceres::Problem problem;
  const auto add_edge = [&](const Edge& e, double sigma_t, double sigma_yaw,
                            ceres::LossFunction* loss) {
    Node& a = nodes_[e.i];
    Node& b = nodes_[e.j];
    auto* cost = new ceres::AutoDiffCostFunction<EdgeResidual, 4, 3, 1, 3, 1>(
        new EdgeResidual(e.t_ij, e.yaw_ij, a.roll, a.pitch, sigma_t, sigma_yaw));
    problem.AddResidualBlock(cost, loss, a.p, &a.yaw, b.p, &b.yaw);
  };
  for (const Edge& e : odometry_edges_) {
    if (e.gap) {
      add_edge(e, options_.gap_sigma_m, options_.gap_sigma_rad, nullptr);
    } else {
      add_edge(e, options_.odometry_sigma_m, options_.odometry_sigma_rad, nullptr);
    }
  }
  for (const Edge& e : loops_) {
    // A loop between keyframes farther apart is measured through more of its points' depth
    // errors: its sigmas grow with the distance.
    const double scale = 1.0 + options_.loop_sigma_per_m * e.t_ij.norm() / options_.loop_sigma_m;
    add_edge(e, scale * options_.loop_sigma_m, scale * options_.loop_sigma_rad,
             new ceres::HuberLoss(options_.loop_huber));
  }
  if (problem.NumResidualBlocks() == 0) return true;
  for (Node& n : nodes_) {
    if (!n.held || !problem.HasParameterBlock(n.p)) continue;
    problem.SetParameterBlockConstant(n.p);
    problem.SetParameterBlockConstant(&n.yaw);
  }
  // The oldest node of each component holds its frame (a node without any edge, a segment of
  // one keyframe, is not in the problem).
  for (std::size_t s = 0; s < segment_start_.size(); ++s) {
    if (component(static_cast<int>(s)) != static_cast<int>(s)) continue;
    Node& held = nodes_[static_cast<std::size_t>(oldest_node(segment_start_[s]))];
    if (held.held || !problem.HasParameterBlock(held.p)) continue;
    problem.SetParameterBlockConstant(held.p);
    problem.SetParameterBlockConstant(&held.yaw);
  }

  std::vector<Node> before = nodes_;
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options_.max_iterations;
  solver_options.num_threads = 1;  // a fixed summation order: the same graph, the same poses
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);

  bool ok = summary.IsSolutionUsable();
  for (const Node& n : nodes_) ok = ok && all_finite(n.p, n.yaw);
  if (!ok) {
    nodes_ = std::move(before);
    return false;
  }
  // Keeps the yaws in (-pi, pi] so they do not creep over many turns of optimization.
  for (Node& n : nodes_) n.yaw = wrap_angle(n.yaw);
  return true;
}

const Eigen::Isometry3d& PoseGraph::odometry(int k) const { return nodes_.at(k).odometry; }

Eigen::Isometry3d PoseGraph::corrected(int k) const {
  const Node& n = nodes_.at(k);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = factors::yaw_pitch_roll(n.yaw, n.pitch, n.roll);
  T.translation() = Eigen::Vector3d(n.p[0], n.p[1], n.p[2]);
  return T;
}

Eigen::Isometry3d PoseGraph::drift(int k) const {
  const Node& n = nodes_.at(k);
  // Built as an exact rotation about z (rather than as corrected * odometry^-1 in floating
  // point) so that applying it to a newer odometry pose cannot tilt that pose.
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  D.linear() = factors::yaw_pitch_roll(n.yaw - factors::yaw_of(n.odometry.linear()), 0.0, 0.0);
  D.translation() = Eigen::Vector3d(n.p[0], n.p[1], n.p[2]) - D.linear() * n.odometry.translation();
  return D;
}

}  // namespace vins::loop
