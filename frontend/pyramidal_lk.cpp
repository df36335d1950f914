#include "frontend/pyramidal_lk.h"

#include "frontend/cpu_features.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

// One level's search is compiled twice: portable, and for AVX2 (chosen at run time where the
// CPU has it). The kernels work on 8 independent float lanes in the same order either way and
// AVX2 brings no FMA, so both give bit-identical results.
#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define VINS_LK_AVX2 1
#endif
#define VINS_LK_INLINE inline __attribute__((always_inline))

namespace vins::frontend {
namespace {

constexpr int kLanes = 8;

int round_up(int n) { return (n + kLanes - 1) / kLanes * kLanes; }

/// Row stride of the window arrays for a window side.
int window_stride(int side) { return round_up(side); }

/// Row stride of the resampled patch (window + 1 px ring + the lanes of the last segment).
int patch_stride(int side) { return window_stride(side) + kLanes; }

struct Bilinear {
  float w00, w01, w10, w11;
};

Bilinear weights(float ax, float ay) {
  return Bilinear{(1.0F - ax) * (1.0F - ay), ax * (1.0F - ay), (1.0F - ax) * ay, ax * ay};
}

// Eight float lanes (GCC/Clang vector extension): one AVX register, or two SSE ones.
typedef float F8 __attribute__((vector_size(32)));
typedef unsigned char U8x8 __attribute__((vector_size(8)));
typedef int I8 __attribute__((vector_size(32)));

VINS_LK_INLINE F8 load(const float* p) {
  F8 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}

/// Eight pixels as floats, portable (exact: integers below 2^24).
struct GenericPixels {
  VINS_LK_INLINE static F8 load(const uchar* p) {
    U8x8 v;
    std::memcpy(&v, p, sizeof(v));
    return __builtin_convertvector(__builtin_convertvector(v, I8), F8);
  }
};

#if defined(VINS_LK_AVX2)
/// Eight pixels as floats with AVX2's widening load (the same values).
struct Avx2Pixels {
  __attribute__((target("avx2"))) static F8 load(const uchar* p) {
    const __m256 f = _mm256_cvtepi32_ps(
        _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))));
    F8 v;
    std::memcpy(&v, &f, sizeof(v));
    return v;
  }
};
#endif

VINS_LK_INLINE void store(float* p, F8 v) { std::memcpy(p, &v, sizeof(v)); }

VINS_LK_INLINE F8 splat(float x) { return F8{} + x; }

/// out[c] = bilinear sample between rows a, b at columns c, c + 1, for c < n (n a multiple of
/// kLanes).
template <class Pixels>
VINS_LK_INLINE void resample_row(const uchar* __restrict a, const uchar* __restrict b, int n,
                                 Bilinear w, float* __restrict out) {
  const F8 w00 = splat(w.w00), w01 = splat(w.w01), w10 = splat(w.w10), w11 = splat(w.w11);
  for (int c = 0; c < n; c += kLanes) {
    store(out + c, (w00 * Pixels::load(a + c) + w01 * Pixels::load(a + c + 1)) +
                       (w10 * Pixels::load(b + c) + w11 * Pixels::load(b + c + 1)));
  }
}

/// Scharr derivatives (normalized to intensity per px) and values of the middle row m of
/// three patch rows, at patch columns c + 1 for c < n (n a multiple of kLanes).
VINS_LK_INLINE void scharr_row(const float* __restrict u, const float* __restrict m,
                               const float* __restrict d, int n, float* __restrict gx,
                               float* __restrict gy, float* __restrict v) {
  const F8 k3 = splat(3.0F / 32.0F), k10 = splat(10.0F / 32.0F);
  for (int c = 0; c < n; c += kLanes) {
    const F8 u0 = load(u + c), u1 = load(u + c + 1), u2 = load(u + c + 2);
    const F8 d0 = load(d + c), d1 = load(d + c + 1), d2 = load(d + c + 2);
    store(gx + c, k3 * ((u2 - u0) + (d2 - d0)) + k10 * (load(m + c + 2) - load(m + c)));
    store(gy + c, k3 * ((d0 - u0) + (d2 - u2)) + k10 * (d1 - u1));
    store(v + c, load(m + c + 1));
  }
}

