// Options of the synthetic EuRoC-format sequence generator (`vins sim`, datasets/simulator.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "factors/imu_options.h"
#include "frontend/camera_model.h"

namespace vins::datasets {

/// EuRoC cam0 T_BS: camera pose in the body (IMU) frame, row-major 4x4.
Eigen::Matrix4d euroc_cam0_T_b_c();

/// Everything that defines a simulated sequence. Same options (and seed) -> same bytes.
struct SimOptions {
  // --- motion ---
  std::string trajectory =
      "figure8";  ///< built-in: figure8, fast_rotation, slow_hover, static_start, random_long
  std::string
      trajectory_file;  ///< EuRoC state csv or TUM file to fly instead (smoothed); empty: built-in
  double trajectory_file_start_s =
      0.0;                   ///< skip this much of the file before the sequence starts [s]
  double duration_s = 30.0;  ///< sequence length [s]; 0 with a trajectory file: the whole file
  double static_duration_s = 3.0;     ///< static_start: time standing still before moving [s]
  double file_knot_spacing_s = 0.05;  ///< trajectory file: quintic B-spline knot spacing [s]
  double file_cutoff_hz =
      2.0;                 ///< trajectory file: smoothing (low-pass cutoff of the spline fit) [Hz]
  std::uint64_t seed = 1;  ///< seeds noise, scene, textures and random_long
  std::int64_t start_time_ns =
      -1;  ///< first IMU timestamp [ns]; < 0: 1.4e18 (built-in) or the file's own time

  // --- IMU ---
  double imu_rate_hz = 200.0;  ///< IMU sample rate [Hz]
  bool add_noise = true;       ///< false: no IMU white noise, no bias random walk, no pixel noise
  factors::ImuNoiseOptions imu_noise;  ///< continuous-time densities (EuRoC ADIS16448) and g_norm
  Eigen::Vector3d initial_gyr_bias{-0.002, 0.021, 0.076};  ///< gyroscope bias at the start [rad/s]
  Eigen::Vector3d initial_acc_bias{-0.013, 0.103,
                                   0.093};  ///< accelerometer bias at the start [m/s^2]

  // --- camera ---
  double cam_rate_hz = 20.0;           ///< frame rate [Hz]
  frontend::CameraCalibration camera;  ///< intrinsics and distortion (EuRoC cam0 by default)
  Eigen::Matrix4d T_b_c = euroc_cam0_T_b_c();  ///< camera pose in the body frame (EuRoC cam0 T_BS)
  double time_offset_s = 0.0;  ///< td: image stamp + td = capture time on the IMU clock [s]

  // --- scene ---
  double room_margin_xy_m = 2.5;     ///< walls this far beyond the trajectory's extent [m]
  double room_margin_below_m = 1.2;  ///< floor this far below the lowest position [m]
  double room_margin_above_m = 1.3;  ///< ceiling this far above the highest position [m]
  double min_clearance_m = 0.7;      ///< no surface closer than this to the camera or body [m]
  int num_boxes = 8;    ///< boxes standing on the floor (placed only where clearance allows)
  int num_pillars = 4;  ///< floor-to-ceiling pillars (placed only where clearance allows)
  double texel_size_m = 0.005;        ///< texture resolution [m per texel]
  double texture_contrast = 1.0;      ///< scales texture contrast around its mean [-]
  double low_texture_fraction = 0.0;  ///< fraction of surfaces with a faint texture only [0, 1]

  // --- rendering ---
  double pixel_noise_sigma = 1.0;     ///< per-pixel Gaussian noise [gray levels]
  double brightness_amplitude = 0.0;  ///< global gain 1 + a sin(2 pi t / period) [-]
  double brightness_period_s = 10.0;  ///< period of the global brightness change [s]
  /// Lights out: the frames captured from dark_from_s for dark_duration_s (seconds since the
  /// start) are black but for the pixel noise, as with a covered lens; 0 s = none.
  double dark_from_s = 0.0;
  double dark_duration_s = 0.0;
  double exposure_s = 0.0;  ///< motion blur: exposure time centred on the capture time [s]; 0 = off
  int blur_samples = 5;     ///< renders averaged over the exposure when exposure_s > 0
  /// Rolling shutter: pixel row v is captured rolling_shutter_readout_s * v / height after row 0
  /// (whose capture the image stamp marks) [s]; 0 = global shutter.
  double rolling_shutter_readout_s = 0.0;
  int supersample = 1;       ///< rays per pixel along each axis (1: one ray at the pixel centre)
  bool write_images = true;  ///< false: no PNGs (cam0/data.csv still lists every frame)
  int png_compression = 0;   ///< cv::imwrite PNG compression level [0, 9]; 0 = stored like EuRoC
  /// A part of the vehicle fixed in view (a landing gear, a propeller guard): the bottom
  /// occluder_rows rows of every image show the same textured panel instead of the room [px];
  /// 0 = none. A tracker mask (`tracker.mask`) keeps features off it.
  int occluder_rows = 0;
  /// The panel swings sideways: its texture is shifted by occluder_swing_px * sin(2 pi
  /// occluder_swing_hz t) pixels (wrapping around), t the frame's time since the start: a leg
  /// or an arm that moves in view, whose corners move unlike the scene's [px]; 0 = fixed.
  double occluder_swing_px = 0.0;
  double occluder_swing_hz = 0.5;  ///< [Hz]

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const;
};

/// Names of the built-in trajectories.
std::vector<std::string> builtin_trajectory_names();

}  // namespace vins::datasets
