// Pyramidal LK on translated analytic textures (known flow), against OpenCV's LK, and on the
// inputs it must refuse.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/video/tracking.hpp>

#include "frontend/pyramidal_lk.h"

namespace vins::frontend {
namespace {

/// A smooth texture with structure from 4 to 200 px, shifted by (dx, dy): pixel (x, y) shows
/// the texture at (x - dx, y - dy), rounded to 8 bits.
cv::Mat texture(int cols, int rows, double dx, double dy) {
  cv::Mat img(rows, cols, CV_8UC1);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const double u = x - dx, v = y - dy;
      const double f = 128.0 + 35.0 * std::sin(0.031 * u + 0.017 * v) +
                       30.0 * std::sin(0.09 * u - 0.13 * v + 1.0) +
                       25.0 * std::sin(0.29 * u + 0.21 * v + 2.0) +
                       15.0 * std::sin(0.61 * u - 0.47 * v + 0.5);
      img.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(std::lround(f));
    }
  }
  return img;
}

std::vector<cv::Point2f> grid(int cols, int rows, int margin, int step) {
  std::vector<cv::Point2f> out;
  for (int y = margin; y < rows - margin; y += step) {
    for (int x = margin; x < cols - margin; x += step) out.emplace_back(x + 0.25F, y - 0.4F);
  }
  return out;
}

struct Result {
  std::vector<cv::Point2f> points;
  std::vector<std::uint8_t> status;
};

Result run(const cv::Mat& a, const cv::Mat& b, int levels, const std::vector<cv::Point2f>& p0,
           const LkParameters& parameters = {}, bool allow_avx2 = true) {
  PyramidalLk lk(parameters, allow_avx2);
  LkPyramid pa, pb;
  pa.build(a, levels, lk.border_px(), parameters.window_px);
  pb.build(b, levels, lk.border_px(), parameters.window_px);
  Result r{p0, {}};
  lk.track(pa, pb, levels, p0, &r.points, &r.status);
  return r;
}

/// Largest distance of a result from p0 shifted by (dx, dy); infinity if any point is lost.
double worst_error(const Result& r, const std::vector<cv::Point2f>& p0, double dx, double dy) {
  double worst = 0.0;
  for (std::size_t i = 0; i < p0.size(); ++i) {
    if (r.status[i] != 1) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, std::hypot(r.points[i].x - p0[i].x - dx, r.points[i].y - p0[i].y - dy));
  }
  return worst;
}

TEST(LkPyramid, LevelsAndBordersAreOpenCvsOpticalFlowPyramid) {
  // 752 x 480: levels of 376 x 240, 188 x 120, 94 x 60, 47 x 30, 24 x 15. OpenCV stops before a
  // level no larger than its window on a side: 4 levels for 21 px, 3 for 31 px.
  const cv::Mat img = texture(752, 480, 0.3, -0.2);
  for (const int window : {21, 31}) {
    LkPyramid ours;
    ours.build(img, 6, window, window);
    std::vector<cv::Mat> theirs;
    const int top = cv::buildOpticalFlowPyramid(img, theirs, cv::Size(window, window), 6, false,
                                                cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT, false);
    ASSERT_EQ(ours.top_level(), top) << window;
    EXPECT_EQ(top, window == 21 ? 4 : 3);
    for (int l = 0; l <= top; ++l) {
      // Compare with the borders: both are views into padded buffers.
      const cv::Mat& a = ours.level(l);
      const cv::Mat& b = theirs[static_cast<std::size_t>(l)];
      ASSERT_EQ(a.size(), b.size()) << l;
      for (int y = -window; y < a.rows + window; ++y) {
        const std::uint8_t* ra = a.data + static_cast<std::ptrdiff_t>(y) * a.step[0];
        const std::uint8_t* rb = b.data + static_cast<std::ptrdiff_t>(y) * b.step[0];
        ASSERT_EQ(std::memcmp(ra - window, rb - window, a.cols + 2 * window), 0) << l << " " << y;
      }
    }
  }
}

