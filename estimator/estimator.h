// The sliding-window visual-inertial estimator: one synchronous call per frame.
//
// States: initializing (collect keyframes ~keyframe_interval_s apart with the IMU
// preintegration between them; when window_keyframes are there call initial::initialize,
// on failure slide the init window and retry at the next keyframe) -> tracking (add the
// frame, predict it with the IMU, triangulate, solve, remove outliers, check for failure,
// marginalize, slide) -> on failure: record a ResetEvent, clear, initialize again.
// The Estimator only orchestrates; the state lives in SlidingWindow (NavStates and
// preintegrations), FeatureManager (tracks), Marginalizer (the prior) and Calibration.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "estimator/calibration.h"
#include "estimator/calibration_uncertainty.h"
#include "estimator/estimator_options.h"
#include "estimator/feature_manager.h"
#include "estimator/final_poses.h"
#include "estimator/imu_forward.h"
#include "estimator/keyframe_policy.h"
#include "estimator/marginalizer.h"
#include "estimator/sliding_window.h"
#include "estimator/stage_timings.h"
#include "estimator/window_blocks.h"
#include "estimator/window_covariance.h"
#include "estimator/window_optimizer.h"
#include "factors/imu_options.h"
#include "factors/imu_preintegration.h"
#include "factors/imu_types.h"
#include "factors/nav_state.h"
#include "frontend/frame_features.h"
#include "initial/init_window.h"
#include "initial/init_window_buffer.h"
#include "initial/initializer_options.h"

namespace vins::estimator {

/// What add_frame() produced.
struct FrameResult {
  bool initialized_now = false;            ///< this frame completed the initialization
  bool is_keyframe = false;                ///< the frame was kept as (init or window) keyframe
  std::optional<factors::NavState> state;  ///< body state at this frame once initialized
  /// Triangulated tracks whose last observing frame left the window at this frame, with their
  /// points in the output frame (a reset's window is dropped, its tracks are not given).
  std::vector<Landmark> landmarks;
  /// Published frames whose pose the window is done with at this frame (a keyframe
  /// marginalized, with the frames dropped after it), in the output frame, t_ns = image stamp +
  /// the current time offset; at a reset the window's as published (and stamped); in time order.
  std::vector<FinalPose> final_poses;
};

/// A reset of the estimator after a detected failure.
struct ResetEvent {
  std::int64_t t_ns = 0;  ///< frame time of the failure [ns]
  std::string reason;     ///< what the failure detector saw
  /// failure.continue_after_reset: seconds from the last pose before the reset to the frame
  /// where the next initialization was aligned to it (or would have been); nullopt while no
  /// pose followed. Resets in a row before a pose share it.
  std::optional<double> bridged_s;
  /// The poses after the reset are in the frame of those before it (not when the IMU carried
  /// the pose longer than failure.max_bridge_s, or its velocity disagreed with the new
  /// initialization's by more than failure.max_bridge_velocity_error).
  bool continued = false;
};

/// The first successful initialization.
struct InitEvent {
  std::int64_t t_ns = 0;  ///< frame time at which it succeeded [ns]
  std::string method;     ///< drt_tight | drt_loose | sfm
  int attempts = 0;       ///< initialize() calls up to and including the successful one
};

/// What the camera-rotation prediction takes from the estimator at one moment, so that it can be
/// evaluated later on any buffer of the same IMU samples (the pipelined run predicts the next
/// image's rotation while the estimator works on this one).
struct RotationPredictor {
  bool ready = false;  ///< false while `calibration.extrinsic: calibrate` has no R_bc yet
  std::int64_t cut_offset_ns = 0;                             ///< image stamp -> IMU time
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();               ///< gyro bias
  Eigen::Quaterniond q_b_c = Eigen::Quaterniond::Identity();  ///< extrinsic rotation
  factors::ImuNoiseOptions noise;

  /// R_c0_c1 from the time-sorted samples `imu` (midpoint rule); nullopt unless ready and `imu`
  /// covers [t0, t1] shifted to IMU time.
  std::optional<Eigen::Quaterniond> predict(const std::vector<factors::ImuSample>& imu,
                                            std::int64_t t0_ns, std::int64_t t1_ns) const;
};

/// Orchestrates initializer, window, feature manager, optimizer, marginalizer and failure
/// detector. Deterministic: the same calls give bit-identical results.
class Estimator {
 public:
  /// Throws std::invalid_argument if any options are invalid or focal_length_px <= 0.
  Estimator(const EstimatorOptions& options, const initial::InitializerOptions& init_options,
            const factors::ImuNoiseOptions& noise, const Eigen::Isometry3d& T_b_c,
            double focal_length_px);

