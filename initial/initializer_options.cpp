#include "initial/initializer_options.h"

namespace vins::initial {

std::string to_string(InitMethod method) {
  switch (method) {
    case InitMethod::kDrtTight:
      return "drt_tight";
    case InitMethod::kDrtLoose:
      return "drt_loose";
    case InitMethod::kSfm:
      return "sfm";
  }
  return "unknown";
}

bool parse_init_method(const std::string& name, InitMethod* method) {
  for (InitMethod m : {InitMethod::kDrtTight, InitMethod::kDrtLoose, InitMethod::kSfm}) {
    if (name == to_string(m)) {
      *method = m;
      return true;
    }
  }
  return false;
}

std::vector<std::string> InitializerOptions::validate() const {
  std::vector<std::string> e;
  if (window_keyframes < 4 || window_keyframes > 30)
    e.push_back("window_keyframes must be in [4, 30]");
  if (!(keyframe_interval_s >= 0.02 && keyframe_interval_s <= 2.0))
    e.push_back("keyframe_interval_s must be in [0.02, 2] s");
  if (max_window_stride < 1 || max_window_stride > 10)
    e.push_back("max_window_stride must be in [1, 10]");
  if (!(min_excitation >= 0.0 && min_excitation <= 10.0))
    e.push_back("min_excitation must be in [0, 10] m/s^2");
  if (min_features < 5 || min_features > 1000) e.push_back("min_features must be in [5, 1000]");
  if (!(max_gravity_error > 0.0 && max_gravity_error <= 5.0))
    e.push_back("max_gravity_error must be in (0, 5] m/s^2");
  if (min_pair_features < 5 || min_pair_features > 1000)
    e.push_back("min_pair_features must be in [5, 1000]");
  if (!(gyro_robust_scale >= 0.0 && gyro_robust_scale <= 1.0))
    e.push_back("gyro_robust_scale must be in [0, 1] (0: no robust loss)");
  if (gyro_max_iterations < 1 || gyro_max_iterations > 10000)
    e.push_back("gyro_max_iterations must be in [1, 10000]");
  if (!(max_gyro_bias > 0.0 && max_gyro_bias <= 10.0))
    e.push_back("max_gyro_bias must be in (0, 10] rad/s");
  if (!(min_feature_angle_deg >= 0.0 && min_feature_angle_deg <= 30.0))
    e.push_back("min_feature_angle_deg must be in [0, 30] deg");
  if (!(max_speed > 0.0 && max_speed <= 1000.0)) e.push_back("max_speed must be in (0, 1000] m/s");
  if (!(sfm_min_parallax_deg >= 0.0 && sfm_min_parallax_deg <= 45.0))
    e.push_back("sfm_min_parallax_deg must be in [0, 45] deg");
  if (sfm_min_correspondences < 8 || sfm_min_correspondences > 1000)
    e.push_back("sfm_min_correspondences must be in [8, 1000]");
  if (sfm_ba_iterations < 0 || sfm_ba_iterations > 1000)
    e.push_back("sfm_ba_iterations must be in [0, 1000]");
  if (!(sfm_ransac_threshold > 0.0 && sfm_ransac_threshold <= 0.1))
    e.push_back("sfm_ransac_threshold must be in (0, 0.1] (normalized image units)");
  if (!(acc_bias_prior >= 0.0 && acc_bias_prior <= 1e6))
    e.push_back("acc_bias_prior must be in [0, 1e6]");
  if (!(acc_bias_bound >= 0.0 && acc_bias_bound <= 10.0))
    e.push_back("acc_bias_bound must be in [0, 10] m/s^2");
  if (!(max_predicted_scale_error > 0.0 && max_predicted_scale_error <= 10.0))
    e.push_back("max_predicted_scale_error must be in (0, 10]");
  if (!(max_predicted_gravity_deg > 0.0 && max_predicted_gravity_deg <= 180.0))
    e.push_back("max_predicted_gravity_deg must be in (0, 180] deg");
  return e;
}

}  // namespace vins::initial
