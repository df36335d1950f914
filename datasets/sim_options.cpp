#include "datasets/sim_options.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/LU>

namespace vins::datasets {

Eigen::Matrix4d euroc_cam0_T_b_c() {
  Eigen::Matrix4d T;
  T << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,  //
      0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,       //
      -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,   //
      0.0, 0.0, 0.0, 1.0;
  return T;
}

std::vector<std::string> builtin_trajectory_names() {
  return {"figure8", "fast_rotation", "slow_hover", "static_start", "random_long"};
}

std::vector<std::string> SimOptions::validate() const {
  std::vector<std::string> errors;
  auto finite = [](double v) { return std::isfinite(v); };
  auto require = [&errors](bool ok, const std::string& message) {
    if (!ok) errors.push_back(message);
  };
  if (trajectory_file.empty()) {
    const auto names = builtin_trajectory_names();
    if (std::find(names.begin(), names.end(), trajectory) == names.end()) {
      std::ostringstream msg;
      msg << "trajectory '" << trajectory << "' is not a built-in (one of:";
      for (const auto& n : names) msg << ' ' << n;
      msg << ')';
      errors.push_back(msg.str());
    }
    require(finite(duration_s) && duration_s > 0.0, "duration_s must be > 0");
  } else {
    require(finite(duration_s) && duration_s >= 0.0,
            "duration_s must be >= 0 (0: the whole trajectory file)");
  }
  require(finite(duration_s) && duration_s <= 3600.0, "duration_s must be <= 3600 s");
  require(finite(trajectory_file_start_s) && trajectory_file_start_s >= 0.0,
          "trajectory_file_start_s must be >= 0");
  require(finite(static_duration_s) && static_duration_s >= 0.0, "static_duration_s must be >= 0");
  require(finite(file_knot_spacing_s) && file_knot_spacing_s >= 0.02 && file_knot_spacing_s <= 2.0,
          "file_knot_spacing_s must be in [0.02, 2] s");
  require(finite(file_cutoff_hz) && file_cutoff_hz > 0.0 && file_cutoff_hz <= 50.0,
          "file_cutoff_hz must be in (0, 50] Hz");
  for (const auto& e : imu_noise.validate()) errors.push_back("imu_noise." + e);
  require(finite(imu_rate_hz) && imu_rate_hz >= 10.0 && imu_rate_hz <= 10000.0,
          "imu_rate_hz must be in [10, 10000] Hz");
  require(finite(cam_rate_hz) && cam_rate_hz >= 0.5 && cam_rate_hz <= 200.0,
          "cam_rate_hz must be in [0.5, 200] Hz");
  if (finite(imu_rate_hz) && finite(cam_rate_hz) && imu_rate_hz >= 10.0 && cam_rate_hz >= 0.5) {
    require(cam_rate_hz <= imu_rate_hz, "cam_rate_hz must not exceed imu_rate_hz");
  }
  require(initial_gyr_bias.allFinite() && initial_gyr_bias.norm() < 1.0,
          "initial_gyr_bias must be finite with norm < 1 rad/s");
  require(initial_acc_bias.allFinite() && initial_acc_bias.norm() < 2.0,
          "initial_acc_bias must be finite with norm < 2 m/s^2");
  for (const auto& e : camera.validate()) errors.push_back("camera: " + e);
  const Eigen::Matrix3d R = T_b_c.topLeftCorner<3, 3>();
  require(T_b_c.allFinite() && (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 &&
              R.determinant() > 0.0 && T_b_c.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1)) &&
              T_b_c.topRightCorner<3, 1>().norm() < 1.0,
          "T_b_c must be a rigid transform (orthonormal rotation, |t| < 1 m)");
  require(finite(time_offset_s) && std::abs(time_offset_s) <= 0.1,
          "time_offset_s must be in [-0.1, 0.1] s");
  require(finite(min_clearance_m) && min_clearance_m > 0.05, "min_clearance_m must be > 0.05 m");
  require(finite(room_margin_xy_m) && room_margin_xy_m >= min_clearance_m,
          "room_margin_xy_m must be >= min_clearance_m");
  require(finite(room_margin_below_m) && room_margin_below_m >= min_clearance_m,
          "room_margin_below_m must be >= min_clearance_m");
  require(finite(room_margin_above_m) && room_margin_above_m >= min_clearance_m,
          "room_margin_above_m must be >= min_clearance_m");
  require(num_boxes >= 0 && num_boxes <= 200, "num_boxes must be in [0, 200]");
  require(num_pillars >= 0 && num_pillars <= 200, "num_pillars must be in [0, 200]");
  require(finite(texel_size_m) && texel_size_m >= 0.001 && texel_size_m <= 0.1,
          "texel_size_m must be in [0.001, 0.1] m");
  require(finite(texture_contrast) && texture_contrast >= 0.0 && texture_contrast <= 4.0,
          "texture_contrast must be in [0, 4]");
  require(
      finite(low_texture_fraction) && low_texture_fraction >= 0.0 && low_texture_fraction <= 1.0,
      "low_texture_fraction must be in [0, 1]");
  require(finite(pixel_noise_sigma) && pixel_noise_sigma >= 0.0 && pixel_noise_sigma <= 50.0,
          "pixel_noise_sigma must be in [0, 50] gray levels");
  require(finite(brightness_amplitude) && brightness_amplitude >= 0.0 && brightness_amplitude < 1.0,
          "brightness_amplitude must be in [0, 1)");
  require(finite(brightness_period_s) && brightness_period_s > 0.0,
          "brightness_period_s must be > 0");
  require(finite(dark_from_s) && dark_from_s >= 0.0, "dark_from_s must be >= 0 s");
  require(finite(dark_duration_s) && dark_duration_s >= 0.0 && dark_duration_s <= 3600.0,
          "dark_duration_s must be in [0, 3600] s");
  require(finite(exposure_s) && exposure_s >= 0.0 && exposure_s <= 0.1,
          "exposure_s must be in [0, 0.1] s");
  require(blur_samples >= 1 && blur_samples <= 64, "blur_samples must be in [1, 64]");
  require(finite(rolling_shutter_readout_s) && rolling_shutter_readout_s >= 0.0 &&
              rolling_shutter_readout_s <= 0.1,
          "rolling_shutter_readout_s must be in [0, 0.1] s");
  require(supersample >= 1 && supersample <= 4, "supersample must be in [1, 4]");
  require(occluder_rows >= 0 && occluder_rows <= camera.height / 2,
          "occluder_rows must be in [0, " + std::to_string(camera.height / 2) +
              "] px (half the image height)");
  require(finite(occluder_swing_px) && occluder_swing_px >= 0.0 &&
              occluder_swing_px <= camera.width / 2,
          "occluder_swing_px must be in [0, " + std::to_string(camera.width / 2) +
              "] px (half the image width)");
  require(occluder_swing_px == 0.0 || occluder_rows > 0,
          "occluder_swing_px needs an occluder (occluder_rows > 0)");
  require(finite(occluder_swing_hz) && occluder_swing_hz > 0.0 && occluder_swing_hz <= 10.0,
          "occluder_swing_hz must be in (0, 10] Hz");
  require(png_compression >= 0 && png_compression <= 9, "png_compression must be in [0, 9]");
  return errors;
}

}  // namespace vins::datasets
