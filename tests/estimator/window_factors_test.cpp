// The accelerometer-bias prior added with the gauge term after each (re)initialization.
#include "estimator/window_factors.h"

#include <algorithm>
#include <string>

#include <gtest/gtest.h>

namespace vins::estimator {
namespace {

WindowFactors factors_with_sigma(double sigma) {
  EstimatorOptions options;
  options.solver.init_acc_bias_sigma = sigma;
  return WindowFactors(options, factors::ImuNoiseOptions{}, 460.0);
}

TEST(AccBiasPrior, ResidualIsBiasOverSigmaWithExactJacobian) {
  const auto cost = factors_with_sigma(0.3).acc_bias_prior();
  ASSERT_NE(cost, nullptr);
  ASSERT_EQ(cost->num_residuals(), 3);
  ASSERT_EQ(cost->parameter_block_sizes(), std::vector<std::int32_t>{9});
  const double speed_bias[9] = {1.0, 2.0, 3.0, 0.3, -0.6, 0.9, 0.01, 0.02, 0.03};
  const double* params[1] = {speed_bias};
  double r[3];
  double J[27];
  double* jacobians[1] = {J};
  ASSERT_TRUE(cost->Evaluate(params, r, jacobians));
  EXPECT_NEAR(r[0], 1.0, 1e-12);
  EXPECT_NEAR(r[1], -2.0, 1e-12);
  EXPECT_NEAR(r[2], 3.0, 1e-12);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 9; ++j) {
      const double expected = (j == 3 + i) ? 1.0 / 0.3 : 0.0;
      EXPECT_NEAR(J[i * 9 + j], expected, 1e-12) << "row " << i << " col " << j;
    }
  }
}

TEST(AccBiasPrior, ZeroSigmaMeansNoPrior) {
  EXPECT_EQ(factors_with_sigma(0.0).acc_bias_prior(), nullptr);
}

TEST(AccBiasPrior, NegativeSigmaIsRejectedByName) {
  EstimatorOptions options;
  options.solver.init_acc_bias_sigma = -0.1;
  const std::vector<std::string> errors = options.validate();
  EXPECT_NE(std::find(errors.begin(), errors.end(),
                      "solver.init_acc_bias_sigma must be in [0, 10] m/s^2"),
            errors.end());
}

}  // namespace
}  // namespace vins::estimator
