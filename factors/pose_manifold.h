// Pose manifold for parameter blocks [p(3), q(x, y, z, w)] with the RIGHT perturbation.
//   Plus(x, [dp, dtheta])  = [p + dp, q * Exp(dtheta)]
//   Minus(y, x)            = [p_y - p_x, Log(q_x^-1 * q_y)]
// PlusJacobian (7x6) and MinusJacobian (6x7) are the true derivatives at delta = 0 / y = x.
// Factors compute minimal Jacobians J_min (rows x 6, wrt [dp, dtheta]) and hand Ceres the
// ambient Jacobian J_min * MinusJacobian(x) (lift_jacobian); since MinusJacobian(x) *
// PlusJacobian(x) = I, Ceres (and GradientChecker) recover J_min = J_ambient * PlusJacobian(x).
// Note: Ceres' own QuaternionManifold/EigenQuaternionManifold perturb on the LEFT.
#pragma once

#include <ceres/manifold.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vins::factors {

/// Ambient size of a pose block [p(3), q(x, y, z, w)].
constexpr int kPoseAmbientSize = 7;
/// Tangent size of a pose block [dp(3), dtheta(3)].
constexpr int kPoseTangentSize = 6;

/// ceres::Manifold over [p, q(x,y,z,w)] with right perturbation q * Exp(dtheta).
class PoseManifold : public ceres::Manifold {
 public:
  /// 7.
  int AmbientSize() const override { return kPoseAmbientSize; }
  /// 6.
  int TangentSize() const override { return kPoseTangentSize; }
  /// x_plus_delta = [p + dp, q * Exp(dtheta)] (quaternion re-normalized).
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  /// 7x6 row-major d Plus(x, delta) / d delta at delta = 0.
  bool PlusJacobian(const double* x, double* jacobian) const override;
  /// y_minus_x = [p_y - p_x, Log(q_x^-1 q_y)].
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  /// 6x7 row-major d Minus(y, x) / d y at y = x.
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

/// 7x6 row-major PlusJacobian of the pose block x.
Eigen::Matrix<double, 7, 6, Eigen::RowMajor> pose_plus_jacobian(const double* x);

/// 6x7 row-major MinusJacobian of the pose block x.
Eigen::Matrix<double, 6, 7, Eigen::RowMajor> pose_minus_jacobian(const double* x);

/// Writes j_min (rows x 6, wrt the pose tangent) as the rows x 7 row-major ambient Jacobian
/// j_min * MinusJacobian(x) into j_ambient (Ceres layout).
void lift_jacobian(const Eigen::Ref<const Eigen::MatrixXd>& j_min, const double* x,
                   double* j_ambient);

/// Writes [p, q(x,y,z,w)] into block (7 doubles).
void pose_to_array(const Eigen::Vector3d& p, const Eigen::Quaterniond& q, double* block);

/// Position of a pose block.
Eigen::Vector3d pose_position(const double* block);

/// Rotation of a pose block (normalized).
Eigen::Quaterniond pose_rotation(const double* block);

}  // namespace vins::factors
