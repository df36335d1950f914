#include "initial/extrinsic_rotation.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

#include <ceres/ceres.h>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "factors/rotation.h"

namespace vins::initial {

namespace {

constexpr double kConvergedStep = 1e-9;  // change of the estimate that ends the reweighting [rad]
constexpr int kMinBiasPairs = 10;        // pairs with a Jacobian before the bias is fitted
constexpr int kRotationRansacIterations = 200;  // samples of the rotation-only model [-]
constexpr unsigned kRotationRansacSeed = 1;     // its random sampling (deterministic)
constexpr double kMinSampleSine = 0.01;         // sample directions closer than this: skipped
// recoverPose counts a point only when it triangulates in front of both cameras and nearer than
// this many baselines; at a small baseline every point is far, and a far point is as good as any
// for the rotation, so the distance is not limited.
constexpr double kUnlimitedDistance = 1e12;

std::string join(const std::vector<std::string>& errors) {
  std::string s;
  for (const std::string& e : errors) s += (s.empty() ? "" : "; ") + e;
  return s;
}

}  // namespace

std::vector<std::string> ExtrinsicRotationOptions::validate() const {
  std::vector<std::string> e;
  if (min_pairs < 3 || min_pairs > 10000) e.push_back("min_pairs must be in [3, 10000]");
  if (max_pairs < min_pairs || max_pairs > 100000)
    e.push_back("max_pairs must be in [min_pairs, 100000]");
  if (!(min_rotation_deg >= 0.0 && min_rotation_deg < 90.0))
    e.push_back("min_rotation_deg must be in [0, 90) deg");
  if (!(huber_threshold_deg > 0.0 && huber_threshold_deg <= 45.0))
    e.push_back("huber_threshold_deg must be in (0, 45] deg");
  if (!(outlier_threshold_deg >= huber_threshold_deg && outlier_threshold_deg <= 180.0))
    e.push_back("outlier_threshold_deg must be in [huber_threshold_deg, 180] deg");
  if (!(min_condition > 0.0 && min_condition < 100.0))
    e.push_back("min_condition must be in (0, 100)");
  if (max_iterations < 1 || max_iterations > 1000)
    e.push_back("max_iterations must be in [1, 1000]");
  if (!(max_gyro_bias > 0.0 && max_gyro_bias <= 10.0))
    e.push_back("max_gyro_bias must be in (0, 10] rad/s");
  return e;
}

std::vector<std::string> RelativeRotationOptions::validate() const {
  std::vector<std::string> e;
  if (!(ransac_threshold > 0.0 && ransac_threshold < 0.1))
    e.push_back("ransac_threshold must be in (0, 0.1) (normalized units)");
  if (!(confidence > 0.0 && confidence < 1.0)) e.push_back("confidence must be in (0, 1)");
  if (min_points < 5 || min_points > 100000) e.push_back("min_points must be in [5, 100000]");
  if (!(min_inlier_ratio >= 0.0 && min_inlier_ratio <= 1.0))
    e.push_back("min_inlier_ratio must be in [0, 1]");
  return e;
}

ExtrinsicRotationCalibrator::ExtrinsicRotationCalibrator(const ExtrinsicRotationOptions& options)
    : options_(options) {
  const std::vector<std::string> errors = options_.validate();
  if (!errors.empty()) throw std::invalid_argument("ExtrinsicRotationOptions: " + join(errors));
}

void ExtrinsicRotationCalibrator::reset() {
  pairs_.clear();
  q_b_c_.reset();
  converged_ = false;
  diagnostics_ = ExtrinsicRotationDiagnostics{};
}

void ExtrinsicRotationCalibrator::add_pair(const Eigen::Quaterniond& q_c_rel,
                                           const Eigen::Quaterniond& q_b_rel) {
  add(q_c_rel, q_b_rel, Eigen::Matrix3d::Zero(), false);
}

void ExtrinsicRotationCalibrator::add_pair(const Eigen::Quaterniond& q_c_rel,
                                           const Eigen::Quaterniond& q_b_rel,
                                           const Eigen::Matrix3d& dgamma_dbg) {
  add(q_c_rel, q_b_rel, dgamma_dbg, true);
}

void ExtrinsicRotationCalibrator::add(const Eigen::Quaterniond& q_c_rel,
                                      const Eigen::Quaterniond& q_b_rel,
                                      const Eigen::Matrix3d& dgamma_dbg, bool has_jacobian) {
  ++diagnostics_.pairs_added;
  if (!q_c_rel.coeffs().allFinite() || !q_b_rel.coeffs().allFinite() || !dgamma_dbg.allFinite() ||
      q_c_rel.norm() < 1e-9 || q_b_rel.norm() < 1e-9) {
    return;
  }
  Pair p;
  p.q_c = factors::positive_w(q_c_rel.normalized());
  p.q_b = factors::positive_w(q_b_rel.normalized());
  p.J_bg = dgamma_dbg;
  p.has_jacobian = has_jacobian;
  p.angle_c = factors::rotation_angle(p.q_c);
  if (factors::rotation_angle(p.q_b) < options_.min_rotation_deg * factors::kDegToRad) {
    ++diagnostics_.pairs_small;
    return;
  }
  pairs_.push_back(p);
  while (static_cast<int>(pairs_.size()) > options_.max_pairs) pairs_.pop_front();
  solve();
}

double ExtrinsicRotationCalibrator::residual_angle(const Eigen::Quaterniond& q_b_c,
                                                   const Eigen::Vector3d& bg,
                                                   const Eigen::Quaterniond& q_c_rel,
                                                   const Eigen::Quaterniond& q_b_rel,
                                                   const Eigen::Matrix3d& dgamma_dbg) {
  const Eigen::Quaterniond q_b_corr = q_b_rel * factors::exp_quat(dgamma_dbg * bg);
  return factors::rotation_angle(q_b_corr.conjugate() * q_b_c * q_c_rel * q_b_c.conjugate());
}

std::vector<double> ExtrinsicRotationCalibrator::residuals(const Eigen::Quaterniond& q_b_c,
                                                           const Eigen::Vector3d& bg) const {
  std::vector<double> r;
  r.reserve(pairs_.size());
  for (const Pair& p : pairs_) {
    r.push_back(
        residual_angle(q_b_c, p.has_jacobian ? bg : Eigen::Vector3d::Zero(), p.q_c, p.q_b, p.J_bg));
  }
  return r;
}

double ExtrinsicRotationCalibrator::huber_weight(double r, bool reject) const {
  const double k = options_.huber_threshold_deg * factors::kDegToRad;
  if (reject && r > options_.outlier_threshold_deg * factors::kDegToRad) return 0.0;
  return r <= k ? 1.0 : k / r;
}

double ExtrinsicRotationCalibrator::truncated_cost(const std::vector<double>& residuals) const {
  const double k = options_.huber_threshold_deg * factors::kDegToRad;
  const double t = options_.outlier_threshold_deg * factors::kDegToRad;
  double cost = 0.0;
  for (double r : residuals) {
    const double rc = std::min(r, t);
    cost += rc <= k ? 0.5 * rc * rc : k * rc - 0.5 * k * k;
  }
  return cost;
}

bool ExtrinsicRotationCalibrator::can_fit_bias() const {
  if (!options_.estimate_gyro_bias) return false;
  int n = 0;
  for (const Pair& p : pairs_) n += p.has_jacobian ? 1 : 0;
  return n >= kMinBiasPairs;
}

void ExtrinsicRotationCalibrator::solve_svd(const std::vector<double>& weights,
                                            const Eigen::Vector3d& bg, Solution* s) const {
  Eigen::MatrixXd A(4 * pairs_.size(), 4);
  for (std::size_t i = 0; i < pairs_.size(); ++i) {
    const Pair& p = pairs_[i];
    const Eigen::Quaterniond q_b =
        p.has_jacobian ? factors::positive_w(p.q_b * factors::exp_quat(p.J_bg * bg)) : p.q_b;
    A.block<4, 4>(4 * static_cast<Eigen::Index>(i), 0) =
        std::sqrt(weights[i]) * (factors::quat_left(q_b) - factors::quat_right(p.q_c));
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  s->q_b_c = factors::positive_w(Eigen::Quaterniond(x(0), x(1), x(2), x(3)).normalized());
  s->singular_values = svd.singularValues();
}

Eigen::Vector3d ExtrinsicRotationCalibrator::fit_bias(const Eigen::Quaterniond& q_b_c,
                                                      const Eigen::Vector3d& bg,
                                                      const std::vector<double>& weights) const {
  // One Gauss-Newton step on sum_i w_i |Log((q_b Exp(J (bg + d)))^-1 q_t)|^2, q_t = q_bc q_c q_cb,
  // with Log((q_b Exp(J (bg + d)))^-1 q_t) ~= Log((q_b Exp(J bg))^-1 q_t) - J d.
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < pairs_.size(); ++i) {
    const Pair& p = pairs_[i];
    if (!p.has_jacobian || weights[i] <= 0.0) continue;
    const double w = weights[i];
    const Eigen::Quaterniond q_t = q_b_c * p.q_c * q_b_c.conjugate();
    const Eigen::Vector3d e =
        factors::log_quat((p.q_b * factors::exp_quat(p.J_bg * bg)).conjugate() * q_t);
    H += w * p.J_bg.transpose() * p.J_bg;
    g += w * p.J_bg.transpose() * e;
  }
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
  if (ldlt.info() != Eigen::Success || H.trace() <= 0.0) return bg;
  const Eigen::Vector3d next = bg + ldlt.solve(g);
  if (!next.allFinite() || next.norm() > options_.max_gyro_bias) return Eigen::Vector3d::Zero();
  return next;
}

ExtrinsicRotationCalibrator::Solution ExtrinsicRotationCalibrator::run_irls(
    std::vector<double> weights, const Eigen::Vector3d& bg_start) const {
  const bool fit = can_fit_bias();
  Solution s;
  s.bg = fit ? bg_start : Eigen::Vector3d::Zero();
  // Huber iterations, then the same with outliers (residual > outlier threshold) removed.
  for (int stage = 0; stage < 2; ++stage) {
    const bool reject = stage == 1;
    if (reject) {
      std::vector<double> w(pairs_.size());
      int kept = 0;
      for (std::size_t i = 0; i < pairs_.size(); ++i) {
        w[i] = huber_weight(s.residuals[i], true);
        kept += w[i] > 0.0 ? 1 : 0;
      }
      if (kept < 3) break;
      weights = w;
    }
    Eigen::Quaterniond previous = s.q_b_c;
    for (int it = 0; it < options_.max_iterations; ++it) {
      ++s.iterations;
      solve_svd(weights, s.bg, &s);
      if (fit) s.bg = fit_bias(s.q_b_c, s.bg, weights);
      s.residuals = residuals(s.q_b_c, s.bg);
      for (std::size_t i = 0; i < pairs_.size(); ++i) {
        weights[i] = huber_weight(s.residuals[i], reject);
      }
      const double step = previous.angularDistance(s.q_b_c);
      previous = s.q_b_c;
      if (it > 0 && step < kConvergedStep) break;
    }
  }
  // Conditioning of the system with the final weights and bias.
  solve_svd(weights, s.bg, &s);
  s.residuals = residuals(s.q_b_c, s.bg);
  s.weights = weights;
  s.cost = truncated_cost(s.residuals);
  return s;
}

void ExtrinsicRotationCalibrator::solve() {
  const std::size_t n = pairs_.size();
  diagnostics_.pairs_used = static_cast<int>(n);
  if (n < 2) return;

  // Cold start: weights from |angle(q_b) - angle(q_c)|, a lower bound of the residual for any
  // q_b_c (conjugation keeps the rotation angle), so gross outliers are down-weighted at once.
  const Eigen::Vector3d bg_prev = can_fit_bias() ? diagnostics_.gyro_bias : Eigen::Vector3d::Zero();
  std::vector<double> cold(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Pair& p = pairs_[i];
    const Eigen::Quaterniond q_b =
        p.has_jacobian ? p.q_b * factors::exp_quat(p.J_bg * bg_prev) : p.q_b;
    cold[i] = huber_weight(std::abs(factors::rotation_angle(q_b) - p.angle_c), true);
  }
  if (std::count_if(cold.begin(), cold.end(), [](double w) { return w > 0.0; }) < 2) {
    std::fill(cold.begin(), cold.end(), 1.0);
  }
  Solution best = run_irls(cold, bg_prev);
  if (q_b_c_) {  // warm start from the previous estimate
    const std::vector<double> r = residuals(*q_b_c_, bg_prev);
    std::vector<double> warm(n);
    for (std::size_t i = 0; i < n; ++i) warm[i] = huber_weight(r[i], false);
    Solution s = run_irls(warm, bg_prev);
    if (s.cost < best.cost) best = std::move(s);
  }

  q_b_c_ = best.q_b_c;
  ExtrinsicRotationDiagnostics& d = diagnostics_;
  d.gyro_bias = best.bg;
  d.iterations = best.iterations;
  d.smallest_sv = best.singular_values(3);
  d.condition = best.singular_values(2);
  d.inliers = 0;
  double sum = 0.0;
  d.residual_max_deg = 0.0;
  const double t = options_.outlier_threshold_deg * factors::kDegToRad;
  for (double r : best.residuals) {
    if (r > t) continue;
    ++d.inliers;
    sum += r;
    d.residual_max_deg = std::max(d.residual_max_deg, r * factors::kRadToDeg);
  }
  d.residual_mean_deg = d.inliers > 0 ? sum / d.inliers * factors::kRadToDeg : 0.0;
  std::vector<double> sorted = best.residuals;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   sorted.end());
  d.residual_median_deg = sorted[n / 2] * factors::kRadToDeg;
  converged_ = d.inliers >= options_.min_pairs && d.condition > options_.min_condition;
}

