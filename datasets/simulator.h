// The synthetic EuRoC-format sequence generator: trajectory + IMU model + textured room +
// ray-cast camera, with exact ground truth. See datasets/SIMULATOR.md.
//
// Time: camera frames are captured (on the IMU clock) at start_ns + j / cam_rate_hz <= end_ns;
// each image is stamped capture - td (VINS convention: image stamp + td = IMU time,
// td = time_offset_s). IMU samples and ground truth are at start_ns + k / imu_rate_hz over
// [imu_start_ns, imu_end_ns], which is [start_ns, end_ns] widened (by td rounded up to an IMU
// period, before the start for td > 0 and after the end for td < 0) to cover every stamp.
// IMU: gyr = omega_b + bg + n_g, acc = R_w_b^T (a_w + G) + ba + n_a, G = (0, 0, g_norm);
// n ~ N(0, density^2 / dt) per sample, bias_{k+1} = bias_k + N(0, random_walk^2 dt).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "datasets/sim_options.h"
#include "datasets/sim_renderer.h"
#include "datasets/sim_scene.h"
#include "datasets/sim_trajectory.h"
#include "factors/imu_types.h"
#include "factors/nav_state.h"
#include "frontend/camera_model.h"

namespace vins::datasets {

/// One camera frame of a simulated sequence.
struct SimFrame {
  std::int64_t stamp_ns = 0;    ///< image timestamp as written to cam0/data.csv [ns]
  std::int64_t capture_ns = 0;  ///< true capture time on the IMU clock = stamp + td [ns]
};

/// IMU measurements and the true states at the same timestamps.
struct SimImuData {
  std::vector<factors::ImuSample> measurements;  ///< what the IMU reports
  std::vector<factors::NavState> truth;          ///< p, q, v and the biases inside each sample
};

/// The IMU of `trajectory` (its t = 0 at start_ns) at start_ns + k * round(1e9 / imu_rate_hz)
/// in [start_ns - lead_ns, end_ns], with the noise model, biases and seed of `options`. The
/// initial biases are those at start_ns; the samples before start_ns come from a stream of their
/// own, so the samples from start_ns on do not depend on lead_ns.
SimImuData simulate_imu(const SimTrajectory& trajectory, std::int64_t start_ns, std::int64_t end_ns,
                        const SimOptions& options, std::int64_t lead_ns = 0);

/// A fully generated sequence in memory (IMU, ground truth, frame times, scene); images are
/// rendered on demand. Immutable after construction; deterministic in SimOptions.
class Simulator {
 public:
  /// Builds trajectory, IMU stream and scene. Throws std::invalid_argument for invalid options
  /// (all messages of SimOptions::validate joined) and InputError for a bad trajectory file or a
  /// duration longer than it.
  explicit Simulator(const SimOptions& options);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// The options this sequence was made with.
  const SimOptions& options() const { return options_; }
  /// The continuous-time body trajectory (t = 0 at start_ns()).
  const SimTrajectory& trajectory() const { return *trajectory_; }
  /// Room, obstacles, textures.
  const SimScene& scene() const { return *scene_; }
  /// The ray-casting renderer.
  const SimRenderer& renderer() const { return *renderer_; }
  /// The camera model built from options().camera.
  const frontend::CameraModel& camera() const { return *camera_; }
  /// Camera pose in the body frame.
  const Eigen::Isometry3d& T_b_c() const { return T_b_c_; }

  /// Start of the sequence: the trajectory's t = 0 and the first capture [ns].
  std::int64_t start_ns() const { return start_ns_; }
  /// Last timestamp of the sequence (start + duration) [ns].
  std::int64_t end_ns() const { return end_ns_; }
  /// First IMU / ground-truth timestamp (start_ns, or earlier with td > 0) [ns].
  std::int64_t imu_start_ns() const { return imu_start_ns_; }
  /// Last IMU / ground-truth timestamp (at most end_ns, or later with td < 0) [ns].
  std::int64_t imu_end_ns() const { return imu_end_ns_; }
  /// Seconds since start_ns() of a timestamp.
  double seconds_since_start(std::int64_t t_ns) const;

