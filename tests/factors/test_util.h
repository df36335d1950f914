// Shared helpers for the factor tests: random states and a GradientChecker wrapper.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <gtest/gtest.h>

#include "factors/nav_state.h"
#include "factors/rotation.h"

namespace vins::factors::testing {

/// Standard-normal 3-vector.
inline Eigen::Vector3d randn3(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng));
}

/// Uniformly random rotation (angle up to ~pi).
inline Eigen::Quaterniond random_rotation(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 3.0);
  return exp_quat(randn3(rng).normalized() * u(rng));
}

/// Random state far from identity.
inline NavState random_state(std::mt19937& rng) {
  NavState s;
  s.p_w_b = 10.0 * randn3(rng);
  s.q_w_b = random_rotation(rng);
  s.v_w_b = 3.0 * randn3(rng);
  s.ba = 0.3 * randn3(rng);
  s.bg = 0.05 * randn3(rng);
  return s;
}

/// Runs Ceres' GradientChecker (Ridders differences along the manifolds) and compares its
/// tangent-space Jacobians entry by entry: |user - numeric| <= relative * |numeric| + floor, with
/// floor = 1e-9 * (largest entry of the block). The floor only absorbs round-off in entries that
/// are structurally zero (the checker's own purely relative test flags 1e-14 vs -1e-14).
inline ::testing::AssertionResult gradients_match(
    const ceres::CostFunction& cost, const std::vector<const ceres::Manifold*>& manifolds,
    const std::vector<const double*>& parameters, double relative) {
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = 1e-4;  // the default 1e-2 * |x| is metres here
  ceres::GradientChecker checker(&cost, &manifolds, options);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(parameters.data(), relative, &results);
  if (results.local_jacobians.size() != parameters.size() ||
      results.local_numeric_jacobians.size() != parameters.size()) {
    return ::testing::AssertionFailure() << "evaluation failed: " << results.error_log;
  }
  std::string bad;
  int num_bad = 0;
  double worst = 0.0;
  for (std::size_t k = 0; k < parameters.size(); ++k) {
    const ceres::Matrix& user = results.local_jacobians[k];
    const ceres::Matrix& numeric = results.local_numeric_jacobians[k];
    const double floor = 1e-9 * std::max(user.cwiseAbs().maxCoeff(), numeric.cwiseAbs().maxCoeff());
    for (int r = 0; r < user.rows(); ++r) {
      for (int c = 0; c < user.cols(); ++c) {
        const double err = std::abs(user(r, c) - numeric(r, c));
        const double allowed = relative * std::abs(numeric(r, c)) + floor;
        worst = std::max(worst, err / (std::abs(numeric(r, c)) + floor + 1e-300));
        if (!(err <= allowed)) {
          ++num_bad;
          if (num_bad <= 20) {
            bad += "block " + std::to_string(k) + " (" + std::to_string(r) + "," +
                   std::to_string(c) + "): user " + std::to_string(user(r, c)) + " numeric " +
                   std::to_string(numeric(r, c)) + "\n";
          }
        }
      }
    }
  }
  if (num_bad > 0) {
    return ::testing::AssertionFailure()
           << num_bad << " bad entries, worst relative error " << worst << "\n"
           << bad;
  }
  return ::testing::AssertionSuccess() << "worst relative error " << worst;
}

}  // namespace vins::factors::testing
