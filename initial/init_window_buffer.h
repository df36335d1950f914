// The keyframes collected while the estimator waits to initialize, and the candidate windows
// drawn from them. Keyframes arrive at the base spacing (initializer.keyframe_interval_s); a
// window is `keyframes` of them ending at the newest, every `stride`-th (stride 1 = the
// shortest window, initialization as early as the motion allows; larger strides stretch the
// same number of keyframes over a longer time for slow motion). The IMU between two window
// keyframes is the concatenation of the base intervals between them.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "factors/imu_preintegration.h"
#include "initial/init_window.h"

namespace vins::initial {

/// Sliding buffer of base-spaced initialization keyframes.
class InitWindowBuffer {
 public:
  /// `keyframes` per window (>= 3) and the largest stride (>= 1); throws std::invalid_argument
  /// otherwise. The buffer keeps (keyframes - 1) * max_stride + 1 keyframes.
  InitWindowBuffer(int keyframes, int max_stride);

  /// Appends a keyframe whose IMU time is t_imu_ns; preint_from_previous integrates the IMU
  /// from the previous keyframe's IMU time (required unless the buffer is empty; throws
  /// std::invalid_argument if it is missing, present for the first keyframe, or does not
  /// start at the previous keyframe's IMU time). Drops the oldest keyframe beyond capacity.
  void push(InitKeyframe keyframe, std::int64_t t_imu_ns,
            std::optional<factors::ImuPreintegration> preint_from_previous);

  /// True if a window of the given stride fits in the buffer.
  bool has_window(int stride) const;

  /// The window of the given stride ending at the newest keyframe (nullopt if it does not fit
  /// or stride is outside [1, max_stride]).
  std::optional<InitWindow> window(int stride, const Eigen::Isometry3d& T_b_c, double g_norm) const;

  /// IMU times of the keyframes of that window (empty if it does not fit).
  std::vector<std::int64_t> imu_times(int stride) const;

  /// Keyframes held.
  int size() const { return static_cast<int>(entries_.size()); }
  /// IMU time of the newest keyframe; nullopt if empty.
  std::optional<std::int64_t> newest_imu_ns() const;
  /// IMU time of the oldest keyframe held; nullopt if empty.
  std::optional<std::int64_t> oldest_imu_ns() const;
  /// The IMU from the second-newest to the newest keyframe (nullptr with fewer than two).
  const factors::ImuPreintegration* newest_preint() const;
  /// Keyframes per window.
  int keyframes() const { return keyframes_; }
  /// Largest stride.
  int max_stride() const { return max_stride_; }
  /// Forgets every keyframe.
  void clear() { entries_.clear(); }

 private:
  struct Entry {
    InitKeyframe keyframe;
    std::int64_t t_imu_ns = 0;
    std::optional<factors::ImuPreintegration> preint_from_previous;
  };
  int first_index(int stride) const;

  int keyframes_;
  int max_stride_;
  std::deque<Entry> entries_;
};

}  // namespace vins::initial
