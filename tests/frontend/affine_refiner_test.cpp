// AffineReference: recovery of a known affine warp (with a brightness change) on images drawn
// from an analytic texture, and the failure cases.
#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <opencv2/core.hpp>

#include "frontend/affine_refiner.h"

namespace vins::frontend {
namespace {

/// A smooth texture: a sum of oblique sinusoids with periods of 6-23 px [gray].
double texture(double x, double y) {
  return 128.0 + 40.0 * std::sin(0.27 * x + 0.11 * y) +
         30.0 * std::sin(-0.13 * x + 0.35 * y + 1.0) + 20.0 * std::cos(0.45 * x - 0.21 * y + 0.3) +
         15.0 * std::sin(0.05 * x + 0.52 * y + 2.0);
}

/// Image whose pixel q shows texture(M^-1 (q - t)) * gain + offset, rounded to 8 bits.
cv::Mat draw(const Eigen::Matrix2d& M, const Eigen::Vector2d& t, double gain = 1.0,
             double offset = 0.0) {
  cv::Mat img(200, 240, CV_8UC1);
  const Eigen::Matrix2d Mi = M.inverse();
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const Eigen::Vector2d p = Mi * (Eigen::Vector2d(x, y) - t);
      img.at<uchar>(y, x) = cv::saturate_cast<uchar>(gain * texture(p.x(), p.y()) + offset);
    }
  }
  return img;
}

/// The warp taking reference offsets around `centre` of draw(I, 0) to draw(M, t).
struct Truth {
  Eigen::Matrix2d A;
  Eigen::Vector2d t;
};
Truth truth(const Eigen::Matrix2d& M, const Eigen::Vector2d& t, const Eigen::Vector2d& centre) {
  return Truth{M, M * centre + t};
}

Eigen::Matrix2d rotation_scale(double deg, double scale) {
  const double a = deg * M_PI / 180.0;
  Eigen::Matrix2d R;
  R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return scale * R;
}

/// Error of the refinement of a reference taken at `centre` of the undeformed texture, in the
/// image draw(M, shift, gain, offset), seeded with no deformation at the true position + seed.
struct Recovery {
  double position_px = 0.0;  ///< |t - true t|
  double warp = 0.0;         ///< |A - true A| (Frobenius)
};
Recovery recover(const Eigen::Vector2d& centre, const Eigen::Matrix2d& M,
                 const Eigen::Vector2d& shift, double gain, double offset,
                 const Eigen::Vector2d& seed, bool checkerboard = false) {
  AffineRefinerParams params;
  params.checkerboard = checkerboard;
  AffineReference reference;
  EXPECT_TRUE(
      reference.build(draw(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero()), centre, params));
  const Truth want = truth(M, shift, centre);
  params.max_iterations = 30;
  params.epsilon_px = 1e-4;
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t = want.t + seed;
  EXPECT_TRUE(reference.track(draw(M, shift, gain, offset), params, &A, &t));
  return Recovery{(t - want.t).norm(), (A - want.A).norm()};
}

TEST(AffineReference, RecoversAKnownAffineWarp) {
  Eigen::Matrix2d M = rotation_scale(6.0, 1.08);
  M(0, 1) += 0.04;  // and a shear
  // Seeded 0.7 px off, as the frame-to-frame LK would hand it over.
  const Recovery r = recover(Eigen::Vector2d(101.3, 97.6), M, Eigen::Vector2d(7.4, -3.1), 1.0, 0.0,
                             Eigen::Vector2d(0.6, -0.4));
  // Measured 0.026 px: both patches are bilinear samples of 8-bit images (the template at a
  // subpixel centre, the image through an 8 % scale change), which smooth them differently.
  EXPECT_LT(r.position_px, 0.05);
  EXPECT_LT(r.warp, 0.01);
  // Every other pixel of the patch: the same answer from half the samples.
  const Recovery half = recover(Eigen::Vector2d(101.3, 97.6), M, Eigen::Vector2d(7.4, -3.1), 1.0,
                                0.0, Eigen::Vector2d(0.6, -0.4), true);
  EXPECT_LT(half.position_px, 0.05);
  EXPECT_LT(half.warp, 0.01);
}

