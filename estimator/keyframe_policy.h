// Keyframe policy: is the second-newest frame of the window a keyframe?
#pragma once

#include "estimator/estimator_options.h"
#include "estimator/feature_manager.h"

namespace vins::estimator {

/// What happens to the window after a solve.
enum class SlideAction {
  kKeepAll,            ///< window not full and the second-newest frame is a keyframe
  kMarginalizeOldest,  ///< second-newest is a keyframe and the window is full
  kDropSecondNewest,   ///< second-newest is not a keyframe: drop it, merge its preintegration
};

/// The decision and why it was taken.
struct KeyframeDecision {
  bool is_keyframe = false;  ///< second-newest frame is a keyframe
  double parallax_px = 0.0;  ///< mean rotation-compensated parallax to the last keyframe [px]
  int common_tracks = 0;     ///< tracks shared with the last keyframe
};

/// Keyframe if the parallax to the previous keyframe reaches keyframe_parallax_px (normalized
/// parallax times focal_length_px) or fewer than min_tracked_for_keyframe tracks are shared.
KeyframeDecision decide_keyframe(const ParallaxStats& to_last_keyframe,
                                 const WindowOptions& options, double focal_length_px);

/// The slide action for a window of num_frames frames (newest included) after a solve.
SlideAction slide_action(const KeyframeDecision& decision, int num_frames,
                         const WindowOptions& options);

}  // namespace vins::estimator
