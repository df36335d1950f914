#include "factors/projection_factor.h"

#include <cmath>

#include "factors/pose_manifold.h"
#include "factors/rotation.h"

namespace vins::factors {

namespace {

bool write_ceres_outputs(const Eigen::Vector2d& r, const ProjectionJacobians& jac,
                         double const* const* parameters, double* residuals, double** jacobians,
                         bool with_td) {
  Eigen::Map<Eigen::Vector2d>{residuals} = r;
  if (!r.allFinite()) {
    return false;
  }
  if (jacobians == nullptr) {
    return true;
  }
  if (jacobians[0] != nullptr) {
    lift_jacobian(jac.pose_i, parameters[0], jacobians[0]);
  }
  if (jacobians[1] != nullptr) {
    lift_jacobian(jac.pose_j, parameters[1], jacobians[1]);
  }
  if (jacobians[2] != nullptr) {
    lift_jacobian(jac.extrinsic, parameters[2], jacobians[2]);
  }
  if (jacobians[3] != nullptr) {
    Eigen::Map<Eigen::Vector2d>{jacobians[3]} = jac.inverse_depth;
  }
  if (with_td && jacobians[4] != nullptr) {
    Eigen::Map<Eigen::Vector2d>{jacobians[4]} = jac.td;
  }
  return true;
}

// projection_residual, computing the extrinsic and td Jacobians only when asked (Ceres passes no
// Jacobian for constant blocks); the entries not computed are left untouched.
Eigen::Vector2d projection_residual_impl(const Eigen::Vector2d& xy_i, const Eigen::Vector2d& xy_j,
                                         const Eigen::Vector2d& vel_i, const Eigen::Vector2d& vel_j,
                                         double td_i, double td_j, const Eigen::Matrix2d& sqrt_info,
                                         const double* pose_i, const double* pose_j,
                                         const double* extrinsic, double inverse_depth, double td,
                                         ProjectionJacobians* jac, bool want_extrinsic,
                                         bool want_td) {
  const Eigen::Vector3d p_i = pose_position(pose_i);
  const Eigen::Matrix3d R_i = pose_rotation(pose_i).toRotationMatrix();
  const Eigen::Vector3d p_j = pose_position(pose_j);
  const Eigen::Matrix3d R_j = pose_rotation(pose_j).toRotationMatrix();
  const Eigen::Vector3d t_bc = pose_position(extrinsic);
  const Eigen::Matrix3d R_bc = pose_rotation(extrinsic).toRotationMatrix();

  const Eigen::Vector2d obs_i = xy_i - (td - td_i) * vel_i;
  const Eigen::Vector2d obs_j = xy_j - (td - td_j) * vel_j;
  const Eigen::Vector3d h_i(obs_i.x(), obs_i.y(), 1.0);
  const double lambda = inverse_depth;
  const Eigen::Vector3d P_ci = h_i / lambda;
  const Eigen::Vector3d P_bi = R_bc * P_ci + t_bc;
  const Eigen::Vector3d P_w = R_i * P_bi + p_i;
  const Eigen::Vector3d P_bj = R_j.transpose() * (P_w - p_j);
  const Eigen::Vector3d P_cj = R_bc.transpose() * (P_bj - t_bc);
  const double z = P_cj.z();
  const Eigen::Vector2d r = sqrt_info * (P_cj.head<2>() / z - obs_j);
  if (jac == nullptr) {
    return r;
  }

  Eigen::Matrix<double, 2, 3> reduce;
  reduce << 1.0 / z, 0.0, -P_cj.x() / (z * z), 0.0, 1.0 / z, -P_cj.y() / (z * z);
  reduce = sqrt_info * reduce;
  const Eigen::Matrix3d R_cb_R_bj_w = R_bc.transpose() * R_j.transpose();
  const Eigen::Matrix3d R_ci_to_cj = R_cb_R_bj_w * R_i * R_bc;

  Eigen::Matrix<double, 3, 6> d;
  d.leftCols<3>() = R_cb_R_bj_w;
  d.rightCols<3>() = -R_cb_R_bj_w * R_i * skew(P_bi);
  jac->pose_i = reduce * d;

  d.leftCols<3>() = -R_cb_R_bj_w;
  d.rightCols<3>() = R_bc.transpose() * skew(P_bj);
  jac->pose_j = reduce * d;

  if (want_extrinsic) {
    d.leftCols<3>() = R_bc.transpose() * (R_j.transpose() * R_i - Eigen::Matrix3d::Identity());
    d.rightCols<3>() = -R_ci_to_cj * skew(P_ci) + skew(P_cj);
    jac->extrinsic = reduce * d;
  }

  jac->inverse_depth = reduce * (R_ci_to_cj * (-h_i / (lambda * lambda)));

  if (want_td) {
    const Eigen::Vector3d dh_dtd(-vel_i.x(), -vel_i.y(), 0.0);
    jac->td = reduce * (R_ci_to_cj * (dh_dtd / lambda)) + sqrt_info * vel_j;
  }
  return r;
}

}  // namespace

Eigen::Vector2d projection_residual(const Eigen::Vector2d& xy_i, const Eigen::Vector2d& xy_j,
                                    const Eigen::Vector2d& vel_i, const Eigen::Vector2d& vel_j,
                                    double td_i, double td_j, const Eigen::Matrix2d& sqrt_info,
                                    const double* pose_i, const double* pose_j,
                                    const double* extrinsic, double inverse_depth, double td,
                                    ProjectionJacobians* jac) {
  return projection_residual_impl(xy_i, xy_j, vel_i, vel_j, td_i, td_j, sqrt_info, pose_i, pose_j,
                                  extrinsic, inverse_depth, td, jac, true, true);
}

ProjectionFactor::ProjectionFactor(const Eigen::Vector2d& xy_i, const Eigen::Vector2d& xy_j,
                                   const Eigen::Matrix2d& sqrt_info)
    : xy_i_(xy_i), xy_j_(xy_j), sqrt_info_(sqrt_info) {}

bool ProjectionFactor::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  ProjectionJacobians jac;
  const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
  const Eigen::Vector2d r = projection_residual_impl(
      xy_i_, xy_j_, zero, zero, 0.0, 0.0, sqrt_info_, parameters[0], parameters[1], parameters[2],
      parameters[3][0], 0.0, jacobians != nullptr ? &jac : nullptr,
      jacobians != nullptr && jacobians[2] != nullptr, false);
  return write_ceres_outputs(r, jac, parameters, residuals, jacobians, false);
}

ProjectionTdFactor::ProjectionTdFactor(const Eigen::Vector2d& xy_i, const Eigen::Vector2d& xy_j,
                                       const Eigen::Vector2d& vel_i, const Eigen::Vector2d& vel_j,
                                       double td_i, double td_j, const Eigen::Matrix2d& sqrt_info)
    : xy_i_(xy_i),
      xy_j_(xy_j),
      vel_i_(vel_i),
      vel_j_(vel_j),
      td_i_(td_i),
      td_j_(td_j),
      sqrt_info_(sqrt_info) {}

bool ProjectionTdFactor::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  ProjectionJacobians jac;
  const Eigen::Vector2d r = projection_residual_impl(
      xy_i_, xy_j_, vel_i_, vel_j_, td_i_, td_j_, sqrt_info_, parameters[0], parameters[1],
      parameters[2], parameters[3][0], parameters[4][0], jacobians != nullptr ? &jac : nullptr,
      jacobians != nullptr && jacobians[2] != nullptr,
      jacobians != nullptr && jacobians[4] != nullptr);
  return write_ceres_outputs(r, jac, parameters, residuals, jacobians, true);
}

}  // namespace vins::factors
