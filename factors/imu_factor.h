// IMU preintegration factor (seed 001 eq. 51, Jacobians as eqs. 55-58 with exact rotation terms).
//
// Residual (15): sqrt_info * r, r = ImuPreintegration::residual(i, j, G) in the error-state order
//   [0 position, 3 rotation Log(gamma_c^-1 q_i^-1 q_j), 6 velocity, 9 ba_j - ba_i, 12 bg_j - bg_i],
// sqrt_info^T sqrt_info = covariance^-1 (LLT of the information).
// Parameter blocks: [pose_i (7: p, q xyzw), speed_bias_i (9: v, ba, bg), pose_j (7), speed_bias_j
// (9)]. Pose tangent [dp, dtheta] with right perturbation (PoseManifold); the minimal pose
// Jacobians are lifted to 7 columns with lift_jacobian, so use PoseManifold on the pose blocks.
#pragma once

#include <memory>

#include <ceres/sized_cost_function.h>
#include <Eigen/Core>

#include "factors/imu_preintegration.h"
#include "factors/nav_state.h"

namespace vins::factors {

/// Upper-triangular S with S^T S = covariance^-1; throws std::invalid_argument if not positive
/// definite.
Eigen::Matrix<double, 15, 15> imu_sqrt_information(const ImuPreintegration& pre);

/// Speed-bias block size [v(3), ba(3), bg(3)].
constexpr int kSpeedBiasSize = 9;

/// Writes [v, ba, bg] of a state into block (9 doubles).
void speed_bias_to_array(const NavState& s, double* block);

/// NavState from a pose block and a speed-bias block (t_ns left 0).
NavState nav_state_from_arrays(const double* pose, const double* speed_bias);

/// Weighted IMU residual sqrt_info * r and (if jac is not null) the weighted MINIMAL Jacobians.
Eigen::Matrix<double, 15, 1> imu_factor_residual(const ImuPreintegration& pre,
                                                 const Eigen::Matrix<double, 15, 15>& sqrt_info,
                                                 const Eigen::Vector3d& G, const double* pose_i,
                                                 const double* speed_bias_i, const double* pose_j,
                                                 const double* speed_bias_j,
                                                 ImuResidualJacobians* jac);

/// Ceres cost function over [pose_i, speed_bias_i, pose_j, speed_bias_j].
class ImuFactor : public ceres::SizedCostFunction<15, 7, 9, 7, 9> {
 public:
  /// Shares the preintegration (not modified); G = (0, 0, g_norm) [m/s^2].
  ImuFactor(std::shared_ptr<const ImuPreintegration> pre, const Eigen::Vector3d& G);

  /// Ceres evaluation with ambient (lifted) pose Jacobians.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// The preintegration in use.
  const ImuPreintegration& preintegration() const { return *pre_; }
  /// The square-root information in use.
  const Eigen::Matrix<double, 15, 15>& sqrt_information() const { return sqrt_info_; }

 private:
  std::shared_ptr<const ImuPreintegration> pre_;
  Eigen::Vector3d G_;
  Eigen::Matrix<double, 15, 15> sqrt_info_;
};

}  // namespace vins::factors
