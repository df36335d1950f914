// FeatureVelocities (estimator/feature_velocity.h): provisional velocities of a new frame,
// final ones of the previous frame, for features moving on a quadratic path (the central
// difference of a quadratic is its exact derivative).
#include "estimator/feature_velocity.h"

#include <gtest/gtest.h>

namespace vins::estimator {
namespace {

constexpr std::int64_t kDtNs = 50'000'000;  // 20 Hz
constexpr double kDt = 0.05;

/// xy(t) = a + b t + c t^2 for feature `id` (t in seconds).
Eigen::Vector2d path(std::uint64_t id, double t) {
  const double k = static_cast<double>(id);
  return Eigen::Vector2d(0.1 * k, -0.2) + Eigen::Vector2d(0.3, 0.1 * k) * t +
         Eigen::Vector2d(-0.4, 0.25) * t * t;
}
Eigen::Vector2d path_rate(std::uint64_t id, double t) {
  const double k = static_cast<double>(id);
  return Eigen::Vector2d(0.3, 0.1 * k) + 2.0 * Eigen::Vector2d(-0.4, 0.25) * t;
}

frontend::FrameFeatures frame_at(int k, const std::vector<std::uint64_t>& ids) {
  frontend::FrameFeatures f;
  f.t_ns = k * kDtNs;
  for (const std::uint64_t id : ids) {
    frontend::FeatureObservation o;
    o.id = id;
    o.xy = path(id, k * kDt);
    f.features.push_back(o);
  }
  return f;
}

TEST(FeatureVelocities, ProvisionalThenFinal) {
  FeatureVelocities v;
  // Feature 1 from frame 0, feature 2 from frame 1, feature 3 only in frame 2.
  FeatureVelocityUpdate u0 = v.add(frame_at(0, {1}));
  EXPECT_FALSE(u0.previous_t_ns.has_value());
  EXPECT_EQ(u0.current.at(1), Eigen::Vector2d::Zero());  // new track: in no term yet

  FeatureVelocityUpdate u1 = v.add(frame_at(1, {1, 2}));
  ASSERT_TRUE(u1.previous_t_ns.has_value());
  EXPECT_EQ(*u1.previous_t_ns, 0);
  // Seen once before: backward difference (provisional).
  EXPECT_TRUE(u1.current.at(1).isApprox((path(1, kDt) - path(1, 0.0)) / kDt, 1e-12));
  EXPECT_EQ(u1.current.at(2), Eigen::Vector2d::Zero());
  // Frame 0 final: feature 1's first observation gets the forward difference.
  EXPECT_TRUE(u1.previous.at(1).isApprox((path(1, kDt) - path(1, 0.0)) / kDt, 1e-12));
  EXPECT_EQ(u1.previous.size(), 1u);

  FeatureVelocityUpdate u2 = v.add(frame_at(2, {1, 2, 3}));
  // Feature 1 seen twice before: the previous frame's backward difference (lagged, independent
  // of this observation).
  EXPECT_TRUE(u2.current.at(1).isApprox((path(1, kDt) - path(1, 0.0)) / kDt, 1e-12));
  // Frame 1 final: feature 1 central (exact derivative of the quadratic), feature 2 forward.
  EXPECT_TRUE(u2.previous.at(1).isApprox(path_rate(1, kDt), 1e-12));
  EXPECT_TRUE(u2.previous.at(2).isApprox((path(2, 2 * kDt) - path(2, kDt)) / kDt, 1e-12));

  // Feature 3 is lost: its provisional (zero) velocity is not replaced.
  FeatureVelocityUpdate u3 = v.add(frame_at(3, {1, 2}));
  EXPECT_EQ(u3.previous.count(3), 0u);
  EXPECT_TRUE(u3.previous.at(1).isApprox(path_rate(1, 2 * kDt), 1e-12));
  EXPECT_TRUE(u3.previous.at(2).isApprox(path_rate(2, 2 * kDt), 1e-12));
}

TEST(FeatureVelocities, TimeGoingBackRestartsTheHistory) {
  FeatureVelocities v;
  v.add(frame_at(4, {1}));
  v.add(frame_at(5, {1}));
  const FeatureVelocityUpdate u = v.add(frame_at(5, {1}));  // same time again
  EXPECT_FALSE(u.previous_t_ns.has_value());
  EXPECT_EQ(u.current.at(1), Eigen::Vector2d::Zero());
}

}  // namespace
}  // namespace vins::estimator
