// The navigation state of the body (IMU) frame: the one state representation.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vins::factors {

/// Body pose, velocity and IMU biases at one instant. World frame: z up; the gravity acceleration
/// is -G, G = (0, 0, g_norm).
struct NavState {
  std::int64_t t_ns = 0;                                      ///< timestamp [ns]
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();            ///< position of body in world [m]
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();  ///< rotation body -> world
  Eigen::Vector3d v_w_b = Eigen::Vector3d::Zero();            ///< velocity in world [m/s]
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();               ///< accelerometer bias [m/s^2]
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();               ///< gyroscope bias [rad/s]
};

}  // namespace vins::factors
