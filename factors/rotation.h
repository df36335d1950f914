// SO(3) and quaternion helpers: the only place in the project that implements them.
// Conventions: Hamilton quaternions (Eigen), right perturbation R * Exp(phi).
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vins::factors {

inline constexpr double kDegToRad = M_PI / 180.0;  ///< degrees to radians
inline constexpr double kRadToDeg = 180.0 / M_PI;  ///< radians to degrees

/// Skew-symmetric matrix [v]x such that skew(v) * w == v.cross(w).
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

/// SO(3) exponential map of a rotation vector phi [rad].
Eigen::Matrix3d exp_so3(const Eigen::Vector3d& phi);

/// Unit quaternion of the rotation vector phi [rad].
Eigen::Quaterniond exp_quat(const Eigen::Vector3d& phi);

/// SO(3) logarithm: rotation vector [rad] with norm in [0, pi].
Eigen::Vector3d log_so3(const Eigen::Matrix3d& R);

/// Rotation vector [rad] of a unit quaternion (shortest, norm in [0, pi]).
Eigen::Vector3d log_quat(const Eigen::Quaterniond& q);

/// Right Jacobian Jr(phi): Exp(phi + d) ~= Exp(phi) * Exp(Jr(phi) * d).
Eigen::Matrix3d right_jacobian(const Eigen::Vector3d& phi);

/// Inverse of the right Jacobian.
Eigen::Matrix3d right_jacobian_inv(const Eigen::Vector3d& phi);

/// Left product matrix: coeffs4(q * p) == quat_left(q) * coeffs4(p), coeffs4 = [w, x, y, z].
Eigen::Matrix4d quat_left(const Eigen::Quaterniond& q);

/// Right product matrix: coeffs4(p * q) == quat_right(q) * coeffs4(p), coeffs4 = [w, x, y, z].
Eigen::Matrix4d quat_right(const Eigen::Quaterniond& q);

/// First-order small-angle quaternion [1, dtheta/2] (normalized).
Eigen::Quaterniond small_angle_quat(const Eigen::Vector3d& dtheta);

/// Quaternion with non-negative w representing the same rotation.
Eigen::Quaterniond positive_w(const Eigen::Quaterniond& q);

/// Yaw angle [rad] (rotation about world z) of a body rotation R_w_b, ZYX convention.
double yaw_of(const Eigen::Matrix3d& R_w_b);

/// R = Rz(yaw) Ry(pitch) Rx(roll) [rad], the ZYX convention of yaw_of.
Eigen::Matrix3d yaw_pitch_roll(double yaw, double pitch, double roll);

/// Pitch and roll [rad] of R = Rz(yaw) Ry(pitch) Rx(roll) (pitch in [-pi/2, pi/2]).
void pitch_roll_of(const Eigen::Matrix3d& R, double* pitch, double* roll);

/// Angle of the rotation q [rad], in [0, pi] (the norm of log_quat(q)).
double rotation_angle(const Eigen::Quaterniond& q);

/// Angle of the rotation between a and b (of a^T b) [deg], in [0, 180].
double rotation_angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

/// Angle of the rotation between the unit quaternions a and b [deg], in [0, 180].
double rotation_angle_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

/// Angle between the directions of the (non-zero) vectors a and b [deg], in [0, 180].
double angle_between_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

/// Rotation R minimizing sum_i |to_i - R from_i|^2 over direction pairs (Kabsch without
/// centering: the rotation about the origin that best maps the `from` directions onto the `to`
/// ones). Needs at least two non-parallel pairs of equal count (std::invalid_argument otherwise
/// for a size mismatch or fewer than two pairs).
Eigen::Matrix3d rotation_fitting(const std::vector<Eigen::Vector3d>& from,
                                 const std::vector<Eigen::Vector3d>& to);

/// Rotation that maps the unit vector `from` onto the unit vector `to` (minimal angle).
Eigen::Matrix3d rotation_between(const Eigen::Vector3d& from, const Eigen::Vector3d& to);

}  // namespace vins::factors
