#include "estimator/sliding_window.h"

#include <gtest/gtest.h>

#include "synthetic_scene.h"

namespace vins::estimator {
namespace {

using factors::ImuPreintegration;

struct WindowFixture : ::testing::Test {
  void SetUp() override {
    testing::SceneOptions o;
    o.duration_s = 1.0;
    scene = testing::make_scene(o);
  }
  ImuPreintegration preint(std::int64_t t0, std::int64_t t1) const {
    return ImuPreintegration::from_samples(scene.imu, t0, t1, noise, Eigen::Vector3d::Zero(),
                                           Eigen::Vector3d::Zero());
  }
  factors::NavState state_at(int k) const {
    factors::NavState s;
    s.t_ns = times[k];
    s.p_w_b = Eigen::Vector3d(k, 0, 0);
    return s;
  }
  testing::Scene scene;
  factors::ImuNoiseOptions noise;
  std::vector<std::int64_t> times{2'500'000, 52'500'000, 102'500'000, 152'500'000};
};

TEST_F(WindowFixture, PushAndRemoveOldestDropsIncomingPreintegration) {
  SlidingWindow w;
  for (int k = 0; k < 4; ++k)
    w.push(
        10 + k, state_at(k),
        k == 0 ? std::nullopt : std::optional<ImuPreintegration>(preint(times[k - 1], times[k])));
  ASSERT_EQ(w.size(), 4);
  EXPECT_FALSE(w.at(0).preint.has_value());
  EXPECT_TRUE(w.at(1).preint.has_value());
  EXPECT_EQ(w.index_of(12), 2);
  EXPECT_EQ(w.index_of(99), -1);
  EXPECT_EQ(w.remove_oldest(), 10);
  EXPECT_EQ(w.size(), 3);
  EXPECT_EQ(w.at(0).id, 11);
  EXPECT_FALSE(w.at(0).preint.has_value());
  EXPECT_EQ(w.newest().id, 13);
}

TEST_F(WindowFixture, DropSecondNewestMergesPreintegration) {
  SlidingWindow w;
  for (int k = 0; k < 4; ++k)
    w.push(
        k, state_at(k),
        k == 0 ? std::nullopt : std::optional<ImuPreintegration>(preint(times[k - 1], times[k])));
  EXPECT_EQ(w.drop_second_newest(), 2);
  ASSERT_EQ(w.size(), 3);
  EXPECT_EQ(w.at(2).id, 3);
  const ImuPreintegration& merged = *w.at(2).preint;
  const ImuPreintegration direct = preint(times[1], times[3]);
  EXPECT_EQ(merged.t0_ns(), times[1]);
  EXPECT_EQ(merged.t1_ns(), times[3]);
  EXPECT_NEAR(merged.dt_s(), 0.1, 1e-12);
  // The merged integral keeps the interpolated knot at the dropped frame's time, so it differs
  // from the direct one by a midpoint discretization term only.
  EXPECT_LT((merged.alpha() - direct.alpha()).norm(), 1e-6);
  EXPECT_LT((merged.beta() - direct.beta()).norm(), 1e-6);
  EXPECT_LT(merged.gamma().angularDistance(direct.gamma()), 1e-7);
  EXPECT_GT(merged.alpha().norm(), 1e-3);
}

TEST_F(WindowFixture, DropSecondNewestNeedsThreeFrames) {
  SlidingWindow w;
  w.push(0, state_at(0), std::nullopt);
  w.push(1, state_at(1), preint(times[0], times[1]));
  EXPECT_THROW(w.drop_second_newest(), std::logic_error);
}

TEST_F(WindowFixture, CameraPosesComposeExtrinsic) {
  SlidingWindow w;
  w.push(5, state_at(2), std::nullopt);
  Eigen::Isometry3d T_b_c = scene.T_b_c;
  const CameraPoses poses = w.camera_poses(T_b_c);
  const Eigen::Isometry3d expected = body_pose(state_at(2)) * T_b_c;
  EXPECT_LT((poses.at(5).matrix() - expected.matrix()).norm(), 1e-15);
}

}  // namespace
}  // namespace vins::estimator
