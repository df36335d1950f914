// Simulator IMU model: sampled white noise and bias random walk match the configured densities;
// noise-free output is exactly the ideal IMU plus the constant biases; seeds.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "datasets/sim_trajectory.h"
#include "datasets/simulator.h"

namespace vins::datasets {
namespace {

struct Stats {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma = Eigen::Vector3d::Zero();
};

Stats stats_of(const std::vector<Eigen::Vector3d>& x) {
  Stats s;
  for (const auto& v : x) s.mean += v;
  s.mean /= static_cast<double>(x.size());
  for (const auto& v : x) s.sigma += (v - s.mean).cwiseAbs2();
  s.sigma = (s.sigma / static_cast<double>(x.size() - 1)).cwiseSqrt();
  return s;
}

class SimImuNoise : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.trajectory = "figure8";
    options_.seed = 5;
    traj_ = make_builtin_trajectory(options_.trajectory, options_);
    data_ = simulate_imu(*traj_, kBuiltinStartNs, kBuiltinStartNs + 60'000'000'000LL, options_);
  }
  SimOptions options_;
  std::unique_ptr<SimTrajectory> traj_;
  SimImuData data_;
};

TEST_F(SimImuNoise, WhiteNoiseMatchesTheDensities) {
  ASSERT_EQ(data_.measurements.size(), 12001u);
  const double dt = 0.005;
  std::vector<Eigen::Vector3d> ng, na;
  for (std::size_t k = 0; k < data_.measurements.size(); ++k) {
    const BodyKinematics kin = traj_->at(k * dt);
    ng.push_back(data_.measurements[k].gyr - kin.omega_b - data_.truth[k].bg);
    na.push_back(data_.measurements[k].acc - specific_force(kin, options_.imu_noise.g_norm) -
                 data_.truth[k].ba);
  }
  const Stats sg = stats_of(ng);
  const Stats sa = stats_of(na);
  const double expect_g = options_.imu_noise.gyr_n / std::sqrt(dt);
  const double expect_a = options_.imu_noise.acc_n / std::sqrt(dt);
  const double n = static_cast<double>(ng.size());
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(sg.sigma[i] / expect_g, 1.0, 0.05) << "gyro axis " << i;
    EXPECT_NEAR(sa.sigma[i] / expect_a, 1.0, 0.05) << "accel axis " << i;
    EXPECT_LT(std::abs(sg.mean[i]), 4.0 * expect_g / std::sqrt(n));
    EXPECT_LT(std::abs(sa.mean[i]), 4.0 * expect_a / std::sqrt(n));
  }
}

TEST_F(SimImuNoise, BiasStepsMatchTheRandomWalk) {
  const double dt = 0.005;
  std::vector<Eigen::Vector3d> dg, da;
  for (std::size_t k = 1; k < data_.truth.size(); ++k) {
    dg.push_back(data_.truth[k].bg - data_.truth[k - 1].bg);
    da.push_back(data_.truth[k].ba - data_.truth[k - 1].ba);
  }
  const Stats sg = stats_of(dg);
  const Stats sa = stats_of(da);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(sg.sigma[i] / (options_.imu_noise.gyr_w * std::sqrt(dt)), 1.0, 0.05);
    EXPECT_NEAR(sa.sigma[i] / (options_.imu_noise.acc_w * std::sqrt(dt)), 1.0, 0.05);
  }
  EXPECT_EQ(data_.truth.front().bg, options_.initial_gyr_bias);
  EXPECT_EQ(data_.truth.front().ba, options_.initial_acc_bias);
}

