// Options of the sliding-window estimator.
#pragma once

#include <string>
#include <vector>

namespace vins::estimator {

/// How the camera-IMU extrinsic is treated.
enum class ExtrinsicMode { kFixed, kRefine, kCalibrate };
/// How the camera-IMU time offset is treated.
enum class TimeOffsetMode { kFixed, kEstimate };

struct WindowOptions {
  int window_size = 10;                ///< keyframes in the window
  double keyframe_parallax_px = 10.0;  ///< mean parallax that makes a keyframe [px]
  int min_tracked_for_keyframe = 50;   ///< fewer tracked features than this makes a keyframe
};

struct SolverOptions {
  int max_iterations = 8;              ///< Ceres iterations per window solve
  double function_tolerance = 1e-3;    ///< stop when the relative cost decrease is below this [-]
  double max_solver_time_s = 0.0;      ///< Ceres time limit per solve [s]; 0 = none (deterministic)
  std::string robust_loss = "cauchy";  ///< huber | cauchy | none (visual terms)
  double robust_loss_scale_px = 1.0;   ///< robust loss scale [px]
  double pixel_sigma = 1.0;            ///< reprojection noise [px]
  double outlier_reprojection_px =
      3.0;  ///< tracks with a larger mean error after a solve are removed [px]
  double repropagate_acc_bias_change =
      0.05;  ///< re-integrate an interval when ba moved more [m/s^2]
  double repropagate_gyr_bias_change =
      0.005;                  ///< re-integrate an interval when bg moved more [rad/s]
  bool sparse_schur = false;  ///< SPARSE_SCHUR instead of DENSE_SCHUR
  double init_acc_bias_sigma =
      0.3;  ///< zero-mean prior on ba after each (re)initialization [m/s^2]; 0 = none
};

struct TriangulationOptions {
  int min_observations = 2;        ///< observations needed to triangulate
  double min_depth_m = 0.1;        ///< closer points are rejected [m]
  double max_depth_m = 200.0;      ///< farther points are rejected [m]
  double min_ray_angle_deg = 0.5;  ///< largest ray angle needed to triangulate [deg]
};

struct FailureOptions {
  int min_tracked_features = 10;          ///< fewer triangulated features ...
  double max_feature_starvation_s = 1.0;  ///< ... for longer than this -> failure [s]
  double max_acc_bias = 2.5;              ///< |ba| above this -> failure [m/s^2]
  double max_gyr_bias = 1.0;              ///< |bg| above this -> failure [rad/s]
  double max_position_jump_m = 5.0;       ///< position change in one frame [m]
  double max_rotation_jump_deg = 50.0;    ///< rotation change in one frame [deg]
  /// After a reset, the trajectory continues in the frame of the poses before it: the last pose
  /// is carried by the IMU to the first pose after the new initialization, which sets the new
  /// world frame's yaw and origin. false: each initialization starts a frame of its own.
  bool continue_after_reset = true;
  /// ... when the IMU carried it at most this long [s] (dead reckoning drifts quadratically),
  double max_bridge_s = 10.0;
  /// ... and the carried velocity is within this of the new initialization's [m/s] (a pose that
  /// was already diverging before the reset is not carried on).
  double max_bridge_velocity_error = 1.0;
};

struct CalibrationOptions {
  ExtrinsicMode extrinsic = ExtrinsicMode::kFixed;      ///< fixed | refine | calibrate
  TimeOffsetMode time_offset = TimeOffsetMode::kFixed;  ///< fixed | estimate
  double time_offset_s = 0.0;  ///< initial time offset: image stamp + td = IMU time [s]
  /// Rolling shutter: time from the capture of the first pixel row to the last [s]; an
  /// observation at row v was taken readout * v / height after the image's (row 0) time
  /// (FeatureObservation::capture_delay_s). 0 = global shutter.
  double rolling_shutter_readout_s = 0.0;
  double extrinsic_prior_rotation_deg =
      5.0;  ///< refine: sigma of the prior on R_bc around its start value [deg]; 0 = no prior
  double extrinsic_prior_translation_m =
      0.02;  ///< refine: sigma of the prior on t_bc around its start value [m]; 0 = no prior
  /// refine/calibrate: the extrinsic is free from the first window after the initialization on
  /// when its sigmas there (prior included) are below this fraction of the prior's: the window
  /// pins it (fast rotation) and a start value off by degrees would otherwise bias the first
  /// poses. Otherwise it is free from the first keyframe after it on. 0 = never early.
  double extrinsic_first_window_ratio = 0.5;
  double time_offset_range_s = 0.05;  ///< estimate: td stays within time_offset_s +- this [s]
  /// estimate: re-cut a frame's IMU intervals when td moved more from its cut [s]. While a
  /// solve took td only part of the way from the cut to the window's optimum (velocities
  /// differenced from the tracks, before the twelfth session), td stopped within a band of a
  /// few times this around the optimum (0.5 ms: fast_rotation +5 ms settled at 4.64 / 5.13 ms
  /// from 0 / 10 ms; 0.05 ms: 4.89 / 4.92). With the predicted velocities 0.5 ms and 0.05 ms
  /// give the same td on fast_rotation (seed 2: +5.008 / -9.992 ms).
  double time_offset_recut_s = 0.00005;
  double time_offset_release_sigma_s =
      0.005;  ///< estimate: td is held at its start value until its sigma is below this [s]
  double uncertainty_interval_s =
      0.25;  ///< calibration sigmas are computed at most this often (image time) [s]
  double settle_window_s = 3.0;          ///< an estimate that moved less than the tolerances below
                                         ///< for this long has settled (kept across resets) [s]
  double settle_rotation_deg = 0.1;      ///< settle tolerance of R_bc [deg]
  double settle_translation_m = 0.005;   ///< settle tolerance of t_bc [m]
  double settle_time_offset_s = 0.0002;  ///< settle tolerance of td [s]
  int hand_eye_pair_depth = 2;           ///< calibrate: each init keyframe is paired with this many
                                         ///< previous ones for the hand-eye rotation
};

struct EstimatorOptions {
  WindowOptions window;
  SolverOptions solver;
  FailureOptions failure;
  CalibrationOptions calibration;
  TriangulationOptions triangulation;
  /// The camera's pixels follow the angle off the axis (a fisheye, an omni camera), not the
  /// normalized plane (a pinhole): the keyframe parallax, the reprojection residuals' weights
  /// and the outlier test then measure angles (angular_metric), since the plane's distances grow
  /// without bound towards 90 deg. Not a config key: set from the camera
  /// (frontend::CameraCalibration::pixels_follow_angle).
  /// A marginalized keyframe's final pose carries its triangulated points (FinalPose::points),
  /// for loop closure. Not a config key: the pipeline sets it with loop.enable.
  bool keyframe_points = false;
  bool pixels_follow_angle = false;

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const;
};

}  // namespace vins::estimator
