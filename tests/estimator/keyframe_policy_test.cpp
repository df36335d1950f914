#include "estimator/keyframe_policy.h"

#include <gtest/gtest.h>

namespace vins::estimator {
namespace {

TEST(KeyframePolicy, ParallaxThresholdIsInPixels) {
  WindowOptions opt;
  opt.keyframe_parallax_px = 10.0;
  opt.min_tracked_for_keyframe = 50;
  // 0.02 normalized at f = 460 px -> 9.2 px: not a keyframe; at f = 520 -> 10.4 px: keyframe.
  const ParallaxStats p{100, 0.02};
  EXPECT_FALSE(decide_keyframe(p, opt, 460.0).is_keyframe);
  EXPECT_NEAR(decide_keyframe(p, opt, 460.0).parallax_px, 9.2, 1e-12);
  EXPECT_TRUE(decide_keyframe(p, opt, 520.0).is_keyframe);
  EXPECT_EQ(decide_keyframe(p, opt, 520.0).common_tracks, 100);
}

TEST(KeyframePolicy, TooFewTracksMakesKeyframe) {
  WindowOptions opt;
  opt.min_tracked_for_keyframe = 50;
  EXPECT_TRUE(decide_keyframe(ParallaxStats{49, 0.0}, opt, 460.0).is_keyframe);
  EXPECT_FALSE(decide_keyframe(ParallaxStats{50, 0.0}, opt, 460.0).is_keyframe);
  EXPECT_TRUE(decide_keyframe(ParallaxStats{0, 0.0}, opt, 460.0).is_keyframe);
}

TEST(KeyframePolicy, SlideActionDependsOnFullness) {
  WindowOptions opt;
  opt.window_size = 10;
  KeyframeDecision kf;
  kf.is_keyframe = true;
  KeyframeDecision non_kf;
  EXPECT_EQ(slide_action(kf, 11, opt), SlideAction::kMarginalizeOldest);
  EXPECT_EQ(slide_action(kf, 10, opt), SlideAction::kKeepAll);
  EXPECT_EQ(slide_action(non_kf, 11, opt), SlideAction::kDropSecondNewest);
  EXPECT_EQ(slide_action(non_kf, 5, opt), SlideAction::kDropSecondNewest);
}

}  // namespace
}  // namespace vins::estimator
