// IMU noise model options (continuous-time densities, as in Kalibr / EuRoC sensor.yaml).
#pragma once

#include <string>
#include <vector>

namespace vins::factors {

struct ImuNoiseOptions {
  double acc_n = 2.0e-3;     ///< accelerometer white noise [m/s^2/sqrt(Hz)]
  double gyr_n = 1.6968e-4;  ///< gyroscope white noise [rad/s/sqrt(Hz)]
  double acc_w = 3.0e-3;     ///< accelerometer bias random walk [m/s^3/sqrt(Hz)]
  double gyr_w = 1.9393e-5;  ///< gyroscope bias random walk [rad/s^2/sqrt(Hz)]
  double g_norm = 9.81;      ///< gravity magnitude [m/s^2]

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const;
};

}  // namespace vins::factors
