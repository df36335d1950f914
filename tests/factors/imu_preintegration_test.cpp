#include "factors/imu_preintegration.h"

#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "factors/rotation.h"
#include "tests/factors/test_trajectory.h"

namespace vins::factors {
namespace {

using testing::AnalyticTrajectory;

constexpr std::int64_t kMs = 1000000;

ImuNoiseOptions default_noise() { return ImuNoiseOptions{}; }

// Noise-free 1 kHz IMU from the analytic trajectory: the residual at the true states is ~0.
TEST(ImuPreintegration, NoiseFreeResidualIsZeroAtTruth) {
  const Eigen::Vector3d ba(0.05, -0.03, 0.08);
  const Eigen::Vector3d bg(0.004, -0.002, 0.003);
  const AnalyticTrajectory traj(9.81, ba, bg);
  const std::int64_t t0 = 300 * kMs;
  const std::int64_t t1 = 1300 * kMs;
  const auto samples = traj.samples(0, 2000 * kMs, kMs);
  const auto pre = ImuPreintegration::from_samples(samples, t0, t1, default_noise(), ba, bg);
  EXPECT_EQ(pre.t0_ns(), t0);
  EXPECT_EQ(pre.t1_ns(), t1);
  EXPECT_NEAR(pre.dt_s(), 1.0, 1e-12);
  EXPECT_EQ(pre.samples().size(), 1001u);
  const NavState si = traj.state(t0);
  const NavState sj = traj.state(t1);
  const auto r = pre.residual(si, sj, traj.G());
  EXPECT_LT(r.norm(), 1e-6) << r.transpose();
  // The motion is not trivial: the terms being checked are large.
  EXPECT_GT(pre.alpha().norm(), 1.0);
  EXPECT_GT(log_quat(pre.gamma()).norm(), 0.3);

  const NavState pj = pre.predict(si, traj.G());
  EXPECT_EQ(pj.t_ns, t1);
  EXPECT_LT((pj.p_w_b - sj.p_w_b).norm(), 1e-6);
  EXPECT_LT((pj.v_w_b - sj.v_w_b).norm(), 1e-6);
  EXPECT_LT(log_quat(pj.q_w_b.conjugate() * sj.q_w_b).norm(), 1e-6);
  EXPECT_TRUE(pj.ba.isApprox(ba));
  EXPECT_TRUE(pj.bg.isApprox(bg));
}

// deltas_at is repropagate without the covariance: the same numbers, the object unchanged.
TEST(ImuPreintegration, DeltasAtAreTheRepropagatedTerms) {
  const AnalyticTrajectory traj(9.81, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const auto samples = traj.samples(0, 2000 * kMs, 5 * kMs);
  const auto pre =
      ImuPreintegration::from_samples(samples, 301 * kMs + 123, 702 * kMs + 77, default_noise(),
                                      Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const Eigen::Vector3d ba(0.05, -0.03, 0.08), bg(0.012, -0.018, 0.027);
  ImuPreintegration copy = pre;
  copy.repropagate(ba, bg);
  const ImuPreintegration::Deltas d = pre.deltas_at(ba, bg);
  EXPECT_EQ(d.dt_s, copy.dt_s());
  EXPECT_EQ(d.alpha, copy.alpha());
  EXPECT_EQ(d.beta, copy.beta());
  EXPECT_EQ(d.gamma.coeffs(), copy.gamma().coeffs());
  EXPECT_EQ(d.jacobian, copy.jacobian());
  EXPECT_GT((d.alpha - pre.alpha()).norm(), 1e-3);  // the biases changed the terms
  EXPECT_EQ(pre.deltas_at(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).alpha, pre.alpha());
}

// Frame times between samples are interpolated; the residual stays small at 200 Hz.
TEST(ImuPreintegration, InterpolatesAtFrameTimes) {
  const AnalyticTrajectory traj(9.81, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const auto samples = traj.samples(0, 2000 * kMs, 5 * kMs);
  const std::int64_t t0 = 301 * kMs + 123;
  const std::int64_t t1 = 702 * kMs + 77;
  const auto pre = ImuPreintegration::from_samples(
      samples, t0, t1, default_noise(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_EQ(pre.t0_ns(), t0);
  EXPECT_EQ(pre.t1_ns(), t1);
  EXPECT_NEAR(pre.dt_s(), 1e-9 * static_cast<double>(t1 - t0), 1e-12);
  const auto r = pre.residual(traj.state(t0), traj.state(t1), traj.G());
  EXPECT_LT(r.norm(), 1e-4) << r.transpose();

  EXPECT_THROW(ImuPreintegration::from_samples(samples, 1900 * kMs, 2100 * kMs, default_noise(),
                                               Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(ImuPreintegration::from_samples(samples, 500 * kMs, 400 * kMs, default_noise(),
                                               Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()),
               std::invalid_argument);
  ImuPreintegration copy = pre;
  EXPECT_THROW(copy.add(samples.front()), std::invalid_argument);
  ImuNoiseOptions bad;
  bad.acc_n = -1.0;
  EXPECT_THROW(
      ImuPreintegration(bad, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), samples.front()),
      std::invalid_argument);
}

// append() of two consecutive intervals equals one preintegration over the union.
TEST(ImuPreintegration, AppendEqualsSinglePreintegration) {
  const Eigen::Vector3d ba(0.02, 0.01, -0.03);
  const Eigen::Vector3d bg(0.001, 0.002, -0.001);
  const AnalyticTrajectory traj(9.81, ba, bg);
  const auto samples = traj.samples(0, 2000 * kMs, 5 * kMs);
  const std::int64_t ta = 100 * kMs + 1;
  const std::int64_t tb = 433 * kMs + 500;
  const std::int64_t tc = 800 * kMs;
  auto first = ImuPreintegration::from_samples(samples, ta, tb, default_noise(), ba, bg);
  const auto second = ImuPreintegration::from_samples(samples, tb, tc, default_noise(), ba, bg);
  const auto whole = ImuPreintegration::from_samples(samples, ta, tc, default_noise(), ba, bg);
  first.append(second);
  EXPECT_EQ(first.t1_ns(), tc);
  // tb is an extra (interpolated) sample in the merged one: results agree to interpolation error.
  EXPECT_LT((first.alpha() - whole.alpha()).norm(), 1e-6);
  EXPECT_LT((first.beta() - whole.beta()).norm(), 1e-6);
  EXPECT_LT(log_quat(first.gamma().conjugate() * whole.gamma()).norm(), 1e-7);
  EXPECT_LT((first.covariance() - whole.covariance()).norm(), 1e-3 * whole.covariance().norm());
  EXPECT_THROW(first.append(second), std::invalid_argument);
}

// The first-order bias correction predicts a re-integration with changed biases.
TEST(ImuPreintegration, BiasJacobianPredictsReintegration) {
  const AnalyticTrajectory traj(9.81, Eigen::Vector3d(0.1, -0.05, 0.02),
                                Eigen::Vector3d(0.01, 0.005, -0.008));
  const auto samples = traj.samples(0, 2000 * kMs, 5 * kMs);
  const std::int64_t t0 = 200 * kMs;
  const std::int64_t t1 = 800 * kMs;
  const Eigen::Vector3d ba0(0.1, -0.05, 0.02);
  const Eigen::Vector3d bg0(0.01, 0.005, -0.008);
  const auto pre = ImuPreintegration::from_samples(samples, t0, t1, default_noise(), ba0, bg0);
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Vector3d dba = 0.05 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Eigen::Vector3d dbg = 0.005 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    ImuPreintegration re = pre;
    re.repropagate(ba0 + dba, bg0 + dbg);
    const Eigen::Vector3d alpha_c = pre.corrected_alpha(ba0 + dba, bg0 + dbg);
    const Eigen::Vector3d beta_c = pre.corrected_beta(ba0 + dba, bg0 + dbg);
    const Eigen::Quaterniond gamma_c = pre.corrected_gamma(bg0 + dbg);
    const double change_alpha = (re.alpha() - pre.alpha()).norm();
    const double change_beta = (re.beta() - pre.beta()).norm();
    const double change_gamma = log_quat(pre.gamma().conjugate() * re.gamma()).norm();
    EXPECT_GT(change_alpha, 1e-3);
    EXPECT_GT(change_gamma, 1e-3);
    // Correction error is second order: far below the change itself.
    EXPECT_LT((alpha_c - re.alpha()).norm(), 0.02 * change_alpha);
    EXPECT_LT((beta_c - re.beta()).norm(), 0.02 * change_beta);
    EXPECT_LT(log_quat(gamma_c.conjugate() * re.gamma()).norm(), 0.02 * change_gamma);
  }
}

// repropagate() with the linearization biases reproduces the same result.
TEST(ImuPreintegration, RepropagateWithSameBiasesChangesNothing) {
  const Eigen::Vector3d ba(0.03, 0.02, 0.01);
  const Eigen::Vector3d bg(0.002, -0.001, 0.004);
  const AnalyticTrajectory traj(9.81, ba, bg);
  const auto samples = traj.samples(0, 1000 * kMs, 5 * kMs);
  const auto pre =
      ImuPreintegration::from_samples(samples, 10 * kMs + 7, 900 * kMs, default_noise(), ba, bg);
  ImuPreintegration re = pre;
  re.repropagate(ba, bg);
  EXPECT_EQ(re.t0_ns(), pre.t0_ns());
  EXPECT_EQ(re.t1_ns(), pre.t1_ns());
  EXPECT_DOUBLE_EQ(re.dt_s(), pre.dt_s());
  EXPECT_LT((re.alpha() - pre.alpha()).norm(), 1e-15);
  EXPECT_LT((re.beta() - pre.beta()).norm(), 1e-15);
  EXPECT_LT((re.gamma().coeffs() - pre.gamma().coeffs()).norm(), 1e-15);
  EXPECT_LT((re.jacobian() - pre.jacobian()).norm(), 1e-15 * pre.jacobian().norm());
  EXPECT_LT((re.covariance() - pre.covariance()).norm(), 1e-15 * pre.covariance().norm());
}

// The propagated covariance matches a Monte Carlo estimate with per-sample white noise
// (sigma = density / sqrt(dt)) and per-sample bias random walk (sigma = density * sqrt(dt)).
TEST(ImuPreintegration, CovarianceMatchesMonteCarlo) {
  const AnalyticTrajectory traj(9.81, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const std::int64_t period = 5 * kMs;
  const auto clean = traj.samples(500 * kMs, 800 * kMs, period);
  ImuNoiseOptions noise;
  noise.acc_n = 0.02;
  noise.gyr_n = 0.002;
  noise.acc_w = 0.02;
  noise.gyr_w = 0.002;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const auto truth = ImuPreintegration::from_samples(clean, clean.front().t_ns, clean.back().t_ns,
                                                     noise, zero, zero);
  const double dt = 1e-9 * static_cast<double>(period);
  std::mt19937 rng(12345);
  std::normal_distribution<double> n(0.0, 1.0);
  auto randn3 = [&]() { return Eigen::Vector3d(n(rng), n(rng), n(rng)); };
  const int runs = 2000;
  Eigen::Matrix<double, 15, 15> sum = Eigen::Matrix<double, 15, 15>::Zero();
  const Eigen::Matrix<double, 15, 15> L = truth.covariance().llt().matrixL();
  for (int run = 0; run < runs; ++run) {
    Eigen::Vector3d ba = zero;
    Eigen::Vector3d bg = zero;
    std::vector<ImuSample> noisy = clean;
    for (std::size_t k = 0; k < noisy.size(); ++k) {
      if (k > 0) {
        ba += noise.acc_w * std::sqrt(dt) * randn3();
        bg += noise.gyr_w * std::sqrt(dt) * randn3();
      }
      noisy[k].acc += ba + noise.acc_n / std::sqrt(dt) * randn3();
      noisy[k].gyr += bg + noise.gyr_n / std::sqrt(dt) * randn3();
    }
    ImuPreintegration est(noise, zero, zero, noisy.front());
    for (std::size_t k = 1; k < noisy.size(); ++k) {
      est.add(noisy[k]);
    }
    Eigen::Matrix<double, 15, 1> e;
    e.segment<3>(0) = truth.alpha() - est.alpha();
    e.segment<3>(3) = log_quat(est.gamma().conjugate() * truth.gamma());
    e.segment<3>(6) = truth.beta() - est.beta();
    e.segment<3>(9) = ba;
    e.segment<3>(12) = bg;
    const Eigen::Matrix<double, 15, 1> w = L.triangularView<Eigen::Lower>().solve(e);
    sum += w * w.transpose();
  }
  const Eigen::Matrix<double, 15, 15> whitened = sum / runs;
  for (int r = 0; r < 15; ++r) {
    EXPECT_NEAR(whitened(r, r), 1.0, 0.1) << "row " << r;
    for (int c = 0; c < r; ++c) {
      EXPECT_NEAR(whitened(r, c), 0.0, 0.1) << "entry " << r << "," << c;
    }
  }
  // The unwhitened diagonal agrees too (position, rotation, velocity).
  const Eigen::Matrix<double, 15, 15> P = truth.covariance();
  const Eigen::Matrix<double, 15, 15> mc = L * whitened * L.transpose();
  for (int r = 0; r < 15; ++r) {
    EXPECT_NEAR(mc(r, r) / P(r, r), 1.0, 0.1) << "row " << r;
  }
}

}  // namespace
}  // namespace vins::factors
