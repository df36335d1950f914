// Shi-Tomasi corner detection restricted to the free part of a mask: the corners of
// cv::goodFeaturesToTrack(img, ..., mask, block, false) (threshold relative to the best free
// pixel, 3x3 non-maximum suppression, strongest first, min distance), but the min eigenvalue is
// evaluated only on the cells of the image that hold free pixels (plus a 1 px margin for the
// suppression), in exact integer-valued float sums (OpenCV's own rounding may order two corners
// of almost equal strength the other way).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace vins::frontend {

/// Reusable buffers and parameters of the detector (one per tracker; not thread-safe).
class CornerDetector {
 public:
  /// block_px: structure-tensor window (odd, >= 3); cell_px: side of the evaluation cells.
  explicit CornerDetector(int block_px = 3, int cell_px = 8);

  /// Up to max_corners corners of the 8-bit image img where mask (8-bit, same size) is
  /// non-zero, with min eigenvalue > quality * (best free pixel), pairwise at least
  /// min_distance_px apart, strongest first (ties by row, then column). Pixels within 1 px of
  /// the image edge are never returned.
  void detect(const cv::Mat& img, const cv::Mat& mask, int max_corners, double quality,
              double min_distance_px, std::vector<cv::Point2f>* corners);

  /// Min eigenvalue of the block_px structure tensor of 3x3 Sobel derivatives (OpenCV's
  /// cornerMinEigenVal up to a constant factor, reflect-101 borders) on rect of img, written to
  /// the same pixels of eig (CV_32FC1, img's size; allocated if needed).
  void min_eigenvalues(const cv::Mat& img, const cv::Rect& rect, cv::Mat* eig);

 private:
  int block_px_;
  int cell_px_;
  cv::Mat eig_;                         // min eigenvalue, valid on the evaluated rects (+1 px)
  std::vector<cv::Rect> rects_;         // runs of cells with free pixels, inside the inner image
  std::vector<int> dx_, dy_;            // one gradient row
  std::vector<float> products_;         // ring of block_px rows of (xx, xy, yy) products
  std::vector<float> sums_;             // (xx, xy, yy) column sums over the block rows
  std::vector<float> hxx_, hxy_, hyy_;  // block sums (columns and rows)
  std::vector<uchar> flags_;            // local maxima of one row
  std::vector<uchar> band_or_;          // OR of the mask rows of one row of cells
  std::vector<int> column_;             // product column -> image column (reflect-101)
  struct Candidate {
    float value;
    int y, x;
  };
  std::vector<Candidate> candidates_;
};

}  // namespace vins::frontend
