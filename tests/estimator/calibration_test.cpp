// Online calibration (issue 9) on the synthetic figure-eight of synthetic_scene.h: hand-eye
// rotation from scratch before initialization, extrinsic refinement from a perturbed guess, and
// the time offset; plus the bookkeeping helpers of estimator/calibration.h.
#include "estimator/calibration.h"

#include <cmath>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "estimator/estimator.h"
#include "factors/rotation.h"
#include "synthetic_scene.h"

namespace vins::estimator {
namespace {

double rotation_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return factors::rotation_angle_deg(a.linear(), b.linear());
}

/// Image stamps = capture time - td (stamp + td = IMU time).
testing::Scene with_time_offset(testing::Scene scene, double td_s) {
  const std::int64_t td_ns = static_cast<std::int64_t>(std::llround(td_s * 1e9));
  for (frontend::FrameFeatures& frame : scene.frames) frame.t_ns -= td_ns;
  return scene;
}

struct CalibRun {
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  double td_s = 0.0;
  double ate_m = 0.0;
  int resets = 0;
  std::optional<std::int64_t> hand_eye_ns;
  double hand_eye_error_deg = 180.0;
  CalibrationHistory history;
  std::vector<factors::NavState> states;
  bool extrinsic_converged = false;
};

CalibRun run(const testing::Scene& scene, const EstimatorOptions& options,
             const Eigen::Isometry3d& T_b_c_start) {
  Estimator estimator(options, initial::InitializerOptions{}, scene.noise, T_b_c_start, 460.0);
  const std::int64_t ahead_ns =
      options.calibration.time_offset == TimeOffsetMode::kEstimate
          ? static_cast<std::int64_t>(options.calibration.time_offset_range_s * 1e9)
          : 0;
  CalibRun out;
  std::vector<Eigen::Vector3d> est, gt;
  std::size_t next_imu = 0;
  for (std::size_t f = 0; f < scene.frames.size(); ++f) {
    const frontend::FrameFeatures& frame = scene.frames[f];
    while (next_imu < scene.imu.size() && scene.imu[next_imu].t_ns <= frame.t_ns + ahead_ns) {
      estimator.add_imu(scene.imu[next_imu++]);
    }
    if (next_imu < scene.imu.size()) estimator.add_imu(scene.imu[next_imu++]);
    const FrameResult r = estimator.add_frame(frame);
    if (r.state) {
      out.states.push_back(*r.state);
      est.push_back(r.state->p_w_b);
      gt.push_back(scene.truth[f].p_w_b);
    }
    if (estimator.hand_eye_converged_ns() && !out.hand_eye_ns) {
      out.hand_eye_ns = estimator.hand_eye_converged_ns();
      out.hand_eye_error_deg = rotation_error_deg(estimator.T_b_c(), scene.T_b_c);
    }
  }
  out.T_b_c = estimator.T_b_c();
  out.td_s = estimator.time_offset_s();
  out.ate_m = est.size() > 10 ? testing::ate_rmse_se3(est, gt) : 1e9;
  out.resets = static_cast<int>(estimator.resets().size());
  out.history = estimator.calibration_history();
  out.extrinsic_converged = estimator.extrinsic_converged();
  return out;
}

testing::Scene scene_of(double duration_s) {
  testing::SceneOptions o;
  o.duration_s = duration_s;
  return testing::make_scene(o);
}

/// The refinement tests' start: 3 deg and 3 cm from the truth.
Eigen::Isometry3d perturbed(const Eigen::Isometry3d& T_b_c) {
  Eigen::Isometry3d start = T_b_c;
  start.linear() =
      start.linear() * factors::exp_so3(Eigen::Vector3d(1.0, -2.0, 2.0) * M_PI / 180.0);
  start.translation() += Eigen::Vector3d(0.02, -0.02, 0.01);
  return start;
}

TEST(OnlineCalibration, HandEyeRotationFromIdentityThenRefined) {
  const testing::Scene scene = scene_of(12.0);
  EstimatorOptions options;
  options.calibration.extrinsic = ExtrinsicMode::kCalibrate;
  Eigen::Isometry3d start = scene.T_b_c;
  start.linear().setIdentity();  // about 90 deg off on two axes
  const CalibRun r = run(scene, options, start);
  ASSERT_TRUE(r.hand_eye_ns.has_value());
  const double converged_s = static_cast<double>(*r.hand_eye_ns) * 1e-9;
  EXPECT_LT(converged_s, 10.0);
  EXPECT_LT(r.hand_eye_error_deg, 0.5);
  EXPECT_LT(rotation_error_deg(r.T_b_c, scene.T_b_c), 0.3);
  EXPECT_EQ(r.resets, 0);
  EXPECT_LT(r.ate_m, 0.05);
}

TEST(OnlineCalibration, RefinesPerturbedExtrinsic) {
  const testing::Scene scene = scene_of(20.0);
  EstimatorOptions options;
  options.calibration.extrinsic = ExtrinsicMode::kRefine;
  const Eigen::Isometry3d start = perturbed(scene.T_b_c);
  ASSERT_NEAR(rotation_error_deg(start, scene.T_b_c), 3.0, 1e-6);
  const CalibRun r = run(scene, options, start);
  EXPECT_EQ(r.resets, 0);
  EXPECT_LT(rotation_error_deg(r.T_b_c, scene.T_b_c), 0.3);
  // The translation is weakly observable (mostly yaw): it improves, but not to 1 cm in 20 s.
  EXPECT_LT((r.T_b_c.translation() - scene.T_b_c.translation()).norm(), 0.02);
  EXPECT_LT(r.ate_m, 0.03);
  EXPECT_FALSE(r.history.samples().empty());
  // Sigmas were computed while the extrinsic was free. This motion leaves t_bc at about 1 cm,
  // above the 5 mm settle tolerance, so it must not be held however little it moves. (With the
  // settle test alone it was held within these 20 s.)
  const CalibrationSample* pinned = r.history.last_with_extrinsic_sigma();
  ASSERT_NE(pinned, nullptr);
  const double sigma_t = pinned->sigma->translation_m->maxCoeff();
  EXPECT_GT(sigma_t, options.calibration.settle_translation_m);
  EXPECT_LT(sigma_t, options.calibration.extrinsic_prior_translation_m);
  EXPECT_FALSE(r.extrinsic_converged);
}

TEST(OnlineCalibration, RefinementStartsAtTheFirstKeyframeWhateverTheWindowSize) {
  // The initialization's window is solved with the start extrinsic; from the first keyframe after
  // it the extrinsic is free. A 20-keyframe window used to wait for its first marginalization,
  // ten keyframes later, and kept the start value's error in the poses of that time: it moved
  // 1.95 s after the initialization, ATE 6.25 cm (now 0.10 s, 1.82 cm).
  const testing::Scene scene = scene_of(12.0);
  EstimatorOptions options;
  options.calibration.extrinsic = ExtrinsicMode::kRefine;
  options.window.window_size = 20;
  const Eigen::Isometry3d start = perturbed(scene.T_b_c);
  const CalibRun r = run(scene, options, start);
  EXPECT_EQ(r.resets, 0);
  const std::vector<CalibrationSample>& samples = r.history.samples();
  ASSERT_GT(samples.size(), 10U);
  std::optional<std::int64_t> moved_ns;
  for (const CalibrationSample& s : samples) {
    if (rotation_error_deg(s.T_b_c, start) > 0.01) {
      moved_ns = s.t_ns;
      break;
    }
  }
  ASSERT_TRUE(moved_ns.has_value());
  const double after_init_s = static_cast<double>(*moved_ns - samples.front().t_ns) * 1e-9;
  EXPECT_LT(after_init_s, 0.5);
  EXPECT_LT(rotation_error_deg(r.T_b_c, scene.T_b_c), 0.3);
  EXPECT_LT(r.ate_m, 0.03);
}

TEST(OnlineCalibration, EstimatesTimeOffset) {
  // td is observable only through changes of velocity and rotation rate (a constant-velocity
  // time shift is a space shift): it is held until its sigma is below the release threshold,
  // then converges. After 12 s it is within 1 ms: +5.26 ms for +5, -9.74 ms for -10, ATE 1.09 /
  // 1.07 cm (thirteenth session; Huber +5.25 / -9.75 ms). The bound was half the offset while
  // the velocities were differenced from the tracks (+3.88 / -10.60 ms, 1.95 / 1.18 cm; with a
  // track's first observation at velocity 0 it had moved 45 % of the way).
  for (const double td_true : {0.005, -0.010}) {
    const testing::Scene scene = with_time_offset(scene_of(12.0), td_true);
    EstimatorOptions options;
    options.calibration.time_offset = TimeOffsetMode::kEstimate;
    const CalibRun r = run(scene, options, scene.T_b_c);
    EXPECT_EQ(r.resets, 0) << "td " << td_true;
    EXPECT_LT(std::abs(r.td_s - td_true), 0.001) << "td " << td_true;
    EXPECT_LT(r.ate_m, 0.02) << "td " << td_true;
    ASSERT_FALSE(r.history.samples().empty());
    EXPECT_NEAR(r.history.samples().back().td_s, r.td_s, 1e-12);
    // Held at the start value until the first sigma below the release threshold.
    const CalibrationSample* pinned = r.history.last_with_time_offset_sigma();
    ASSERT_NE(pinned, nullptr);
    EXPECT_LT(*pinned->sigma->time_offset_s, options.calibration.time_offset_release_sigma_s);
    EXPECT_GT(*pinned->sigma->time_offset_s, 0.0);
    EXPECT_EQ(r.history.samples().front().td_s, 0.0);
  }
}

TEST(CalibrationHistory, SettledAtAndFor) {
  CalibrationHistory h;
  SettleTest test;
  test.extrinsic = false;
  test.time_offset_s = 1e-4;
  EXPECT_FALSE(h.settled_at(test).has_value());
  const std::int64_t s = 1000000000;
  for (int k = 0; k <= 10; ++k) {
    CalibrationSample c;
    c.t_ns = k * s;
    c.td_s = k < 5 ? 0.001 * k : 0.005 + 1e-5 * k;
    h.add(c);
  }
  ASSERT_TRUE(h.settled_at(test).has_value());
  EXPECT_EQ(*h.settled_at(test), 5 * s);
  EXPECT_TRUE(h.settled_for(5 * s, test));
  EXPECT_FALSE(h.settled_for(6 * s, test));
  test.time_offset_s = 1e-6;
  EXPECT_EQ(*h.settled_at(test), 10 * s);
  EXPECT_FALSE(h.settled_for(1 * s, test));
}

TEST(CalibrationOptions, TimeOffsetAtBound) {
  CalibrationOptions o;
  o.time_offset_s = 0.01;
  o.time_offset_range_s = 0.05;
  EXPECT_TRUE(time_offset_at_bound(o, 0.06));
  EXPECT_TRUE(time_offset_at_bound(o, -0.04));
  EXPECT_TRUE(time_offset_at_bound(o, 0.0599995));  // within 1 us: where the solver stops
  EXPECT_FALSE(time_offset_at_bound(o, 0.0599985));
  EXPECT_FALSE(time_offset_at_bound(o, 0.01));
  EXPECT_FALSE(time_offset_at_bound(o, -0.0399985));
}

TEST(HandEyeBootstrap, PairsWithPreviousKeyframes) {
  HandEyeBootstrap he(2);
  std::vector<frontend::FeatureObservation> none;
  factors::ImuPreintegration pre = factors::ImuPreintegration::from_samples(
      {factors::ImuSample{0, Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0, 0, 9.81)},
       factors::ImuSample{100000000, Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0, 0, 9.81)}},
      0, 100000000, factors::ImuNoiseOptions{}, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_EQ(he.add_keyframe(none, nullptr), 0);
  // No common features: every pair fails visually.
  EXPECT_EQ(he.add_keyframe(none, &pre), 0);
  EXPECT_EQ(he.add_keyframe(none, &pre), 0);
  EXPECT_EQ(he.visual_failures(), 3);
  EXPECT_FALSE(he.converged());
  EXPECT_THROW(HandEyeBootstrap(0), std::invalid_argument);
}

}  // namespace
}  // namespace vins::estimator
