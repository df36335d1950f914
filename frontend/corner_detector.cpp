#include "frontend/corner_detector.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

// The row kernels below are also compiled for AVX2 (chosen at run time where the CPU has it):
// the same operations 8 floats at a time instead of 4, no FMA, so the results are identical.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define VINS_ROW_KERNEL __attribute__((target_clones("avx2", "default")))
#else
#define VINS_ROW_KERNEL
#endif
#define VINS_ROW_INLINE inline __attribute__((always_inline))

namespace vins::frontend {
namespace {

int reflect101(int p, int len) {
  if (p >= 0 && p < len) return p;
  return cv::borderInterpolate(p, len, cv::BORDER_REFLECT_101);
}

/// acc[i] |= m[i] for n bytes.
VINS_ROW_KERNEL void or_row(const uchar* __restrict m, int n, uchar* __restrict acc) {
  for (int i = 0; i < n; ++i) acc[i] |= m[i];
}

/// h[o] = sum of c[o .. o + block - 1] for the three planes xx, xy, yy of sums (stride width).
VINS_ROW_INLINE void block_sums(const float* __restrict sums, int width, int n, int block,
                                float* __restrict hxx, float* __restrict hxy,
                                float* __restrict hyy) {
  const float* cxx = sums;
  const float* cxy = sums + width;
  const float* cyy = sums + 2 * width;
  for (int o = 0; o < n; ++o) {
    hxx[o] = cxx[o];
    hxy[o] = cxy[o];
    hyy[o] = cyy[o];
  }
  for (int t = 1; t < block; ++t) {
    for (int o = 0; o < n; ++o) {
      hxx[o] += cxx[o + t];
      hxy[o] += cxy[o + t];
      hyy[o] += cyy[o + t];
    }
  }
}

/// Min eigenvalue of [[xx, xy], [xy, yy]] / 2 per element, in OpenCV's formula.
VINS_ROW_INLINE void min_eigenvalue_row(const float* __restrict hxx, const float* __restrict hxy,
                                        const float* __restrict hyy, int n, float* __restrict out) {
  for (int o = 0; o < n; ++o) {
    const float a = 0.5F * hxx[o], b = hxy[o], c = 0.5F * hyy[o];
    out[o] = (a + c) - std::sqrt((a - c) * (a - c) + b * b);
  }
}

/// 3x3 Sobel derivatives of the middle row r1 at columns [x0, x1] (no border handling).
VINS_ROW_INLINE void sobel_row(const uchar* __restrict r0, const uchar* __restrict r1,
                               const uchar* __restrict r2, int x0, int x1, int* __restrict dx,
                               int* __restrict dy) {
  for (int x = x0; x <= x1; ++x) {
    dx[x - x0] = (r0[x + 1] - r0[x - 1]) + 2 * (r1[x + 1] - r1[x - 1]) + (r2[x + 1] - r2[x - 1]);
    dy[x - x0] = (r2[x - 1] + 2 * r2[x] + r2[x + 1]) - (r0[x - 1] + 2 * r0[x] + r0[x + 1]);
  }
}

/// Products xx, xy, yy of n gradients (integer valued, exact in float) into the ring row p
/// (planes of stride width), and the running column sums v (same layout) moved from the row p
/// held before to the new one: exact, all values are integers below 2^24.
VINS_ROW_INLINE void accumulate_products(const int* __restrict dx, const int* __restrict dy, int n,
                                         int width, float* __restrict p, float* __restrict v) {
  for (int j = 0; j < n; ++j) {
    const float fx = static_cast<float>(dx[j]), fy = static_cast<float>(dy[j]);
    const float xx = fx * fx, xy = fx * fy, yy = fy * fy;
    v[j] += xx - p[j];
    v[width + j] += xy - p[width + j];
    v[2 * width + j] += yy - p[2 * width + j];
    p[j] = xx;
    p[width + j] = xy;
    p[2 * width + j] = yy;
  }
}

/// Max of v over the n elements where m is non-zero (0 if none is larger).
VINS_ROW_KERNEL float masked_max(const uchar* __restrict m, const float* __restrict v, int n) {
  float best = 0.0F;
  for (int i = 0; i < n; ++i) {
    const float x = v[i] * static_cast<float>(m[i] != 0);  // v finite: exactly v or 0
    best = std::max(best, x);
  }
  return best;
}

/// Whether any of the n bytes is non-zero.
bool any_set(const uchar* m, int n) {
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    std::uint64_t w;
    std::memcpy(&w, m + i, sizeof(w));
    if (w != 0) return true;
  }
  for (; i < n; ++i) {
    if (m[i] != 0) return true;
  }
  return false;
}

/// flags[i] = 1 where m[i] != 0, row[i] > threshold and row[i] >= its 8 neighbours (row pointers
/// may be read at [-1] and [n]).
VINS_ROW_KERNEL void local_maxima(const uchar* __restrict m, const float* __restrict up,
                                  const float* __restrict row, const float* __restrict down, int n,
                                  float threshold, uchar* __restrict flags) {
  for (int i = 0; i < n; ++i) {
    const float v = row[i];
    const bool keep = (m[i] != 0) & (v > threshold) & (v >= row[i - 1]) & (v >= row[i + 1]) &
                      (v >= up[i - 1]) & (v >= up[i]) & (v >= up[i + 1]) & (v >= down[i - 1]) &
                      (v >= down[i]) & (v >= down[i + 1]);
    flags[i] = keep ? 1 : 0;
  }
}

/// What eigen_rows works on: the rect r of img (inside it), its gradient columns [g0, g1] (of
/// which [lo, hi] need no reflection), the product-column map and the buffers.
struct EigenRows {
  const cv::Mat* img;
  cv::Rect r;
  int block, g0, g1, lo, hi;
  const int* column;       // product column -> gradient index
  int *dx, *dy;            // one gradient row, g1 - g0 + 1
  float* products;         // ring of block rows of (xx, xy, yy) planes, 3 x width each
  float* sums;             // running sums of the ring's rows, 3 x width
  float *hxx, *hxy, *hyy;  // block sums of one output row, r.width each
  cv::Mat* eig;            // output
};

/// The min-eigenvalue rows of one rect in one pass over its product rows: Sobel, products into
/// the ring while the column sums follow them (exact: integer values below 2^24, the same sums
/// as adding the block rows), then the horizontal block sums and the eigenvalue.
VINS_ROW_KERNEL void eigen_rows(const EigenRows& e) {
  const cv::Mat& img = *e.img;
  const cv::Rect& r = e.r;
  const int half = e.block / 2;
  const int width = r.width + 2 * half;
  const int cols = img.cols, rows = img.rows;
  const int gw = e.g1 - e.g0 + 1;
  const int j0 = e.g0 - (r.x - half);  // product column of image column g0
  std::fill(e.products, e.products + static_cast<std::size_t>(3 * width * e.block), 0.0F);
  std::fill(e.sums, e.sums + static_cast<std::size_t>(3 * width), 0.0F);
  const int product_rows = r.height + 2 * half;
  for (int k = 0; k < product_rows; ++k) {
    // 3x3 Sobel derivatives of image row py (reflect-101 image border).
    const int py = reflect101(r.y - half + k, rows);
    const uchar* r0 = img.ptr<uchar>(reflect101(py - 1, rows));
    const uchar* r1 = img.ptr<uchar>(py);
    const uchar* r2 = img.ptr<uchar>(reflect101(py + 1, rows));
    int* dx = e.dx;
    int* dy = e.dy;
    if (e.lo <= e.hi) sobel_row(r0, r1, r2, e.lo, e.hi, dx + (e.lo - e.g0), dy + (e.lo - e.g0));
    const auto edge_gradient = [&](int x) {
      const int xl = reflect101(x - 1, cols), xr = reflect101(x + 1, cols);
      dx[x - e.g0] = (r0[xr] - r0[xl]) + 2 * (r1[xr] - r1[xl]) + (r2[xr] - r2[xl]);
      dy[x - e.g0] = (r2[xl] + 2 * r2[x] + r2[xr]) - (r0[xl] + 2 * r0[x] + r0[xr]);
    };
    for (int x = e.g0; x <= std::min(e.g1, e.lo - 1); ++x) edge_gradient(x);
    for (int x = std::max(e.g0, e.hi + 1); x <= e.g1; ++x) edge_gradient(x);

    // Products into the ring row this image row replaces; columns outside [g0, g1] are
    // reflected (the box filter's reflect-101 border).
    float* p = e.products + static_cast<std::size_t>(3 * width * (k % e.block));
    accumulate_products(dx, dy, gw, width, p + j0, e.sums + j0);
    for (int j = 0; j < width; ++j) {
      if (j == j0) j += gw;  // skip the contiguous part
      if (j >= width) break;
      const float fx = static_cast<float>(dx[e.column[j]]);
      const float fy = static_cast<float>(dy[e.column[j]]);
      const float xx = fx * fx, xy = fx * fy, yy = fy * fy;
      e.sums[j] += xx - p[j];
      e.sums[width + j] += xy - p[width + j];
      e.sums[2 * width + j] += yy - p[2 * width + j];
      p[j] = xx;
      p[width + j] = xy;
      p[2 * width + j] = yy;
    }
    if (k < 2 * half) continue;

    // Output row k - 2 half: block sums along the row, then the eigenvalue.
    block_sums(e.sums, width, r.width, e.block, e.hxx, e.hxy, e.hyy);
    min_eigenvalue_row(e.hxx, e.hxy, e.hyy, r.width, e.eig->ptr<float>(r.y + k - 2 * half) + r.x);
  }
}

}  // namespace

