// Contrast-limited adaptive histogram equalization of 8-bit images, the output of OpenCV's
// cv::CLAHE (same clip limit, tile grid, clipping, redistribution, LUT rounding and bilinear
// blend of the four neighbouring tile LUTs in the same float arithmetic), computed faster: the
// four LUT entries a pixel needs are packed into one 32-bit word per (tile pair, grey value), so
// a pixel costs one table load, and the blend runs 8 (AVX2 where the CPU has it, no FMA) or 4
// (SSE2) pixels at a time. Images whose size is not a multiple of the tile grid are passed to
// cv::CLAHE.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace vins::frontend {

/// CLAHE with reusable buffers (one per tracker; not thread-safe).
class Clahe {
 public:
  /// clip_limit as OpenCV's clipLimit (> 0); tiles per image side (>= 1).
  Clahe(double clip_limit, int tiles);

  /// dst = CLAHE(src) for an 8-bit single-channel src (dst is (re)allocated; must not be src).
  void apply(const cv::Mat& src, cv::Mat* dst);

 private:
  void tile_luts(const cv::Mat& src, int tile_w, int tile_h);

  double clip_limit_;
  int tiles_;
  cv::Ptr<cv::CLAHE> fallback_;           // for sizes that are not multiples of the grid
  std::vector<std::uint8_t> luts_;        // [tile row][tile column][256]
  std::vector<std::uint32_t> packed_;     // [row pair][column pair][256]: 4 LUT entries
  std::vector<int> hist_;                 // [tile column][2][256] for one row of tiles
  std::vector<int> column_offset_;        // per image column: column pair * 256
  std::vector<float> wx_, wx1_;           // per image column: right and left weights
  std::vector<std::uint32_t> row_words_;  // one image row of packed LUT words
};

}  // namespace vins::frontend
