// The poses of published frames once the window is done with them: a fixed-lag smoothed
// trajectory. A keyframe's pose is final when it is marginalized; a frame dropped as
// non-keyframe moves with the keyframe before it (the correction that keyframe receives until
// it is final is applied to the dropped frame too).
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include "estimator/feature_manager.h"
#include "factors/nav_state.h"

namespace vins::estimator {

/// A triangulated track of a keyframe, with its point (world frame of the pose it comes with).
struct KeyframePoint {
  std::uint64_t id = 0;                         ///< frontend feature id
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< world point [m]
};

/// A final pose: the frame's image stamp and its body state (world frame of its
/// initialization; t_ns as the window has it).
struct FinalPose {
  std::int64_t image_t_ns = 0;
  factors::NavState state;
  /// A keyframe marginalized: final with the window's estimate of its points (loop closure).
  bool keyframe = false;
  /// With keyframe (and EstimatorOptions::keyframe_points): the triangulated tracks it observed,
  /// their points as the window had them.
  std::vector<KeyframePoint> points;
};

/// Which published frames still wait for their final pose, and how to make it.
class FinalPoses {
 public:
  /// The frame id (image stamp image_t_ns) was published with state, its row stamped
  /// stamp_ns: it gets a final pose.
  void published(FrameId id, std::int64_t image_t_ns, std::int64_t stamp_ns,
                 const factors::NavState& state);

  /// Frame id (state at its drop) leaves the window as a non-keyframe; anchor is the keyframe
  /// before it, anchor_state that keyframe's state now. Unpublished frames are ignored.
  void dropped(FrameId id, const factors::NavState& state, FrameId anchor,
               const factors::NavState& anchor_state);

  /// Keyframe id leaves the window with its final state: its pose (when published, first and
  /// marked keyframe) and those of the frames dropped with it as anchor, in time order.
  std::vector<FinalPose> finalize(FrameId id, const factors::NavState& state);

  /// The window is discarded (a reset): every waiting frame's pose as it was published (a
  /// dropped frame's at its drop, one solve newer), with state.t_ns the stamp it was published
  /// with; in time order. The states, like the window's, are in that initialization's world frame.
  std::vector<FinalPose> discard();

  /// The poses the window would give now (states of the window's frames by id), in time order,
  /// without forgetting them.
  std::vector<FinalPose> peek(const std::map<FrameId, factors::NavState>& window_states) const;

 private:
  struct Waiting {
    std::int64_t image_t_ns = 0;
    std::int64_t stamp_ns = 0;    ///< its row's stamp when published
    factors::NavState published;  ///< the state when the frame was the newest
  };
  struct Dependent {
    FrameId id = 0;
    std::int64_t image_t_ns = 0;
    std::int64_t stamp_ns = 0;
    factors::NavState state;   ///< at its drop
    factors::NavState anchor;  ///< the anchor's state at the drop
  };
  /// dependent's state moved by the anchor's correction from d.anchor to anchor_final.
  static FinalPose carry(const Dependent& d, const factors::NavState& anchor_final);
  void append_final(FrameId id, const factors::NavState& state, std::vector<FinalPose>* out) const;

  std::map<FrameId, Waiting> waiting_;                    ///< published frames in the window
  std::map<FrameId, std::vector<Dependent>> dependents_;  ///< by anchor keyframe
};

}  // namespace vins::estimator
