#include "initial/init_window_buffer.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace vins::initial {
namespace {

constexpr std::int64_t kImuStep = 5'000'000;    // 200 Hz
constexpr std::int64_t kKeyStep = 150'000'000;  // base keyframe spacing 0.15 s

// A rotating, accelerating body: every sample differs, so a wrong concatenation shows.
factors::ImuSample sample(std::int64_t t_ns) {
  const double t = 1e-9 * static_cast<double>(t_ns);
  factors::ImuSample s;
  s.t_ns = t_ns;
  s.gyr = Eigen::Vector3d(0.3 * std::sin(t), 0.2 * std::cos(2 * t), 0.5);
  s.acc = Eigen::Vector3d(0.5 * std::cos(t), 0.4 * std::sin(3 * t), 9.81);
  return s;
}

std::vector<factors::ImuSample> samples(std::int64_t t0, std::int64_t t1) {
  std::vector<factors::ImuSample> out;
  for (std::int64_t t = t0; t <= t1; t += kImuStep) out.push_back(sample(t));
  return out;
}

factors::ImuPreintegration preint(std::int64_t t0, std::int64_t t1) {
  return factors::ImuPreintegration::from_samples(samples(t0, t1), t0, t1, {},
                                                  Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
}

InitKeyframe keyframe(std::int64_t t_ns) {
  InitKeyframe kf;
  kf.t_ns = t_ns;
  return kf;
}

void fill(InitWindowBuffer& buffer, int n) {
  for (int k = 0; k < n; ++k) {
    const std::int64_t t = k * kKeyStep;
    std::optional<factors::ImuPreintegration> p;
    if (k > 0) p = preint(t - kKeyStep, t);
    buffer.push(keyframe(t), t, std::move(p));
  }
}

TEST(InitWindowBuffer, StrideOneIsTheNewestKeyframes) {
  InitWindowBuffer buffer(10, 3);
  fill(buffer, 9);
  EXPECT_FALSE(buffer.has_window(1));
  EXPECT_FALSE(buffer.window(1, Eigen::Isometry3d::Identity(), 9.81).has_value());
  buffer.clear();
  fill(buffer, 12);
  ASSERT_TRUE(buffer.has_window(1));
  EXPECT_FALSE(buffer.has_window(2));  // needs 19 keyframes
  const auto w = buffer.window(1, Eigen::Isometry3d::Identity(), 9.7);
  ASSERT_TRUE(w.has_value());
  ASSERT_EQ(w->keyframes.size(), 10u);
  ASSERT_EQ(w->preint.size(), 9u);
  EXPECT_EQ(w->keyframes.front().t_ns, 2 * kKeyStep);
  EXPECT_EQ(w->keyframes.back().t_ns, 11 * kKeyStep);
  EXPECT_EQ(w->preint.front().t0_ns(), 2 * kKeyStep);
  EXPECT_EQ(w->preint.back().t1_ns(), 11 * kKeyStep);
  EXPECT_EQ(w->g_norm, 9.7);
  EXPECT_EQ(buffer.imu_times(1).front(), 2 * kKeyStep);
  EXPECT_EQ(buffer.oldest_imu_ns(), 0);
  ASSERT_NE(buffer.newest_preint(), nullptr);
  EXPECT_EQ(buffer.newest_preint()->t0_ns(), 10 * kKeyStep);
  EXPECT_EQ(buffer.newest_preint()->t1_ns(), 11 * kKeyStep);
}

TEST(InitWindowBuffer, LongerStrideConcatenatesTheIntervalsExactly) {
  InitWindowBuffer buffer(10, 3);
  fill(buffer, 40);
  EXPECT_EQ(buffer.size(), 28);  // (10 - 1) * 3 + 1
  EXPECT_EQ(buffer.oldest_imu_ns(), 12 * kKeyStep);
  ASSERT_TRUE(buffer.has_window(3));
  const auto w = buffer.window(3, Eigen::Isometry3d::Identity(), 9.81);
  ASSERT_TRUE(w.has_value());
  ASSERT_EQ(w->keyframes.size(), 10u);
  EXPECT_EQ(w->keyframes.front().t_ns, 12 * kKeyStep);
  EXPECT_EQ(w->keyframes.back().t_ns, 39 * kKeyStep);
  const std::vector<std::int64_t> times = buffer.imu_times(3);
  ASSERT_EQ(times.size(), 10u);
  for (std::size_t k = 0; k + 1 < times.size(); ++k) {
    EXPECT_EQ(times[k + 1] - times[k], 3 * kKeyStep);
    const factors::ImuPreintegration direct = preint(times[k], times[k + 1]);
    const factors::ImuPreintegration& joined = w->preint[k];
    EXPECT_EQ(joined.t0_ns(), times[k]);
    EXPECT_EQ(joined.t1_ns(), times[k + 1]);
    EXPECT_LT((joined.alpha() - direct.alpha()).norm(), 1e-12);
    EXPECT_LT((joined.beta() - direct.beta()).norm(), 1e-12);
    EXPECT_LT(joined.gamma().angularDistance(direct.gamma()), 1e-12);
    EXPECT_LT((joined.covariance() - direct.covariance()).norm(),
              1e-9 * direct.covariance().norm());
  }
  EXPECT_FALSE(buffer.window(4, Eigen::Isometry3d::Identity(), 9.81).has_value());
  EXPECT_FALSE(buffer.window(0, Eigen::Isometry3d::Identity(), 9.81).has_value());
}

TEST(InitWindowBuffer, RejectsBrokenIntervalsWithMessages) {
  EXPECT_THROW(InitWindowBuffer(2, 1), std::invalid_argument);
  EXPECT_THROW(InitWindowBuffer(10, 0), std::invalid_argument);
  InitWindowBuffer buffer(4, 1);
  try {
    buffer.push(keyframe(0), 0, preint(0, kKeyStep));
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "InitWindowBuffer::push: first keyframe has no predecessor");
  }
  buffer.push(keyframe(0), 0, std::nullopt);
  try {
    buffer.push(keyframe(kKeyStep), kKeyStep, std::nullopt);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "InitWindowBuffer::push: missing IMU from the previous keyframe");
  }
  try {
    buffer.push(keyframe(2 * kKeyStep), 2 * kKeyStep, preint(kKeyStep, 2 * kKeyStep));
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "InitWindowBuffer::push: IMU interval does not join the previous keyframe");
  }
  EXPECT_EQ(buffer.size(), 1);
  EXPECT_EQ(buffer.newest_imu_ns(), 0);
  EXPECT_EQ(buffer.newest_preint(), nullptr);
}

}  // namespace
}  // namespace vins::initial
