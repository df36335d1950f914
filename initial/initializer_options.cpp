#include "initial/initializer_options.h"

namespace vins::initial {

std::vector<std::string> InitializerOptions::validate() const {
  std::vector<std::string> e;
  if (window_keyframes < 4 || window_keyframes > 30)
    e.push_back("window_keyframes must be in [4, 30]");
  if (!(keyframe_interval_s >= 0.02 && keyframe_interval_s <= 2.0))
    e.push_back("keyframe_interval_s must be in [0.02, 2] s");
  if (!(min_excitation >= 0.0 && min_excitation <= 10.0))
    e.push_back("min_excitation must be in [0, 10] m/s^2");
  if (min_features < 5 || min_features > 1000) e.push_back("min_features must be in [5, 1000]");
  if (!(max_gravity_error > 0.0 && max_gravity_error <= 5.0))
    e.push_back("max_gravity_error must be in (0, 5] m/s^2");
  return e;
}

}  // namespace vins::initial
