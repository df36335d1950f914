#include "factors/imu_options.h"

#include <cmath>

namespace vins::factors {

std::vector<std::string> ImuNoiseOptions::validate() const {
  std::vector<std::string> errors;
  // 10 (SI units) is far above any IMU's density: a larger value is a typo or a unit mix-up.
  auto positive = [&errors](const char* name, double value) {
    if (!(value > 0.0 && value <= 10.0))
      errors.push_back(std::string(name) + " must be in (0, 10]");
  };
  positive("acc_n", acc_n);
  positive("gyr_n", gyr_n);
  positive("acc_w", acc_w);
  positive("gyr_w", gyr_w);
  if (!std::isfinite(g_norm) || g_norm < 9.0 || g_norm > 10.5) {
    errors.push_back("g_norm must be in [9.0, 10.5] m/s^2");
  }
  return errors;
}

}  // namespace vins::factors
