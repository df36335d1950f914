#include "factors/pose_manifold.h"

#include "factors/rotation.h"

namespace vins::factors {

void pose_to_array(const Eigen::Vector3d& p, const Eigen::Quaterniond& q, double* block) {
  Eigen::Map<Eigen::Vector3d>{block} = p;
  Eigen::Map<Eigen::Vector4d>(block + 3) = q.coeffs();
}

Eigen::Vector3d pose_position(const double* block) {
  return Eigen::Map<const Eigen::Vector3d>(block);
}

Eigen::Quaterniond pose_rotation(const double* block) {
  return Eigen::Map<const Eigen::Quaterniond>(block + 3).normalized();
}

bool PoseManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Eigen::Map<const Eigen::Vector3d> dp(delta);
  const Eigen::Map<const Eigen::Vector3d> dtheta(delta + 3);
  const Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  Eigen::Map<Eigen::Vector3d>{x_plus_delta} = Eigen::Map<const Eigen::Vector3d>(x) + dp;
  Eigen::Map<Eigen::Quaterniond>(x_plus_delta + 3) = (q * exp_quat(dtheta)).normalized();
  return true;
}

Eigen::Matrix<double, 7, 6, Eigen::RowMajor> pose_plus_jacobian(const double* x) {
  const Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> J =
      Eigen::Matrix<double, 7, 6, Eigen::RowMajor>::Zero();
  J.block<3, 3>(0, 0).setIdentity();
  // d (q * [dtheta/2, 1]) / d dtheta: vector part 0.5 (w I + [v]x), scalar part -0.5 v^T.
  J.block<3, 3>(3, 3) = 0.5 * (q.w() * Eigen::Matrix3d::Identity() + skew(q.vec()));
  J.block<1, 3>(6, 3) = -0.5 * q.vec().transpose();
  return J;
}

Eigen::Matrix<double, 6, 7, Eigen::RowMajor> pose_minus_jacobian(const double* x) {
  const Eigen::Map<const Eigen::Quaterniond> q(x + 3);
  Eigen::Matrix<double, 6, 7, Eigen::RowMajor> J =
      Eigen::Matrix<double, 6, 7, Eigen::RowMajor>::Zero();
  J.block<3, 3>(0, 0).setIdentity();
  // Log(q^-1 q_y) ~= 2 vec(q^-1 q_y) near q_y = q.
  J.block<3, 3>(3, 3) = 2.0 * (q.w() * Eigen::Matrix3d::Identity() - skew(q.vec()));
  J.block<3, 1>(3, 6) = -2.0 * q.vec();
  return J;
}

bool PoseManifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>>{jacobian} = pose_plus_jacobian(x);
  return true;
}

bool PoseManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  const Eigen::Map<const Eigen::Quaterniond> qx(x + 3);
  const Eigen::Map<const Eigen::Quaterniond> qy(y + 3);
  Eigen::Map<Eigen::Vector3d>{y_minus_x} =
      Eigen::Map<const Eigen::Vector3d>(y) - Eigen::Map<const Eigen::Vector3d>(x);
  Eigen::Map<Eigen::Vector3d>(y_minus_x + 3) = log_quat(qx.conjugate() * qy);
  return true;
}

bool PoseManifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>>{jacobian} = pose_minus_jacobian(x);
  return true;
}

void lift_jacobian(const Eigen::Ref<const Eigen::MatrixXd>& j_min, const double* x,
                   double* j_ambient) {
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, kPoseAmbientSize, Eigen::RowMajor>>(
      j_ambient, j_min.rows(), kPoseAmbientSize)
      .noalias() = j_min * pose_minus_jacobian(x);
}

}  // namespace vins::factors
