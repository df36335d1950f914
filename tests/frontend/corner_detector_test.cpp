// CornerDetector: the same corners as cv::goodFeaturesToTrack, also with a sparse mask, and
// OpenCV's min eigenvalues up to the derivative scale.
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "frontend/corner_detector.h"
#include "real_frame.h"

namespace vins::frontend {
namespace {

cv::Mat real_frame() {
  cv::Mat eq;
  cv::createCLAHE(3.0, cv::Size(8, 8))->apply(testing::real_clip_frame(), eq);
  return eq;
}

void expect_same_as_opencv(const cv::Mat& img, const cv::Mat& mask, int n, double dist) {
  std::vector<cv::Point2f> ref, ours;
  cv::goodFeaturesToTrack(img, ref, n, 0.01, dist, mask, 3, false, 0.04);
  CornerDetector detector;
  detector.detect(img, mask, n, 0.01, dist, &ours);
  ASSERT_EQ(ours.size(), ref.size());
  int same = 0;
  for (const cv::Point2f& p : ours) {
    for (const cv::Point2f& q : ref) same += (p == q) ? 1 : 0;
  }
  EXPECT_EQ(same, static_cast<int>(ref.size()));
}

TEST(CornerDetector, MatchesGoodFeaturesToTrack) {
  const cv::Mat img = real_frame();
  cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(1, 1, img.cols - 2, img.rows - 2)).setTo(255);
  expect_same_as_opencv(img, mask, 150, 30.0);
  expect_same_as_opencv(img, mask, 400, 10.0);
}

TEST(CornerDetector, MatchesGoodFeaturesToTrackWithSparseMask) {
  const cv::Mat img = real_frame();
  cv::Mat mask(img.size(), CV_8UC1, cv::Scalar(0));
  // A few free discs, as when a handful of tracks were lost; one touches the image edge.
  for (const cv::Point c : {cv::Point(100, 100), cv::Point(400, 300), cv::Point(700, 60),
                            cv::Point(5, 470), cv::Point(640, 420)}) {
    cv::circle(mask, c, 45, cv::Scalar(255), cv::FILLED);
  }
  mask.row(0).setTo(0);
  mask.row(mask.rows - 1).setTo(0);
  mask.col(0).setTo(0);
  mask.col(mask.cols - 1).setTo(0);
  expect_same_as_opencv(img, mask, 20, 30.0);
}

TEST(CornerDetector, MinEigenvaluesMatchOpenCvUpToScale) {
  const cv::Mat img = real_frame();
  cv::Mat ref;
  cv::cornerMinEigenVal(img, ref, 3, 3);
  CornerDetector detector;
  cv::Mat ours(img.size(), CV_32FC1, cv::Scalar(-1.0F));
  // Whole image (borders included) and a small rect touching the right edge.
  detector.min_eigenvalues(img, cv::Rect(0, 0, img.cols, img.rows), &ours);
  const double scale = 1.0 / (4.0 * 3.0 * 255.0);  // OpenCV's derivative scale for 8-bit, 3x3
  double ref_max = 0.0;
  cv::minMaxLoc(ref, nullptr, &ref_max);
  ASSERT_GT(ref_max, 0.0);
  cv::Mat scaled;
  ours.convertTo(scaled, CV_32FC1, scale * scale);
  EXPECT_LT(cv::norm(scaled, ref, cv::NORM_INF), 1e-5 * ref_max);
  cv::Mat part(img.size(), CV_32FC1, cv::Scalar(0.0F));
  const cv::Rect rect(img.cols - 20, 100, 20, 13);
  detector.min_eigenvalues(img, rect, &part);
  EXPECT_EQ(cv::norm(part(rect), ours(rect), cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::countNonZero(part(cv::Rect(0, 0, img.cols, 100))), 0);
}

TEST(CornerDetector, EmptyInputs) {
  CornerDetector detector;
  std::vector<cv::Point2f> corners{{1.0F, 1.0F}};
  const cv::Mat flat(480, 752, CV_8UC1, cv::Scalar(77));
  const cv::Mat all(480, 752, CV_8UC1, cv::Scalar(255));
  detector.detect(flat, all, 100, 0.01, 30.0, &corners);
  EXPECT_TRUE(corners.empty());
  detector.detect(real_frame(), cv::Mat::zeros(480, 752, CV_8UC1), 100, 0.01, 30.0, &corners);
  EXPECT_TRUE(corners.empty());
  EXPECT_THROW(detector.detect(flat, cv::Mat::zeros(10, 10, CV_8UC1), 1, 0.01, 1.0, &corners),
               std::invalid_argument);
}

}  // namespace
}  // namespace vins::frontend
