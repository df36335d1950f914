// The observability check of the DRT solves: the first-order response of the constrained least
// squares, the predicted sensitivity of scale and gravity to an unmodelled accelerometer bias
// against finite differences of the solves, and the check's verdict on well- and under-excited
// synthetic windows with a bias.
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "initial/constrained_ls.h"
#include "initial/drt_velocity_gravity.h"
#include "initial/initializer.h"
#include "initial/window_data.h"
#include "random_ls.h"
#include "synthetic_window.h"

namespace vins::initial {
namespace {

/// Scale of the similarity fit of a onto b (b ~ s R a + t, Eigen::umeyama) minus 1.
double sim3_scale_minus_one(const std::vector<Eigen::Vector3d>& a,
                            const std::vector<Eigen::Vector3d>& b) {
  Eigen::Matrix3Xd A(3, a.size());
  Eigen::Matrix3Xd B(3, b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    A.col(static_cast<Eigen::Index>(k)) = a[k];
    B.col(static_cast<Eigen::Index>(k)) = b[k];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(A, B, true);
  return T.topLeftCorner<3, 3>().col(0).norm() - 1.0;
}

TEST(ConstrainedLsResponse, MatchesFiniteDifferences) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 3 + trial % 4;
    const auto [A, b] = testing::random_ls(rng, 4 * n, n, 5.0);
    const Eigen::MatrixXd N = A.transpose() * A;
    const Eigen::VectorXd r = A.transpose() * b;
    const auto base = solve_norm_constrained(N, r, 9.81);
    ASSERT_TRUE(base.ok);
    const Eigen::MatrixXd P = constrained_ls_response(N, r, base.x);
    ASSERT_EQ(P.rows(), n);
    const double h = 1e-6;
    for (int i = 0; i < n; ++i) {
      Eigen::VectorXd rp = r;
      Eigen::VectorXd rm = r;
      rp(i) += h;
      rm(i) -= h;
      const Eigen::VectorXd fd =
          (solve_norm_constrained(N, rp, 9.81).x - solve_norm_constrained(N, rm, 9.81).x) /
          (2.0 * h);
      EXPECT_LT((fd - P.col(i)).norm(), 1e-5 * (1.0 + fd.norm())) << "trial " << trial;
    }
  }
}

/// Intervals as if preintegrated with accelerometer bias ba (first order, as the solver models).
std::vector<ImuInterval> with_acc_bias(std::vector<ImuInterval> in, const Eigen::Vector3d& ba) {
  for (auto& it : in) {
    it.alpha += it.dalpha_dba * ba;
    it.beta += it.dbeta_dba * ba;
  }
  return in;
}

// The prediction is the derivative of the solve wrt the bias assumed in the preintegration:
// solving with the intervals corrected for a bias ba moves G by -dgravity_dba ba and the
// positions by a similarity of scale 1 + dscale_dba ba (the error the held-at-zero solve makes).
/// What the DRT solves take, from a synthetic window (rotations from the true gyro bias).
struct SolveInputs {
  explicit SolveInputs(const synth::SyntheticWindow& sw, const Eigen::Vector3d& bg)
      : tracks(make_tracks(sw.window)),
        intervals(make_intervals(sw.window, bg)),
        R_0k(chain_rotations(intervals)),
        t_s(relative_times(sw.window)),
        p_b_c(sw.window.T_b_c.translation()) {
    params.min_ray_sine = std::sin(0.3 * M_PI / 180.0);
  }
  VelocityGravityResult solve(bool tight, const std::vector<ImuInterval>& iv) const {
    return tight ? solve_drt_tight(tracks, iv, R_0k, t_s, p_b_c, params)
                 : solve_drt_loose(tracks, iv, R_0k, p_b_c, params);
  }
  std::map<std::uint64_t, Track> tracks;
  std::vector<ImuInterval> intervals;
  std::vector<Eigen::Matrix3d> R_0k;
  std::vector<double> t_s;
  Eigen::Vector3d p_b_c;
  DrtSolveParams params;
};

TEST(Observability, SensitivityMatchesFiniteDifferenceOfTheSolve) {
  synth::SyntheticSpec spec;
  spec.pixel_noise_px = 0.5;
  spec.imu_noise = true;
  const auto sw = synth::make_synthetic_window(spec);
  const SolveInputs in(sw, spec.bg);
  const auto& intervals = in.intervals;
  const DrtSolveParams& params = in.params;
  for (bool tight : {true, false}) {
    auto solve = [&](const std::vector<ImuInterval>& iv) { return in.solve(tight, iv); };
    const VelocityGravityResult base = solve(intervals);
    ASSERT_EQ(base.reason, InitFailure::kNone);
    ASSERT_TRUE(base.prediction.valid);
    const double h = 0.01;  // [m/s^2]
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d e = h * Eigen::Vector3d::Unit(i);
      const VelocityGravityResult plus = solve(with_acc_bias(intervals, e));
      const VelocityGravityResult minus = solve(with_acc_bias(intervals, -e));
      ASSERT_EQ(plus.reason, InitFailure::kNone);
      ASSERT_EQ(minus.reason, InitFailure::kNone);
      const Eigen::Vector3d dG = -(plus.G - minus.G) / (2.0 * h);
      const Eigen::Vector3d pred_G = base.prediction.dgravity_dba.col(i);
      EXPECT_LT((dG - pred_G).norm(), 0.02 * pred_G.norm() + 1e-3)
          << (tight ? "tight" : "loose") << " axis " << i << ": " << dG.transpose() << " vs "
          << pred_G.transpose();
      const double ds = (sim3_scale_minus_one(base.p_b0, plus.p_b0) -
                         sim3_scale_minus_one(base.p_b0, minus.p_b0)) /
                        (2.0 * h);
      const double pred_s = base.prediction.dscale_dba(i);
      EXPECT_NEAR(ds, pred_s, 0.03 * std::abs(pred_s) + 2e-3)
          << (tight ? "tight" : "loose") << " axis " << i;
    }
    // The bounds are the largest responses over |ba| <= acc_bias_bound.
    EXPECT_NEAR(base.prediction.scale_bias,
                params.acc_bias_bound * base.prediction.dscale_dba.norm(), 1e-12);
    EXPECT_GT(base.prediction.scale_noise, 0.0);
    EXPECT_NEAR(base.prediction.scale, base.prediction.scale_bias + base.prediction.scale_noise,
                1e-12);
  }
}

