#include "estimator/estimator_options.h"

#include <cmath>

namespace vins::estimator {

std::vector<std::string> EstimatorOptions::validate() const {
  std::vector<std::string> e;
  if (window.window_size < 4 || window.window_size > 30)
    e.push_back("window.window_size must be in [4, 30]");
  if (!(window.keyframe_parallax_px > 0.0 && window.keyframe_parallax_px <= 100.0))
    e.push_back("window.keyframe_parallax_px must be in (0, 100] px");
  if (window.min_tracked_for_keyframe < 0)
    e.push_back("window.min_tracked_for_keyframe must be >= 0");
  if (solver.max_iterations < 1 || solver.max_iterations > 100)
    e.push_back("solver.max_iterations must be in [1, 100]");
  if (!(solver.function_tolerance > 0.0 && solver.function_tolerance < 1.0))
    e.push_back("solver.function_tolerance must be in (0, 1)");
  if (!(solver.max_solver_time_s >= 0.0 && solver.max_solver_time_s <= 10.0))
    e.push_back("solver.max_solver_time_s must be in [0, 10] s");
  if (solver.robust_loss != "huber" && solver.robust_loss != "cauchy" &&
      solver.robust_loss != "none")
    e.push_back("solver.robust_loss must be one of huber, cauchy, none");
  if (!(solver.robust_loss_scale_px > 0.0 && solver.robust_loss_scale_px <= 50.0))
    e.push_back("solver.robust_loss_scale_px must be in (0, 50] px");
  if (!(solver.pixel_sigma > 0.0 && solver.pixel_sigma <= 20.0))
    e.push_back("solver.pixel_sigma must be in (0, 20] px");
  if (!(solver.outlier_reprojection_px > 0.0))
    e.push_back("solver.outlier_reprojection_px must be > 0 px");
  if (!(solver.repropagate_acc_bias_change > 0.0))
    e.push_back("solver.repropagate_acc_bias_change must be > 0 m/s^2");
  if (!(solver.repropagate_gyr_bias_change > 0.0))
    e.push_back("solver.repropagate_gyr_bias_change must be > 0 rad/s");
  if (!(solver.init_acc_bias_sigma >= 0.0 && solver.init_acc_bias_sigma <= 10.0))
    e.push_back("solver.init_acc_bias_sigma must be in [0, 10] m/s^2");
  if (triangulation.min_observations < 2)
    e.push_back("triangulation.min_observations must be >= 2");
  if (!(triangulation.min_depth_m > 0.0)) {
    e.push_back("triangulation.min_depth_m must be > 0 m");
  } else if (!(triangulation.max_depth_m > triangulation.min_depth_m)) {
    e.push_back("triangulation.max_depth_m must be > triangulation.min_depth_m");
  }
  if (!(triangulation.min_ray_angle_deg >= 0.0 && triangulation.min_ray_angle_deg < 90.0))
    e.push_back("triangulation.min_ray_angle_deg must be in [0, 90) deg");
  if (failure.min_tracked_features < 0) e.push_back("failure.min_tracked_features must be >= 0");
  if (!(failure.max_feature_starvation_s >= 0.0 && failure.max_feature_starvation_s <= 60.0))
    e.push_back("failure.max_feature_starvation_s must be in [0, 60] s");
  if (!(failure.max_acc_bias > 0.0)) e.push_back("failure.max_acc_bias must be > 0");
  if (!(failure.max_gyr_bias > 0.0)) e.push_back("failure.max_gyr_bias must be > 0");
  if (!(failure.max_position_jump_m > 0.0)) e.push_back("failure.max_position_jump_m must be > 0");
  if (!(failure.max_rotation_jump_deg > 0.0 && failure.max_rotation_jump_deg <= 180.0))
    e.push_back("failure.max_rotation_jump_deg must be in (0, 180] deg");
  if (!(failure.max_bridge_s > 0.0 && failure.max_bridge_s <= 600.0))
    e.push_back("failure.max_bridge_s must be in (0, 600] s");
  if (!(failure.max_bridge_velocity_error > 0.0))
    e.push_back("failure.max_bridge_velocity_error must be > 0 m/s");
  if (!(std::abs(calibration.time_offset_s) <= 0.5))
    e.push_back("calibration.time_offset_s must be in [-0.5, 0.5] s");
  if (!(calibration.rolling_shutter_readout_s >= 0.0 &&
        calibration.rolling_shutter_readout_s <= 0.1))
    e.push_back("calibration.rolling_shutter_readout_s must be in [0, 0.1] s");
  const CalibrationOptions& c = calibration;
  if (!(c.extrinsic_prior_rotation_deg >= 0.0 && c.extrinsic_prior_rotation_deg <= 180.0))
    e.push_back("calibration.extrinsic_prior_rotation_deg must be in [0, 180] deg");
  if (!(c.extrinsic_prior_translation_m >= 0.0 && c.extrinsic_prior_translation_m <= 10.0))
    e.push_back("calibration.extrinsic_prior_translation_m must be in [0, 10] m");
  if (!(c.extrinsic_first_window_ratio >= 0.0 && c.extrinsic_first_window_ratio <= 1.0))
    e.push_back("calibration.extrinsic_first_window_ratio must be in [0, 1]");
  if (!(c.time_offset_range_s > 0.0 && c.time_offset_range_s <= 0.5))
    e.push_back("calibration.time_offset_range_s must be in (0, 0.5] s");
  if (!(c.time_offset_recut_s > 0.0 && c.time_offset_recut_s <= 0.1))
    e.push_back("calibration.time_offset_recut_s must be in (0, 0.1] s");
  if (!(c.time_offset_release_sigma_s > 0.0 && c.time_offset_release_sigma_s <= 0.5))
    e.push_back("calibration.time_offset_release_sigma_s must be in (0, 0.5] s");
  if (!(c.uncertainty_interval_s >= 0.0 && c.uncertainty_interval_s <= 60.0))
    e.push_back("calibration.uncertainty_interval_s must be in [0, 60] s");
  if (!(c.settle_window_s > 0.0 && c.settle_window_s <= 600.0))
    e.push_back("calibration.settle_window_s must be in (0, 600] s");
  if (!(c.settle_rotation_deg > 0.0))
    e.push_back("calibration.settle_rotation_deg must be > 0 deg");
  if (!(c.settle_translation_m > 0.0))
    e.push_back("calibration.settle_translation_m must be > 0 m");
  if (!(c.settle_time_offset_s > 0.0))
    e.push_back("calibration.settle_time_offset_s must be > 0 s");
  if (c.hand_eye_pair_depth < 1 || c.hand_eye_pair_depth > 5)
    e.push_back("calibration.hand_eye_pair_depth must be in [1, 5]");
  return e;
}

}  // namespace vins::estimator
