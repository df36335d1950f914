// Extrinsic rotation from scratch on a rendered `vins sim` figure8 (issue 9, part 1): KLT tracks
// -> visual relative rotations of keyframes (every 5th image) + gyro preintegrated rotations ->
// ExtrinsicRotationCalibrator starting from nothing; within 0.5 deg of the true R_bc in < 10 s
// (seed 3, measured in the thirteenth session: converges after 5.5 s at 0.052 deg, 0.038 deg
// after 9.5 s, gyro bias within 1e-4; the same with the code before 6c9e423, and 0.21 / 0.17
// deg with an older tracker).
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "datasets/simulator.h"
#include "factors/imu_preintegration.h"
#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"
#include "initial/extrinsic_rotation.h"

namespace vins {
namespace {

TEST(ExtrinsicRotationOnSimulation, Figure8FromScratch) {
  datasets::SimOptions options;
  options.trajectory = "figure8";
  options.duration_s = 9.5;
  options.seed = 3;
  const datasets::Simulator sim(options);
  const std::shared_ptr<const frontend::CameraModel> cam = frontend::make_camera(options.camera);
  frontend::FeatureTracker tracker(frontend::TrackerOptions{}, cam);
  const Eigen::Quaterniond q_b_c_true(sim.T_b_c().linear());

  initial::ExtrinsicRotationCalibrator calib;
  const int keyframe_step = 5;
  // Each new keyframe is paired with the previous two keyframes (0.25 s and 0.5 s back): the
  // figure8 turns gently about pitch and roll, and the longer pairs carry more of that rotation.
  const std::size_t pair_depth = 2;
  struct Keyframe {
    frontend::FrameFeatures features;
    std::int64_t capture_ns;
  };
  std::vector<Keyframe> keyframes;
  int pairs = 0, visual_failures = 0;
  double converged_after_s = -1.0, error_at_convergence_deg = 180.0;
  for (std::size_t i = 0; i < sim.frames().size(); ++i) {
    const frontend::FrameFeatures f = tracker.track(sim.frames()[i].stamp_ns, sim.render_frame(i));
    if (i % keyframe_step != 0) continue;
    const std::int64_t capture_ns = sim.frames()[i].capture_ns;
    for (std::size_t back = 1; back <= pair_depth && back <= keyframes.size(); ++back) {
      const Keyframe& k = keyframes[keyframes.size() - back];
      std::map<std::uint64_t, Eigen::Vector2d> previous;
      for (const auto& o : k.features.features) previous[o.id] = o.xy;
      std::vector<Eigen::Vector2d> xy_k, xy_k1;
      for (const auto& o : f.features) {
        const auto it = previous.find(o.id);
        if (it == previous.end()) continue;
        xy_k.push_back(it->second);
        xy_k1.push_back(o.xy);
      }
      const auto q_c = initial::relative_rotation_from_points(xy_k, xy_k1);
      if (!q_c) {
        ++visual_failures;
        continue;
      }
      const factors::ImuPreintegration pre = factors::ImuPreintegration::from_samples(
          sim.imu(), k.capture_ns, capture_ns, options.imu_noise, Eigen::Vector3d::Zero(),
          Eigen::Vector3d::Zero());
      calib.add_pair(*q_c, pre.gamma(), pre.jacobian().block<3, 3>(3, 12));
      ++pairs;
      if (calib.converged() && converged_after_s < 0.0) {
        converged_after_s = sim.seconds_since_start(capture_ns);
        error_at_convergence_deg = calib.q_b_c()->angularDistance(q_b_c_true) * 180.0 / M_PI;
      }
    }
    keyframes.push_back(Keyframe{f, capture_ns});
  }
  const initial::ExtrinsicRotationDiagnostics& d = calib.diagnostics();
  EXPECT_EQ(visual_failures, 0);
  EXPECT_GE(pairs, 30);
  ASSERT_TRUE(calib.q_b_c().has_value());
  ASSERT_TRUE(calib.converged()) << "condition " << d.condition << " inliers " << d.inliers;
  EXPECT_GT(converged_after_s, 0.0);
  EXPECT_LT(converged_after_s, 10.0);
  EXPECT_LT(error_at_convergence_deg, 0.5) << "converged after " << converged_after_s << " s";
  const double error_deg = calib.q_b_c()->angularDistance(q_b_c_true) * 180.0 / M_PI;
  EXPECT_LT(error_deg, 0.5) << "pairs " << d.pairs_used << " inliers " << d.inliers << " condition "
                            << d.condition << " median residual " << d.residual_median_deg
                            << " deg, bg " << d.gyro_bias.transpose();
  // The fitted gyro bias is close to the simulator's (its bias drifts slowly from this start).
  EXPECT_LT((d.gyro_bias - options.initial_gyr_bias).norm(), 0.01) << d.gyro_bias.transpose();
}

}  // namespace
}  // namespace vins