TEST(PyramidalLk, RecoversASubpixelShiftOnTheBaseLevel) {
  const double dx = 2.3, dy = -1.7;
  const cv::Mat a = texture(320, 240, 0.0, 0.0), b = texture(320, 240, dx, dy);
  const std::vector<cv::Point2f> p0 = grid(320, 240, 30, 20);
  EXPECT_LT(worst_error(run(a, b, 0, p0), p0, dx, dy), 0.02);
}

TEST(PyramidalLk, ThePyramidBringsALargeShiftIntoReach) {
  const double dx = 14.6, dy = -9.2;
  const cv::Mat a = texture(320, 240, 0.0, 0.0), b = texture(320, 240, dx, dy);
  const std::vector<cv::Point2f> p0 = grid(320, 240, 40, 20);
  EXPECT_LT(worst_error(run(a, b, 3, p0), p0, dx, dy), 0.02);
  // Without the pyramid the same shift is out of the window's basin for some points.
  const Result flat = run(a, b, 0, p0);
  int wrong = 0;
  for (std::size_t i = 0; i < p0.size(); ++i) {
    const double e = std::hypot(flat.points[i].x - p0[i].x - dx, flat.points[i].y - p0[i].y - dy);
    if (!flat.status[i] || e > 0.1) ++wrong;
  }
  EXPECT_GT(wrong, 0);
}

TEST(PyramidalLk, AgreesWithOpenCvInsideTheImage) {
  const cv::Mat a = texture(320, 240, 0.0, 0.0), b = texture(320, 240, 5.4, 3.1);
  const std::vector<cv::Point2f> p0 = grid(320, 240, 30, 15);
  const LkParameters same_windows{21, 21, 30, 0.01};
  const Result r = run(a, b, 3, p0, same_windows);
  std::vector<cv::Mat> pa, pb;
  cv::buildOpticalFlowPyramid(a, pa, cv::Size(21, 21), 3, true);
  cv::buildOpticalFlowPyramid(b, pb, cv::Size(21, 21), 3, true);
  std::vector<cv::Point2f> cv_points = p0;
  std::vector<std::uint8_t> cv_status;
  cv::calcOpticalFlowPyrLK(
      pa, pb, p0, cv_points, cv_status, cv::noArray(), cv::Size(21, 21), 3,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01),
      cv::OPTFLOW_USE_INITIAL_FLOW);
  double sum = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < p0.size(); ++i) {
    ASSERT_EQ(r.status[i], 1) << i;
    ASSERT_EQ(cv_status[i], 1) << i;
    const double d = cv::norm(r.points[i] - cv_points[i]);
    sum += d;
    worst = std::max(worst, d);
  }
  EXPECT_LT(sum / static_cast<double>(p0.size()), 0.005);
  EXPECT_LT(worst, 0.03);
}

TEST(PyramidalLk, WindowsOverTheImageEdgeAreNotPulledByTheReflectedBorder) {
  // Centres 2-6 px from the edges: a third of each window lies in the reflected border, whose
  // content moves against the image.
  const double dx = 1.6, dy = 1.2;
  const cv::Mat a = texture(320, 240, 0.0, 0.0), b = texture(320, 240, dx, dy);
  const std::vector<cv::Point2f> p0 = {{3.0F, 120.0F},   {316.0F, 80.0F}, {160.0F, 2.5F},
                                       {100.0F, 236.0F}, {5.5F, 5.5F},    {200.0F, 6.0F}};
  const Result r = run(a, b, 3, p0);
  for (std::size_t i = 0; i < p0.size(); ++i) {
    ASSERT_EQ(r.status[i], 1) << i;
    // Reflected pixels with weight: 0.6-1.3 px off. Without them: under 0.1 px (the next
    // window still reads a little border when the motion is towards the edge).
    EXPECT_LT(std::hypot(r.points[i].x - p0[i].x - dx, r.points[i].y - p0[i].y - dy), 0.15) << i;
  }
}

