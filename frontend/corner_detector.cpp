#include "frontend/corner_detector.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace vins::frontend {

CornerDetector::CornerDetector(int block_px, int tile_px) : block_px_(block_px), tile_px_(tile_px) {
  if (block_px < 3 || block_px % 2 == 0) throw std::invalid_argument("block_px must be odd, >= 3");
  if (tile_px < 8) throw std::invalid_argument("tile_px must be >= 8");
}

void CornerDetector::detect(const cv::Mat& img, const cv::Mat& mask, int max_corners,
                            double quality, double min_distance_px,
                            std::vector<cv::Point2f>* corners) {
  corners->clear();
  if (max_corners <= 0 || img.empty()) return;
  if (img.type() != CV_8UC1 || mask.type() != CV_8UC1 || mask.size() != img.size()) {
    throw std::invalid_argument("CornerDetector: need 8-bit single-channel image and mask");
  }
  const cv::Rect image_rect(0, 0, img.cols, img.rows);
  const cv::Rect inner(1, 1, img.cols - 2, img.rows - 2);  // candidates need 3x3 neighbours
  if (inner.width <= 0 || inner.height <= 0) return;
  eig_.create(img.size(), CV_32FC1);

  // 1. Min eigenvalue on tiles with free pixels. OpenCV's derivative filters read the parent
  //    image outside an ROI; the structure-tensor box filter does not, hence the margin.
  const int margin = block_px_ / 2 + 3;
  tiles_.clear();
  double best = 0.0;
  for (int y0 = 0; y0 < img.rows; y0 += tile_px_) {
    // Bands of full width (OpenCV's filters are much faster on wide ROIs), cropped to the
    // bounding box of their free pixels.
    const cv::Rect band = cv::Rect(0, y0, img.cols, tile_px_) & inner;
    if (band.empty()) continue;
    const cv::Rect free = cv::boundingRect(mask(band));  // of the non-zero pixels
    if (free.empty()) continue;
    const cv::Rect tile = free + band.tl();
    const cv::Rect padded = cv::Rect(tile.x - margin, tile.y - margin, tile.width + 2 * margin,
                                     tile.height + 2 * margin) &
                            image_rect;
    cv::cornerMinEigenVal(img(padded), tile_eig_, block_px_, 3);
    const cv::Rect keep =
        cv::Rect(tile.x - 1, tile.y - 1, tile.width + 2, tile.height + 2) & image_rect;
    tile_eig_(keep - padded.tl()).copyTo(eig_(keep));
    double tile_best = 0.0;
    cv::minMaxLoc(eig_(tile), nullptr, &tile_best, nullptr, nullptr, mask(tile));
    best = std::max(best, tile_best);
    tiles_.push_back(tile);
  }
  if (!(best > 0.0)) return;
  const float threshold = static_cast<float>(best * quality);

  // 2. Free pixels above the threshold that are 3x3 local maxima.
  candidates_.clear();
  for (const cv::Rect& tile : tiles_) {
    for (int y = tile.y; y < tile.y + tile.height; ++y) {
      const uchar* m = mask.ptr<uchar>(y);
      const float* up = eig_.ptr<float>(y - 1);
      const float* row = eig_.ptr<float>(y);
      const float* down = eig_.ptr<float>(y + 1);
      for (int x = tile.x; x < tile.x + tile.width; ++x) {
        const float v = row[x];
        if (m[x] == 0 || !(v > threshold)) continue;
        if (v < row[x - 1] || v < row[x + 1] || v < up[x - 1] || v < up[x] || v < up[x + 1] ||
            v < down[x - 1] || v < down[x] || v < down[x + 1]) {
          continue;
        }
        candidates_.push_back(Candidate{v, y, x});
      }
    }
  }
  const auto stronger = [](const Candidate& a, const Candidate& b) {
    if (a.value != b.value) return a.value > b.value;
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  };
  // Only the strongest few are usually needed: order a head first, the rest if it runs out.
  const std::size_t head =
      std::min(candidates_.size(), static_cast<std::size_t>(8 * max_corners + 64));
  std::nth_element(candidates_.begin(), candidates_.begin() + static_cast<std::ptrdiff_t>(head),
                   candidates_.end(), stronger);
  std::sort(candidates_.begin(), candidates_.begin() + static_cast<std::ptrdiff_t>(head), stronger);
  bool tail_sorted = head == candidates_.size();

  // 3. Greedy minimum distance on a grid of cells of side min_distance.
  const double min_d = std::max(min_distance_px, 0.0);
  const double min_d2 = min_d * min_d;
  const int cell = std::max(1, static_cast<int>(std::ceil(min_d)));
  const int gw = (img.cols + cell - 1) / cell, gh = (img.rows + cell - 1) / cell;
  std::vector<std::vector<cv::Point2f>> grid(static_cast<std::size_t>(gw) * gh);
  for (std::size_t i = 0; i < candidates_.size(); ++i) {
    if (i == head && !tail_sorted) {
      std::sort(candidates_.begin() + static_cast<std::ptrdiff_t>(head), candidates_.end(),
                stronger);
      tail_sorted = true;
    }
    const Candidate& c = candidates_[i];
    const int gx = c.x / cell, gy = c.y / cell;
    bool ok = true;
    if (min_d > 0.0) {
      for (int yy = std::max(0, gy - 1); ok && yy <= std::min(gh - 1, gy + 1); ++yy) {
        for (int xx = std::max(0, gx - 1); ok && xx <= std::min(gw - 1, gx + 1); ++xx) {
          for (const cv::Point2f& p : grid[static_cast<std::size_t>(yy) * gw + xx]) {
            const double dx = p.x - c.x, dy = p.y - c.y;
            if (dx * dx + dy * dy < min_d2) {
              ok = false;
              break;
            }
          }
        }
      }
    }
    if (!ok) continue;
    const cv::Point2f p(static_cast<float>(c.x), static_cast<float>(c.y));
    grid[static_cast<std::size_t>(gy) * gw + gx].push_back(p);
    corners->push_back(p);
    if (static_cast<int>(corners->size()) >= max_corners) break;
  }
}

}  // namespace vins::frontend
