// Clahe: pixel for pixel the output of cv::CLAHE (real frame, random noise, saturated and flat
// images, other grids), sizes off the tile grid through the OpenCV fallback, and input errors.
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "frontend/clahe.h"
#include "real_frame.h"

namespace vins::frontend {
namespace {

cv::Mat real_frame() { return testing::real_clip_frame(); }

/// Number of pixels where Clahe and cv::CLAHE differ.
int differing_pixels(const cv::Mat& img, double clip, int tiles) {
  cv::Mat ref, ours;
  cv::createCLAHE(clip, cv::Size(tiles, tiles))->apply(img, ref);
  Clahe clahe(clip, tiles);
  clahe.apply(img, &ours);
  if (ours.size() != ref.size() || ours.type() != ref.type()) return -1;
  return cv::countNonZero(ours != ref);
}

TEST(Clahe, RealFrameIsBitIdenticalToOpenCv) {
  const cv::Mat img = real_frame();
  EXPECT_EQ(differing_pixels(img, 3.0, 8), 0);
  EXPECT_EQ(differing_pixels(img, 1.0, 4), 0);
  EXPECT_EQ(differing_pixels(img, 40.0, 16), 0);
  // A view into a larger image (row stride != width).
  EXPECT_EQ(differing_pixels(img(cv::Rect(8, 16, 736, 448)), 3.0, 8), 0);
}

TEST(Clahe, SyntheticImagesAreBitIdenticalToOpenCv) {
  cv::Mat noise(480, 752, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  EXPECT_EQ(differing_pixels(noise, 3.0, 8), 0);
  cv::Mat ramp(240, 320, CV_8UC1);
  for (int y = 0; y < ramp.rows; ++y) {
    for (int x = 0; x < ramp.cols; ++x)
      ramp.at<uchar>(y, x) = static_cast<uchar>((x + 3 * y) % 256);
  }
  EXPECT_EQ(differing_pixels(ramp, 2.0, 8), 0);
  // Widths that leave a tail after the 16-pixel blocks.
  EXPECT_EQ(differing_pixels(noise(cv::Rect(0, 0, 744, 480)), 3.0, 8), 0);
  EXPECT_EQ(differing_pixels(noise(cv::Rect(0, 0, 100, 40)), 2.0, 4), 0);
  EXPECT_EQ(differing_pixels(cv::Mat(480, 752, CV_8UC1, cv::Scalar(0)), 3.0, 8), 0);
  EXPECT_EQ(differing_pixels(cv::Mat(480, 752, CV_8UC1, cv::Scalar(255)), 3.0, 8), 0);
  EXPECT_EQ(differing_pixels(cv::Mat(480, 752, CV_8UC1, cv::Scalar(77)), 3.0, 1), 0);
}

TEST(Clahe, SizesOffTheGridUseOpenCv) {
  const cv::Mat img = real_frame();
  EXPECT_EQ(differing_pixels(img(cv::Rect(0, 0, 750, 477)), 3.0, 8), 0);
  EXPECT_EQ(differing_pixels(img(cv::Rect(0, 0, 5, 5)), 3.0, 8), 0);
}

TEST(Clahe, BuffersAreReusedAcrossSizes) {
  const cv::Mat img = real_frame();
  Clahe clahe(3.0, 8);
  cv::Mat out, ref;
  clahe.apply(img(cv::Rect(0, 0, 320, 240)), &out);
  clahe.apply(img, &out);
  cv::createCLAHE(3.0, cv::Size(8, 8))->apply(img, ref);
  EXPECT_EQ(cv::countNonZero(out != ref), 0);
}

TEST(Clahe, InvalidInputsThrow) {
  EXPECT_THROW(Clahe(0.0, 8), std::invalid_argument);
  EXPECT_THROW(Clahe(3.0, 0), std::invalid_argument);
  Clahe clahe(3.0, 8);
  cv::Mat out;
  EXPECT_THROW(clahe.apply(cv::Mat(480, 752, CV_8UC3, cv::Scalar(0, 0, 0)), &out),
               std::invalid_argument);
  cv::Mat same(480, 752, CV_8UC1, cv::Scalar(9));
  EXPECT_THROW(clahe.apply(same, &same), std::invalid_argument);
}

}  // namespace
}  // namespace vins::frontend
