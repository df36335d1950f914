// frontend/cv_pose.h: OpenCV's rvec / tvec to and from Eigen, checked against OpenCV's own
// projection of a point (x_camera = R x + t).
#include "frontend/cv_pose.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

namespace vins::frontend {
namespace {

TEST(CvPose, RoundTripsAndMatchesOpenCvsProjection) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(0.2, -1.1, 3.5);
  cv::Mat rvec, tvec;
  rvec_tvec_from_pose(R, t, &rvec, &tvec);
  EXPECT_EQ(rvec.type(), CV_64F);
  Eigen::Matrix3d R2;
  Eigen::Vector3d t2;
  ASSERT_TRUE(pose_from_rvec_tvec(rvec, tvec, &R2, &t2));
  EXPECT_LT((R2 - R).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((t2 - t).cwiseAbs().maxCoeff(), 1e-15);

  const Eigen::Vector3d x(0.4, 0.3, 2.0);
  const Eigen::Vector3d c = R * x + t;
  std::vector<cv::Point2d> projected;
  cv::projectPoints(std::vector<cv::Point3d>{{x.x(), x.y(), x.z()}}, rvec, tvec,
                    cv::Mat::eye(3, 3, CV_64F), cv::noArray(), projected);
  ASSERT_EQ(projected.size(), 1u);
  EXPECT_NEAR(projected[0].x, c.x() / c.z(), 1e-12);
  EXPECT_NEAR(projected[0].y, c.y() / c.z(), 1e-12);
}

TEST(CvPose, ANonFiniteSolutionIsRefusedAndLeavesTheOutputs) {
  const cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0.1, 0.2, 0.3);
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << 1.0, std::numeric_limits<double>::quiet_NaN(), 0);
  Eigen::Matrix3d R = Eigen::Matrix3d::Constant(7.0);
  Eigen::Vector3d t = Eigen::Vector3d::Constant(7.0);
  EXPECT_FALSE(pose_from_rvec_tvec(rvec, tvec, &R, &t));
  EXPECT_EQ(R, Eigen::Matrix3d::Constant(7.0));
  EXPECT_EQ(t, Eigen::Vector3d::Constant(7.0));
}

}  // namespace
}  // namespace vins::frontend