  /// Buffers one IMU sample; throws std::invalid_argument unless times strictly increase.
  void add_imu(const factors::ImuSample& sample);

  /// Processes one frame (IMU up to the frame time should have been added; missing samples at
  /// the end are extrapolated by holding the last one). Throws std::invalid_argument unless
  /// frame times strictly increase.
  FrameResult add_frame(const frontend::FrameFeatures& frame);

  /// Rotation R_c0_c1 of the camera at image time t1_ns relative to image time t0_ns, from the
  /// buffered gyro (midpoint rule) with the newest gyro-bias estimate (zero before the
  /// initialization), the extrinsic rotation and the time offset. nullopt unless the buffer
  /// covers [t0, t1] shifted to IMU time, and while `calibration.extrinsic: calibrate` has no
  /// hand-eye rotation yet. The pipeline rotates the tracks with it to seed the
  /// tracker's next search.
  std::optional<Eigen::Quaterniond> predict_camera_rotation(std::int64_t t0_ns,
                                                            std::int64_t t1_ns) const;
  /// predict_camera_rotation's inputs as they are now: RotationPredictor::predict on the
  /// buffered samples is predict_camera_rotation.
  RotationPredictor rotation_predictor() const;

  /// True while tracking.
  bool initialized() const { return initialized_; }
  /// Body state at the newest frame while tracking (in the output frame, as add_frame gives it).
  std::optional<factors::NavState> latest_state() const;
  /// The triangulated tracks of the window, points in the output frame (empty while not
  /// tracking): at the end of a run, the landmarks that did not leave the window.
  std::vector<Landmark> window_landmarks() const;
  /// The final poses of the frames still waiting for them, from the window as it is (as
  /// FrameResult::final_poses; none from the window while not tracking), after those an
  /// add_frame that threw had made and not handed over: at the end of a run, or when it stops.
  std::vector<FinalPose> window_final_poses() const;
  /// Marginal covariance of the newest frame's pose given everything the window and its prior
  /// hold (about one window solve): tangent [dp (output frame) [m], dtheta (body, right
  /// increment) [rad]]; nullopt while not tracking or when it cannot be computed.
  std::optional<Eigen::Matrix<double, 6, 6>> newest_pose_covariance() const;
  /// Resets so far.
  const std::vector<ResetEvent>& resets() const { return resets_; }
  /// The first successful initialization, if any.
  std::optional<InitEvent> init_event() const { return init_event_; }
  /// initialize() attempts so far (all, including those after resets).
  int init_attempts() const { return init_attempts_; }
  /// Reason of the last failed initialize() call (empty if none).
  const std::string& last_init_failure() const { return last_init_failure_; }
  /// Per-stage timing samples [ms].
  const StageTimings& timings() const { return timings_; }
  /// Current camera-IMU extrinsic (camera pose in body).
  Eigen::Isometry3d T_b_c() const { return calib_.T_b_c; }
  /// Current time offset: image stamp + td = IMU time [s].
  double time_offset_s() const { return calib_.td_s; }
  /// The stamp of a pose on the IMU clock (the ground truth's): image stamp + the current time
  /// offset, rounded to the ns; what trajectory.tum and trajectory_smoothed.tum rows carry.
  std::int64_t output_stamp_ns(std::int64_t image_t_ns) const;
  /// True once the refined extrinsic converged (settled): it is held constant from then on.
  bool extrinsic_converged() const { return calib_.hold_extrinsic; }
  /// Calibration estimates after every tracked frame (empty when nothing is estimated).
  const CalibrationHistory& calibration_history() const { return history_; }
  /// Image time at which td was first released (its sigma fell below
  /// calibration.time_offset_release_sigma_s); nullopt while it was held the whole time.
  std::optional<std::int64_t> time_offset_released_ns() const { return time_offset_released_ns_; }
  /// The hand-eye bootstrap (calibration.extrinsic: calibrate), else nullptr.
  const HandEyeBootstrap* hand_eye() const { return hand_eye_ ? &*hand_eye_ : nullptr; }
  /// Image time at which the hand-eye rotation converged (calibrate mode), if it did.
  std::optional<std::int64_t> hand_eye_converged_ns() const { return hand_eye_converged_ns_; }
  /// Frames processed, and frames kept as window keyframes (init keyframes included).
  int frames() const { return frames_; }
  /// Window keyframes so far (marginalized oldest frames plus the initial window).
  int keyframes() const { return keyframes_; }
  /// The window (read-only, for diagnostics and tests).
  const SlidingWindow& window() const { return window_; }
  /// The feature tracks (read-only, for diagnostics and tests).
  const FeatureManager& features() const { return features_; }

