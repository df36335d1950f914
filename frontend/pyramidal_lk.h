// Pyramidal Lucas-Kanade optical flow (Bouguet's coarse-to-fine scheme), in float on small
// patches, written so that its loops vectorize (one pass over 8 lanes per window row segment).
//
// Per point and level: the previous image is resampled bilinearly on the window plus a 1 px
// ring, and the Scharr derivatives are taken on that patch (bilinear resampling and the Scharr
// filter are both shift-invariant linear filters, so this equals resampling the derivatives of
// the image, away from the image border). Then Gauss-Newton steps on the translation: resample
// the next image at the current estimate, b = sum (J - I) grad I, step = -G^-1 b, until the
// step is shorter than epsilon_px or it oscillates (half a step back, as in OpenCV's LK).
//
// A point is lost on the base level when its window leaves the padded image, or when the
// structure tensor's mean smallest eigenvalue is below kMinEigenvaluePerPixel; on a coarser
// level it keeps its estimate and goes on (as in cv::calcOpticalFlowPyrLK).
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace vins::frontend {

/// Options of the LK search.
struct LkParameters {
  int window_px = 21;         ///< window side on the base level [px] (odd, >= 3)
  int coarse_window_px = 11;  ///< window side on the coarser levels [px] (odd, >= 3)
  int max_iterations = 30;    ///< Gauss-Newton steps per level [-]
  double epsilon_px = 0.01;   ///< stop when a step is shorter than this [px]
};

/// Smallest structure-tensor eigenvalue per window pixel below which a window is flat
/// [intensity^2 / px^2]: OpenCV's default minEigThreshold 1e-4, which is in units of
/// 1/1024 of these.
inline constexpr double kMinEigenvaluePerPixel = 1e-4 * 1024.0;

/// An 8-bit image pyramid whose levels carry a reflected border (BORDER_REFLECT_101) of
/// border() px, so that every window the LK search accepts can be read without a check.
class LkPyramid {
 public:
  /// Builds `levels` levels above gray (8-bit, one channel) by cv::pyrDown, fewer when a level
  /// would be no larger than min_side_px on a side (cv::buildOpticalFlowPyramid's rule for its
  /// window), each with a border of border_px; reuses the buffers of the previous build when
  /// the sizes match.
  void build(const cv::Mat& gray, int levels, int border_px, int min_side_px);

  /// Levels above the base image actually built.
  int top_level() const { return static_cast<int>(levels_.size()) - 1; }
  const cv::Mat& level(int l) const { return levels_[static_cast<std::size_t>(l)]; }
  int border_px() const { return border_; }

 private:
  std::vector<cv::Mat> buffers_;  // each level with its border
  std::vector<cv::Mat> levels_;   // views of the buffers without the border
  cv::Mat reduced_;               // the last pyrDown output, before its border
  int border_ = 0;
};

/// The search; holds reusable buffers (one per tracker, not thread-safe).
class PyramidalLk {
 public:
  /// Throws std::invalid_argument for even or too small windows, or non-positive limits.
  /// allow_avx2 = false forces the portable build of the kernels (the results are the same;
  /// the tests compare both).
  explicit PyramidalLk(const LkParameters& parameters, bool allow_avx2 = true);

  /// Border the pyramids handed to track() must have.
  int border_px() const;

  /// Tracks p0 (base-level pixels of from) into to, starting on top_level (at most both
  /// pyramids' top level) from the guesses in p1, which receive the results; status[i] = 1
  /// where the base level converged. Points lost with the coarse window get a second search
  /// with the base window on every level.
  void track(const LkPyramid& from, const LkPyramid& to, int top_level,
             const std::vector<cv::Point2f>& p0, std::vector<cv::Point2f>* p1,
             std::vector<std::uint8_t>* status);

 private:
  /// All levels from top_level down for one point with the given windows; false if lost on
  /// the base level.
  bool track_point(const LkPyramid& from, const LkPyramid& to, int top_level, int coarse_side,
                   cv::Point2f p0, cv::Point2f* p1);
  /// One level: p (previous image) and *q (next image) are window centres on that level.
  bool track_level(const cv::Mat& prev, const cv::Mat& next, int side, cv::Point2f p,
                   cv::Point2f* q);
  /// track_level's body, with the pixel loads of Pixels.
  template <class Pixels>
  bool level(const cv::Mat& prev, const cv::Mat& next, int side, cv::Point2f p, cv::Point2f* q);
  /// level() compiled for AVX2.
  bool level_avx2(const cv::Mat& prev, const cv::Mat& next, int side, cv::Point2f p,
                  cv::Point2f* q);

  LkParameters parameters_;
  bool avx2_ = false;           // the CPU has AVX2: level_avx2
  std::vector<float> patch_;    // resampled previous image: (side + 2) rows of stride_ + 8
  std::vector<float> value_;    // window values, side rows of stride_
  std::vector<float> gx_, gy_;  // window derivatives, zero beyond side in each row
};

}  // namespace vins::frontend
