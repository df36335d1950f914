#include "factors/imu_factor.h"

#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "factors/pose_manifold.h"
#include "tests/factors/test_trajectory.h"
#include "tests/factors/test_util.h"

namespace vins::factors {
namespace {

using testing::AnalyticTrajectory;
using testing::random_state;

constexpr std::int64_t kMs = 1000000;

std::shared_ptr<const ImuPreintegration> make_preintegration(const Eigen::Vector3d& ba,
                                                             const Eigen::Vector3d& bg,
                                                             std::int64_t t0, std::int64_t t1) {
  const AnalyticTrajectory traj(9.81, ba, bg);
  const auto samples = traj.samples(0, 3000 * kMs, 5 * kMs);
  return std::make_shared<const ImuPreintegration>(
      ImuPreintegration::from_samples(samples, t0, t1, ImuNoiseOptions{}, ba, bg));
}

struct Blocks {
  double pose_i[7], sb_i[9], pose_j[7], sb_j[9];
  std::vector<const double*> pointers() const { return {pose_i, sb_i, pose_j, sb_j}; }
};

Blocks to_blocks(const NavState& i, const NavState& j) {
  Blocks b;
  pose_to_array(i.p_w_b, i.q_w_b, b.pose_i);
  speed_bias_to_array(i, b.sb_i);
  pose_to_array(j.p_w_b, j.q_w_b, b.pose_j);
  speed_bias_to_array(j, b.sb_j);
  return b;
}

TEST(ImuFactor, ResidualIsZeroAtTruth) {
  const Eigen::Vector3d ba(0.05, -0.02, 0.1);
  const Eigen::Vector3d bg(0.003, 0.001, -0.002);
  const AnalyticTrajectory traj(9.81, ba, bg);
  const auto pre = make_preintegration(ba, bg, 400 * kMs, 900 * kMs);
  const ImuFactor factor(pre, traj.G());
  const Blocks b = to_blocks(traj.state(400 * kMs), traj.state(900 * kMs));
  double r[15];
  ASSERT_TRUE(factor.Evaluate(b.pointers().data(), r, nullptr));
  // Weighted residual: small relative to the (sub-millimetre) information scale.
  const Eigen::Map<const Eigen::Matrix<double, 15, 1>> rv(r);
  EXPECT_LT(rv.norm(), 1e-2);
  const Eigen::Matrix<double, 15, 15> S = factor.sqrt_information();
  EXPECT_LT(
      (S.transpose() * S * pre->covariance() - Eigen::Matrix<double, 15, 15>::Identity()).norm(),
      1e-6);
}

TEST(ImuFactor, GradientCheckerAtRandomStates) {
  std::mt19937 rng(21);
  const PoseManifold pose_manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&pose_manifold, nullptr, &pose_manifold,
                                                         nullptr};
  for (int trial = 0; trial < 6; ++trial) {
    const NavState lin = random_state(rng);
    const auto pre =
        make_preintegration(lin.ba, lin.bg, (100 + 50 * trial) * kMs, (600 + 100 * trial) * kMs);
    const ImuFactor factor(pre, Eigen::Vector3d(0.0, 0.0, 9.81));
    // State j near the prediction from i (rotation error up to ~1 rad, away from Log's cut at pi),
    // biases away from the linearization point.
    const NavState si = random_state(rng);
    NavState sj = pre->predict(si, Eigen::Vector3d(0.0, 0.0, 9.81));
    sj.p_w_b += 0.5 * testing::randn3(rng);
    sj.q_w_b = sj.q_w_b * exp_quat(0.4 * testing::randn3(rng));
    sj.v_w_b += 0.5 * testing::randn3(rng);
    sj.ba += 0.1 * testing::randn3(rng);
    sj.bg += 0.01 * testing::randn3(rng);
    const Blocks b = to_blocks(si, sj);
    EXPECT_TRUE(testing::gradients_match(factor, manifolds, b.pointers(), 1e-5)) << trial;
  }
}

TEST(ImuFactor, MinimalJacobiansMatchCeresLayout) {
  std::mt19937 rng(22);
  const NavState lin = random_state(rng);
  const auto pre = make_preintegration(lin.ba, lin.bg, 0, 500 * kMs);
  const ImuFactor factor(pre, Eigen::Vector3d(0.0, 0.0, 9.81));
  const Blocks b = to_blocks(random_state(rng), random_state(rng));
  ImuResidualJacobians jac;
  const Eigen::Matrix<double, 15, 1> r =
      imu_factor_residual(*pre, factor.sqrt_information(), Eigen::Vector3d(0.0, 0.0, 9.81),
                          b.pose_i, b.sb_i, b.pose_j, b.sb_j, &jac);
  Eigen::Matrix<double, 15, 7, Eigen::RowMajor> j0, j2;
  Eigen::Matrix<double, 15, 9, Eigen::RowMajor> j1, j3;
  double* jacobians[4] = {j0.data(), j1.data(), j2.data(), j3.data()};
  double res[15];
  ASSERT_TRUE(factor.Evaluate(b.pointers().data(), res, jacobians));
  const Eigen::Map<const Eigen::Matrix<double, 15, 1>> resv(res);
  EXPECT_LT((resv - r).norm(), 1e-12 * r.norm());
  EXPECT_LT((j0 * pose_plus_jacobian(b.pose_i) - jac.pose_i).norm(), 1e-9 * jac.pose_i.norm());
  EXPECT_LT((j2 * pose_plus_jacobian(b.pose_j) - jac.pose_j).norm(), 1e-9 * jac.pose_j.norm());
  EXPECT_LT((j1 - jac.speed_bias_i).norm(), 1e-12 * jac.speed_bias_i.norm());
  EXPECT_LT((j3 - jac.speed_bias_j).norm(), 1e-12 * jac.speed_bias_j.norm());
}

}  // namespace
}  // namespace vins::factors