 private:
  FrameResult add_frame_initializing(const frontend::FrameFeatures& frame, std::int64_t t_imu_ns);
  FrameResult add_frame_tracking(const frontend::FrameFeatures& frame, std::int64_t t_imu_ns);
  /// Loads an initialization (load_initialization), counts its keyframes and solves it
  /// (solve_first_window); resets when that solve fails. Returns that solve's final cost.
  double start_tracking(const initial::InitResult& result, const initial::InitWindow& window,
                        const std::vector<std::int64_t>& imu_times);
  /// Replaces the window, the tracks and the marginalization by an initialization's states
  /// (the keyframes' IMU times imu_times), with landmarks triangulated; no solve.
  void load_initialization(const initial::InitResult& result, const initial::InitWindow& window,
                           const std::vector<std::int64_t>& imu_times);
  /// Outcome of solve_first_window.
  struct FirstSolve {
    std::optional<std::string> failure;  ///< solver breakdown or detect_failure, if any
    double final_cost = 0.0;             ///< the solve's final cost
  };
  /// Solves the just loaded window once.
  FirstSolve solve_first_window();
  /// What a solve or an initialization of the first window replaces: restored when a settle
  /// does not contract, or a second initialization at another td fails or fits worse.
  struct StartState {
    SlidingWindow window;
    FeatureManager features;
    Calibration calib;
    std::int64_t newest_imu_ns = 0;
    std::optional<std::int64_t> starved_since_ns;
  };
  StartState start_state() const;
  void restore(const StartState& state);
  /// The init window's IMU intervals cut at stamp + td_ns (zero-bias preintegrations, one per
  /// gap); imu_times receives the keyframes' IMU times.
  std::vector<factors::ImuPreintegration> recut_preintegrations(
      const initial::InitWindow& init_window, std::int64_t td_ns,
      std::vector<std::int64_t>* imu_times);
  /// The td [ns] minimizing the DRT gyro-bias cost (rotation only: visual rotations against the
  /// gyro over the IMU intervals cut at stamp + td) over calibration.time_offset_s +- the range,
  /// on a grid of 2 kGyroTimeOffsetSteps + 1 points refined by a parabola (a point whose cost
  /// cannot be evaluated is skipped); nullopt when none can.
  std::optional<std::int64_t> gyro_time_offset(const initial::InitWindow& init_window);
  static constexpr int kGyroTimeOffsetSteps = 20;
  /// Initializes the keyframes of init_window again with the IMU cut at stamp + td_ns and solves
  /// the window (td free); repeats at the solved td until it moves less than
  /// kReinitializeTimeOffsetNs (at most kMaxTimeOffsetReinitializations times). Returns the last
  /// solve's final cost; nullopt, the state unchanged, when the first initialization or solve
  /// fails (a later failure keeps the previous one).
  std::optional<double> initialize_at_time_offset(const initial::InitWindow& init_window,
                                                  std::int64_t td_ns);
  /// At the initialization, with td estimated: the initialization used the start td, so its
  /// gyro bias, velocities and gravity carry that error, and one solve per frame takes several
  /// frames to move td (fast_rotation at -30 ms: the first poses 38 cm off).
  /// - First, a refined or calibrated R_bc the window knows is solved with td
  ///   (settle_rotation_with_time_offset_at_start); the steps below use what it keeps.
  /// - When the window pins td (its sigma below the release threshold), td is released and the
  ///   keyframes are initialized again at the td the window solved, and again from the minimum
  ///   of the DRT gyro cost over the td range (from a start 40 ms off the window's estimate
  ///   stops in a local minimum at -13 ms; the gyro cost has its minimum at the true td where
  ///   rotation is fast, but is flat and 7-15 ms off on figure8); the start with the lower
  ///   final cost is kept.
  /// - Otherwise the keyframes are initialized at the gyro cost's td, kept (td released) only
  ///   when that window pins td and fits better than held_cost, the held solve's cost (a start
  ///   45 ms off inflates the window's td sigma: 5.6 ms on fast_rotation).
  /// Then the extrinsic and td are settled (settle_extrinsic_at_start,
  /// settle_time_offset_at_start).
  void start_at_estimated_time_offset(const initial::InitWindow& init_window, std::int64_t t_ns,
                                      double held_cost);
  static constexpr int kMaxTimeOffsetReinitializations = 5;
  static constexpr std::int64_t kReinitializeTimeOffsetNs = 500000;  ///< 0.5 ms
  /// The calibration sigmas of the current window and prior; nullopt where they cannot be
  /// computed.
  std::optional<CalibrationSigma> calibration_sigma() const;
  /// True when sigma pins td: below calibration.time_offset_release_sigma_s.
  bool pins_time_offset(const std::optional<CalibrationSigma>& sigma) const;
  void reset(std::int64_t t_ns, const std::string& reason);
  /// The state in the output frame: the world frame of the first initialization, into which
  /// later initializations are turned (yaw) and moved (failure.continue_after_reset).
  factors::NavState to_output(const factors::NavState& world) const;
  Eigen::Vector3d to_output(const Eigen::Vector3d& p_w) const;
  /// Publishes a window state: aligns a new initialization's frame to the bridged pose when
  /// one is pending, converts it to the output frame and takes it as the bridge's estimate.
  factors::NavState publish(const factors::NavState& world);
  /// publish for the newest frame (image stamp image_t_ns), which then waits for its final pose.
  factors::NavState publish_newest(std::int64_t image_t_ns);
  /// Final poses into the output frame, stamped image stamp + the current time offset.
  std::vector<FinalPose> to_output(std::vector<FinalPose> poses) const;
  SolveReport solve_and_clean();
  /// Slides the window; the tracks it ends are appended to retired (world frame).
  void slide(SlideAction action, std::vector<Landmark>* retired);
  /// The triangulated tracks frame id observes, with their points in the output frame.
  std::vector<KeyframePoint> keyframe_points(FrameId id, const CameraPoses& poses) const;
  factors::ImuPreintegration preintegrate(std::int64_t t0_ns, std::int64_t t1_ns,
                                          const Eigen::Vector3d& ba, const Eigen::Vector3d& bg);
  void trim_imu(std::int64_t keep_from_ns);
  std::int64_t cut_offset_ns() const;
  bool estimating_td() const;
  /// Whether the visual terms move observations in time (td estimated, or a rolling shutter's
  /// row delays): the feature velocities and row shifts are predicted before each solve, and
  /// the IMU buffer keeps the whole window (re-cuts, the gyroscope at every frame's time).
  bool shifts_observations() const;
  /// initial::initialize on the window; with a rolling shutter each observation is first turned
  /// back from its row's capture to its keyframe's time (imu_times) with the gyroscope (the
  /// initializer has no time-shifted terms).
  initial::InitResult run_initializer(const initial::InitWindow& window,
                                      const std::vector<std::int64_t>& imu_times) const;
  bool estimating_calibration() const;
  bool feed_hand_eye(const frontend::FrameFeatures& frame);
  /// When td is released at the initialization: solves the first window again (re-cut each
  /// time) until td moves less than time_offset_recut_s, at most kMaxStartSettleSolves times;
  /// if a step is more than half the previous one, the window goes back to its state before.
  void settle_time_offset_at_start(std::int64_t t_ns);
  /// The extrinsic's sigmas in the window just initialized (no prior yet); nullopt when the
  /// extrinsic is fixed or held, a prior sigma or the first-window ratio is 0, or they cannot be
  /// computed.
  std::optional<CalibrationSigma> first_window_extrinsic_sigma() const;
  /// True when the extrinsic is estimated and the window (just initialized, no prior yet) pins
  /// it: each sigma below calibration.extrinsic_first_window_ratio times the prior's.
  bool first_window_pins_extrinsic() const;
  /// With td estimated, when the first window does not pin the whole extrinsic (which is then
  /// held in it) but knows R_bc better than its prior (each rotation sigma below
  /// calibration.extrinsic_prior_rotation_deg): solves the window with the extrinsic and td free
  /// until neither moves (extrinsic_step, time_offset_step below 1), at most
  /// kMaxStartSettleSolves times, and keeps that state when it pins td away from its bound;
  /// otherwise the window goes back to its state before. The re-initializations of
  /// start_at_estimated_time_offset then use that extrinsic and td.
  void settle_rotation_with_time_offset_at_start();
  /// The extrinsic's change since `before`, in units of kStartSettleFraction times the settle
  /// tolerances (the larger of rotation and translation).
  double extrinsic_step(const Calibration& before) const;
  /// td's change since `before`, in units of calibration.time_offset_recut_s.
  double time_offset_step(const Calibration& before) const;
  /// When the first window frees the extrinsic: settles it until the extrinsic moves less than
  /// a tenth of the settle tolerances.
  void settle_extrinsic_at_start(std::int64_t t_ns);
  /// Solves the just initialized window again until step_of(calibration before the solve), the
  /// change in units of its tolerance, is below 1, at most kMaxStartSettleSolves times; if a
  /// step is more than half the previous one, the window goes back to its state before.
  void settle_first_window(std::int64_t t_ns,
                           const std::function<double(const Calibration&)>& step_of);
  static constexpr int kMaxStartSettleSolves = 10;
  /// The extrinsic settle stops below this fraction of the settle tolerances.
  static constexpr double kStartSettleFraction = 0.1;
  void recut_time_offset();
  /// IMU reading at an IMU time, interpolated between the buffered samples (the nearest one
  /// outside them; imu_ not empty).
  factors::ImuSample imu_at(std::int64_t t_ns) const;
  /// Its gyroscope rate.
  Eigen::Vector3d gyro_at(std::int64_t t_ns) const;
  /// Camera rates of the window's frames, from their states (velocity, gyro bias), the
  /// gyroscope at their times and the extrinsic: what predict_velocities needs for td.
  std::map<FrameId, CameraRates> camera_rates() const;
  void record_calibration(std::int64_t t_ns);
  /// Seconds the newest frame (at t_ns, num_tracked triangulated tracks) has been below
  /// failure.min_tracked_features without a break; 0 when it is not below.
  double starvation_s(int num_tracked, std::int64_t t_ns);