/// Sums of gx^2, gx gy, gy^2 over n values (n a multiple of kLanes), per lane.
VINS_LK_INLINE void tensor_sums(const float* __restrict gx, const float* __restrict gy, int n,
                                F8* __restrict xx, F8* __restrict xy, F8* __restrict yy) {
  for (int k = 0; k < n; k += kLanes) {
    const F8 x = load(gx + k), y = load(gy + k);
    *xx += x * x;
    *xy += x * y;
    *yy += y * y;
  }
}

/// Sums of (J - v) gx and (J - v) gy over one window row of n values (a multiple of kLanes),
/// per lane, J the bilinear sample of the next image between rows a, b.
template <class Pixels>
VINS_LK_INLINE void mismatch_row(const uchar* __restrict a, const uchar* __restrict b, int n,
                                 Bilinear w, const float* __restrict v, const float* __restrict gx,
                                 const float* __restrict gy, F8* __restrict bx, F8* __restrict by) {
  const F8 w00 = splat(w.w00), w01 = splat(w.w01), w10 = splat(w.w10), w11 = splat(w.w11);
  for (int c = 0; c < n; c += kLanes) {
    const F8 j = (w00 * Pixels::load(a + c) + w01 * Pixels::load(a + c + 1)) +
                 (w10 * Pixels::load(b + c) + w11 * Pixels::load(b + c + 1));
    const F8 e = j - load(v + c);
    *bx += e * load(gx + c);
    *by += e * load(gy + c);
  }
}

VINS_LK_INLINE double lane_sum(F8 s) {
  double total = 0.0;
  for (int l = 0; l < kLanes; ++l) total += static_cast<double>(s[l]);
  return total;
}

/// Pointer to pixel (x, y) of a padded level (x, y may be negative, down to -border).
const uchar* pixel(const cv::Mat& img, int x, int y) {
  return img.data + static_cast<std::ptrdiff_t>(y) * static_cast<std::ptrdiff_t>(img.step[0]) + x;
}

/// Window origin floor(centre - half) in integers and its fractional part; false if the
/// origin is outside [-side, size) (OpenCV's test), or not finite.
bool window_origin(cv::Point2f centre, int side, const cv::Mat& img, int* x0, int* y0, float* ax,
                   float* ay) {
  const float half = 0.5F * static_cast<float>(side - 1);
  const float x = centre.x - half, y = centre.y - half;
  const float fx = std::floor(x), fy = std::floor(y);
  if (!(fx >= static_cast<float>(-side) && fx < static_cast<float>(img.cols) &&
        fy >= static_cast<float>(-side) && fy < static_cast<float>(img.rows))) {
    return false;
  }
  *x0 = static_cast<int>(fx);
  *y0 = static_cast<int>(fy);
  *ax = x - fx;
  *ay = y - fy;
  return true;
}

}  // namespace

void LkPyramid::build(const cv::Mat& gray, int levels, int border_px, int min_side_px) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    throw std::invalid_argument("LkPyramid: need a non-empty 8-bit single-channel image");
  }
  if (levels < 0 || border_px < 1) throw std::invalid_argument("LkPyramid: bad levels or border");
  border_ = border_px;
  const auto add_level = [&](std::size_t l, const cv::Mat& img) {
    if (buffers_.size() <= l) buffers_.resize(l + 1);
    cv::copyMakeBorder(img, buffers_[l], border_px, border_px, border_px, border_px,
                       cv::BORDER_REFLECT_101 | cv::BORDER_ISOLATED);
    levels_.resize(l + 1);
    levels_[l] = buffers_[l](cv::Rect(border_px, border_px, img.cols, img.rows));
  };
  add_level(0, gray);
  for (int l = 1; l <= levels; ++l) {
    const cv::Mat& prev = levels_[static_cast<std::size_t>(l - 1)];
    const cv::Size size((prev.cols + 1) / 2, (prev.rows + 1) / 2);
    if (size.width <= min_side_px || size.height <= min_side_px) break;
    cv::pyrDown(prev, reduced_, size);
    add_level(static_cast<std::size_t>(l), reduced_);
  }
}