namespace {

/// Sampson distance of a correspondence (x_k, x_k1) under E = [t]x R (X_k1 = R X_k + t).
struct SampsonResidual {
  SampsonResidual(const Eigen::Vector2d& xk, const Eigen::Vector2d& xk1) : xk_(xk), xk1_(xk1) {}

  template <typename T>
  bool operator()(const T* q_raw, const T* t_raw, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_raw);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(t_raw);
    Eigen::Matrix<T, 3, 3> tx;
    tx << T(0), -t.z(), t.y(), t.z(), T(0), -t.x(), -t.y(), t.x(), T(0);
    const Eigen::Matrix<T, 3, 3> E = tx * q.toRotationMatrix();
    const Eigen::Matrix<T, 3, 1> a(T(xk_.x()), T(xk_.y()), T(1));
    const Eigen::Matrix<T, 3, 1> b(T(xk1_.x()), T(xk1_.y()), T(1));
    const Eigen::Matrix<T, 3, 1> Ea = E * a;
    const Eigen::Matrix<T, 3, 1> Etb = E.transpose() * b;
    const T denom = Ea.x() * Ea.x() + Ea.y() * Ea.y() + Etb.x() * Etb.x() + Etb.y() * Etb.y();
    residual[0] = b.dot(Ea) / ceres::sqrt(denom + T(1e-30));
    return true;
  }

