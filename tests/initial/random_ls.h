// Random dense least-squares problems for the constrained-solver tests.
#pragma once

#include <random>

#include <Eigen/Core>

namespace vins::initial::testing {

/// min |A x - b|^2 with standard-normal A (rows x cols) and b of standard deviation b_sigma.
struct RandomLs {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
};

inline RandomLs random_ls(std::mt19937& rng, int rows, int cols, double b_sigma) {
  std::normal_distribution<double> g(0.0, 1.0);
  RandomLs p{Eigen::MatrixXd(rows, cols), Eigen::VectorXd(rows)};
  for (int i = 0; i < p.A.size(); ++i) p.A(i) = g(rng);
  for (int i = 0; i < p.b.size(); ++i) p.b(i) = b_sigma * g(rng);
  return p;
}

}  // namespace vins::initial::testing
