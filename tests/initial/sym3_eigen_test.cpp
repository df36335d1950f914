#include "initial/sym3_eigen.h"

#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

namespace vins::initial {
namespace {

double closed_form(const Eigen::Matrix3d& A) {
  return smallest_eigenvalue_sym3(A(0, 0), A(0, 1), A(0, 2), A(1, 1), A(1, 2), A(2, 2));
}

Eigen::Matrix3d with_eigenvalues(const Eigen::Vector3d& ev, std::mt19937* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Quaterniond q = Eigen::Quaterniond(g(*rng), g(*rng), g(*rng), g(*rng)).normalized();
  const Eigen::Matrix3d Q = q.toRotationMatrix();
  return Q * ev.asDiagonal() * Q.transpose();
}

TEST(Sym3Eigen, MatchesEigenOnRandomMatrices) {
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    Eigen::Matrix3d B;
    for (int i = 0; i < 9; ++i) B(i) = g(rng);
    const Eigen::Matrix3d A = B + B.transpose();
    const double ref = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A).eigenvalues()(0);
    EXPECT_NEAR(closed_form(A), ref, 1e-10 * (1.0 + A.norm())) << A;
  }
}

TEST(Sym3Eigen, NearDegenerateCases) {
  std::mt19937 rng(2);
  const std::vector<Eigen::Vector3d> spectra = {
      {1.0, 1.0, 1.0},           // all equal (multiple of identity after rotation)
      {2.0, 2.0, 2.0 + 1e-12},   // all nearly equal
      {0.5, 0.5 + 1e-9, 3.0},    // repeated smallest pair
      {0.5, 0.5, 3.0},           // exactly repeated smallest pair
      {0.1, 4.0, 4.0 + 1e-9},    // repeated largest pair
      {0.1, 4.0, 4.0},           // exactly repeated largest pair
      {0.0, 1.0, 2.0},           // rank deficient, smallest 0
      {1e-12, 1.0, 1.0 + 1e-8},  // tiny smallest, near-repeated largest
      {-3.0, 1e-6, 5.0},         // indefinite
  };
  for (const auto& ev : spectra) {
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::Matrix3d A = with_eigenvalues(ev, &rng);
      const double ref = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A).eigenvalues()(0);
      EXPECT_NEAR(closed_form(A), ref, 1e-9 * (1.0 + ev.cwiseAbs().maxCoeff()))
          << "spectrum " << ev.transpose();
    }
  }
  // Exactly diagonal and exactly zero.
  EXPECT_NEAR(closed_form(Eigen::Vector3d(3.0, -1.0, 2.0).asDiagonal()), -1.0, 1e-14);
  EXPECT_EQ(closed_form(Eigen::Matrix3d::Zero()), 0.0);
}

TEST(Sym3Eigen, JetDerivativeMatchesEigenvectorFormula) {
  // d lambda = v' dA v for a simple eigenvalue, also next to a repeated largest pair.
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  using Jet = ceres::Jet<double, 6>;
  const std::vector<Eigen::Vector3d> spectra = {
      {0.2, 1.0, 2.5}, {0.0, 1.5, 1.5 + 1e-7}, {1e-8, 0.3, 0.9}, {-1.0, 2.0, 2.0}};
  for (const auto& ev : spectra) {
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Matrix3d A = with_eigenvalues(ev, &rng);
      Jet a[6] = {Jet(A(0, 0), 0), Jet(A(0, 1), 1), Jet(A(0, 2), 2),
                  Jet(A(1, 1), 3), Jet(A(1, 2), 4), Jet(A(2, 2), 5)};
      const Jet lam = smallest_eigenvalue_sym3(a[0], a[1], a[2], a[3], a[4], a[5]);
      const Eigen::Vector3d v =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A).eigenvectors().col(0);
      const double expected[6] = {v(0) * v(0), 2 * v(0) * v(1), 2 * v(0) * v(2),
                                  v(1) * v(1), 2 * v(1) * v(2), v(2) * v(2)};
      for (int i = 0; i < 6; ++i) {
        EXPECT_NEAR(lam.v(i), expected[i], 1e-6) << "entry " << i << " spectrum " << ev.transpose();
      }
    }
  }
}

}  // namespace
}  // namespace vins::initial