  Eigen::Vector2d xk_;
  Eigen::Vector2d xk1_;
};

/// A rotation between two frames and how many correspondences it explains.
struct RotationFit {
  Eigen::Matrix3d R_k_k1 = Eigen::Matrix3d::Identity();  ///< maps frame k+1 directions into k
  int inliers = 0;
};

/// The rotation-only model xy_k ~ R xy_k1 of a camera that turns without visible translation
/// (parallax below the noise, where the essential matrix degenerates): RANSAC over pairs of
/// correspondences (a fixed seed: same input, same result), then a least-squares fit on the
/// inliers. An inlier is within `threshold` of its prediction on the normalized plane.
RotationFit fit_rotation_only(const std::vector<Eigen::Vector2d>& xy_k,
                              const std::vector<Eigen::Vector2d>& xy_k1, double threshold) {
  const int n = static_cast<int>(xy_k.size());
  std::vector<Eigen::Vector3d> b_k(xy_k.size()), b_k1(xy_k1.size());
  for (int i = 0; i < n; ++i) {
    b_k[i] = xy_k[i].homogeneous().normalized();
    b_k1[i] = xy_k1[i].homogeneous().normalized();
  }
  const auto inliers_of = [&](const Eigen::Matrix3d& R, std::vector<int>* which) {
    int count = 0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d p = R * b_k1[i];
      if (p.z() <= 0.0 || (p.head<2>() / p.z() - xy_k[i]).norm() > threshold) continue;
      ++count;
      if (which != nullptr) which->push_back(i);
    }
    return count;
  };
  RotationFit best;
  std::mt19937 rng(kRotationRansacSeed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  for (int it = 0; it < kRotationRansacIterations; ++it) {
    const int i = pick(rng);
    const int j = pick(rng);
    if (i == j || b_k1[i].cross(b_k1[j]).norm() < kMinSampleSine) continue;
    const Eigen::Matrix3d R = factors::rotation_fitting({b_k1[i], b_k1[j]}, {b_k[i], b_k[j]});
    const int count = inliers_of(R, nullptr);
    if (count > best.inliers) best = RotationFit{R, count};
  }
  if (best.inliers < 2) return best;
  std::vector<int> which;
  inliers_of(best.R_k_k1, &which);
  std::vector<Eigen::Vector3d> from, to;
  for (int i : which) {
    from.push_back(b_k1[i]);
    to.push_back(b_k[i]);
  }
  const Eigen::Matrix3d R = factors::rotation_fitting(from, to);
  const int count = inliers_of(R, nullptr);
  if (count >= best.inliers) best = RotationFit{R, count};
  return best;
}

}  // namespace

