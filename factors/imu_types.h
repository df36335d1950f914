// Raw inertial measurements.
#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace vins::factors {

/// One IMU sample in the body (IMU) frame.
struct ImuSample {
  std::int64_t t_ns = 0;                          ///< timestamp [ns]
  Eigen::Vector3d gyr = Eigen::Vector3d::Zero();  ///< angular velocity [rad/s]
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();  ///< specific force [m/s^2]
};

}  // namespace vins::factors