TEST(PyramidalLk, ThePortableAndTheAvx2KernelsGiveTheSameBits) {
  const cv::Mat a = texture(320, 240, 0.0, 0.0), b = texture(320, 240, 7.3, -4.9);
  const std::vector<cv::Point2f> p0 = grid(320, 240, 2, 13);
  const Result fast = run(a, b, 3, p0, LkParameters{}, true);
  const Result portable = run(a, b, 3, p0, LkParameters{}, false);
  ASSERT_EQ(fast.status, portable.status);
  for (std::size_t i = 0; i < p0.size(); ++i) {
    EXPECT_EQ(fast.points[i].x, portable.points[i].x) << i;
    EXPECT_EQ(fast.points[i].y, portable.points[i].y) << i;
  }
}

TEST(PyramidalLk, LosesFlatWindowsAndPointsOffTheImage) {
  const cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(90));
  const std::vector<cv::Point2f> p0 = grid(320, 240, 30, 40);
  const Result r = run(flat, flat, 3, p0);
  for (std::uint8_t s : r.status) EXPECT_EQ(s, 0);

  const cv::Mat a = texture(320, 240, 0.0, 0.0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<cv::Point2f> off = {{-40.0F, 100.0F}, {400.0F, 100.0F}, {100.0F, -35.0F},
                                        {100.0F, 300.0F}, {nan, 100.0F},    {100.0F, inf}};
  const Result o = run(a, a, 3, off);
  for (std::uint8_t s : o.status) EXPECT_EQ(s, 0);
  // A guess far outside the image is lost too, without reading outside the padding.
  PyramidalLk lk{LkParameters{}};
  LkPyramid pa;
  pa.build(a, 3, lk.border_px(), 21);
  std::vector<cv::Point2f> guess = {{1e6F, -1e6F}};
  std::vector<std::uint8_t> status;
  lk.track(pa, pa, 3, {cv::Point2f(100.0F, 100.0F)}, &guess, &status);
  EXPECT_EQ(status[0], 0);
}

TEST(PyramidalLk, RefusesBadParametersAndInputs) {
  EXPECT_THROW(PyramidalLk(LkParameters{20, 11, 30, 0.01}), std::invalid_argument);
  EXPECT_THROW(PyramidalLk(LkParameters{21, 1, 30, 0.01}), std::invalid_argument);
  EXPECT_THROW(PyramidalLk(LkParameters{21, 11, 0, 0.01}), std::invalid_argument);
  EXPECT_THROW(PyramidalLk(LkParameters{21, 11, 30, 0.0}), std::invalid_argument);
  PyramidalLk lk{LkParameters{}};
  const cv::Mat a = texture(320, 240, 0.0, 0.0);
  LkPyramid thin, ok;
  thin.build(a, 3, 4, 21);
  ok.build(a, 3, lk.border_px(), 21);
  std::vector<cv::Point2f> p1 = {{10.0F, 10.0F}};
  std::vector<std::uint8_t> status;
  EXPECT_THROW(lk.track(thin, ok, 3, {cv::Point2f(10.0F, 10.0F)}, &p1, &status),
               std::invalid_argument);
  std::vector<cv::Point2f> two = {{10.0F, 10.0F}, {20.0F, 20.0F}};
  EXPECT_THROW(lk.track(ok, ok, 3, {cv::Point2f(10.0F, 10.0F)}, &two, &status),
               std::invalid_argument);
  EXPECT_THROW(ok.build(cv::Mat(), 3, 10, 21), std::invalid_argument);
  EXPECT_THROW(ok.build(cv::Mat(10, 10, CV_32FC1), 3, 10, 21), std::invalid_argument);
}

}  // namespace
}  // namespace vins::frontend