std::optional<Eigen::Quaterniond> relative_rotation_from_points(
    const std::vector<Eigen::Vector2d>& xy_k, const std::vector<Eigen::Vector2d>& xy_k1,
    const RelativeRotationOptions& options) {
  const std::vector<std::string> errors = options.validate();
  if (!errors.empty()) throw std::invalid_argument("RelativeRotationOptions: " + join(errors));
  const int n = static_cast<int>(xy_k.size());
  if (xy_k.size() != xy_k1.size() || n < options.min_points) return std::nullopt;
  cv::Mat p_k(n, 2, CV_64F), p_k1(n, 2, CV_64F);
  for (int i = 0; i < n; ++i) {
    if (!xy_k[i].allFinite() || !xy_k1[i].allFinite()) return std::nullopt;
    p_k.at<double>(i, 0) = xy_k[i].x();
    p_k.at<double>(i, 1) = xy_k[i].y();
    p_k1.at<double>(i, 0) = xy_k1[i].x();
    p_k1.at<double>(i, 1) = xy_k1[i].y();
  }
  const int needed = std::max(options.min_points, static_cast<int>(options.min_inlier_ratio * n));
  // The rotation-only model wins where it explains at least as many points as the epipolar one:
  // there the parallax is below the noise and the essential matrix is degenerate.
  const RotationFit turn = fit_rotation_only(xy_k, xy_k1, options.ransac_threshold);
  const auto rotation_only = [&]() -> std::optional<Eigen::Quaterniond> {
    if (turn.inliers < needed) return std::nullopt;
    return factors::positive_w(Eigen::Quaterniond(turn.R_k_k1).normalized());
  };
  cv::Mat mask;
  const cv::Mat E = cv::findEssentialMat(p_k, p_k1, 1.0, cv::Point2d(0.0, 0.0), cv::RANSAC,
                                         options.confidence, options.ransac_threshold, mask);
  if (E.rows != 3 || E.cols != 3) return rotation_only();
  cv::Mat R_cv, t_cv;
  const int inliers = cv::recoverPose(E, p_k, p_k1, cv::Mat::eye(3, 3, CV_64F), R_cv, t_cv,
                                      kUnlimitedDistance, mask);
  if (inliers < needed || turn.inliers >= inliers) return rotation_only();
  Eigen::Matrix3d R_k1_k;
  Eigen::Vector3d t_k1;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R_k1_k(r, c) = R_cv.at<double>(r, c);
    t_k1(r) = t_cv.at<double>(r, 0);
  }
  if (!R_k1_k.allFinite() || !t_k1.allFinite() || t_k1.norm() < 1e-9) return rotation_only();
  Eigen::Quaterniond q_k1_k(R_k1_k);
  q_k1_k.normalize();

  if (options.refine) {
    Eigen::Quaterniond q = q_k1_k;
    Eigen::Vector3d t = t_k1.normalized();
    ceres::Problem problem;
    for (int i = 0; i < n; ++i) {
      if (mask.at<unsigned char>(i) == 0) continue;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SampsonResidual, 1, 4, 3>(
                                   new SampsonResidual(xy_k[i], xy_k1[i])),
                               new ceres::HuberLoss(options.ransac_threshold), q.coeffs().data(),
                               t.data());
    }
    problem.SetManifold(q.coeffs().data(), new ceres::EigenQuaternionManifold);
    problem.SetManifold(t.data(), new ceres::SphereManifold<3>);
    ceres::Solver::Options solver_options;
    solver_options.max_num_iterations = 20;
    solver_options.linear_solver_type = ceres::DENSE_QR;
    solver_options.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    // Keep the refinement only if it converged near the RANSAC solution (same decomposition).
    if (summary.IsSolutionUsable() && q.coeffs().allFinite() &&
        q.normalized().angularDistance(q_k1_k) < 5.0 * factors::kDegToRad && t.dot(t_k1) > 0.5) {
      q_k1_k = q.normalized();
    }
  }
  return factors::positive_w(q_k1_k.conjugate());
}

}  // namespace vins::initial
