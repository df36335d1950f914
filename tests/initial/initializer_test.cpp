#include "initial/initializer.h"

#include <cmath>
#include <optional>

#include <gtest/gtest.h>

#include "synthetic_window.h"

namespace vins::initial {
namespace {

struct Errors {
  double bias_rel = 0.0;       ///< |bg - bg_true| / |bg_true|
  double gravity_deg = 0.0;    ///< angle between estimated and true gravity in the first body frame
  double velocity_rmse = 0.0;  ///< [m/s], in the first body frame
  double scale_err = 0.0;      ///< | |p_est| sum / |p_true| sum - 1 |
  double position_rmse = 0.0;  ///< [m], in the first body frame
};

Errors errors_of(const InitResult& r, const synth::SyntheticWindow& sw) {
  Errors e;
  const auto& truth = sw.truth;
  e.bias_rel = (r.bg - truth[0].bg).norm() / truth[0].bg.norm();
  const Eigen::Matrix3d Re0 = r.states[0].q_w_b.toRotationMatrix();
  const Eigen::Matrix3d Rt0 = truth[0].q_w_b.toRotationMatrix();
  const Eigen::Vector3d ge = Re0.transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d gt = Rt0.transpose() * Eigen::Vector3d::UnitZ();
  e.gravity_deg = std::atan2(ge.cross(gt).norm(), ge.dot(gt)) * 180.0 / M_PI;
  double sv = 0.0;
  double sp = 0.0;
  double ne = 0.0;
  double nt = 0.0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const Eigen::Vector3d ve = Re0.transpose() * r.states[k].v_w_b;
    const Eigen::Vector3d vt = Rt0.transpose() * truth[k].v_w_b;
    sv += (ve - vt).squaredNorm();
    const Eigen::Vector3d pe = Re0.transpose() * (r.states[k].p_w_b - r.states[0].p_w_b);
    const Eigen::Vector3d pt = Rt0.transpose() * (truth[k].p_w_b - truth[0].p_w_b);
    sp += (pe - pt).squaredNorm();
    ne += pe.norm();
    nt += pt.norm();
  }
  e.velocity_rmse = std::sqrt(sv / truth.size());
  e.position_rmse = std::sqrt(sp / truth.size());
  e.scale_err = std::abs(ne / nt - 1.0);
  return e;
}

/// Method m as the paper specifies it: ba held at zero (drt_tight estimates it by default).
InitializerOptions options_for(InitMethod m) {
  InitializerOptions o;
  o.method = m;
  o.estimate_acc_bias = false;
  return o;
}

void expect_consistent_output(const InitResult& r, const InitWindow& w) {
  ASSERT_EQ(r.states.size(), w.keyframes.size());
  EXPECT_LT(r.states[0].p_w_b.norm(), 1e-12);
  EXPECT_NEAR(factors::yaw_of(r.states[0].q_w_b.toRotationMatrix()), 0.0, 1e-9);
  for (std::size_t k = 0; k < r.states.size(); ++k) {
    EXPECT_EQ(r.states[k].t_ns, w.keyframes[k].t_ns);
    EXPECT_TRUE(r.states[k].ba.isZero(0.0));  // ba held at zero (options_for)
    EXPECT_EQ(r.states[k].bg, r.bg);
  }
  EXPECT_GE(r.landmarks_w.size(), 20u);
}

struct Case {
  InitMethod method;
  double bias_rel, gravity_deg, velocity, scale;  // tolerances
};

// Tolerances: noise-free / with EuRoC-level IMU noise and 1 px bearing noise.
const Case kNoiseFree[] = {{InitMethod::kDrtTight, 0.01, 0.05, 0.005, 0.005},
                           {InitMethod::kDrtLoose, 0.01, 0.05, 0.005, 0.005},
                           {InitMethod::kSfm, 0.02, 0.1, 0.01, 0.01}};
// The sfm baseline's gyro bias comes from consecutive SfM rotations, whose errors under 1 px
// noise (rotation/translation ambiguity of short baselines) are much larger than DRT's: its
// tolerances are the baseline's measured behaviour, not a target.
const Case kNoisy[] = {{InitMethod::kDrtTight, 0.10, 1.0, 0.05, 0.05},
                       {InitMethod::kDrtLoose, 0.10, 1.0, 0.05, 0.05},
                       {InitMethod::kSfm, 0.6, 1.5, 0.1, 0.05}};

TEST(Initializer, RecoversStateWithoutNoise) {
  synth::SyntheticSpec spec;
  const auto sw = synth::make_synthetic_window(spec);
  for (const Case& c : kNoiseFree) {
    const InitResult r = initialize(sw.window, options_for(c.method));
    ASSERT_TRUE(r.success) << to_string(c.method) << ": " << to_string(r.reason);
    expect_consistent_output(r, sw.window);
    const Errors e = errors_of(r, sw);
    EXPECT_LT(e.bias_rel, c.bias_rel) << to_string(c.method);
    EXPECT_LT(e.gravity_deg, c.gravity_deg) << to_string(c.method);
    EXPECT_LT(e.velocity_rmse, c.velocity) << to_string(c.method);
    EXPECT_LT(e.scale_err, c.scale) << to_string(c.method);
    EXPECT_LT(std::abs(r.diagnostics.gravity_unrefined.norm() - 9.81), 0.05) << to_string(c.method);
  }
}

TEST(Initializer, RecoversStateWithNoise) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const synth::SyntheticSpec spec = synth::noisy_spec(seed);
    const auto sw = synth::make_synthetic_window(spec);
    for (const Case& c : kNoisy) {
      const InitResult r = initialize(sw.window, options_for(c.method));
      ASSERT_TRUE(r.success) << to_string(c.method) << " seed " << seed << ": "
                             << to_string(r.reason);
      expect_consistent_output(r, sw.window);
      const Errors e = errors_of(r, sw);
      EXPECT_LT(e.bias_rel, c.bias_rel) << to_string(c.method) << " seed " << seed;
      EXPECT_LT(e.gravity_deg, c.gravity_deg) << to_string(c.method) << " seed " << seed;
      EXPECT_LT(e.velocity_rmse, c.velocity) << to_string(c.method) << " seed " << seed;
      EXPECT_LT(e.scale_err, c.scale) << to_string(c.method) << " seed " << seed;
    }
  }
}