  /// IMU measurements (noisy unless options().add_noise is false).
  const std::vector<factors::ImuSample>& imu() const { return imu_; }
  /// True states at the IMU timestamps (p, q, v, and the biases contained in that sample);
  /// quaternion signs are continuous along the sequence.
  const std::vector<factors::NavState>& groundtruth() const { return truth_; }
  /// Camera frames in time order.
  const std::vector<SimFrame>& frames() const { return frames_; }

  /// Exact kinematics at any time [ns on the IMU clock].
  BodyKinematics kinematics(std::int64_t t_ns) const;
  /// True state at any time; biases are those of the last IMU sample at or before t.
  factors::NavState true_state(std::int64_t t_ns) const;
  /// Body pose in world at t.
  Eigen::Isometry3d T_w_b(std::int64_t t_ns) const;
  /// Camera pose in world at t (T_w_b * T_b_c).
  Eigen::Isometry3d T_w_c(std::int64_t t_ns) const;
  /// Global brightness gain applied to the frame captured at t [-] (0 while the lights are out).
  double brightness_gain(std::int64_t t_ns) const;

  /// Capture time of pixel row v of frame `index` (rolling shutter; the frame's capture_ns for
  /// a global shutter) [ns on the IMU clock].
  std::int64_t row_capture_ns(std::size_t index, double v) const;

  /// Frame `index` exactly as written to its PNG (blur, gain, pixel noise included).
  cv::Mat render_frame(std::size_t index) const;

  /// World point seen at pixel uv of frame `index` (the scene surface along the pixel's ray at
  /// capture time): the true landmark of a feature detected there; nullopt on the occluder.
  std::optional<Eigen::Vector3d> landmark_at_pixel(std::size_t index,
                                                   const Eigen::Vector2d& uv) const;
  /// Pixel of world point p_w in frame `index` if it is in front, inside the image and not
  /// occluded by the scene or the occluder panel (p_w should lie on a scene surface).
  std::optional<Eigen::Vector2d> project_visible(std::size_t index,
                                                 const Eigen::Vector3d& p_w) const;

  /// Smallest distance from the camera or body to any surface over [start_ns, end_ns] [m].
  double min_surface_distance_m() const { return min_surface_distance_; }

  /// Whether pixel uv lies on the occluder panel (the bottom occluder_rows rows).
  bool occluded(const Eigen::Vector2d& uv) const;
  /// How far the occluder panel's texture is shifted right in frame `index` [px] (0 unless it
  /// swings).
  double occluder_swing_px(std::size_t index) const;

  /// Writes the EuRoC/ASL folder (see datasets/SIMULATOR.md) under output_dir, creating it.
  /// progress(done, total) is called after each image. Throws InputError kMissingPath if a
  /// file cannot be written.
  void write(const std::string& output_dir,
             const std::function<void(std::size_t, std::size_t)>& progress = {}) const;

 private:
  SimOptions options_;
  std::unique_ptr<SimTrajectory> trajectory_;
  std::unique_ptr<frontend::CameraModel> camera_;
  std::unique_ptr<SimScene> scene_;
  std::unique_ptr<SimRenderer> renderer_;
  Eigen::Isometry3d T_b_c_ = Eigen::Isometry3d::Identity();
  std::int64_t start_ns_ = 0;
  std::int64_t end_ns_ = 0;
  std::int64_t imu_start_ns_ = 0;
  std::int64_t imu_end_ns_ = 0;
  std::int64_t imu_period_ns_ = 0;
  std::int64_t cam_period_ns_ = 0;
  std::vector<factors::ImuSample> imu_;
  std::vector<factors::NavState> truth_;
  std::vector<SimFrame> frames_;
  double min_surface_distance_ = 0.0;
  /// The occluder panel (occluder_rows x width, before gain and noise); empty without one.
  cv::Mat occluder_;
};

/// Generates the sequence of `options` and writes it under output_dir (Simulator::write).
void write_sim_sequence(const SimOptions& options, const std::string& output_dir,
                        const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace vins::datasets
