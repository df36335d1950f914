#include "factors/imu_options.h"

#include <cmath>

namespace vins::factors {

std::vector<std::string> ImuNoiseOptions::validate() const {
  std::vector<std::string> errors;
  auto positive = [&errors](const char* name, double value) {
    if (!std::isfinite(value) || value <= 0.0) {
      errors.push_back(std::string(name) + " must be a positive finite number");
    }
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