TEST(Initializer, AccBiasEstimateReducesScaleError) {
  synth::SyntheticSpec spec;
  spec.ba = Eigen::Vector3d(-0.1, 0.15, 0.1);
  const auto sw = synth::make_synthetic_window(spec);
  InitializerOptions held = options_for(InitMethod::kDrtTight);
  InitializerOptions est;  // the default: drt_tight estimates ba
  ASSERT_EQ(est.method, InitMethod::kDrtTight);
  ASSERT_TRUE(est.estimate_acc_bias);
  const InitResult r_held = initialize(sw.window, held);
  const InitResult r_est = initialize(sw.window, est);
  ASSERT_TRUE(r_held.success);
  ASSERT_TRUE(r_est.success);
  EXPECT_TRUE(r_held.states[0].ba.isZero(0.0));
  // ba itself is weakly observable in a 2 s window (shrunk by the ridge); the state improves.
  EXPECT_LT((r_est.states[0].ba - spec.ba).norm(), spec.ba.norm());
  EXPECT_LT(errors_of(r_est, sw).velocity_rmse, errors_of(r_held, sw).velocity_rmse);
}

// The default drt_tight estimates ba: with a EuRoC-sized bias and noise it meets the noisy
// tolerances of the methods with ba held at zero on unbiased windows.
TEST(Initializer, DefaultTightRecoversStateWithAnAccBias) {
  for (unsigned seed : {1u, 2u, 3u}) {
    synth::SyntheticSpec spec = synth::noisy_spec(seed);
    spec.ba = Eigen::Vector3d(-0.013, 0.103, 0.093);  // the simulator's (EuRoC V1_02's) bias
    const auto sw = synth::make_synthetic_window(spec);
    const InitResult r = initialize(sw.window, InitializerOptions{});
    ASSERT_TRUE(r.success) << "seed " << seed << ": " << to_string(r.reason);
    const Errors e = errors_of(r, sw);
    const Case& c = kNoisy[0];
    EXPECT_LT(e.bias_rel, c.bias_rel) << "seed " << seed;
    EXPECT_LT(e.gravity_deg, c.gravity_deg) << "seed " << seed;
    EXPECT_LT(e.velocity_rmse, c.velocity) << "seed " << seed;
    EXPECT_LT(e.scale_err, c.scale) << "seed " << seed;
    EXPECT_FALSE(r.states[0].ba.isZero(0.0));
  }
}

