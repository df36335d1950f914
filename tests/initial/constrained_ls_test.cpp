#include "initial/constrained_ls.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/QR>

#include "random_ls.h"

namespace vins::initial {
namespace {

double cost(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& x) {
  return (A * x - b).squaredNorm();
}

TEST(ConstrainedLs, NormHoldsAndBeatsPerturbations) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 3 + trial % 5;
    const auto [A, b] = testing::random_ls(rng, 3 * n, n, 5.0);
    const double gn = 9.81;
    const auto res = solve_norm_constrained(A.transpose() * A, A.transpose() * b, gn);
    ASSERT_TRUE(res.ok);
    EXPECT_NEAR(res.x.tail<3>().norm(), gn, 1e-9);
    const double c0 = cost(A, b, res.x);
    // Any other feasible point (G on the sphere, y optimal for it) costs at least as much.
    for (int k = 0; k < 200; ++k) {
      Eigen::VectorXd x = res.x;
      Eigen::Vector3d G = x.tail<3>() + 2.0 * Eigen::Vector3d(g(rng), g(rng), g(rng));
      G *= gn / G.norm();
      x.tail<3>() = G;
      if (n > 3) {
        const int m = n - 3;
        const Eigen::MatrixXd Ay = A.leftCols(m);
        x.head(m) = Ay.colPivHouseholderQr().solve(b - A.rightCols(3) * G);
      }
      EXPECT_GE(cost(A, b, x), c0 - 1e-8 * (1.0 + c0));
    }
  }
}

TEST(ConstrainedLs, ExactWhenUnconstrainedSolutionIsFeasible) {
  std::mt19937 rng(12);
  const Eigen::MatrixXd A = testing::random_ls(rng, 30, 6, 0.0).A;
  Eigen::VectorXd x_true(6);
  x_true << 0.3, -0.2, 0.1, 1.0, 2.0, 9.81 * std::sqrt(1.0 - 5.0 / (9.81 * 9.81));
  const Eigen::VectorXd b = A * x_true;
  const auto res = solve_norm_constrained(A.transpose() * A, A.transpose() * b, 9.81);
  ASSERT_TRUE(res.ok);
  EXPECT_LT((res.x - x_true).norm(), 1e-9);
  EXPECT_LT((res.x_unconstrained - x_true).norm(), 1e-9);
}

TEST(ConstrainedLs, HardCaseAndSingular) {
  // S = diag(1, 2, 3), s = 0: any G along the smallest eigenvector, norm g.
  Eigen::MatrixXd N = Eigen::Vector3d(1.0, 2.0, 3.0).asDiagonal();
  const auto res = solve_norm_constrained(N, Eigen::Vector3d::Zero(), 2.0);
  ASSERT_TRUE(res.ok);
  EXPECT_NEAR(std::abs(res.x(0)), 2.0, 1e-12);
  EXPECT_NEAR(res.x.tail<2>().norm(), 0.0, 1e-12);
  // Singular block of the eliminated unknowns.
  Eigen::MatrixXd Ns = Eigen::MatrixXd::Zero(5, 5);
  Ns(3, 3) = Ns(4, 4) = 1.0;
  EXPECT_FALSE(solve_norm_constrained(Ns, Eigen::VectorXd::Zero(5), 1.0).ok);
}

}  // namespace
}  // namespace vins::initial
