// FinalPoses: which published frames get a final pose, when, and how a dropped frame follows
// its anchor keyframe.
#include "estimator/final_poses.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <map>
#include <vector>

namespace vins::estimator {
namespace {

factors::NavState state(std::int64_t t_ns, const Eigen::Vector3d& p, double yaw_rad,
                        const Eigen::Vector3d& v) {
  factors::NavState s;
  s.t_ns = t_ns;
  s.p_w_b = p;
  s.q_w_b = Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()));
  s.v_w_b = v;
  s.ba = Eigen::Vector3d(0.01, -0.02, 0.03);
  s.bg = Eigen::Vector3d(1e-3, 2e-3, -1e-3);
  return s;
}

Eigen::Isometry3d pose(const factors::NavState& s) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = s.q_w_b.toRotationMatrix();
  T.translation() = s.p_w_b;
  return T;
}

TEST(FinalPoses, AKeyframeIsFinalWhenItLeavesWithTheStateItLeavesWith) {
  FinalPoses f;
  const factors::NavState published = state(1000, {1, 2, 3}, 0.1, {0.5, 0, 0});
  f.published(7, 900, 905, published);
  factors::NavState final_state = published;
  final_state.p_w_b += Eigen::Vector3d(0.01, 0.02, -0.03);
  const std::vector<FinalPose> out = f.finalize(7, final_state);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].image_t_ns, 900);
  EXPECT_EQ(out[0].state.p_w_b, final_state.p_w_b);
  // Given once.
  EXPECT_TRUE(f.finalize(7, final_state).empty());
}

// Loop closure takes the marginalized keyframes: the keyframe's own pose is marked, the frames
// dropped with it as anchor are not, nor is a dependent whose anchor was never published.
TEST(FinalPoses, OnlyTheMarginalizedKeyframeItselfIsMarkedKeyframe) {
  FinalPoses f;
  const factors::NavState a = state(1000, {1, 2, 3}, 0.1, {0.5, 0, 0});
  const factors::NavState b = state(1050, {1.1, 2, 3}, 0.1, {0.5, 0, 0});
  f.published(7, 1000, 1000, a);
  f.published(8, 1050, 1050, b);
  f.dropped(8, b, 7, a);
  const std::vector<FinalPose> out = f.finalize(7, a);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].keyframe);
  EXPECT_EQ(out[0].image_t_ns, 1000);
  EXPECT_FALSE(out[1].keyframe);

  FinalPoses g;
  g.published(9, 1100, 1100, b);
  g.dropped(9, b, 3, a);  // anchor 3 was an initialization keyframe, never published
  const std::vector<FinalPose> dependents = g.finalize(3, a);
  ASSERT_EQ(dependents.size(), 1u);
  EXPECT_FALSE(dependents[0].keyframe);
  // Neither a reset's window nor the window at the end are marked.
  g.published(10, 1150, 1150, b);
  for (const FinalPose& p : g.discard()) EXPECT_FALSE(p.keyframe);
}

TEST(FinalPoses, FramesNeverPublishedGetNone) {
  FinalPoses f;
  const factors::NavState s = state(1000, {0, 0, 0}, 0.0, {0, 0, 0});
  EXPECT_TRUE(f.finalize(3, s).empty());  // an initialization keyframe before the first pose
  f.dropped(4, s, 3, s);
  EXPECT_TRUE(f.finalize(3, s).empty());
  EXPECT_TRUE(f.discard().empty());
}

TEST(FinalPoses, ADroppedFrameMovesRigidlyWithItsAnchor) {
  FinalPoses f;
  const factors::NavState anchor_drop = state(1000, {1, 2, 3}, 0.3, {0.4, -0.2, 0.1});
  const factors::NavState dropped = state(1050, {1.02, 2.01, 3.0}, 0.35, {0.5, -0.1, 0.1});
  f.published(10, 900, 905, anchor_drop);
  f.published(11, 950, 955, dropped);
  f.dropped(11, dropped, 10, anchor_drop);

  // The anchor's correction: turned by 2 deg of yaw and a tilt, moved 5 cm, faster, new biases.
  factors::NavState anchor_final = anchor_drop;
  const Eigen::Quaterniond dq(Eigen::AngleAxisd(0.035, Eigen::Vector3d(0.2, 0.1, 1).normalized()));
  anchor_final.q_w_b = dq * anchor_drop.q_w_b;
  anchor_final.p_w_b += Eigen::Vector3d(0.05, -0.01, 0.02);
  anchor_final.v_w_b = dq * anchor_drop.v_w_b + Eigen::Vector3d(0.03, 0, 0);
  anchor_final.ba += Eigen::Vector3d(0.1, 0, 0);
  anchor_final.bg += Eigen::Vector3d(0, 1e-3, 0);

  const std::vector<FinalPose> out = f.finalize(10, anchor_final);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].image_t_ns, 900);
  EXPECT_EQ(out[1].image_t_ns, 950);
  EXPECT_EQ(out[1].state.t_ns, dropped.t_ns);
  // The pose relative to the anchor is kept.
  const Eigen::Isometry3d rel_before = pose(anchor_drop).inverse() * pose(dropped);
  const Eigen::Isometry3d rel_after = pose(anchor_final).inverse() * pose(out[1].state);
  EXPECT_LT((rel_before.matrix() - rel_after.matrix()).norm(), 1e-12);
  // The velocity difference turns with the anchor; the biases take its change.
  const Eigen::Vector3d v_expected = anchor_final.v_w_b + dq * (dropped.v_w_b - anchor_drop.v_w_b);
  EXPECT_LT((out[1].state.v_w_b - v_expected).norm(), 1e-12);
  EXPECT_LT((out[1].state.ba - (dropped.ba + Eigen::Vector3d(0.1, 0, 0))).norm(), 1e-15);
  EXPECT_LT((out[1].state.bg - (dropped.bg + Eigen::Vector3d(0, 1e-3, 0))).norm(), 1e-15);
}