PyramidalLk::PyramidalLk(const LkParameters& parameters, bool allow_avx2)
    : parameters_(parameters) {
#if defined(VINS_LK_AVX2)
  avx2_ = allow_avx2 && cpu_has_avx2();
#else
  (void)allow_avx2;
#endif
  const auto odd_window = [](int side) { return side >= 3 && side % 2 == 1; };
  if (!odd_window(parameters_.window_px) || !odd_window(parameters_.coarse_window_px)) {
    throw std::invalid_argument("PyramidalLk: windows must be odd and >= 3 px");
  }
  if (parameters_.max_iterations < 1 || !(parameters_.epsilon_px > 0.0)) {
    throw std::invalid_argument("PyramidalLk: need max_iterations >= 1 and epsilon_px > 0");
  }
}

int PyramidalLk::border_px() const {
  // Reads reach from origin - 1 >= -side - 1 to origin + patch_stride < size + patch_stride.
  const int side = std::max(parameters_.window_px, parameters_.coarse_window_px);
  return patch_stride(side) + 2;
}

void PyramidalLk::track(const LkPyramid& from, const LkPyramid& to, int top_level,
                        const std::vector<cv::Point2f>& p0, std::vector<cv::Point2f>* p1,
                        std::vector<std::uint8_t>* status) {
  if (p1->size() != p0.size()) throw std::invalid_argument("PyramidalLk: need one guess per point");
  if (from.border_px() < border_px() || to.border_px() < border_px()) {
    throw std::invalid_argument("PyramidalLk: pyramid border too small");
  }
  const int top = std::max(0, std::min({top_level, from.top_level(), to.top_level()}));
  status->assign(p0.size(), 0);
  for (std::size_t i = 0; i < p0.size(); ++i) {
    const cv::Point2f guess = (*p1)[i];
    cv::Point2f q = guess;
    bool ok = track_point(from, to, top, parameters_.coarse_window_px, p0[i], &q);
    if (!ok && top > 0 && parameters_.coarse_window_px != parameters_.window_px) {
      q = guess;
      ok = track_point(from, to, top, parameters_.window_px, p0[i], &q);
    }
    (*p1)[i] = q;
    (*status)[i] = ok ? 1 : 0;
  }
}

bool PyramidalLk::track_point(const LkPyramid& from, const LkPyramid& to, int top_level,
                              int coarse_side, cv::Point2f p0, cv::Point2f* p1) {
  cv::Point2f q = *p1 * (1.0F / static_cast<float>(1 << top_level));
  bool ok = false;
  for (int level = top_level; level >= 0; --level) {
    const float scale = 1.0F / static_cast<float>(1 << level);
    const int side = level == 0 ? parameters_.window_px : coarse_side;
    ok = track_level(from.level(level), to.level(level), side, p0 * scale, &q);
    if (level > 0) q *= 2.0F;
  }
  *p1 = q;
  return ok;
}

#if defined(VINS_LK_AVX2)
__attribute__((target("avx2"), flatten)) bool PyramidalLk::level_avx2(const cv::Mat& prev,
                                                                      const cv::Mat& next, int side,
                                                                      cv::Point2f p,
                                                                      cv::Point2f* q) {
  return level<Avx2Pixels>(prev, next, side, p, q);
}
#endif

bool PyramidalLk::track_level(const cv::Mat& prev, const cv::Mat& next, int side, cv::Point2f p,
                              cv::Point2f* q) {
#if defined(VINS_LK_AVX2)
  if (avx2_) return level_avx2(prev, next, side, p, q);
#endif
  return level<GenericPixels>(prev, next, side, p, q);
}

