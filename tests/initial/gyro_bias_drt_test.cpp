#include "initial/gyro_bias_drt.h"

#include <gtest/gtest.h>

#include "initial/window_data.h"
#include "synthetic_window.h"

namespace vins::initial {
namespace {

DrtGyroCost make_cost(const synth::SyntheticWindow& sw, double robust_scale) {
  const auto intervals = make_intervals(sw.window, Eigen::Vector3d::Zero());
  return DrtGyroCost(build_gyro_pairs(make_tracks(sw.window), intervals, 15), robust_scale);
}

TEST(DrtGyroBias, PairBlocksCoverAllPairs) {
  synth::SyntheticSpec spec;
  const auto sw = synth::make_synthetic_window(spec);
  const auto pairs = build_gyro_pairs(make_tracks(sw.window),
                                      make_intervals(sw.window, Eigen::Vector3d::Zero()), 15);
  EXPECT_EQ(pairs.size(), 45u);
  for (const auto& p : pairs) EXPECT_GE(p.count, 15);
}

TEST(DrtGyroBias, EigenvalueVanishesAtTrueBiasWithoutNoise) {
  synth::SyntheticSpec spec;
  const auto sw = synth::make_synthetic_window(spec);
  const auto pairs = build_gyro_pairs(make_tracks(sw.window),
                                      make_intervals(sw.window, Eigen::Vector3d::Zero()), 15);
  for (const auto& p : pairs) {
    const double at_true = pair_lambda_min(p, spec.bg.data());
    const double zero[3] = {0.0, 0.0, 0.0};
    const double at_zero = pair_lambda_min(p, zero);
    EXPECT_LT(at_true, 1e-9) << p.i << "-" << p.j;
    EXPECT_GT(at_zero, 10.0 * at_true);
  }
}

TEST(DrtGyroBias, GradientMatchesNumericDifferences) {
  synth::SyntheticSpec spec;
  spec.pixel_noise_px = 1.0;
  spec.imu_noise = true;
  const auto sw = synth::make_synthetic_window(spec);
  for (double robust : {0.0, 1e-4}) {
    const DrtGyroCost cost = make_cost(sw, robust);
    std::mt19937 rng(5);
    std::normal_distribution<double> g(0.0, 0.03);
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::Vector3d bg(g(rng), g(rng), g(rng));
      Eigen::Vector3d grad;
      const double c = cost.evaluate(bg, &grad);
      EXPECT_NEAR(c, cost.evaluate(bg), 1e-15);
      const double h = 1e-6;
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        d(i) = h;
        const double num = (cost.evaluate(bg + d) - cost.evaluate(bg - d)) / (2.0 * h);
        EXPECT_NEAR(grad(i), num, 1e-5 * (std::abs(num) + 1e-4)) << "axis " << i;
      }
    }
  }
}

TEST(DrtGyroBias, RecoversBiasWithoutNoise) {
  synth::SyntheticSpec spec;
  const auto sw = synth::make_synthetic_window(spec);
  const auto res = solve_gyro_bias_drt(make_cost(sw, 1e-4), 100);
  EXPECT_TRUE(res.converged);
  EXPECT_LT((res.bg - spec.bg).norm(), 0.01 * spec.bg.norm()) << res.bg.transpose();
  EXPECT_LT(res.final_cost, 1e-3 * res.initial_cost);
}

TEST(DrtGyroBias, RecoversBiasWithNoise) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const synth::SyntheticSpec spec = synth::noisy_spec(seed);
    const auto sw = synth::make_synthetic_window(spec);
    const auto res = solve_gyro_bias_drt(make_cost(sw, 1e-4), 100);
    EXPECT_TRUE(res.converged);
    EXPECT_LT((res.bg - spec.bg).norm(), 0.10 * spec.bg.norm())
        << "seed " << seed << ": " << res.bg.transpose();
  }
}

}  // namespace
}  // namespace vins::initial