/// Three frames published at images 900 / 950 / 1000, the middle one dropped (its state at the
/// drop: b_at_drop) with the first as anchor.
struct ThreeFrames {
  factors::NavState a = state(1000, {1, 0, 0}, 0.0, {1, 0, 0});
  factors::NavState b = state(1050, {1.05, 0, 0}, 0.0, {1, 0, 0});
  factors::NavState c = state(1100, {1.1, 0, 0}, 0.0, {1, 0, 0});
  factors::NavState b_at_drop;
  FinalPoses f;

  explicit ThreeFrames(double b_drop_x) {
    b_at_drop = b;
    b_at_drop.p_w_b.x() = b_drop_x;
    f.published(1, 900, 905, a);
    f.published(2, 950, 955, b);
    f.dropped(2, b_at_drop, 1, a);
    f.published(3, 1000, 1005, c);
  }
};

TEST(FinalPoses, ADiscardedWindowGivesThePublishedPosesInTimeOrder) {
  ThreeFrames t(1.06);  // b one solve newer at its drop than at its publication
  const factors::NavState &a = t.a, &b_at_drop = t.b_at_drop, &c = t.c;
  FinalPoses& f = t.f;
  const std::vector<FinalPose> out = f.discard();
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].image_t_ns, 900);
  EXPECT_EQ(out[1].image_t_ns, 950);
  EXPECT_EQ(out[2].image_t_ns, 1000);
  EXPECT_EQ(out[0].state.p_w_b, a.p_w_b);
  EXPECT_EQ(out[1].state.p_w_b, b_at_drop.p_w_b);
  EXPECT_EQ(out[2].state.p_w_b, c.p_w_b);
  // Stamped as they were published (image + a td of 5 ns here), not at the reset's td.
  EXPECT_EQ(out[0].state.t_ns, 905);
  EXPECT_EQ(out[1].state.t_ns, 955);
  EXPECT_EQ(out[2].state.t_ns, 1005);
  EXPECT_TRUE(f.discard().empty());
}

TEST(FinalPoses, AFinalizedKeyframeAndItsDependentsAreNotGivenAgain) {
  ThreeFrames t(1.05);
  EXPECT_EQ(t.f.finalize(1, t.a).size(), 2u);  // a and b, which followed it
  const std::vector<FinalPose> rest = t.f.discard();
  ASSERT_EQ(rest.size(), 1u);
  EXPECT_EQ(rest[0].image_t_ns, 1000);
  EXPECT_TRUE(t.f.finalize(1, t.a).empty());
}

TEST(FinalPoses, ADependentOfAnUnpublishedKeyframeIsGivenWithIt) {
  // Frame 1 is an initialization keyframe before the first pose; 2 is published, then dropped
  // with 1 as its anchor.
  FinalPoses f;
  const factors::NavState anchor = state(1000, {0, 0, 0}, 0.0, {1, 0, 0});
  const factors::NavState dropped = state(1050, {0.05, 0, 0}, 0.0, {1, 0, 0});
  f.published(2, 950, 955, dropped);
  f.dropped(2, dropped, 1, anchor);
  factors::NavState anchor_final = anchor;
  anchor_final.p_w_b.z() = 0.01;
  const std::vector<FinalPose> out = f.finalize(1, anchor_final);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].image_t_ns, 950);
  EXPECT_NEAR(out[0].state.p_w_b.z(), 0.01, 1e-15);
  EXPECT_NEAR(out[0].state.p_w_b.x(), 0.05, 1e-15);
  EXPECT_TRUE(f.discard().empty());
}

TEST(FinalPoses, PeekGivesTheWindowsPosesAndForgetsNothing) {
  ThreeFrames t(1.05);
  const factors::NavState &a = t.a, &c = t.c;
  const FinalPoses& f = t.f;
  factors::NavState a_now = a;
  a_now.p_w_b.y() = 0.1;
  const std::map<FrameId, factors::NavState> window = {{1, a_now}, {3, c}};
  const std::vector<FinalPose> peeked = f.peek(window);
  ASSERT_EQ(peeked.size(), 3u);
  EXPECT_EQ(peeked[0].state.p_w_b, a_now.p_w_b);
  EXPECT_NEAR(peeked[1].state.p_w_b.y(), 0.1, 1e-15);  // b follows a
  EXPECT_EQ(peeked[2].image_t_ns, 1000);
  EXPECT_EQ(f.peek(window).size(), 3u);
}

}  // namespace
}  // namespace vins::estimator