TEST(AffineReference, MatchesThroughAGainAndOffsetChange) {
  // Darker and lower contrast.
  const Recovery r = recover(Eigen::Vector2d(120.0, 90.0), rotation_scale(-3.0, 0.95),
                             Eigen::Vector2d(-4.2, 2.7), 0.7, 30.0, Eigen::Vector2d(-0.3, 0.5));
  EXPECT_LT(r.position_px, 0.03);
  EXPECT_LT(r.warp, 0.01);
}

TEST(AffineReference, PortableAndAvx2SamplingGiveTheSameBits) {
  const Eigen::Vector2d centre(110.6, 95.2);
  AffineReference reference;
  ASSERT_TRUE(reference.build(draw(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero()), centre,
                              AffineRefinerParams{}));
  const Eigen::Matrix2d M = rotation_scale(4.0, 1.03);
  const Eigen::Vector2d shift(2.2, -1.7);
  const cv::Mat img = draw(M, shift);
  const Truth want = truth(M, shift, centre);
  AffineRefinerParams portable;
  portable.allow_avx2 = false;
  Eigen::Matrix2d A1 = Eigen::Matrix2d::Identity(), A2 = A1;
  Eigen::Vector2d t1 = want.t + Eigen::Vector2d(0.4, 0.3), t2 = t1;
  ASSERT_TRUE(reference.track(img, portable, &A1, &t1));
  ASSERT_TRUE(reference.track(img, AffineRefinerParams{}, &A2, &t2));
  EXPECT_EQ(t1, t2);
  EXPECT_EQ(A1, A2);
  EXPECT_LT((t1 - want.t).norm(), 0.05);
}

TEST(AffineReference, FailureCases) {
  const cv::Mat ref = draw(Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero());
  AffineReference reference;
  // The patch (and its half-pixel gradient ring) must lie inside the image.
  EXPECT_FALSE(reference.build(ref, Eigen::Vector2d(6.0, 50.0), AffineRefinerParams{}));
  EXPECT_FALSE(reference.valid());
  EXPECT_FALSE(reference.build(ref, Eigen::Vector2d(NAN, 50.0), AffineRefinerParams{}));
  // A flat patch has no texture to match.
  EXPECT_FALSE(reference.build(cv::Mat(200, 240, CV_8UC1, cv::Scalar(90)),
                               Eigen::Vector2d(100, 100), AffineRefinerParams{}));
  ASSERT_TRUE(reference.build(ref, Eigen::Vector2d(100.0, 100.0), AffineRefinerParams{}));
  EXPECT_TRUE(reference.valid());
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  // A warp that leaves the image.
  Eigen::Vector2d t(3.0, 100.0);
  EXPECT_FALSE(reference.track(ref, AffineRefinerParams{}, &A, &t));
  EXPECT_EQ(t, Eigen::Vector2d(3.0, 100.0));  // unchanged on failure
  // A flat image: the brightness cannot be matched.
  t = Eigen::Vector2d(100.0, 100.0);
  EXPECT_FALSE(
      reference.track(cv::Mat(200, 240, CV_8UC1, cv::Scalar(90)), AffineRefinerParams{}, &A, &t));
  // Same image, start on the answer: stays there.
  t = Eigen::Vector2d(100.0, 100.0);
  ASSERT_TRUE(reference.track(ref, AffineRefinerParams{}, &A, &t));
  EXPECT_LT((t - Eigen::Vector2d(100.0, 100.0)).norm(), 1e-3);
  EXPECT_LT((A - Eigen::Matrix2d::Identity()).norm(), 1e-3);
}

}  // namespace
}  // namespace vins::frontend