/// Initializer options of method m with the observability check on (the check is about a bias
/// held at zero: drt_tight does not estimate it here).
InitializerOptions checked(InitMethod m) {
  InitializerOptions o;
  o.method = m;
  o.estimate_acc_bias = false;
  o.check_observability = true;
  return o;
}

/// Sim3 scale error of the initializer's positions against the truth.
double scale_error(const InitResult& r, const synth::SyntheticWindow& sw) {
  std::vector<Eigen::Vector3d> pe;
  std::vector<Eigen::Vector3d> pg;
  for (std::size_t k = 0; k < sw.truth.size(); ++k) {
    pe.push_back(r.states[k].p_w_b);
    pg.push_back(sw.truth[k].p_w_b);
  }
  return sim3_scale_minus_one(pe, pg);
}

// The synthetic motion's world z is the body -y axis: a bias along it is the hardest to tell
// from scale (it looks like a gravity of another magnitude).
const Eigen::Vector3d kVerticalBias(0.0, -0.15, 0.0);

// A noisy synthetic window with the vertical bias and the given amount of motion.
synth::SyntheticSpec biased_spec(double motion_scale) {
  synth::SyntheticSpec spec;
  spec.motion_scale = motion_scale;
  spec.pixel_noise_px = 1.0;
  spec.imu_noise = true;
  spec.ba = kVerticalBias;
  return spec;
}

TEST(Observability, WellExcitedWindowWithBiasPasses) {
  const synth::SyntheticSpec spec = biased_spec(2.5);
  const auto sw = synth::make_synthetic_window(spec);
  for (InitMethod m : {InitMethod::kDrtTight, InitMethod::kDrtLoose}) {
    InitializerOptions o = checked(m);
    const InitResult r = initialize(sw.window, o);
    ASSERT_TRUE(r.success) << to_string(m) << ": " << to_string(r.reason);
    const ErrorPrediction& p = r.diagnostics.prediction;
    ASSERT_TRUE(p.valid);
    EXPECT_LT(p.scale, o.max_predicted_scale_error) << to_string(m);
    EXPECT_LT(p.gravity_deg, o.max_predicted_gravity_deg) << to_string(m);
    // The actual error is within the bound and close to the prediction at the true bias.
    const double actual = scale_error(r, sw);
    EXPECT_LT(std::abs(actual), p.scale) << to_string(m);
    EXPECT_NEAR(actual, p.dscale_dba.dot(spec.ba), 0.02) << to_string(m);
  }
}