TEST(Initializer, LandmarksMatchTruthUpToTheGauge) {
  synth::SyntheticSpec spec;
  const auto sw = synth::make_synthetic_window(spec);
  const InitResult r = initialize(sw.window, options_for(InitMethod::kDrtTight));
  ASSERT_TRUE(r.success);
  // Reproject every landmark into every keyframe that saw it: residual ~ 0 without noise.
  const Eigen::Isometry3d T_b_c = sw.window.T_b_c;
  double worst = 0.0;
  for (std::size_t k = 0; k < sw.window.keyframes.size(); ++k) {
    const Eigen::Matrix3d R = r.states[k].q_w_b.toRotationMatrix() * T_b_c.linear();
    const Eigen::Vector3d c = r.states[k].p_w_b + r.states[k].q_w_b * T_b_c.translation();
    for (const auto& f : sw.window.keyframes[k].features) {
      const auto it = r.landmarks_w.find(f.id);
      if (it == r.landmarks_w.end()) continue;
      const Eigen::Vector3d pc = R.transpose() * (it->second - c);
      worst = std::max(worst, (pc.head<2>() / pc.z() - f.xy).norm());
    }
  }
  EXPECT_LT(worst * 460.0, 0.5);  // pixels
}

TEST(Initializer, StaticWindowIsLowExcitation) {
  synth::SyntheticSpec spec;
  spec.motion_scale = 0.0;
  spec.imu_noise = true;
  spec.pixel_noise_px = 0.5;
  const auto sw = synth::make_synthetic_window(spec);
  for (InitMethod m : {InitMethod::kDrtTight, InitMethod::kDrtLoose, InitMethod::kSfm}) {
    const InitResult r = initialize(sw.window, options_for(m));
    EXPECT_FALSE(r.success);
    EXPECT_EQ(r.reason, InitFailure::kLowExcitation) << to_string(r.reason);
    EXPECT_TRUE(r.states.empty());
  }
  EXPECT_LT(window_excitation(sw.window, spec.bg), 0.05);
  EXPECT_GT(window_excitation(sw.window, Eigen::Vector3d::Zero()), 0.05);  // gyro drift alone
}

TEST(Initializer, ConstantVelocityIsLowExcitation) {
  synth::SyntheticSpec spec;
  spec.constant_velocity = true;
  const auto sw = synth::make_synthetic_window(spec);
  const InitResult r = initialize(sw.window, options_for(InitMethod::kDrtTight));
  EXPECT_EQ(r.reason, InitFailure::kLowExcitation) << to_string(r.reason);
}

TEST(Initializer, TooFewFeatures) {
  synth::SyntheticSpec spec;
  spec.landmarks = 12;
  const auto sw = synth::make_synthetic_window(spec);
  for (InitMethod m : {InitMethod::kDrtTight, InitMethod::kDrtLoose, InitMethod::kSfm}) {
    const InitResult r = initialize(sw.window, options_for(m));
    EXPECT_FALSE(r.success);
    EXPECT_EQ(r.reason, InitFailure::kTooFewFeatures) << to_string(r.reason);
  }
}

