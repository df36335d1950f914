#include "estimator/failure_detector.h"

#include <limits>

#include <gtest/gtest.h>

#include "factors/rotation.h"

namespace vins::estimator {
namespace {

FailureCheckInput healthy() {
  FailureCheckInput in;
  in.num_tracked = 100;
  in.after.p_w_b = Eigen::Vector3d(0.1, 0.0, 0.0);
  in.after.ba = Eigen::Vector3d(0.1, 0.0, 0.0);
  in.after.bg = Eigen::Vector3d(0.0, 0.01, 0.0);
  return in;
}

TEST(FailureDetector, HealthyStatePasses) {
  EXPECT_FALSE(detect_failure(healthy(), FailureOptions{}).has_value());
}

TEST(FailureDetector, EachThresholdTriggersAtItsBoundary) {
  FailureOptions opt;
  auto in = healthy();
  in.num_tracked = opt.min_tracked_features - 1;
  in.starved_s = opt.max_feature_starvation_s;
  ASSERT_TRUE(detect_failure(in, opt).has_value());
  EXPECT_EQ(*detect_failure(in, opt), "too few features (9 < 10 for 1 s)");
  in.num_tracked = opt.min_tracked_features;
  EXPECT_FALSE(detect_failure(in, opt).has_value());
  // A feature-poor stretch shorter than max_feature_starvation_s is ridden out on the IMU.
  in.num_tracked = 0;
  in.starved_s = 0.95 * opt.max_feature_starvation_s;
  EXPECT_FALSE(detect_failure(in, opt).has_value());
  in.solver_ok = false;  // no visual term left: the missing features are the reason
  EXPECT_EQ(detect_failure(in, opt).value_or(""),
            "too few features (0 < 10 for 0.95 s, and the solve failed)");
  in.solver_ok = true;
  opt.max_feature_starvation_s = 0.0;
  in.starved_s = 0.0;
  EXPECT_EQ(detect_failure(in, opt).value_or(""), "too few features (0 < 10 for 0 s)");
  opt = FailureOptions{};

  in = healthy();
  in.after.ba = Eigen::Vector3d(opt.max_acc_bias * 1.01, 0, 0);
  EXPECT_NE(detect_failure(in, opt).value_or("").find("accelerometer bias"), std::string::npos);
  in.after.ba = Eigen::Vector3d(opt.max_acc_bias * 0.99, 0, 0);
  EXPECT_FALSE(detect_failure(in, opt).has_value());

  in = healthy();
  in.after.bg = Eigen::Vector3d(0, 0, opt.max_gyr_bias * 1.01);
  EXPECT_NE(detect_failure(in, opt).value_or("").find("gyroscope bias"), std::string::npos);

  in = healthy();
  in.after.p_w_b = in.before.p_w_b + Eigen::Vector3d(0, opt.max_position_jump_m * 1.01, 0);
  EXPECT_NE(detect_failure(in, opt).value_or("").find("position jump"), std::string::npos);
  in.after.p_w_b = in.before.p_w_b + Eigen::Vector3d(0, opt.max_position_jump_m * 0.99, 0);
  EXPECT_FALSE(detect_failure(in, opt).has_value());

  in = healthy();
  const double over = (opt.max_rotation_jump_deg + 1.0) * M_PI / 180.0;
  in.after.q_w_b = factors::exp_quat(Eigen::Vector3d(over, 0, 0));
  EXPECT_NE(detect_failure(in, opt).value_or("").find("rotation jump"), std::string::npos);
  const double under = (opt.max_rotation_jump_deg - 1.0) * M_PI / 180.0;
  in.after.q_w_b = factors::exp_quat(Eigen::Vector3d(0, under, 0));
  EXPECT_FALSE(detect_failure(in, opt).has_value());
}

TEST(FailureDetector, SolverBreakdownAndNonFiniteState) {
  auto in = healthy();
  in.solver_ok = false;
  EXPECT_EQ(detect_failure(in, FailureOptions{}).value_or(""), "solver breakdown");
  in = healthy();
  in.after.v_w_b.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(detect_failure(in, FailureOptions{}).value_or(""), "solver breakdown");
}

}  // namespace
}  // namespace vins::estimator
