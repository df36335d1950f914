// The window of frames: one NavState per frame and the IMU preintegration between neighbours.
#pragma once

#include <deque>
#include <optional>

#include <Eigen/Geometry>

#include "estimator/feature_manager.h"
#include "factors/imu_preintegration.h"
#include "factors/nav_state.h"

namespace vins::estimator {

/// One frame of the window.
struct WindowFrame {
  FrameId id = 0;           ///< estimator frame id
  factors::NavState state;  ///< body state at the frame (IMU) time
  /// IMU preintegration from the previous frame of the window to this one (none for the oldest).
  std::optional<factors::ImuPreintegration> preint;
};

/// Time-ordered frames: window_size keyframes plus the newest frame. The owner of the states.
class SlidingWindow {
 public:
  /// Appends the newest frame; preint must start at the previous frame's time (ignored if empty).
  void push(FrameId id, const factors::NavState& state,
            std::optional<factors::ImuPreintegration> preint);

  /// Removes the oldest frame (the next frame loses its incoming preintegration); returns its id.
  FrameId remove_oldest();

  /// Removes the second-newest frame and merges its preintegration into the newest; returns its
  /// id. Requires at least three frames.
  FrameId drop_second_newest();

  /// Erases all frames.
  void clear() { frames_.clear(); }

  /// Number of frames (newest included).
  int size() const { return static_cast<int>(frames_.size()); }
  /// True when there are no frames.
  bool empty() const { return frames_.empty(); }
  /// Frame k, 0 = oldest.
  const WindowFrame& at(int k) const { return frames_.at(static_cast<std::size_t>(k)); }
  /// Mutable frame k, 0 = oldest (states are written back by the optimizer).
  WindowFrame& at(int k) { return frames_.at(static_cast<std::size_t>(k)); }
  /// The newest frame.
  const WindowFrame& newest() const { return frames_.back(); }
  /// All frames, oldest first.
  const std::deque<WindowFrame>& frames() const { return frames_; }
  /// Index of a frame id, or -1.
  int index_of(FrameId id) const;

  /// Camera poses T_w_c = T_w_b * T_b_c of every frame.
  CameraPoses camera_poses(const Eigen::Isometry3d& T_b_c) const;

  /// Re-integrates the preintegrations whose linearization biases differ from their start
  /// frame's biases by more than max_dba [m/s^2] or max_dbg [rad/s]; returns how many.
  int repropagate_drifted(double max_dba, double max_dbg);

 private:
  std::deque<WindowFrame> frames_;
};

/// T_w_b of a state.
Eigen::Isometry3d body_pose(const factors::NavState& state);

}  // namespace vins::estimator