TEST(Initializer, CorruptedImuIsRejectedNotAccepted) {
  // Accelerometer scaled by 1.3: |G| cannot be consistent; no method may claim success
  // with the wrong scale or gravity.
  synth::SyntheticSpec spec;
  auto sw = synth::make_synthetic_window(spec);
  synth::SyntheticSpec spec2 = spec;
  auto sw2 = synth::make_synthetic_window(spec2);
  factors::ImuNoiseOptions noise;
  for (std::size_t k = 0; k < sw.window.preint.size(); ++k) {
    auto samples = sw.window.preint[k].samples();
    for (auto& s : samples) s.acc *= 1.3;
    factors::ImuPreintegration p(noise, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                 samples.front());
    for (std::size_t i = 1; i < samples.size(); ++i) p.add(samples[i]);
    sw.window.preint[k] = p;
  }
  for (InitMethod m : {InitMethod::kDrtTight, InitMethod::kDrtLoose, InitMethod::kSfm}) {
    const InitResult r = initialize(sw.window, options_for(m));
    EXPECT_FALSE(r.success) << to_string(m);
    EXPECT_EQ(r.reason, InitFailure::kImplausibleGravity)
        << to_string(m) << ": " << to_string(r.reason);
  }
}

// window_gyro_bias is initialize()'s DRT gyro step alone: the estimator compares its cost over
// windows cut at different time offsets.
TEST(Initializer, WindowGyroBiasIsTheInitializationsGyroStep) {
  const auto sw = synth::make_synthetic_window(synth::noisy_spec(2));
  const InitializerOptions options;
  const std::optional<GyroBiasResult> gb = window_gyro_bias(sw.window, options);
  ASSERT_TRUE(gb.has_value());
  const InitResult r = initialize(sw.window, options);
  ASSERT_TRUE(r.success) << to_string(r.reason);
  EXPECT_EQ(gb->final_cost, r.diagnostics.gyro_cost_final);
  EXPECT_EQ(gb->initial_cost, r.diagnostics.gyro_cost_initial);
  EXPECT_EQ(gb->bg, r.bg);

  synth::SyntheticSpec few;
  few.landmarks = 12;
  EXPECT_FALSE(window_gyro_bias(synth::make_synthetic_window(few).window, options).has_value());
  InitWindow malformed = sw.window;
  malformed.preint.pop_back();
  EXPECT_THROW(window_gyro_bias(malformed, options), std::invalid_argument);
}

TEST(Initializer, MalformedWindowThrows) {
  InitWindow w;
  EXPECT_THROW(initialize(w, InitializerOptions{}), std::invalid_argument);
  synth::SyntheticSpec spec;
  auto sw = synth::make_synthetic_window(spec);
  sw.window.preint.pop_back();
  EXPECT_THROW(initialize(sw.window, InitializerOptions{}), std::invalid_argument);
  InitializerOptions bad;
  bad.min_features = 0;
  EXPECT_THROW(initialize(synth::make_synthetic_window(spec).window, bad), std::invalid_argument);
}

TEST(InitializerOptions, MethodNamesRoundTrip) {
  for (InitMethod m : {InitMethod::kDrtTight, InitMethod::kDrtLoose, InitMethod::kSfm}) {
    InitMethod parsed = InitMethod::kSfm;
    ASSERT_TRUE(parse_init_method(to_string(m), &parsed));
    EXPECT_EQ(parsed, m);
  }
  InitMethod m = InitMethod::kDrtLoose;
  EXPECT_FALSE(parse_init_method("vins", &m));
  EXPECT_EQ(m, InitMethod::kDrtLoose);
  EXPECT_TRUE(InitializerOptions{}.validate().empty());
}

}  // namespace
}  // namespace vins::initial
