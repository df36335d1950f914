// The gauge term and the accelerometer-bias prior added with it after each (re)initialization.
#include "estimator/window_factors.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace vins::estimator {
namespace {

WindowFactors factors_with_sigma(double sigma) {
  EstimatorOptions options;
  options.solver.init_acc_bias_sigma = sigma;
  return WindowFactors(options, factors::ImuNoiseOptions{}, 460.0);
}

// Pose block [p, qx, qy, qz, qw] of a rotation.
std::array<double, 7> pose_block(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  return {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
}

double gauge_yaw_residual(const ceres::CostFunction& cost, const std::array<double, 7>& pose) {
  const double* params[1] = {pose.data()};
  double r[4];
  EXPECT_TRUE(cost.Evaluate(params, r, nullptr));
  return r[3];
}

// A EuRoC-mounted IMU has its x axis (almost) up: pitch near -90 deg, where an Euler yaw is
// singular. The gauge must pin exactly the rotation about gravity and leave the tilt free.
TEST(Gauge, PinsTheRotationAboutGravityAndIgnoresTiltNearPitch90) {
  const WindowFactors factors = factors_with_sigma(0.3);
  const Eigen::Quaterniond q0 = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(-1.46, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()))
                                    .normalized();
  const Eigen::Vector3d p0(1.0, -2.0, 0.5);
  const std::array<double, 7> ref = pose_block(p0, q0);
  const auto cost = factors.gauge(ref.data());
  ASSERT_EQ(cost->num_residuals(), 4);
  EXPECT_NEAR(gauge_yaw_residual(*cost, ref), 0.0, 1e-12);
  const double w = 1e3;  // 1 mm / 1 mrad
  for (const double angle : {1e-3, 0.01, -0.05}) {
    const Eigen::Quaterniond yawed = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()) * q0;
    EXPECT_NEAR(gauge_yaw_residual(*cost, pose_block(p0, yawed)), w * 2.0 * std::sin(angle / 2),
                1e-9);
    for (const Eigen::Vector3d& axis : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0)}) {
      const Eigen::Quaterniond tilted = Eigen::AngleAxisd(angle, axis) * q0;
      EXPECT_NEAR(gauge_yaw_residual(*cost, pose_block(p0, tilted)), 0.0, 1e-9);
    }
  }
  // The position part and its Jacobian.
  std::array<double, 7> moved = ref;
  moved[1] += 0.002;
  const double* params[1] = {moved.data()};
  double r[4];
  double J[28];
  double* jacobians[1] = {J};
  ASSERT_TRUE(cost->Evaluate(params, r, jacobians));
  EXPECT_NEAR(r[0], 0.0, 1e-12);
  EXPECT_NEAR(r[1], 2.0, 1e-9);
  EXPECT_NEAR(J[1 * 7 + 1], w, 1e-9);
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