template <class Pixels>
bool PyramidalLk::level(const cv::Mat& prev, const cv::Mat& next, int side, cv::Point2f p,
                        cv::Point2f* q) {
  int x0 = 0, y0 = 0;
  float ax = 0.0F, ay = 0.0F;
  if (!window_origin(p, side, prev, &x0, &y0, &ax, &ay)) return false;

  // The previous image on the window and a 1 px ring: patch row r, column c is the sample
  // at window offset (c - 1, r - 1).
  const int stride = window_stride(side);
  const int pstride = patch_stride(side);
  patch_.resize(static_cast<std::size_t>((side + 2) * pstride));
  value_.resize(static_cast<std::size_t>(side * stride));
  gx_.resize(value_.size());
  gy_.resize(value_.size());
  const Bilinear wp = weights(ax, ay);
  for (int r = 0; r < side + 2; ++r) {
    resample_row<Pixels>(pixel(prev, x0 - 1, y0 - 1 + r), pixel(prev, x0 - 1, y0 + r), pstride, wp,
                         patch_.data() + static_cast<std::size_t>(r * pstride));
  }
  // Window pixels whose sample lies outside the image (in the reflected border) carry no
  // weight: the reflection moves against the image, which would bias the search (OpenCV pads
  // its derivative images with zeros for the same reason).
  const int c_lo = std::max(0, -x0);
  const int c_hi = std::min(side, prev.cols - 1 - x0 + (ax > 0.0F ? 0 : 1));  // exclusive
  const int r_lo = std::max(0, -y0);
  const int r_hi = std::min(side, prev.rows - 1 - y0 + (ay > 0.0F ? 0 : 1));
  for (int r = 0; r < side; ++r) {
    const float* u = patch_.data() + static_cast<std::size_t>(r * pstride);
    const std::size_t o = static_cast<std::size_t>(r * stride);
    float* gx = gx_.data() + o;
    float* gy = gy_.data() + o;
    scharr_row(u, u + pstride, u + 2 * pstride, stride, gx, gy, value_.data() + o);
    const bool inside = r >= r_lo && r < r_hi;
    for (int c = 0; c < stride; ++c) {
      if (!inside || c < c_lo || c >= c_hi) gx[c] = gy[c] = 0.0F;
    }
  }
  F8 sxx{}, sxy{}, syy{};
  tensor_sums(gx_.data(), gy_.data(), side * stride, &sxx, &sxy, &syy);
  const double a11 = lane_sum(sxx), a12 = lane_sum(sxy), a22 = lane_sum(syy);
  const double area = static_cast<double>(side) * side;
  const double min_eig =
      (a11 + a22 - std::sqrt((a11 - a22) * (a11 - a22) + 4.0 * a12 * a12)) / (2.0 * area);
  const double det = a11 * a22 - a12 * a12;
  if (!(min_eig >= kMinEigenvaluePerPixel) || !(det > 0.0)) return false;

  const double eps2 = parameters_.epsilon_px * parameters_.epsilon_px;
  cv::Point2f prev_step(0.0F, 0.0F);
  for (int it = 0; it < parameters_.max_iterations; ++it) {
    int jx = 0, jy = 0;
    float bx_frac = 0.0F, by_frac = 0.0F;
    if (!window_origin(*q, side, next, &jx, &jy, &bx_frac, &by_frac)) return false;
    const Bilinear wq = weights(bx_frac, by_frac);
    F8 bx{}, by{};
    for (int r = 0; r < side; ++r) {
      const std::size_t o = static_cast<std::size_t>(r * stride);
      mismatch_row<Pixels>(pixel(next, jx, jy + r), pixel(next, jx, jy + r + 1), stride, wq,
                           value_.data() + o, gx_.data() + o, gy_.data() + o, &bx, &by);
    }
    const double b1 = lane_sum(bx), b2 = lane_sum(by);
    const cv::Point2f step(static_cast<float>((a12 * b2 - a22 * b1) / det),
                           static_cast<float>((a12 * b1 - a11 * b2) / det));
    *q += step;
    if (static_cast<double>(step.dot(step)) <= eps2) break;
    if (it > 0 && std::abs(step.x + prev_step.x) < 0.01F &&
        std::abs(step.y + prev_step.y) < 0.01F) {
      *q -= step * 0.5F;  // oscillating between two positions: settle in the middle
      break;
    }
    prev_step = step;
  }
  return true;
}

}  // namespace vins::frontend
