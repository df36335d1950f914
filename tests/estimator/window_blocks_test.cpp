// The parameter blocks of one solve: values copied in and written back, and the memory layout
// the solver's deterministic elimination order depends on.
#include "estimator/window_blocks.h"

#include <gtest/gtest.h>

namespace vins::estimator {
namespace {

TEST(WindowBlocks, LaysOutDepthsThenFramesThenCalibrationAndRoundTrips) {
  SlidingWindow window;
  CameraPoses T_w_c;
  for (int k = 0; k < 3; ++k) {
    factors::NavState s;
    s.t_ns = 1000 + k;
    s.p_w_b = Eigen::Vector3d(0.1 * k, 0.0, 0.0);
    s.v_w_b = Eigen::Vector3d(1.0, 2.0, 3.0 + k);
    s.ba = Eigen::Vector3d::Constant(0.01 * k);
    s.bg = Eigen::Vector3d::Constant(-0.001 * k);
    window.push(20 + k, s, std::nullopt);
    T_w_c[20 + k] = Eigen::Translation3d(0.1 * k, 0.0, 0.0) * Eigen::Isometry3d::Identity();
  }
  FeatureManager features;
  // Track ids out of order, each seen by all three frames; 7 is never triangulated.
  for (int k = 0; k < 3; ++k) {
    frontend::FrameFeatures ff;
    ff.t_ns = 1000 + k;
    for (const std::uint64_t id : {9u, 2u, 7u, 5u}) {
      frontend::FeatureObservation f;
      f.id = id;
      f.xy = Eigen::Vector2d(0.01 * static_cast<double>(id) - 0.1 * k, 0.02);
      ff.features.push_back(f);
    }
    features.add_frame(20 + k, ff);
  }
  for (const std::uint64_t id : {9u, 2u, 5u}) {
    ASSERT_TRUE(
        features.set_world_point(id,
                                 Eigen::Vector3d(0.01 * static_cast<double>(id), 0.02, 1.0) *
                                     (1.0 + 0.1 * static_cast<double>(id)),
                                 T_w_c, 0.1));
  }
  Calibration calib;
  calib.td_s = 0.004;
  calib.T_b_c.translation() = Eigen::Vector3d(0.05, -0.02, 0.01);

  WindowBlocks blocks = WindowBlocks::from(window, features, calib);
  ASSERT_EQ(blocks.inv_depth.size(), 3u);
  ASSERT_EQ(blocks.pose.size(), 3u);
  // Addresses increase in solver order: depths by id, then (pose, speed-bias) per frame in
  // window order, then the extrinsic and the time offset.
  const double* last = nullptr;
  const auto after = [&last](const double* p, int size) {
    const bool ok = last == nullptr || p > last;
    last = p + size - 1;
    return ok;
  };
  for (const auto& [id, p] : blocks.inv_depth) EXPECT_TRUE(after(p, 1)) << id;
  for (int k = 0; k < window.size(); ++k) {
    EXPECT_TRUE(after(blocks.pose.at(window.at(k).id), 7)) << k;
    EXPECT_TRUE(after(blocks.speed_bias.at(window.at(k).id), 9)) << k;
  }
  EXPECT_TRUE(after(blocks.extrinsic, 7));
  EXPECT_TRUE(after(blocks.td, 1));

  EXPECT_DOUBLE_EQ(*blocks.td, 0.004);
  EXPECT_DOUBLE_EQ(blocks.extrinsic[0], 0.05);
  EXPECT_DOUBLE_EQ(blocks.speed_bias.at(22)[2], 5.0);
  EXPECT_NEAR(*blocks.inv_depth.at(5), 1.0 / 1.5, 1e-12);
  EXPECT_TRUE(blocks.all_finite());

  // Moving keeps the pointers valid; write_back puts the changed values back.
  WindowBlocks moved = std::move(blocks);
  *moved.inv_depth.at(2) = 0.25;
  moved.speed_bias.at(21)[0] = -4.0;
  *moved.td = 0.006;
  moved.write_back(window, features, calib, false, true);
  EXPECT_DOUBLE_EQ(window.at(1).state.v_w_b.x(), -4.0);
  EXPECT_DOUBLE_EQ(features.tracks().at(2).inv_depth, 0.25);
  EXPECT_DOUBLE_EQ(calib.td_s, 0.006);
  moved.pose.at(20)[0] = std::nan("");
  EXPECT_FALSE(moved.all_finite());
}

}  // namespace
}  // namespace vins::estimator
