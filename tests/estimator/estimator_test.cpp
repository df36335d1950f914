#include "estimator/estimator.h"

#include <algorithm>
#include <cstring>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "estimator/sliding_window.h"
#include "factors/rotation.h"

#include "synthetic_scene.h"

namespace vins::estimator {
namespace {

struct RunOutput {
  std::vector<factors::NavState> states;  ///< per frame after initialization
  std::vector<factors::NavState> truth;   ///< matching ground truth
  std::optional<InitEvent> init;
  std::vector<ResetEvent> resets;
  int frames = 0;
  int keyframes = 0;
};

RunOutput run(const testing::Scene& scene, const EstimatorOptions& options,
              const initial::InitializerOptions& init_options) {
  Estimator estimator(options, init_options, scene.noise, scene.T_b_c, 460.0);
  RunOutput out;
  std::size_t next_imu = 0;
  for (std::size_t f = 0; f < scene.frames.size(); ++f) {
    const frontend::FrameFeatures& frame = scene.frames[f];
    while (next_imu < scene.imu.size() && scene.imu[next_imu].t_ns <= frame.t_ns) {
      estimator.add_imu(scene.imu[next_imu++]);
    }
    if (next_imu < scene.imu.size()) estimator.add_imu(scene.imu[next_imu++]);
    const FrameResult r = estimator.add_frame(frame);
    if (r.state) {
      out.states.push_back(*r.state);
      out.truth.push_back(scene.truth[f]);
    }
  }
  out.init = estimator.init_event();
  out.resets = estimator.resets();
  out.frames = estimator.frames();
  out.keyframes = estimator.keyframes();
  return out;
}

double ate(const RunOutput& out) {
  std::vector<Eigen::Vector3d> est, gt;
  for (std::size_t k = 0; k < out.states.size(); ++k) {
    est.push_back(out.states[k].p_w_b);
    gt.push_back(out.truth[k].p_w_b);
  }
  return testing::ate_rmse_se3(est, gt);
}

TEST(Estimator, SyntheticFigureEightIsAccurateAndDeterministic) {
  testing::SceneOptions scene_options;
  scene_options.duration_s = 10.0;
  const testing::Scene scene = testing::make_scene(scene_options);
  EstimatorOptions options;
  options.solver.max_solver_time_s = 0.0;  // iteration limit only: deterministic
  initial::InitializerOptions init_options;
  init_options.window_keyframes = 8;
  init_options.keyframe_interval_s = 0.2;

  const RunOutput a = run(scene, options, init_options);
  ASSERT_TRUE(a.init.has_value());
  EXPECT_LT(a.init->t_ns, 3'000'000'000);
  EXPECT_TRUE(a.resets.empty()) << a.resets.front().reason;
  ASSERT_GT(a.states.size(), 100u);
  const double rmse = ate(a);
  EXPECT_LT(rmse, 0.05) << "ATE RMSE " << rmse;
  // Biases converge towards the truth.
  EXPECT_LT((a.states.back().bg - scene_options.bg).norm(), 2e-3);
  EXPECT_LT((a.states.back().ba - scene_options.ba).norm(), 0.1);
  EXPECT_GT(a.keyframes, 10);

  const RunOutput b = run(scene, options, init_options);
  ASSERT_EQ(a.states.size(), b.states.size());
  for (std::size_t k = 0; k < a.states.size(); ++k) {
    const factors::NavState& x = a.states[k];
    const factors::NavState& y = b.states[k];
    ASSERT_EQ(x.t_ns, y.t_ns);
    ASSERT_EQ(0, std::memcmp(x.p_w_b.data(), y.p_w_b.data(), sizeof(double) * 3)) << "state " << k;
    ASSERT_EQ(0, std::memcmp(x.q_w_b.coeffs().data(), y.q_w_b.coeffs().data(), sizeof(double) * 4));
    ASSERT_EQ(0, std::memcmp(x.v_w_b.data(), y.v_w_b.data(), sizeof(double) * 3));
    ASSERT_EQ(0, std::memcmp(x.ba.data(), y.ba.data(), sizeof(double) * 3));
    ASSERT_EQ(0, std::memcmp(x.bg.data(), y.bg.data(), sizeof(double) * 3));
  }
}

// Loop closure's input: each marginalized keyframe's final pose comes marked, with the
// triangulated points it observed. In the keyframe's body frame (which no choice of world frame
// moves) they are the true landmarks within about 1 % of their distance (the scene's points are
// 6-10 m away, seen with 0.5 px of noise).
TEST(Estimator, MarginalizedKeyframesCarryTheirTriangulatedPoints) {
  testing::SceneOptions scene_options;
  scene_options.duration_s = 8.0;
  const testing::Scene scene = testing::make_scene(scene_options);
  EstimatorOptions options;
  options.keyframe_points = true;
  initial::InitializerOptions init_options;
  init_options.window_keyframes = 8;
  init_options.keyframe_interval_s = 0.2;
  Estimator estimator(options, init_options, scene.noise, scene.T_b_c, 460.0);
  std::map<std::int64_t, std::size_t> frame_of;
  for (std::size_t f = 0; f < scene.frames.size(); ++f) frame_of[scene.frames[f].t_ns] = f;
  std::size_t next_imu = 0, keyframes = 0, dependents = 0;
  std::vector<double> errors;
  for (const frontend::FrameFeatures& frame : scene.frames) {
    while (next_imu < scene.imu.size() && scene.imu[next_imu].t_ns <= frame.t_ns)
      estimator.add_imu(scene.imu[next_imu++]);
    if (next_imu < scene.imu.size()) estimator.add_imu(scene.imu[next_imu++]);
    for (const FinalPose& p : estimator.add_frame(frame).final_poses) {
      if (!p.keyframe) {
        EXPECT_TRUE(p.points.empty());
        ++dependents;
        continue;
      }
      ++keyframes;
      const std::size_t f = frame_of.at(p.image_t_ns);
      std::set<std::uint64_t> observed;
      for (const frontend::FeatureObservation& o : scene.frames[f].features) observed.insert(o.id);
      EXPECT_GE(p.points.size(), 20u);
      const Eigen::Isometry3d T_est = body_pose(p.state);
      const Eigen::Isometry3d T_true = body_pose(scene.truth[f]);
      for (const KeyframePoint& k : p.points) {
        EXPECT_EQ(observed.count(k.id), 1u) << k.id;
        const Eigen::Vector3d truth = T_true.inverse() * scene.landmarks.at(k.id / 1000);
        errors.push_back((T_est.inverse() * k.p - truth).norm() / truth.norm());
      }
    }
  }
  EXPECT_GT(keyframes, 10u);
  EXPECT_GT(dependents, 0u);
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  // Measured: median 0.75 %, 90th percentile 2.7 % of the distance.
  EXPECT_LT(errors[errors.size() / 2], 0.015);
  EXPECT_LT(errors[errors.size() * 9 / 10], 0.05);
}

// The camera rotation between two images from the buffered gyro: the true one up to the
// uncorrected gyro bias (zero before initialization), nothing outside the buffer.
TEST(Estimator, PredictsTheCameraRotationBetweenImagesFromTheGyro) {
  testing::SceneOptions scene_options;
  scene_options.duration_s = 2.0;
  scene_options.gyr_sigma = 0.0;
  scene_options.bg = Eigen::Vector3d(0.002, -0.003, 0.001);
  const testing::Scene scene = testing::make_scene(scene_options);
  factors::ImuNoiseOptions noise = scene.noise;
  noise.gyr_n = 1e-4;  // the samples are noise-free; the estimator needs a positive density
  Estimator estimator(EstimatorOptions{}, initial::InitializerOptions{}, noise, scene.T_b_c, 460.0);
  for (const factors::ImuSample& s : scene.imu) estimator.add_imu(s);
  const Eigen::Matrix3d R_b_c = scene.T_b_c.linear();
  for (const std::size_t k : {3u, 10u, 25u}) {
    const std::int64_t t0 = scene.frames[k].t_ns, t1 = scene.frames[k + 1].t_ns;
    const std::optional<Eigen::Quaterniond> q = estimator.predict_camera_rotation(t0, t1);
    ASSERT_TRUE(q.has_value()) << k;
    const Eigen::Matrix3d R_true = R_b_c.transpose() *
                                   scene.truth[k].q_w_b.toRotationMatrix().transpose() *
                                   scene.truth[k + 1].q_w_b.toRotationMatrix() * R_b_c;
    const double dt = 1e-9 * static_cast<double>(t1 - t0);
    const double err = factors::log_so3(R_true.transpose() * q->toRotationMatrix()).norm();
    // Not initialized: the whole bias stays in (|bg| dt = 0.19 mrad), plus the midpoint rule.
    EXPECT_NEAR(err, scene_options.bg.norm() * dt, 2e-5) << k;
    EXPECT_GT(factors::log_so3(R_true).norm(), 5.0 * err) << k;  // the rotation is not tiny
  }
  EXPECT_FALSE(estimator.predict_camera_rotation(scene.frames[3].t_ns, scene.frames[3].t_ns));
  EXPECT_FALSE(
      estimator.predict_camera_rotation(scene.frames[3].t_ns, scene.imu.back().t_ns + 1'000'000));
  EXPECT_FALSE(estimator.predict_camera_rotation(scene.imu.front().t_ns - 1, scene.frames[3].t_ns));

  // Calibrating the extrinsic from scratch: no rotation until the hand-eye solve converged.
  EstimatorOptions calibrate;
  calibrate.calibration.extrinsic = ExtrinsicMode::kCalibrate;
  Estimator from_scratch(calibrate, initial::InitializerOptions{}, noise, scene.T_b_c, 460.0);
  for (const factors::ImuSample& s : scene.imu) from_scratch.add_imu(s);
  EXPECT_FALSE(from_scratch.predict_camera_rotation(scene.frames[3].t_ns, scene.frames[4].t_ns));
}

TEST(Estimator, FeaturelessFramesResetWithReason) {
  testing::SceneOptions scene_options;
  scene_options.duration_s = 6.0;
  testing::Scene scene = testing::make_scene(scene_options);
  // Blind the camera from 4 s on: the tracker loses every feature.
  for (frontend::FrameFeatures& f : scene.frames)
    if (f.t_ns > 4'000'000'000) f.features.clear();
  EstimatorOptions options;
  options.solver.max_solver_time_s = 0.0;
  initial::InitializerOptions init_options;
  init_options.window_keyframes = 8;
  init_options.keyframe_interval_s = 0.2;
  const RunOutput out = run(scene, options, init_options);
  ASSERT_TRUE(out.init.has_value());
  ASSERT_FALSE(out.resets.empty());
  // The IMU carries the window until the last visual term leaves it (at most
  // failure.max_feature_starvation_s = 1 s), then it resets, naming the missing features.
  EXPECT_GT(out.resets.front().t_ns, 4'000'000'000);
  EXPECT_LT(out.resets.front().t_ns, 5'200'000'000);
  EXPECT_EQ(out.resets.front().reason.rfind("too few features (0 < 10 for ", 0), 0u)
      << out.resets.front().reason << " at " << out.resets.front().t_ns;
}

TEST(Estimator, RejectsInvalidInput) {
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  EstimatorOptions bad;
  bad.window.window_size = 1;
  EXPECT_THROW(Estimator(bad, {}, {}, T, 460.0), std::invalid_argument);
  EXPECT_THROW(Estimator({}, {}, {}, T, 0.0), std::invalid_argument);
  Estimator e({}, {}, {}, T, 460.0);
  factors::ImuSample s;
  s.t_ns = 10;
  e.add_imu(s);
  EXPECT_THROW(e.add_imu(s), std::invalid_argument);
  frontend::FrameFeatures f;
  f.t_ns = 5;
  e.add_frame(f);
  EXPECT_THROW(e.add_frame(f), std::invalid_argument);
  EXPECT_FALSE(e.initialized());
  EXPECT_FALSE(e.latest_state().has_value());
}

}  // namespace
}  // namespace vins::estimator
