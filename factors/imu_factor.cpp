#include "factors/imu_factor.h"

#include <stdexcept>
#include <utility>

#include "factors/pose_manifold.h"

namespace vins::factors {

Eigen::Matrix<double, 15, 15> imu_sqrt_information(const ImuPreintegration& pre) {
  using Matrix15 = Eigen::Matrix<double, 15, 15>;
  const Eigen::LLT<Matrix15> cov_llt(pre.covariance());
  if (cov_llt.info() != Eigen::Success) {
    throw std::invalid_argument(
        "imu_sqrt_information: preintegration covariance is not positive definite");
  }
  Matrix15 info = cov_llt.solve(Matrix15::Identity());
  info = 0.5 * (info + info.transpose()).eval();
  const Eigen::LLT<Matrix15> info_llt(info);
  if (info_llt.info() != Eigen::Success) {
    throw std::invalid_argument("imu_sqrt_information: information is not positive definite");
  }
  return info_llt.matrixU();
}

void speed_bias_to_array(const NavState& s, double* block) {
  Eigen::Map<Eigen::Matrix<double, 9, 1>> b(block);
  b << s.v_w_b, s.ba, s.bg;
}

NavState nav_state_from_arrays(const double* pose, const double* speed_bias) {
  NavState s;
  s.p_w_b = pose_position(pose);
  s.q_w_b = pose_rotation(pose);
  s.v_w_b = Eigen::Map<const Eigen::Vector3d>(speed_bias);
  s.ba = Eigen::Map<const Eigen::Vector3d>(speed_bias + 3);
  s.bg = Eigen::Map<const Eigen::Vector3d>(speed_bias + 6);
  return s;
}

Eigen::Matrix<double, 15, 1> imu_factor_residual(const ImuPreintegration& pre,
                                                 const Eigen::Matrix<double, 15, 15>& sqrt_info,
                                                 const Eigen::Vector3d& G, const double* pose_i,
                                                 const double* speed_bias_i, const double* pose_j,
                                                 const double* speed_bias_j,
                                                 ImuResidualJacobians* jac) {
  const NavState si = nav_state_from_arrays(pose_i, speed_bias_i);
  const NavState sj = nav_state_from_arrays(pose_j, speed_bias_j);
  const Eigen::Matrix<double, 15, 1> r = sqrt_info * pre.residual(si, sj, G, jac);
  if (jac != nullptr) {
    jac->pose_i = sqrt_info * jac->pose_i;
    jac->speed_bias_i = sqrt_info * jac->speed_bias_i;
    jac->pose_j = sqrt_info * jac->pose_j;
    jac->speed_bias_j = sqrt_info * jac->speed_bias_j;
  }
  return r;
}

ImuFactor::ImuFactor(std::shared_ptr<const ImuPreintegration> pre, const Eigen::Vector3d& G)
    : pre_(std::move(pre)), G_(G), sqrt_info_(imu_sqrt_information(*pre_)) {}

bool ImuFactor::Evaluate(double const* const* parameters, double* residuals,
                         double** jacobians) const {
  ImuResidualJacobians jac;
  const bool want_jac = jacobians != nullptr;
  Eigen::Map<Eigen::Matrix<double, 15, 1>>{residuals} =
      imu_factor_residual(*pre_, sqrt_info_, G_, parameters[0], parameters[1], parameters[2],
                          parameters[3], want_jac ? &jac : nullptr);
  if (!want_jac) {
    return true;
  }
  using SpeedBiasJacobian = Eigen::Matrix<double, 15, 9, Eigen::RowMajor>;
  if (jacobians[0] != nullptr) {
    lift_jacobian(jac.pose_i, parameters[0], jacobians[0]);
  }
  if (jacobians[1] != nullptr) {
    Eigen::Map<SpeedBiasJacobian>{jacobians[1]} = jac.speed_bias_i;
  }
  if (jacobians[2] != nullptr) {
    lift_jacobian(jac.pose_j, parameters[2], jacobians[2]);
  }
  if (jacobians[3] != nullptr) {
    Eigen::Map<SpeedBiasJacobian>{jacobians[3]} = jac.speed_bias_j;
  }
  return true;
}

}  // namespace vins::factors