TEST(SimImu, NoiseFreeIsIdealPlusConstantBias) {
  SimOptions options;
  options.add_noise = false;
  options.initial_gyr_bias = Eigen::Vector3d(0.01, -0.02, 0.03);
  options.initial_acc_bias = Eigen::Vector3d(-0.1, 0.2, 0.05);
  const auto traj = make_builtin_trajectory("fast_rotation", options);
  const SimImuData data =
      simulate_imu(*traj, kBuiltinStartNs, kBuiltinStartNs + 1'000'000'000LL, options);
  ASSERT_EQ(data.measurements.size(), 201u);
  for (std::size_t k = 0; k < data.measurements.size(); ++k) {
    const BodyKinematics kin = traj->at(k * 0.005);
    EXPECT_EQ(data.measurements[k].t_ns, kBuiltinStartNs + static_cast<std::int64_t>(k) * 5000000);
    EXPECT_LT((data.measurements[k].gyr - kin.omega_b - options.initial_gyr_bias).norm(), 1e-12);
    EXPECT_LT(
        (data.measurements[k].acc - specific_force(kin, 9.81) - options.initial_acc_bias).norm(),
        1e-13);
    EXPECT_EQ(data.truth[k].bg, options.initial_gyr_bias);
  }
  // At rest the accelerometer reads +g along body "up" (EuRoC: body x up).
  const auto still = make_builtin_trajectory("static_start", options);
  const Eigen::Vector3d f = specific_force(still->at(0.5), 9.81);
  EXPECT_NEAR(f.norm(), 9.81, 1e-12);
  EXPECT_GT(f.x(), 9.7);
}

TEST(SimImu, GroundTruthQuaternionsAreSignContinuous) {
  SimOptions options;
  const auto traj = make_builtin_trajectory("random_long", options);
  const SimImuData data = simulate_imu(*traj, 0, 120'000'000'000LL, options);
  EXPECT_GE(data.truth.front().q_w_b.w(), 0.0);
  int raw_flips = 0;  // sign changes of the trajectory's own quaternions, to prove the point
  for (std::size_t k = 1; k < data.truth.size(); ++k) {
    raw_flips +=
        traj->at(k * 0.005).q_w_b.coeffs().dot(traj->at((k - 1) * 0.005).q_w_b.coeffs()) < 0;
    ASSERT_GT(data.truth[k].q_w_b.coeffs().dot(data.truth[k - 1].q_w_b.coeffs()), 0.99);
    ASSERT_LT(data.truth[k].q_w_b.angularDistance(traj->at(k * 0.005).q_w_b), 1e-12);
  }
  EXPECT_GT(raw_flips, 0);
}

TEST(SimImu, SameSeedSameNoiseOtherSeedOtherNoise) {
  SimOptions a;
  a.seed = 3;
  SimOptions c = a;
  c.seed = 4;
  const auto traj = make_builtin_trajectory("figure8", a);
  const auto da = simulate_imu(*traj, 0, 500'000'000, a);
  const auto db = simulate_imu(*traj, 0, 500'000'000, a);
  const auto dc = simulate_imu(*traj, 0, 500'000'000, c);
  for (std::size_t k = 0; k < da.measurements.size(); ++k) {
    EXPECT_EQ(da.measurements[k].gyr, db.measurements[k].gyr);
    EXPECT_EQ(da.measurements[k].acc, db.measurements[k].acc);
  }
  EXPECT_NE(da.measurements[7].gyr, dc.measurements[7].gyr);
}

TEST(SimImu, RatesAndTimeOffsetFollowTheOptions) {
  SimOptions options;
  options.duration_s = 2.0;
  options.imu_rate_hz = 400.0;
  options.cam_rate_hz = 10.0;
  options.time_offset_s = 0.012;
  options.write_images = false;
  options.num_boxes = 0;
  options.num_pillars = 0;
  const Simulator sim(options);
  // The IMU starts 12 ms rounded up to its period (5 samples) before the first capture.
  EXPECT_EQ(sim.imu().size(), 806u);
  EXPECT_EQ(sim.imu_start_ns(), sim.start_ns() - 12500000);
  EXPECT_EQ(sim.imu_end_ns(), sim.end_ns());
  EXPECT_EQ(sim.imu().front().t_ns, sim.imu_start_ns());
  EXPECT_EQ(sim.groundtruth().front().t_ns, sim.imu_start_ns());
  EXPECT_EQ(sim.imu()[1].t_ns - sim.imu()[0].t_ns, 2500000);
  ASSERT_EQ(sim.frames().size(), 21u);  // every capture is kept
  for (const SimFrame& f : sim.frames()) {
    EXPECT_EQ(f.capture_ns - f.stamp_ns, 12000000);  // stamp + td = capture time
    EXPECT_EQ((f.capture_ns - sim.start_ns()) % 100000000, 0);
    EXPECT_GE(f.stamp_ns, sim.imu().front().t_ns);
    EXPECT_LE(f.stamp_ns, sim.imu().back().t_ns);
  }
  options.time_offset_s = -0.012;
  const Simulator late(options);
  EXPECT_EQ(late.imu_start_ns(), late.start_ns());
  EXPECT_EQ(late.imu_end_ns(), late.end_ns() + 12500000);
  EXPECT_EQ(late.imu().back().t_ns, late.imu_end_ns());
  ASSERT_EQ(late.frames().size(), 21u);
  EXPECT_LE(late.frames().back().stamp_ns, late.imu().back().t_ns);
}

TEST(SimImu, ALeadBeforeTheStartLeavesTheLaterSamplesAlone) {
  SimOptions options;
  const auto traj = make_builtin_trajectory("figure8", options);
  const std::int64_t period = 5000000;
  const auto plain = simulate_imu(*traj, 0, 500'000'000, options);
  const auto led = simulate_imu(*traj, 0, 500'000'000, options, 3 * period);
  ASSERT_EQ(led.measurements.size(), plain.measurements.size() + 3);
  EXPECT_EQ(led.measurements.front().t_ns, -3 * period);
  for (std::size_t k = 0; k < plain.measurements.size(); ++k) {
    EXPECT_EQ(led.measurements[k + 3].t_ns, plain.measurements[k].t_ns);
    EXPECT_EQ(led.measurements[k + 3].gyr, plain.measurements[k].gyr);
    EXPECT_EQ(led.measurements[k + 3].acc, plain.measurements[k].acc);
    EXPECT_EQ(led.truth[k + 3].q_w_b.coeffs(), plain.truth[k].q_w_b.coeffs());
  }
  // The lead's biases walk backward from the initial ones: close to them, but not equal.
  const Eigen::Vector3d step = led.truth[2].bg - options.initial_gyr_bias;
  EXPECT_GT(step.norm(), 0.0);
  EXPECT_LT(step.norm(), 10.0 * options.imu_noise.gyr_w * std::sqrt(5e-3));
  // Its measurements are the trajectory plus bias plus noise, like the others.
  const BodyKinematics k = traj->at(-2.0 * period * 1e-9);
  const double white = options.imu_noise.gyr_n / std::sqrt(5e-3);
  EXPECT_LT((led.measurements[1].gyr - k.omega_b - led.truth[1].bg).norm(), 5.0 * white);
}

TEST(SimOptionsTest, ValidateNamesTheBadFields) {
  SimOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.trajectory = "loop";
  o.duration_s = -1;
  o.supersample = 9;
  o.time_offset_s = 0.5;
  const auto e = o.validate();
  ASSERT_EQ(e.size(), 4u);
  EXPECT_NE(e[0].find("loop"), std::string::npos);
  EXPECT_THROW(Simulator{o}, std::invalid_argument);
}

}  // namespace
}  // namespace vins::datasets