  EstimatorOptions options_;
  initial::InitializerOptions init_options_;
  factors::ImuNoiseOptions noise_;
  double focal_length_px_;
  Eigen::Isometry3d T_b_c0_;  ///< configured extrinsic (restored on reset)
  Eigen::Vector3d G_;
  std::int64_t td0_ns_;  ///< time offset at which IMU intervals are cut [ns]

  std::vector<factors::ImuSample> imu_;
  std::int64_t last_frame_ns_ = 0;
  bool have_frame_ = false;
  std::optional<std::int64_t> starved_since_ns_;  ///< first frame of the current feature-poor run

  bool initialized_ = false;
  initial::InitWindowBuffer init_buffer_;  ///< base-spaced init keyframes, windows of strides

  FrameId next_id_ = 0;
  std::int64_t newest_imu_ns_ = 0;
  SlidingWindow window_;
  FeatureManager features_;
  Calibration calib_;
  double td_restart_s_;                       ///< td restored on reset [s]
  Eigen::Isometry3d T_b_c_prior0_;            ///< centre of the refine prior
  std::optional<HandEyeBootstrap> hand_eye_;  ///< calibrate mode only
  bool extrinsic_ready_ = true;               ///< false until the hand-eye rotation converged
  std::optional<std::int64_t> hand_eye_converged_ns_;
  CalibrationHistory history_;
  std::optional<std::int64_t> last_sigma_ns_;            ///< frame time of the last sigma
  std::optional<std::int64_t> time_offset_released_ns_;  ///< first release of td
  WindowOptimizer optimizer_;
  Marginalizer marginalizer_;
  CalibrationUncertainty uncertainty_;
  WindowCovariance covariance_;
  FinalPoses final_poses_;
  std::vector<FinalPose> finalized_;  ///< final poses of the current add_frame, output frame

  /// The last published pose, carried by the IMU (continue_after_reset).
  std::optional<ImuForward> bridge_;
  std::optional<factors::NavState> last_published_;
  bool bridging_ = false;               ///< a reset happened since the last published pose
  std::size_t bridge_first_reset_ = 0;  ///< the first of those resets
  bool aligned_ = false;  ///< the world frame is turned and moved into the output frame
  Eigen::Matrix3d R_out_w_ = Eigen::Matrix3d::Identity();        ///< output frame <- world (yaw)
  Eigen::Quaterniond q_out_w_ = Eigen::Quaterniond::Identity();  ///< the same rotation
  Eigen::Vector3d t_out_w_ = Eigen::Vector3d::Zero();

  std::vector<ResetEvent> resets_;
  std::optional<InitEvent> init_event_;
  int init_attempts_ = 0;
  std::string last_init_failure_;
  StageTimings timings_;
  int frames_ = 0;
  int keyframes_ = 0;
};

}  // namespace vins::estimator