TEST(Observability, UnderExcitedWindowWithBiasIsRejected) {
  const synth::SyntheticSpec spec = biased_spec(0.5);
  const auto sw = synth::make_synthetic_window(spec);
  for (InitMethod m : {InitMethod::kDrtTight, InitMethod::kDrtLoose}) {
    InitializerOptions o = checked(m);
    const InitResult r = initialize(sw.window, o);
    // Enough acceleration for the excitation test, not enough to pin scale against the bias.
    EXPECT_GT(r.diagnostics.excitation, o.min_excitation);
    EXPECT_FALSE(r.success);
    EXPECT_EQ(r.reason, InitFailure::kIllConditioned)
        << to_string(m) << ": " << to_string(r.reason);
    EXPECT_TRUE(r.states.empty());
    EXPECT_GT(r.diagnostics.prediction.scale, o.max_predicted_scale_error);
    // Without the check the tight solve, whose positions are integrated from v_0 over the whole
    // window, gives a garbage success: the check is not too strict for it. The loose alignment
    // between consecutive keyframes absorbs most of this bias; its bound stays a worst case.
    o.check_observability = false;
    const InitResult u = initialize(sw.window, o);
    ASSERT_TRUE(u.success) << to_string(m);
    if (m == InitMethod::kDrtTight) {
      EXPECT_GT(std::abs(scale_error(u, sw)), 0.10);
    } else {
      EXPECT_LT(std::abs(scale_error(u, sw)), 0.05);
      EXPECT_LT(std::abs(scale_error(u, sw)), r.diagnostics.prediction.scale);
    }
  }
}

/// Mean over 8 bias-free synthetic windows of the signed Sim3 scale error (fit estimate ->
/// truth, minus 1: positive when the estimate is too small) of a DRT solve without and with
/// the noise-bias corrections.
struct MeanScaleErrors {
  double plain = 0.0;
  double debiased = 0.0;
};

MeanScaleErrors mean_scale_errors(bool tight, double pixel_noise_px, double motion_scale,
                                  unsigned seed0) {
  MeanScaleErrors m;
  const int trials = 8;
  for (int trial = 0; trial < trials; ++trial) {
    synth::SyntheticSpec spec;
    spec.pixel_noise_px = pixel_noise_px;
    spec.motion_scale = motion_scale;
    spec.seed = seed0 + static_cast<unsigned>(trial);
    const auto sw = synth::make_synthetic_window(spec);
    SolveInputs in(sw, spec.bg);
    std::vector<Eigen::Vector3d> truth;
    for (const auto& st : sw.truth) truth.push_back(st.p_w_b);
    for (bool debias : {false, true}) {
      in.params.debias = debias;
      const VelocityGravityResult r = in.solve(tight, in.intervals);
      EXPECT_EQ(r.reason, InitFailure::kNone) << "trial " << trial;
      if (r.reason != InitFailure::kNone) continue;
      (debias ? m.debiased : m.plain) += sim3_scale_minus_one(r.p_b0, truth) / trials;
    }
  }
  return m;
}

// Bearing noise without any bias: the plain tight least squares shrinks the translation (the
// constraint is homogeneous in the centres, so every smaller configuration has a smaller
// residual); removing the noise floor of the visual normal matrix removes that pull.
TEST(DrtTight, DebiasedNormalEquationsDoNotShrinkTheTranslation) {
  const MeanScaleErrors m = mean_scale_errors(true, 1.0, 0.6, 100);
  // Plain: +1.4 %. Debiased: the shrinkage is gone; on these windows (isotropic bearing noise)
  // the correction overshoots about as much (-1.5 %), on rendered KLT tracks it does not
  // (initial/README.md).
  EXPECT_GT(m.plain, 0.01);
  EXPECT_LT(m.debiased, 0.0);
  EXPECT_LT(std::abs(m.debiased), 1.25 * m.plain);
}

// The loose alignment regresses the IMU on noisy visual centres: the noise inflates the scale
// column and biases the scale low (regression dilution); the correction takes most of it out.
TEST(DrtLoose, ErrorsInVariablesCorrectionUnbiasesTheScale) {
  const MeanScaleErrors m = mean_scale_errors(false, 0.5, 0.5, 200);
  // Plain +1.5 %, corrected -0.7 %. The correction is first order: at 1-2 px of isotropic
  // bearing noise on these windows it overshoots about as much as it removes.
  EXPECT_GT(m.plain, 0.01);
  EXPECT_LT(std::abs(m.debiased), 0.6 * m.plain);
}

TEST(Observability, OptionsAreValidated) {
  InitializerOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.acc_bias_bound = -0.1;
  EXPECT_EQ(o.validate().size(), 1u);
  o = InitializerOptions{};
  o.max_predicted_scale_error = 0.0;
  o.max_predicted_gravity_deg = 0.0;
  EXPECT_EQ(o.validate().size(), 2u);
}

}  // namespace
}  // namespace vins::initial
