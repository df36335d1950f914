#include "initial/gyro_bias_drt.h"

#include <cmath>
#include <memory>
#include <utility>

#include <ceres/ceres.h>
#include <ceres/jet.h>

#include "initial/sym3_eigen.h"

namespace vins::initial {

namespace {

/// (b, m, sign) with eps_abm != 0 for each a: n_a = sum sign * f_b * u_m.
struct EpsTerm {
  int b;
  int m;
  double sign;
};
constexpr EpsTerm kEps[3][2] = {
    {{1, 2, 1.0}, {2, 1, -1.0}}, {{2, 0, 1.0}, {0, 2, -1.0}}, {{0, 1, 1.0}, {1, 0, -1.0}}};

/// Index of F_bd in GyroPairBlocks::F.
constexpr int kBlockIndex[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

}  // namespace

std::vector<GyroPairBlocks> build_gyro_pairs(const std::map<std::uint64_t, Track>& tracks,
                                             const std::vector<ImuInterval>& intervals,
                                             int min_common) {
  const int n = static_cast<int>(intervals.size()) + 1;
  // Rotation and bias Jacobian of every pair by chaining: R_{i,j+1} = R_ij gamma_j Exp(J_j bg),
  // J_{i,j+1} = gamma_j^T J_ij + J_j.
  std::vector<GyroPairBlocks> all;
  std::vector<std::vector<int>> index(n, std::vector<int>(n, -1));
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
    for (int j = i + 1; j < n; ++j) {
      const Eigen::Matrix3d g = intervals[j - 1].gamma.toRotationMatrix();
      J = g.transpose() * J + intervals[j - 1].dgamma_dbg;
      R = R * g;
      GyroPairBlocks p;
      p.i = i;
      p.j = j;
      p.R_ij = R;
      p.J_ij = J;
      for (auto& F : p.F) F.setZero();
      index[i][j] = static_cast<int>(all.size());
      all.push_back(p);
    }
  }
  for (const auto& [id, track] : tracks) {
    for (std::size_t a = 0; a < track.size(); ++a) {
      for (std::size_t b = a + 1; b < track.size(); ++b) {
        GyroPairBlocks& p = all[index[track[a].frame][track[b].frame]];
        const Eigen::Vector3d& f = track[a].bearing_b;
        const Eigen::Vector3d& fp = track[b].bearing_b;
        const Eigen::Matrix3d ff = fp * fp.transpose();
        p.F[0] += f.x() * f.x() * ff;
        p.F[1] += f.x() * f.y() * ff;
        p.F[2] += f.x() * f.z() * ff;
        p.F[3] += f.y() * f.y() * ff;
        p.F[4] += f.y() * f.z() * ff;
        p.F[5] += f.z() * f.z() * ff;
        ++p.count;
      }
    }
  }
  std::vector<GyroPairBlocks> out;
  for (auto& p : all) {
    if (p.count < min_common) continue;
    for (auto& F : p.F) F /= static_cast<double>(p.count);
    out.push_back(std::move(p));
  }
  return out;
}

template <typename T>
T pair_lambda_min(const GyroPairBlocks& pair, const T* bg) {
  // c = J bg / 2, the Cayley vector of the bias correction.
  Eigen::Matrix<T, 3, 1> c;
  for (int r = 0; r < 3; ++r) {
    c(r) = T(0.5 * pair.J_ij(r, 0)) * bg[0] + T(0.5 * pair.J_ij(r, 1)) * bg[1] +
           T(0.5 * pair.J_ij(r, 2)) * bg[2];
  }
  const T cc = c.squaredNorm();
  Eigen::Matrix<T, 3, 3> C;
  C << T(1.0) - cc + T(2.0) * c(0) * c(0), T(2.0) * (c(0) * c(1) - c(2)),
      T(2.0) * (c(0) * c(2) + c(1)), T(2.0) * (c(1) * c(0) + c(2)),
      T(1.0) - cc + T(2.0) * c(1) * c(1), T(2.0) * (c(1) * c(2) - c(0)),
      T(2.0) * (c(2) * c(0) - c(1)), T(2.0) * (c(2) * c(1) + c(0)),
      T(1.0) - cc + T(2.0) * c(2) * c(2);
  C /= (T(1.0) + cc);
  const Eigen::Matrix<T, 3, 3> R = pair.R_ij.cast<T>() * C;
  // G[b][d][n] = F_bd * r_n, then M_ac = sum s1 s2 r_m^T G[b][d][n].
  Eigen::Matrix<T, 3, 1> FR[6][3];
  for (int k = 0; k < 6; ++k) {
    for (int nn = 0; nn < 3; ++nn) {
      FR[k][nn] = pair.F[k].cast<T>() * R.row(nn).transpose();
    }
  }
  T M[3][3];
  for (int a = 0; a < 3; ++a) {
    for (int cidx = a; cidx < 3; ++cidx) {
      T sum = T(0.0);
      for (const EpsTerm& e1 : kEps[a]) {
        for (const EpsTerm& e2 : kEps[cidx]) {
          const T v = R.row(e1.m).transpose().dot(FR[kBlockIndex[e1.b][e2.b]][e2.m]);
          sum += T(e1.sign * e2.sign) * v;
        }
      }
      M[a][cidx] = sum;
    }
  }
  return smallest_eigenvalue_sym3(M[0][0], M[0][1], M[0][2], M[1][1], M[1][2], M[2][2]);
}

template double pair_lambda_min<double>(const GyroPairBlocks&, const double*);
template ceres::Jet<double, 3> pair_lambda_min<ceres::Jet<double, 3>>(const GyroPairBlocks&,
                                                                      const ceres::Jet<double, 3>*);

DrtGyroCost::DrtGyroCost(std::vector<GyroPairBlocks> pairs, double robust_scale)
    : pairs_(std::move(pairs)), robust_scale_(robust_scale) {}

template <typename T>
T DrtGyroCost::cost(const T* bg) const {
  using std::log;
  T total = T(0.0);
  for (const auto& p : pairs_) {
    T lambda = pair_lambda_min(p, bg);
    if (lambda < 0.0) lambda = T(0.0) * lambda;  // round-off below zero
    if (robust_scale_ > 0.0) {
      total += T(robust_scale_) * log(T(1.0) + lambda / robust_scale_);
    } else {
      total += lambda;
    }
  }
  return total;
}

double DrtGyroCost::evaluate(const Eigen::Vector3d& bg, Eigen::Vector3d* gradient) const {
  if (gradient == nullptr) return cost(bg.data());
  using Jet = ceres::Jet<double, 3>;
  Jet x[3];
  for (int k = 0; k < 3; ++k) x[k] = Jet(bg(k), k);
  const Jet c = cost(x);
  *gradient = c.v;
  return c.a;
}

namespace {

class GyroFunction : public ceres::FirstOrderFunction {
 public:
  explicit GyroFunction(const DrtGyroCost& cost) : cost_(cost) {}
  bool Evaluate(const double* parameters, double* cost, double* gradient) const override {
    const Eigen::Vector3d bg(parameters[0], parameters[1], parameters[2]);
    if (gradient == nullptr) {
      *cost = cost_.evaluate(bg);
    } else {
      Eigen::Vector3d g;
      *cost = cost_.evaluate(bg, &g);
      for (int k = 0; k < 3; ++k) gradient[k] = g(k);
    }
    return std::isfinite(*cost);
  }
  int NumParameters() const override { return 3; }

 private:
  const DrtGyroCost& cost_;
};

}  // namespace

GyroBiasResult solve_gyro_bias_drt(const DrtGyroCost& cost, int max_iterations) {
  GyroBiasResult result;
  result.initial_cost = cost.evaluate(Eigen::Vector3d::Zero());
  if (cost.num_pairs() == 0) return result;
  double x[3] = {0.0, 0.0, 0.0};
  // Ceres 2.1 takes ownership of the raw pointer.
  ceres::GradientProblem problem(std::make_unique<GyroFunction>(cost).release());
  ceres::GradientProblemSolver::Options options;
  options.line_search_direction_type = ceres::LBFGS;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-14 * (1.0 + result.initial_cost);
  options.parameter_tolerance = 1e-12;
  options.logging_type = ceres::SILENT;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(options, problem, x, &summary);
  result.bg = Eigen::Vector3d(x[0], x[1], x[2]);
  result.final_cost = summary.final_cost;
  result.iterations = static_cast<int>(summary.iterations.size());
  result.converged = summary.termination_type == ceres::CONVERGENCE ||
                     (summary.termination_type == ceres::NO_CONVERGENCE &&
                      summary.final_cost <= summary.initial_cost);
  return result;
}

}  // namespace vins::initial
