// Refinement of a track's position against its reference appearance, with an affine warp.
//
// Frame-to-frame LK with a translation-only model drifts: each step matches a slightly
// deformed patch (perspective, scale, roll), and the small errors add up along the track
// (measured on rendered figure8: 0.043 px per image, 0.9 px after 40 images;
// tests/app/exact_tracks_test.cpp). Matching every image against the patch where the track
// started, with an affine warp that absorbs the deformation, does not accumulate: 0.15 px after
// 20-24 images, and `vins bench` on figure8 falls from 1.43 to 0.52 cm (with failed tracks
// ended, FeatureTracker's refine_drop_failed).
//
// The reference is a square patch of the image where the track started (or was re-anchored),
// resampled bilinearly around the track's subpixel position with a 1 px ring, and its
// gradients (central differences on that resampled patch). The search is inverse-compositional
// Gauss-Newton on the six affine parameters, seeded by the frame-to-frame LK position and the
// previous image's warp, on the raw image (not CLAHE-equalized: that mapping changes from image
// to image), with the brightness of the patch matched by gain and offset at every step.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace vins::frontend {

/// Options of the affine search.
struct AffineRefinerParams {
  int window_px = 21;         ///< patch side [px] (odd, >= 5, <= AffineReference::kMaxWindowPx)
  bool checkerboard = false;  ///< use every other pixel of the patch (half the cost)
  int max_iterations = 10;    ///< Gauss-Newton steps [-]
  double epsilon_px = 0.003;  ///< stop when the centre moves less than this in a step [px]
  bool allow_avx2 = true;     ///< use the AVX2 sampling where the CPU has it (same results)
};

/// One track's reference patch. Immutable after build(); track() is const and thread-safe.
class AffineReference {
 public:
  static constexpr int kMaxWindowPx = 63;  ///< largest window_px
  static constexpr int kLanes = 8;         ///< samples per vector step (the padding unit)
  /// Takes the patch of the 8-bit image around uv. False (and unusable) when the patch or its
  /// gradient ring leaves the image, or the patch has too little texture.
  bool build(const cv::Mat& image, const Eigen::Vector2d& uv, const AffineRefinerParams& params);

  /// Whether build() succeeded.
  bool valid() const { return valid_; }

  /// Searches the 8-bit image for the patch, from the warp (A, t): reference offset d (pixels
  /// from the reference centre) appears at A d + t. On success updates A and t and returns
  /// true; false when the warp leaves the image, degenerates, or does not converge.
  bool track(const cv::Mat& image, const AffineRefinerParams& params, Eigen::Matrix2d* A,
             Eigen::Vector2d* t) const;

 private:
  /// Offset of steepest-descent image c in sd_.
  std::size_t plane(int c) const { return static_cast<std::size_t>(c * padded_); }

  int half_ = 0;
  bool valid_ = false;
  int count_ = 0;                       // samples of the patch
  int padded_ = 0;                      // count_ rounded up to kLanes
  std::vector<float> dx_, dy_;          // sample offsets from the centre [px], zero-padded
  std::vector<float> mask_;             // 1 for a sample, 0 for the padding
  std::vector<float> sd_;               // the six steepest-descent images, planar, zero-padded
  Eigen::Matrix<double, 6, 1> sd_sum_;  // sum of the steepest-descent images
  Eigen::Matrix<double, 6, 1> sd_t_;    // their sum weighted by the zero-mean template
  Eigen::Matrix<double, 6, 6> h_inv_;   // inverse Gauss-Newton Hessian
  double sigma_ = 0.0;                  // template standard deviation
};

}  // namespace vins::frontend
