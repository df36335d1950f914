// ImuForward: the newest estimate carried to each arriving IMU sample, against an exact motion
// and against the one IMU integrator, across new estimates and resets.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

#include "estimator/imu_forward.h"
#include "factors/imu_preintegration.h"

namespace vins::estimator {
namespace {

constexpr double kG = 9.81;
constexpr std::int64_t kDtNs = 5000000;  // 200 Hz

/// A body turning at constant rates while accelerating at a constant world acceleration, with
/// IMU biases: the exact state and its exact IMU samples.
struct Motion {
  Eigen::Vector3d omega{0.3, -0.2, 0.5};  // body rate [rad/s]
  Eigen::Vector3d acc_w{0.4, -0.3, 0.2};  // world acceleration [m/s^2]
  Eigen::Vector3d v0{1.0, 0.5, -0.1};
  Eigen::Vector3d ba{0.05, -0.02, 0.03};
  Eigen::Vector3d bg{0.004, 0.002, -0.003};

  factors::NavState state(std::int64_t t_ns) const {
    const double t = 1e-9 * static_cast<double>(t_ns);
    factors::NavState s;
    s.t_ns = t_ns;
    s.q_w_b = Eigen::Quaterniond(Eigen::AngleAxisd(omega.norm() * t, omega.normalized()));
    s.p_w_b = v0 * t + 0.5 * acc_w * t * t;
    s.v_w_b = v0 + acc_w * t;
    s.ba = ba;
    s.bg = bg;
    return s;
  }
  factors::ImuSample sample(std::int64_t t_ns) const {
    const factors::NavState s = state(t_ns);
    factors::ImuSample m;
    m.t_ns = t_ns;
    m.gyr = omega + bg;
    m.acc = s.q_w_b.conjugate() * (acc_w + Eigen::Vector3d(0, 0, kG)) + ba;
    return m;
  }
};

factors::ImuNoiseOptions noise() { return factors::ImuNoiseOptions{}; }

TEST(ImuForward, CarriesTheEstimateToEachSampleAlongTheTrueMotion) {
  const Motion motion;
  ImuForward forward(noise(), kG);
  for (int k = 0; k < 10; ++k) EXPECT_FALSE(forward.add(motion.sample(k * kDtNs)));
  // An estimate between two samples (t = 47.5 ms), then one second of samples.
  const std::int64_t t0 = 9 * kDtNs + kDtNs / 2;
  forward.set_estimate(motion.state(t0));
  double worst_p = 0.0, worst_q = 0.0;
  for (int k = 10; k <= 209; ++k) {
    const std::int64_t t = k * kDtNs;
    const auto state = forward.add(motion.sample(t));
    ASSERT_TRUE(state);
    ASSERT_EQ(state->t_ns, t);
    const factors::NavState truth = motion.state(t);
    worst_p = std::max(worst_p, (state->p_w_b - truth.p_w_b).norm());
    worst_q = std::max(worst_q, state->q_w_b.angularDistance(truth.q_w_b));
    EXPECT_EQ(state->ba, motion.ba);
    EXPECT_EQ(state->bg, motion.bg);
  }
  // Constant rates leave the midpoint rule only rounding and the acceleration's second-order
  // term within a step (measured: 8e-9 m, 4e-16 rad after 1 s).
  std::printf("1 s at 200 Hz: position %.3g m, rotation %.3g rad off\n", worst_p, worst_q);
  EXPECT_LT(worst_p, 1e-7);
  EXPECT_LT(worst_q, 1e-12);
}

TEST(ImuForward, ANewEstimateTakesOverWithTheSamplesAlreadyReceived) {
  const Motion motion;
  std::vector<factors::ImuSample> samples;
  for (int k = 0; k <= 40; ++k) samples.push_back(motion.sample(k * kDtNs));
  // An estimate 30 cm off at 50 ms, then the estimate at 102.5 ms arrives after the samples up to
  // 120 ms: the next sample is carried from it, through the three it had already received.
  factors::NavState off = motion.state(10 * kDtNs);
  off.p_w_b.x() += 0.3;
  const factors::NavState later = motion.state(20 * kDtNs + kDtNs / 2);
  ImuForward forward(noise(), kG);
  for (int k = 0; k <= 10; ++k) forward.add(samples[k]);
  forward.set_estimate(off);
  for (int k = 11; k <= 24; ++k) {
    const auto state = forward.add(samples[k]);
    ASSERT_TRUE(state);
    EXPECT_GT(state->p_w_b.x() - motion.state(samples[k].t_ns).p_w_b.x(), 0.29);
  }
  forward.set_estimate(later);
  const auto next = forward.add(samples[25]);
  ASSERT_TRUE(next);
  const factors::NavState expected =
      factors::ImuPreintegration::from_samples(samples, later.t_ns, samples[25].t_ns, noise(),
                                               later.ba, later.bg)
          .predict(later, Eigen::Vector3d(0, 0, kG));
  EXPECT_LT((next->p_w_b - expected.p_w_b).norm(), 1e-12);
  EXPECT_LT((next->v_w_b - expected.v_w_b).norm(), 1e-12);
  EXPECT_LT(next->q_w_b.angularDistance(expected.q_w_b), 1e-12);
  EXPECT_LT((next->p_w_b - motion.state(samples[25].t_ns).p_w_b).norm(), 1e-5);

  // An estimate exactly at a sample's time is returned as it is for that sample.
  ImuForward exact(noise(), kG);
  exact.add(samples[0]);
  exact.set_estimate(motion.state(samples[1].t_ns));
  const auto at = exact.add(samples[1]);
  ASSERT_TRUE(at);
  EXPECT_EQ(at->p_w_b, motion.state(samples[1].t_ns).p_w_b);
}

TEST(ImuForward, StateAtAnyTimeBetweenTheEstimateAndTheNewestSample) {
  const Motion motion;
  ImuForward forward(noise(), kG);
  forward.add(motion.sample(0));
  forward.set_estimate(motion.state(kDtNs / 2));
  EXPECT_FALSE(forward.state_at(kDtNs));  // no sample after the estimate yet
  std::optional<factors::NavState> at_sample;
  for (int k = 1; k <= 100; ++k) at_sample = forward.add(motion.sample(k * kDtNs));
  const auto same = forward.state_at(100 * kDtNs);
  ASSERT_TRUE(same && at_sample);
  EXPECT_LT((same->p_w_b - at_sample->p_w_b).norm(), 1e-12);
  // Between samples: the truth to the midpoint rule's accuracy.
  const std::int64_t t = 57 * kDtNs + 1234567;
  const auto between = forward.state_at(t);
  ASSERT_TRUE(between);
  EXPECT_EQ(between->t_ns, t);
  EXPECT_LT((between->p_w_b - motion.state(t).p_w_b).norm(), 1e-7);
  EXPECT_FALSE(forward.state_at(kDtNs / 4));    // before the estimate
  EXPECT_FALSE(forward.state_at(101 * kDtNs));  // after the newest sample
}

TEST(ImuForward, NothingAfterAResetUntilTheNextEstimate) {
  const Motion motion;
  ImuForward forward(noise(), kG);
  forward.add(motion.sample(0));
  forward.set_estimate(motion.state(0));
  EXPECT_TRUE(forward.add(motion.sample(kDtNs)));
  forward.clear_estimate();
  EXPECT_FALSE(forward.add(motion.sample(2 * kDtNs)));
  // A later estimate than every sample so far: carried from the first sample after it.
  forward.set_estimate(motion.state(3 * kDtNs + 1000));
  EXPECT_FALSE(forward.add(motion.sample(3 * kDtNs)));
  const auto state = forward.add(motion.sample(4 * kDtNs));
  ASSERT_TRUE(state);
  EXPECT_LT((state->p_w_b - motion.state(4 * kDtNs).p_w_b).norm(), 1e-6);
  EXPECT_THROW(forward.add(motion.sample(4 * kDtNs)), std::invalid_argument);
}

}  // namespace
}  // namespace vins::estimator
