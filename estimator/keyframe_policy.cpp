#include "estimator/keyframe_policy.h"

namespace vins::estimator {

KeyframeDecision decide_keyframe(const ParallaxStats& to_last_keyframe,
                                 const WindowOptions& options, double focal_length_px) {
  KeyframeDecision d;
  d.common_tracks = to_last_keyframe.common;
  d.parallax_px = to_last_keyframe.mean_parallax * focal_length_px;
  d.is_keyframe = to_last_keyframe.common < options.min_tracked_for_keyframe ||
                  d.parallax_px >= options.keyframe_parallax_px;
  return d;
}

SlideAction slide_action(const KeyframeDecision& decision, int num_frames,
                         const WindowOptions& options) {
  if (!decision.is_keyframe) return SlideAction::kDropSecondNewest;
  return num_frames > options.window_size ? SlideAction::kMarginalizeOldest : SlideAction::kKeepAll;
}

}  // namespace vins::estimator
