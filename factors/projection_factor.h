// Inverse-depth reprojection factors (seed 001 section 1; temporal calibration as in Qin & Shen,
// IROS 2018).
//
// A feature is anchored in frame i by its undistorted normalized coordinates xy_i and inverse
// depth lambda (camera i): P_ci = [xy_i, 1] / lambda. It is carried through body i, the world and
// body j into camera j:
//   P_bi = R_bc P_ci + t_bc,  P_w = R_i P_bi + p_i,  P_bj = R_j^T (P_w - p_j),
//   P_cj = R_bc^T (P_bj - t_bc),
// residual (2) = sqrt_info * (P_cj.xy / P_cj.z - xy_j) on the normalized plane.
// Parameter blocks: [pose_i (7), pose_j (7), extrinsic T_b_c (7), inverse_depth (1)]
// (ProjectionTdFactor adds [td (1), seconds]). Pose tangent [dp, dtheta], right perturbation
// (PoseManifold); the minimal Jacobians are lifted with lift_jacobian.
// Time offset: an observation made at image time t is moved along its normalized-plane feature
// velocity to xy - (td - td_obs) * velocity, td_obs being the td used when the feature was tracked.
#pragma once

#include <ceres/sized_cost_function.h>
#include <Eigen/Core>

namespace vins::factors {

/// Weighted minimal Jacobians of a reprojection residual.
struct ProjectionJacobians {
  Eigen::Matrix<double, 2, 6> pose_i;     ///< d r / d [dp_i, dtheta_i]
  Eigen::Matrix<double, 2, 6> pose_j;     ///< d r / d [dp_j, dtheta_j]
  Eigen::Matrix<double, 2, 6> extrinsic;  ///< d r / d [dt_bc, dtheta_bc]
  Eigen::Vector2d inverse_depth;          ///< d r / d lambda
  Eigen::Vector2d td;                     ///< d r / d td (zero without time offset)
};

/// Weighted residual and (if jac is not null) minimal Jacobians of the time-offset reprojection;
/// with vel_i = vel_j = 0 it is the plain ProjectionFactor residual.
Eigen::Vector2d projection_residual(const Eigen::Vector2d& xy_i, const Eigen::Vector2d& xy_j,
                                    const Eigen::Vector2d& vel_i, const Eigen::Vector2d& vel_j,
                                    double td_i, double td_j, const Eigen::Matrix2d& sqrt_info,
                                    const double* pose_i, const double* pose_j,
                                    const double* extrinsic, double inverse_depth, double td,
                                    ProjectionJacobians* jac);

/// Reprojection factor over [pose_i, pose_j, extrinsic T_b_c, inverse_depth].
class ProjectionFactor : public ceres::SizedCostFunction<2, 7, 7, 7, 1> {
 public:
  /// xy_i, xy_j: undistorted normalized coordinates; sqrt_info e.g. focal / pixel_sigma * I.
  ProjectionFactor(const Eigen::Vector2d& xy_i, const Eigen::Vector2d& xy_j,
                   const Eigen::Matrix2d& sqrt_info);

  /// Ceres evaluation with lifted pose Jacobians.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector2d xy_i_;
  Eigen::Vector2d xy_j_;
  Eigen::Matrix2d sqrt_info_;
};

/// Reprojection factor with a time-offset block: [pose_i, pose_j, extrinsic, inverse_depth, td].
class ProjectionTdFactor : public ceres::SizedCostFunction<2, 7, 7, 7, 1, 1> {
 public:
  /// vel_*: feature velocities on the normalized plane [1/s]; td_*: time offsets [s] at
  /// observation.
  ProjectionTdFactor(const Eigen::Vector2d& xy_i, const Eigen::Vector2d& xy_j,
                     const Eigen::Vector2d& vel_i, const Eigen::Vector2d& vel_j, double td_i,
                     double td_j, const Eigen::Matrix2d& sqrt_info);

  /// Ceres evaluation with lifted pose Jacobians.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector2d xy_i_;
  Eigen::Vector2d xy_j_;
  Eigen::Vector2d vel_i_;
  Eigen::Vector2d vel_j_;
  double td_i_;
  double td_j_;
  Eigen::Matrix2d sqrt_info_;
};

}  // namespace vins::factors
