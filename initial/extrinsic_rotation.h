// Camera-IMU extrinsic rotation from scratch (hand-eye on quaternions), run before
// initialization when the extrinsic is unknown (`calibration.extrinsic: calibrate`).
//
// For every pair of keyframes k, k+1: R_{b_k b_k+1} R_bc = R_bc R_{c_k c_k+1}, i.e. in
// quaternions (coeffs4 = [w, x, y, z], factors/rotation.h):
//   (quat_left(q_b) - quat_right(q_c)) coeffs4(q_bc) = 0.
// All pairs are stacked with Huber weights on the angular residual of the previous estimate
// (iteratively reweighted) and solved by SVD (right singular vector of the smallest singular
// value). Optionally a constant gyro bias is fitted too (pairs given with their preintegration
// bias Jacobian), alternating with the SVD. Convergence: enough inlier pairs and the
// second-smallest singular value of the weighted system above a threshold (rotation about at
// least two axes). Derivation and choices: initial/CALIBRATION.md.
#pragma once

#include <deque>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "initial/extrinsic_rotation_options.h"

namespace vins::initial {

/// What the last solve of ExtrinsicRotationCalibrator saw.
struct ExtrinsicRotationDiagnostics {
  int pairs_added = 0;               ///< add_pair calls since construction / reset
  int pairs_small = 0;               ///< pairs ignored for a gyro rotation below min_rotation_deg
  int pairs_used = 0;                ///< informative pairs kept in the system (<= max_pairs)
  int inliers = 0;                   ///< used pairs with residual <= outlier_threshold_deg
  double condition = 0.0;            ///< 2nd-smallest singular value of the weighted system [-]
  double smallest_sv = 0.0;          ///< smallest singular value of the weighted system [-]
  double residual_mean_deg = 0.0;    ///< mean angular residual of the inliers [deg]
  double residual_median_deg = 0.0;  ///< median angular residual of all used pairs [deg]
  double residual_max_deg = 0.0;     ///< largest angular residual of the inliers [deg]
  int iterations = 0;                ///< reweighting iterations of the last solve
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  ///< fitted gyro bias [rad/s]
};

/// Online hand-eye estimate of q_b_c (camera -> body rotation) from rotation pairs.
class ExtrinsicRotationCalibrator {
 public:
  /// Throws std::invalid_argument if options.validate() reports errors.
  explicit ExtrinsicRotationCalibrator(const ExtrinsicRotationOptions& options = {});

  /// Adds a pair: q_c_rel = R_{c_k c_k+1} (visual), q_b_rel = R_{b_k b_k+1} (gyro) and re-solves.
  void add_pair(const Eigen::Quaterniond& q_c_rel, const Eigen::Quaterniond& q_b_rel);

  /// Same, with dgamma_dbg = d Log(gamma) / d bg of the gyro preintegration (J(3,12)), so that
  /// the gyro bias can be fitted (gamma corrected as gamma Exp(dgamma_dbg bg)).
  void add_pair(const Eigen::Quaterniond& q_c_rel, const Eigen::Quaterniond& q_b_rel,
                const Eigen::Matrix3d& dgamma_dbg);

  /// True once enough inlier pairs are used and the conditioning test passes.
  bool converged() const { return converged_; }

  /// Current estimate of q_b_c (maps camera vectors into the body frame); nullopt before two
  /// informative pairs. Trust it only when converged().
  std::optional<Eigen::Quaterniond> q_b_c() const { return q_b_c_; }

  /// Fitted gyro bias [rad/s] (zero unless estimate_gyro_bias and Jacobians were given).
  const Eigen::Vector3d& gyro_bias() const { return diagnostics_.gyro_bias; }

  /// Counts and statistics of the last solve.
  const ExtrinsicRotationDiagnostics& diagnostics() const { return diagnostics_; }

  /// The options in use.
  const ExtrinsicRotationOptions& options() const { return options_; }

  /// Forgets all pairs and the estimate.
  void reset();

  /// Angle [rad] of the pair residual (q_b Exp(J bg))^-1 q_b_c q_c q_b_c^-1 for the given estimate.
  static double residual_angle(const Eigen::Quaterniond& q_b_c, const Eigen::Vector3d& bg,
                               const Eigen::Quaterniond& q_c_rel, const Eigen::Quaterniond& q_b_rel,
                               const Eigen::Matrix3d& dgamma_dbg);

 private:
  struct Pair {
    Eigen::Quaterniond q_c;
    Eigen::Quaterniond q_b;
    Eigen::Matrix3d J_bg;
    bool has_jacobian;
    double angle_c;
  };
  struct Solution {
    Eigen::Quaterniond q_b_c = Eigen::Quaterniond::Identity();
    Eigen::Vector3d bg = Eigen::Vector3d::Zero();
    Eigen::Vector4d singular_values = Eigen::Vector4d::Zero();
    std::vector<double> residuals;
    std::vector<double> weights;
    double cost = 0.0;
    int iterations = 0;
  };

  void add(const Eigen::Quaterniond& q_c_rel, const Eigen::Quaterniond& q_b_rel,
           const Eigen::Matrix3d& dgamma_dbg, bool has_jacobian);
  void solve();
  Solution run_irls(std::vector<double> start_weights, const Eigen::Vector3d& bg_start) const;
  void solve_svd(const std::vector<double>& weights, const Eigen::Vector3d& bg, Solution* s) const;
  Eigen::Vector3d fit_bias(const Eigen::Quaterniond& q_b_c, const Eigen::Vector3d& bg,
                           const std::vector<double>& weights) const;
  std::vector<double> residuals(const Eigen::Quaterniond& q_b_c, const Eigen::Vector3d& bg) const;
  double huber_weight(double r, bool reject) const;
  double truncated_cost(const std::vector<double>& residuals) const;
  bool can_fit_bias() const;

  ExtrinsicRotationOptions options_;
  std::deque<Pair> pairs_;
  std::optional<Eigen::Quaterniond> q_b_c_;
  bool converged_ = false;
  ExtrinsicRotationDiagnostics diagnostics_;
};

/// Relative camera rotation R_{c_k c_k+1} (maps vectors of frame k+1 into frame k) from
/// corresponding undistorted normalized points (z = 1) of frames k and k+1: essential matrix
/// (RANSAC, focal 1, principal point 0) + cheirality (cv::recoverPose, points at any distance),
/// then an optional Sampson refinement on the inliers; or a rotation-only model (RANSAC +
/// Kabsch) where that explains at least as many points or the epipolar fit fails (a camera that
/// turns without visible translation). nullopt for fewer than options.min_points points,
/// mismatched sizes, non-finite input, or too few inliers for both models.
std::optional<Eigen::Quaterniond> relative_rotation_from_points(
    const std::vector<Eigen::Vector2d>& xy_k, const std::vector<Eigen::Vector2d>& xy_k1,
    const RelativeRotationOptions& options = {});

}  // namespace vins::initial
