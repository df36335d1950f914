#include "factors/projection_factor.h"

#include <random>

#include <gtest/gtest.h>

#include "factors/pose_manifold.h"
#include "tests/factors/test_util.h"

namespace vins::factors {
namespace {

using testing::randn3;
using testing::random_rotation;

// One feature seen by two body poses with a common extrinsic, built from truth.
struct Scene {
  double pose_i[7], pose_j[7], extrinsic[7];
  double inverse_depth;
  Eigen::Vector2d xy_i, xy_j;
};

Scene make_scene(std::mt19937& rng) {
  Scene s;
  const Eigen::Quaterniond q_i = random_rotation(rng);
  const Eigen::Vector3d p_i = 10.0 * randn3(rng);
  const Eigen::Quaterniond q_bc = random_rotation(rng);
  const Eigen::Vector3d t_bc = 0.1 * randn3(rng);
  pose_to_array(p_i, q_i, s.pose_i);
  pose_to_array(t_bc, q_bc, s.extrinsic);
  // Camera j: camera i moved a little, looking roughly the same way.
  const Eigen::Quaterniond q_wc_i = q_i * q_bc;
  const Eigen::Vector3d p_wc_i = q_i * t_bc + p_i;
  const Eigen::Quaterniond q_wc_j = q_wc_i * exp_quat(0.2 * randn3(rng));
  const Eigen::Vector3d p_wc_j = p_wc_i + 0.5 * randn3(rng);
  const Eigen::Quaterniond q_j = q_wc_j * q_bc.conjugate();
  const Eigen::Vector3d p_j = p_wc_j - q_j * t_bc;
  pose_to_array(p_j, q_j, s.pose_j);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  std::uniform_real_distribution<double> depth(3.0, 8.0);
  const Eigen::Vector3d P_ci = depth(rng) * Eigen::Vector3d(u(rng), u(rng), 1.0);
  s.inverse_depth = 1.0 / P_ci.z();
  s.xy_i = P_ci.head<2>() / P_ci.z();
  const Eigen::Vector3d P_w = q_wc_i * P_ci + p_wc_i;
  const Eigen::Vector3d P_cj = q_wc_j.conjugate() * (P_w - p_wc_j);
  EXPECT_GT(P_cj.z(), 0.5);
  s.xy_j = P_cj.head<2>() / P_cj.z();
  return s;
}

const Eigen::Matrix2d kSqrtInfo = (460.0 / 1.5) * Eigen::Matrix2d::Identity();

TEST(ProjectionFactor, ResidualIsZeroAtTruth) {
  std::mt19937 rng(31);
  for (int k = 0; k < 5; ++k) {
    const Scene s = make_scene(rng);
    const ProjectionFactor f(s.xy_i, s.xy_j, kSqrtInfo);
    const double* params[4] = {s.pose_i, s.pose_j, s.extrinsic, &s.inverse_depth};
    double r[2];
    ASSERT_TRUE(f.Evaluate(params, r, nullptr));
    EXPECT_LT(std::hypot(r[0], r[1]), 1e-9);
    // One pixel off in image j is (sqrt_info / focal) = 1/1.5 sigma.
    const ProjectionFactor off(s.xy_i, s.xy_j + Eigen::Vector2d(1.0 / 460.0, 0.0), kSqrtInfo);
    ASSERT_TRUE(off.Evaluate(params, r, nullptr));
    EXPECT_NEAR(r[0], -1.0 / 1.5, 1e-9);
  }
}

TEST(ProjectionFactor, GradientCheckerAtRandomStates) {
  std::mt19937 rng(32);
  const PoseManifold pose;
  const std::vector<const ceres::Manifold*> manifolds = {&pose, &pose, &pose, nullptr};
  for (int k = 0; k < 8; ++k) {
    Scene s = make_scene(rng);
    const ProjectionFactor f(s.xy_i, s.xy_j + 0.01 * randn3(rng).head<2>(), kSqrtInfo);
    // Evaluate away from truth.
    const double d_pose[6] = {0.05, -0.03, 0.02, 0.02, -0.01, 0.03};
    double pose_j[7];
    pose.Plus(s.pose_j, d_pose, pose_j);
    s.inverse_depth *= 1.2;
    EXPECT_TRUE(testing::gradients_match(f, manifolds,
                                         {s.pose_i, pose_j, s.extrinsic, &s.inverse_depth}, 1e-6))
        << k;
  }
}

TEST(ProjectionTdFactor, GradientCheckerAndTimeShift) {
  std::mt19937 rng(33);
  const PoseManifold pose;
  const std::vector<const ceres::Manifold*> manifolds = {&pose, &pose, &pose, nullptr, nullptr};
  for (int k = 0; k < 8; ++k) {
    const Scene s = make_scene(rng);
    const Eigen::Vector2d vel_i = 0.5 * randn3(rng).head<2>();
    const Eigen::Vector2d vel_j = 0.5 * randn3(rng).head<2>();
    const double td_i = 0.002;
    const double td_j = -0.001;
    // At td = td_i = td_j the factor equals the plain one.
    {
      const ProjectionTdFactor f(s.xy_i, s.xy_j, vel_i, vel_j, 0.003, 0.003, kSqrtInfo);
      const double td = 0.003;
      const double* params[5] = {s.pose_i, s.pose_j, s.extrinsic, &s.inverse_depth, &td};
      double r[2];
      ASSERT_TRUE(f.Evaluate(params, r, nullptr));
      EXPECT_LT(std::hypot(r[0], r[1]), 1e-9);
    }
    // The observation moves along its velocity: observing xy + vel * dt at td_obs = td - dt is
    // consistent with the truth.
    {
      const double dt = 0.004;
      const ProjectionTdFactor f(s.xy_i + vel_i * dt, s.xy_j + vel_j * dt, vel_i, vel_j, 0.01 - dt,
                                 0.01 - dt, kSqrtInfo);
      const double td = 0.01;
      const double* params[5] = {s.pose_i, s.pose_j, s.extrinsic, &s.inverse_depth, &td};
      double r[2];
      ASSERT_TRUE(f.Evaluate(params, r, nullptr));
      EXPECT_LT(std::hypot(r[0], r[1]), 1e-9);
    }
    const ProjectionTdFactor f(s.xy_i, s.xy_j + 0.01 * randn3(rng).head<2>(), vel_i, vel_j, td_i,
                               td_j, kSqrtInfo);
    double inverse_depth = 0.8 * s.inverse_depth;
    const double td = 0.015;
    EXPECT_TRUE(testing::gradients_match(
        f, manifolds, {s.pose_i, s.pose_j, s.extrinsic, &inverse_depth, &td}, 1e-6))
        << k;
  }
}

}  // namespace
}  // namespace vins::factors
