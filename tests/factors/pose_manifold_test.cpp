#include "factors/pose_manifold.h"

#include <random>

#include <ceres/manifold.h>
#include <ceres/manifold_test_utils.h>
#include <gtest/gtest.h>

#include "factors/rotation.h"

namespace vins::factors {
namespace {

Eigen::Matrix<double, 7, 1> random_pose(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix<double, 7, 1> x;
  const Eigen::Vector3d phi = Eigen::Vector3d(n(rng), n(rng), n(rng));
  pose_to_array(5.0 * Eigen::Vector3d(n(rng), n(rng), n(rng)),
                exp_quat(phi.normalized() * std::fmod(phi.norm(), 3.1)), x.data());
  return x;
}

TEST(PoseManifold, InvariantsHoldOnRandomPoses) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  const PoseManifold manifold;
  using namespace ceres;  // NOLINT: the Ceres macro names its matchers unqualified
  for (int k = 0; k < 20; ++k) {
    const ceres::Vector x = random_pose(rng);
    const ceres::Vector y = random_pose(rng);
    ceres::Vector delta(6);
    for (int i = 0; i < 6; ++i) {
      delta[i] = 0.5 * n(rng);
    }
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, 1e-9);
  }
}

TEST(PoseManifold, MinusOfPlusAndLiftedJacobian) {
  std::mt19937 rng(12);
  const PoseManifold manifold;
  const Eigen::Matrix<double, 7, 1> x = random_pose(rng);
  const Eigen::Matrix<double, 6, 7, Eigen::RowMajor> M = pose_minus_jacobian(x.data());
  const Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P = pose_plus_jacobian(x.data());
  EXPECT_LT((M * P - Eigen::Matrix<double, 6, 6>::Identity()).norm(), 1e-14);
  Eigen::Matrix<double, 2, 6> j_min;
  j_min << 1, 2, 3, 4, 5, 6, -1, 0.5, 0.25, 7, -8, 9;
  Eigen::Matrix<double, 2, 7, Eigen::RowMajor> j_amb;
  lift_jacobian(j_min, x.data(), j_amb.data());
  EXPECT_LT((j_amb * P - j_min).norm(), 1e-13);
  EXPECT_EQ(manifold.AmbientSize(), 7);
  EXPECT_EQ(manifold.TangentSize(), 6);
}

// Pin: Plus perturbs the rotation on the RIGHT (q * Exp(dtheta)), unlike Ceres' own manifolds.
TEST(PoseManifold, PlusIsRightPerturbation) {
  const PoseManifold manifold;
  const Eigen::Quaterniond q = exp_quat(Eigen::Vector3d(0.4, -1.1, 0.7));
  double x[7];
  pose_to_array(Eigen::Vector3d(1.0, 2.0, 3.0), q, x);
  const double delta[6] = {0.1, -0.2, 0.3, 0.05, 0.2, -0.1};
  const Eigen::Vector3d dtheta(delta[3], delta[4], delta[5]);
  double out[7];
  ASSERT_TRUE(manifold.Plus(x, delta, out));
  const Eigen::Quaterniond right = q * exp_quat(dtheta);
  const Eigen::Quaterniond left = exp_quat(dtheta) * q;
  EXPECT_LT((pose_rotation(out).coeffs() - right.coeffs()).norm(), 1e-14);
  EXPECT_GT((pose_rotation(out).coeffs() - left.coeffs()).norm(), 1e-2);
  EXPECT_LT((pose_position(out) - Eigen::Vector3d(1.1, 1.8, 3.3)).norm(), 1e-14);

  // Ceres' EigenQuaternionManifold is the left one (and its delta is the half angle).
  const ceres::EigenQuaternionManifold ceres_q;
  double q_out[4];
  ASSERT_TRUE(ceres_q.Plus(x + 3, delta + 3, q_out));
  const Eigen::Quaterniond ceres_left = exp_quat(2.0 * dtheta) * q;
  EXPECT_LT((Eigen::Map<const Eigen::Vector4d>(q_out) - ceres_left.coeffs()).norm(), 1e-14);
}

}  // namespace
}  // namespace vins::factors
