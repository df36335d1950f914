// Shi-Tomasi corner detection restricted to the free part of a mask, evaluated tile by tile:
// the same corners as cv::goodFeaturesToTrack(img, ..., mask, block, false) (threshold relative
// to the best free pixel, 3x3 non-maximum suppression, strongest first, min distance), but
// evaluated only on the bounding boxes of the free pixels of horizontal bands.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace vins::frontend {

/// Reusable buffers and parameters of the detector (one per tracker; not thread-safe).
class CornerDetector {
 public:
  /// block_px: structure-tensor window (odd, >= 3); band_px: height of the evaluation bands.
  explicit CornerDetector(int block_px = 3, int band_px = 48);

  /// Up to max_corners corners of the 8-bit image img where mask (8-bit, same size) is
  /// non-zero, with min eigenvalue > quality * (best free pixel), pairwise at least
  /// min_distance_px apart, strongest first (ties by row, then column). Pixels within 1 px of
  /// the image edge are never returned.
  void detect(const cv::Mat& img, const cv::Mat& mask, int max_corners, double quality,
              double min_distance_px, std::vector<cv::Point2f>* corners);

 private:
  int block_px_;
  int tile_px_;
  cv::Mat eig_;       // min eigenvalue, valid on evaluated tiles (+1 px)
  cv::Mat tile_eig_;  // scratch
  std::vector<cv::Rect> tiles_;
  struct Candidate {
    float value;
    int y, x;
  };
  std::vector<Candidate> candidates_;
};

}  // namespace vins::frontend
