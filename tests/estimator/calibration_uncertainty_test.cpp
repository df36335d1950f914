// CalibrationUncertainty (estimator/calibration_uncertainty.h) on a window of the synthetic
// figure-eight: its sigmas equal the square roots of the diagonal of the inverse of the dense
// Gauss-Newton matrix of the same terms (MarginalizationInfo::linearize), with the extrinsic
// either marginalized or conditioned on; and fixed blocks give no sigma.
#include "estimator/calibration_uncertainty.h"

#include <gtest/gtest.h>

#include "estimator/estimator.h"
#include "estimator/window_factors.h"
#include "synthetic_scene.h"

namespace vins::estimator {
namespace {

struct WindowCase {
  testing::Scene scene;
  EstimatorOptions options;
  SlidingWindow window;
  FeatureManager features;
  Calibration calib;
};

/// The estimator's window after 5 s of the synthetic figure-eight, td estimated.
WindowCase tracked_window() {
  WindowCase c;
  testing::SceneOptions so;
  so.duration_s = 5.0;
  c.scene = testing::make_scene(so);
  c.options.calibration.time_offset = TimeOffsetMode::kEstimate;
  c.options.calibration.extrinsic = ExtrinsicMode::kRefine;
  Estimator estimator(c.options, initial::InitializerOptions{}, c.scene.noise, c.scene.T_b_c,
                      460.0);
  std::size_t next_imu = 0;
  const std::int64_t ahead_ns =
      static_cast<std::int64_t>(c.options.calibration.time_offset_range_s * 1e9);
  for (const frontend::FrameFeatures& frame : c.scene.frames) {
    while (next_imu < c.scene.imu.size() && c.scene.imu[next_imu].t_ns <= frame.t_ns + ahead_ns)
      estimator.add_imu(c.scene.imu[next_imu++]);
    estimator.add_frame(frame);
  }
  EXPECT_TRUE(estimator.initialized());
  c.window = estimator.window();
  c.features = estimator.features();
  c.calib.T_b_c = estimator.T_b_c();
  c.calib.T_b_c_prior = c.scene.T_b_c;
  c.calib.td_s = estimator.time_offset_s();
  return c;
}

/// Marginal sigmas of the kExtrinsic (6) and kTimeOffset (1) blocks from the dense inverse,
/// with the extrinsic rows dropped first when it is conditioned on.
Eigen::VectorXd dense_sigmas(WindowCase& c, bool estimate_extrinsic) {
  WindowFactors factors(c.options, c.scene.noise, 460.0);
  WindowBlocks blocks = WindowBlocks::from(c.window, c.features, c.calib);
  const WindowTerms terms =
      factors.window_terms(c.window, c.features, blocks, nullptr, c.calib, estimate_extrinsic);
  factors::MarginalizationInfo info;
  for (const WindowTerm& t : terms.terms) info.add_residual(t.cost, t.loss, t.keys, t.values);
  const factors::LinearSystem sys = info.linearize();
  std::vector<int> keep;
  int extrinsic = -1;
  int td = -1;
  for (std::size_t k = 0; k < sys.keys.size(); ++k) {
    const factors::BlockKind kind = sys.keys[k].kind;
    if (kind == factors::BlockKind::kExtrinsic) {
      extrinsic = sys.offsets[k];
      if (!estimate_extrinsic) continue;
    }
    if (kind == factors::BlockKind::kTimeOffset) td = sys.offsets[k];
    for (int i = 0; i < sys.sizes[k]; ++i) keep.push_back(sys.offsets[k] + i);
  }
  EXPECT_GE(extrinsic, 0);
  EXPECT_GE(td, 0);
  const int n = static_cast<int>(keep.size());
  Eigen::MatrixXd H(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) H(i, j) = sys.H(keep[i], keep[j]);
  const Eigen::MatrixXd cov = H.inverse();
  Eigen::VectorXd out = Eigen::VectorXd::Zero(7);
  for (int i = 0; i < n; ++i) {
    if (estimate_extrinsic && keep[i] >= extrinsic && keep[i] < extrinsic + 6)
      out(keep[i] - extrinsic) = std::sqrt(cov(i, i));
    if (keep[i] == td) out(6) = std::sqrt(cov(i, i));
  }
  return out;
}

TEST(CalibrationUncertainty, EqualsTheDenseInverse) {
  WindowCase c = tracked_window();
  const CalibrationUncertainty uncertainty(c.options, c.scene.noise, 460.0);
  for (const bool estimate_extrinsic : {true, false}) {
    const std::optional<CalibrationSigma> s =
        uncertainty.compute(c.window, c.features, nullptr, c.calib, estimate_extrinsic);
    ASSERT_TRUE(s.has_value());
    const Eigen::VectorXd ref = dense_sigmas(c, estimate_extrinsic);
    ASSERT_TRUE(s->time_offset_s.has_value());
    EXPECT_NEAR(*s->time_offset_s, ref(6), 1e-6 * ref(6)) << estimate_extrinsic;
    EXPECT_GT(*s->time_offset_s, 0.0);
    if (estimate_extrinsic) {
      ASSERT_TRUE(s->translation_m && s->rotation_rad);
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR((*s->translation_m)(k), ref(k), 1e-6 * ref(k));
        EXPECT_NEAR((*s->rotation_rad)(k), ref(3 + k), 1e-6 * ref(3 + k));
      }
      // Bounded by the extrinsic prior's sigmas (5 deg, 2 cm).
      EXPECT_LT(s->translation_m->maxCoeff(), c.options.calibration.extrinsic_prior_translation_m);
    } else {
      EXPECT_FALSE(s->translation_m.has_value());
      EXPECT_FALSE(s->rotation_rad.has_value());
    }
  }
}

TEST(CalibrationUncertainty, NothingEstimatedGivesNoSigmas) {
  WindowCase c = tracked_window();
  EstimatorOptions fixed = c.options;
  fixed.calibration.time_offset = TimeOffsetMode::kFixed;
  const CalibrationUncertainty uncertainty(fixed, c.scene.noise, 460.0);
  const std::optional<CalibrationSigma> s =
      uncertainty.compute(c.window, c.features, nullptr, c.calib, false);
  ASSERT_TRUE(s.has_value());
  EXPECT_FALSE(s->time_offset_s || s->translation_m || s->rotation_rad);
}

}  // namespace
}  // namespace vins::estimator