CornerDetector::CornerDetector(int block_px, int cell_px) : block_px_(block_px), cell_px_(cell_px) {
  if (block_px < 3 || block_px % 2 == 0) throw std::invalid_argument("block_px must be odd, >= 3");
  if (cell_px < 4) throw std::invalid_argument("cell_px must be >= 4");
}

void CornerDetector::min_eigenvalues(const cv::Mat& img, const cv::Rect& rect, cv::Mat* eig) {
  if (img.type() != CV_8UC1) throw std::invalid_argument("CornerDetector: need an 8-bit image");
  const cv::Rect r = rect & cv::Rect(0, 0, img.cols, img.rows);
  if (r.empty()) return;
  eig->create(img.size(), CV_32FC1);
  const int half = block_px_ / 2;
  const int width = r.width + 2 * half;  // product columns
  const int cols = img.cols;
  // Gradients are needed on the in-image columns [g0, g1]; product columns outside the image
  // reuse the reflected in-image products (the box filter's reflect-101 border).
  const int g0 = std::max(0, r.x - half), g1 = std::min(cols - 1, r.x + r.width - 1 + half);
  const int gw = g1 - g0 + 1;
  column_.resize(static_cast<std::size_t>(width));
  for (int j = 0; j < width; ++j) {
    const int x = r.x - half + j;
    column_[j] = (x >= g0 && x <= g1 ? x : std::clamp(reflect101(x, cols), g0, g1)) - g0;
  }
  dx_.resize(static_cast<std::size_t>(gw));
  dy_.resize(static_cast<std::size_t>(gw));
  products_.resize(static_cast<std::size_t>(3 * width * block_px_));
  sums_.resize(static_cast<std::size_t>(3 * width));
  hxx_.resize(static_cast<std::size_t>(r.width));
  hxy_.resize(static_cast<std::size_t>(r.width));
  hyy_.resize(static_cast<std::size_t>(r.width));

  const int lo = std::max(g0, 1), hi = std::min(g1, cols - 2);  // no column reflection inside
  eigen_rows(EigenRows{&img, r, block_px_, g0, g1, lo, hi, column_.data(), dx_.data(), dy_.data(),
                       products_.data(), sums_.data(), hxx_.data(), hxy_.data(), hyy_.data(), eig});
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

  // 1. Runs of cells holding free pixels, per row of cells; min eigenvalue on each run + 1 px.
  rects_.clear();
  const int cells_x = (inner.width + cell_px_ - 1) / cell_px_;
  std::vector<uchar> active(static_cast<std::size_t>(cells_x));
  band_or_.resize(static_cast<std::size_t>(inner.width));
  for (int y0 = inner.y; y0 < inner.y + inner.height; y0 += cell_px_) {
    const int y1 = std::min(y0 + cell_px_, inner.y + inner.height);
    std::fill(band_or_.begin(), band_or_.end(), 0);
    for (int y = y0; y < y1; ++y)
      or_row(mask.ptr<uchar>(y) + inner.x, inner.width, band_or_.data());
    for (int c = 0; c < cells_x; ++c) {
      const int x0 = c * cell_px_, x1 = std::min(x0 + cell_px_, inner.width);
      active[c] = any_set(band_or_.data() + x0, x1 - x0) ? 1 : 0;
    }
    for (int c = 0; c < cells_x;) {
      if (!active[c]) {
        ++c;
        continue;
      }
      int e = c;
      while (e < cells_x && active[e]) ++e;
      const int x0 = inner.x + c * cell_px_;
      const int x1 = std::min(inner.x + e * cell_px_, inner.x + inner.width);
      rects_.emplace_back(x0, y0, x1 - x0, y1 - y0);
      c = e;
    }
  }
  double best = 0.0;
  for (const cv::Rect& rect : rects_) {
    min_eigenvalues(img, cv::Rect(rect.x - 1, rect.y - 1, rect.width + 2, rect.height + 2), &eig_);
    for (int y = rect.y; y < rect.y + rect.height; ++y) {
      const float row_best =
          masked_max(mask.ptr<uchar>(y) + rect.x, eig_.ptr<float>(y) + rect.x, rect.width);
      best = std::max(best, static_cast<double>(row_best));
    }
  }
  if (!(best > 0.0)) return;
  const float threshold = static_cast<float>(best * quality);

  // 2. Free pixels above the threshold that are 3x3 local maxima.
  candidates_.clear();
  for (const cv::Rect& rect : rects_) {
    flags_.resize(static_cast<std::size_t>(rect.width));
    for (int y = rect.y; y < rect.y + rect.height; ++y) {
      const float* row = eig_.ptr<float>(y);
      local_maxima(mask.ptr<uchar>(y) + rect.x, eig_.ptr<float>(y - 1) + rect.x, row + rect.x,
                   eig_.ptr<float>(y + 1) + rect.x, rect.width, threshold, flags_.data());
      for (int i = 0; i < rect.width; ++i) {
        if (i + 8 <= rect.width && !any_set(flags_.data() + i, 8)) {
          i += 7;
          continue;
        }
        if (flags_[i] != 0) candidates_.push_back(Candidate{row[rect.x + i], y, rect.x + i});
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
