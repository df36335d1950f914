#include "frontend/affine_refiner.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <Eigen/Dense>

#include "frontend/cpu_features.h"
#include "frontend/pyramidal_lk.h"

// The patch sampling is compiled twice: portable, and with AVX2 gathers (chosen at run time
// where the CPU has them); both do the same float operations, so the results are identical.
#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define VINS_AFFINE_AVX2 1
#endif
#define VINS_AFFINE_INLINE inline __attribute__((always_inline))

namespace vins::frontend {
namespace {

constexpr int kF8Lanes = AffineReference::kLanes;
/// Distance the warped patch keeps from the image edges: the gathers read two bytes beyond
/// each bilinear pair [px].
constexpr double kFetchMarginPx = 3.0;

// Eight float lanes (GCC/Clang vector extension); sums per lane, then over the lanes in a fixed
// order, so the result does not depend on the instruction set.
typedef float F8 __attribute__((vector_size(32)));

inline F8 load8(const float* p) {
  F8 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}

inline double lane_sum(F8 v) {
  double total = 0.0;
  for (int l = 0; l < kF8Lanes; ++l) total += static_cast<double>(v[l]);
  return total;
}

typedef int I8 __attribute__((vector_size(32)));

/// The four bilinear neighbours of eight samples at byte offsets off (and off + 1, off + step,
/// off + step + 1) of data, portable.
struct GenericFetch {
  VINS_AFFINE_INLINE static void fetch(const std::uint8_t* data, I8 off, int step, F8* p00, F8* p01,
                                       F8* p10, F8* p11) {
    for (int l = 0; l < kF8Lanes; ++l) {
      const std::uint8_t* r = data + off[l];
      (*p00)[l] = static_cast<float>(r[0]);
      (*p01)[l] = static_cast<float>(r[1]);
      (*p10)[l] = static_cast<float>(r[step]);
      (*p11)[l] = static_cast<float>(r[step + 1]);
    }
  }
};

#if defined(VINS_AFFINE_AVX2)
/// The same with two AVX2 gathers of four bytes each (the caller keeps 3 px from the right
/// edge, so the two bytes beyond each pair are inside the image).
struct Avx2Fetch {
  __attribute__((target("avx2"))) static void fetch(const std::uint8_t* data, I8 off, int step,
                                                    F8* p00, F8* p01, F8* p10, F8* p11) {
    __m256i o;
    std::memcpy(&o, &off, sizeof(o));
    const auto* base = reinterpret_cast<const int*>(data);
    const __m256i w0 = _mm256_i32gather_epi32(base, o, 1);
    const __m256i w1 =
        _mm256_i32gather_epi32(base, _mm256_add_epi32(o, _mm256_set1_epi32(step)), 1);
    const __m256i byte = _mm256_set1_epi32(0xFF);
    const __m256 f00 = _mm256_cvtepi32_ps(_mm256_and_si256(w0, byte));
    const __m256 f01 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(w0, 8), byte));
    const __m256 f10 = _mm256_cvtepi32_ps(_mm256_and_si256(w1, byte));
    const __m256 f11 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(w1, 8), byte));
    std::memcpy(p00, &f00, sizeof(f00));
    std::memcpy(p01, &f01, sizeof(f01));
    std::memcpy(p10, &f10, sizeof(f10));
    std::memcpy(p11, &f11, sizeof(f11));
  }
};
#endif

/// Samples the patch bilinearly at A (dx[k], dy[k]) + c (w = a00, a01, a10, a11, cx, cy) for
/// k < padded (a multiple of kF8Lanes; mask[k] is 1 for a sample, 0 for padding) and returns
/// out = {sum I, sum I^2, sum sd_q I (q = 0..5)}, sd the planar steepest-descent images. The
/// same float operations in the same order whichever Fetch.
template <class Fetch>
VINS_AFFINE_INLINE void warp_sums(const std::uint8_t* data, int step, const float* dx,
                                  const float* dy, const float* mask, const float* sd, int padded,
                                  const float w[6], double out[8]) {
  const F8 a00 = F8{} + w[0], a01 = F8{} + w[1], a10 = F8{} + w[2], a11 = F8{} + w[3];
  const F8 cx = F8{} + w[4], cy = F8{} + w[5];
  const I8 stride = I8{} + step;
  F8 sum{}, sum2{}, si[6] = {};
  for (int k = 0; k < padded; k += kF8Lanes) {
    const F8 x = load8(dx + k), y = load8(dy + k);
    const F8 qx = (a00 * x + a01 * y) + cx;
    const F8 qy = (a10 * x + a11 * y) + cy;
    const I8 i = __builtin_convertvector(qx, I8);
    const I8 j = __builtin_convertvector(qy, I8);
    const F8 wx = qx - __builtin_convertvector(i, F8);
    const F8 wy = qy - __builtin_convertvector(j, F8);
    F8 p00, p01, p10, p11;
    Fetch::fetch(data, j * stride + i, step, &p00, &p01, &p10, &p11);
    const F8 top = p00 + wx * (p01 - p00);
    const F8 bottom = p10 + wx * (p11 - p10);
    const F8 v = (top + wy * (bottom - top)) * load8(mask + k);
    sum += v;
    sum2 += v * v;
    for (int q = 0; q < 6; ++q) si[q] += load8(sd + q * padded + k) * v;
  }
  out[0] = lane_sum(sum);
  out[1] = lane_sum(sum2);
  for (int q = 0; q < 6; ++q) out[2 + q] = lane_sum(si[q]);
}

void warp_sums_generic(const std::uint8_t* data, int step, const float* dx, const float* dy,
                       const float* mask, const float* sd, int padded, const float w[6],
                       double out[8]) {
  warp_sums<GenericFetch>(data, step, dx, dy, mask, sd, padded, w, out);
}

#if defined(VINS_AFFINE_AVX2)
__attribute__((target("avx2"), flatten)) void warp_sums_avx2(const std::uint8_t* data, int step,
                                                             const float* dx, const float* dy,
                                                             const float* mask, const float* sd,
                                                             int padded, const float w[6],
                                                             double out[8]) {
  warp_sums<Avx2Fetch>(data, step, dx, dy, mask, sd, padded, w, out);
}
#endif

/// Whether every point within `reach` px of the square [-half, half]^2 mapped by (A, t) can be
/// sampled bilinearly.
bool inside(const cv::Mat& m, const Eigen::Matrix2d& A, const Eigen::Vector2d& t, int half,
            double reach) {
  const double h = half;
  for (const Eigen::Vector2d& d : {Eigen::Vector2d(-h, -h), Eigen::Vector2d(h, -h),
                                   Eigen::Vector2d(-h, h), Eigen::Vector2d(h, h)}) {
    const Eigen::Vector2d q = A * d + t;
    if (!(q.x() >= reach && q.y() >= reach && q.x() < m.cols - 1 - reach &&
          q.y() < m.rows - 1 - reach)) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool AffineReference::build(const cv::Mat& image, const Eigen::Vector2d& uv,
                            const AffineRefinerParams& params) {
  valid_ = false;
  half_ = params.window_px / 2;
  if (!uv.allFinite() || !inside(image, Eigen::Matrix2d::Identity(), uv, half_, 1.5)) {
    return false;
  }
  dx_.clear();
  dy_.clear();
  for (int y = -half_; y <= half_; ++y) {
    for (int x = -half_; x <= half_; ++x) {
      if (params.checkerboard && (x + y) % 2 != 0) continue;
      dx_.push_back(static_cast<float>(x));
      dy_.push_back(static_cast<float>(y));
    }
  }
  count_ = static_cast<int>(dx_.size());
  padded_ = (count_ + kLanes - 1) / kLanes * kLanes;
  mask_.assign(static_cast<std::size_t>(padded_), 0.0F);
  std::fill(mask_.begin(), mask_.begin() + count_, 1.0F);
  dx_.resize(static_cast<std::size_t>(padded_), 0.0F);
  dy_.resize(static_cast<std::size_t>(padded_), 0.0F);
  sd_.assign(static_cast<std::size_t>(6 * padded_), 0.0F);
  // The patch and a 1 px ring, resampled at the subpixel centre: one set of bilinear weights.
  const int g = 2 * half_ + 3;
  const double left = uv.x() - half_ - 1, top = uv.y() - half_ - 1;
  const int i0 = static_cast<int>(std::floor(left)), j0 = static_cast<int>(std::floor(top));
  const auto fx = static_cast<float>(left - i0), fy = static_cast<float>(top - j0);
  std::vector<float> grid(static_cast<std::size_t>(g * g));
  for (int r = 0; r < g; ++r) {
    const std::uint8_t* r0 = image.ptr<std::uint8_t>(j0 + r) + i0;
    const std::uint8_t* r1 = image.ptr<std::uint8_t>(j0 + r + 1) + i0;
    float* out = &grid[static_cast<std::size_t>(r * g)];
    for (int c = 0; c < g; ++c) {
      const float a = static_cast<float>(r0[c]) + fx * static_cast<float>(r0[c + 1] - r0[c]);
      const float b = static_cast<float>(r1[c]) + fx * static_cast<float>(r1[c + 1] - r1[c]);
      out[c] = a + fy * (b - a);
    }
  }
  // Values, central-difference gradients and the steepest-descent images at the samples.
  std::vector<float> value(static_cast<std::size_t>(padded_), 0.0F);
  for (int k = 0; k < count_; ++k) {
    const auto x = static_cast<int>(dx_[static_cast<std::size_t>(k)]);
    const auto y = static_cast<int>(dy_[static_cast<std::size_t>(k)]);
    const float* p = &grid[static_cast<std::size_t>((y + half_ + 1) * g + (x + half_ + 1))];
    const float gx = 0.5F * (p[1] - p[-1]);
    const float gy = 0.5F * (p[g] - p[-g]);
    const auto ku = static_cast<std::size_t>(k);
    value[ku] = p[0];
    sd_[plane(0) + ku] = gx * static_cast<float>(x);
    sd_[plane(1) + ku] = gy * static_cast<float>(x);
    sd_[plane(2) + ku] = gx * static_cast<float>(y);
    sd_[plane(3) + ku] = gy * static_cast<float>(y);
    sd_[plane(4) + ku] = gx;
    sd_[plane(5) + ku] = gy;
  }
  const auto dot = [this](const float* a, const float* b) {
    F8 acc{};
    for (int k = 0; k < padded_; k += kLanes) acc += load8(a + k) * load8(b + k);
    return lane_sum(acc);
  };
  const double count = count_;
  const double mean = dot(value.data(), mask_.data()) / count;
  sigma_ = std::sqrt(std::max(0.0, dot(value.data(), value.data()) / count - mean * mean));
  Eigen::Matrix<double, 6, 6> H;
  for (int a = 0; a < 6; ++a) {
    sd_sum_[a] = dot(&sd_[plane(a)], mask_.data());
    sd_t_[a] = dot(&sd_[plane(a)], value.data()) - mean * sd_sum_[a];
    for (int b = a; b < 6; ++b) H(a, b) = H(b, a) = dot(&sd_[plane(a)], &sd_[plane(b)]);
  }
  // The same texture test as the LK search (the translation block of H is the structure
  // tensor), then a well-conditioned affine Hessian.
  const Eigen::Matrix2d tensor = H.block<2, 2>(4, 4);
  const double half_trace = 0.5 * tensor.trace();
  const double min_eig =
      half_trace - std::sqrt(std::max(0.0, half_trace * half_trace - tensor.determinant()));
  if (min_eig / count < kMinEigenvaluePerPixel || !(sigma_ > 0.0)) return false;
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
  const Eigen::Matrix<double, 6, 1> d = ldlt.vectorD();
  if (ldlt.info() != Eigen::Success || !(d.minCoeff() > 1e-9 * d.maxCoeff())) return false;
  h_inv_ = ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  valid_ = true;
  return true;
}

bool AffineReference::track(const cv::Mat& image, const AffineRefinerParams& params,
                            Eigen::Matrix2d* A, Eigen::Vector2d* t) const {
  if (!valid_) return false;
  const double pixels = count_;
  const std::uint8_t* data = image.ptr<std::uint8_t>(0);
  const auto step = static_cast<int>(image.step[0]);
  const bool avx2 = params.allow_avx2 && cpu_has_avx2();
  Eigen::Matrix2d a = *A;
  Eigen::Vector2d c = *t;
  double last_step = 0.0;
  for (int it = 0; it < params.max_iterations; ++it) {
    if (!inside(image, a, c, half_, kFetchMarginPx)) return false;
    const float w[6] = {static_cast<float>(a(0, 0)), static_cast<float>(a(0, 1)),
                        static_cast<float>(a(1, 0)), static_cast<float>(a(1, 1)),
                        static_cast<float>(c.x()),   static_cast<float>(c.y())};
    double sums[8];
#if defined(VINS_AFFINE_AVX2)
    if (avx2) {
      warp_sums_avx2(data, step, dx_.data(), dy_.data(), mask_.data(), sd_.data(), padded_, w,
                     sums);
    } else {
      warp_sums_generic(data, step, dx_.data(), dy_.data(), mask_.data(), sd_.data(), padded_, w,
                        sums);
    }
#else
    warp_sums_generic(data, step, dx_.data(), dy_.data(), mask_.data(), sd_.data(), padded_, w,
                      sums);
#endif
    const double mean = sums[0] / pixels;
    const double sigma = std::sqrt(std::max(0.0, sums[1] / pixels - mean * mean));
    if (!(sigma > 1e-3 * sigma_)) return false;
    // The brightness-matched residual gain (I - mean) - (T - mean_T) against the
    // steepest-descent images.
    const double gain = sigma_ / sigma;
    Eigen::Matrix<double, 6, 1> bb;
    for (int q = 0; q < 6; ++q) bb[q] = gain * (sums[2 + q] - mean * sd_sum_[q]) - sd_t_[q];
    const Eigen::Matrix<double, 6, 1> dp = h_inv_ * bb;
    Eigen::Matrix2d dA;
    dA << 1.0 + dp[0], dp[2], dp[1], 1.0 + dp[3];
    const double det = dA.determinant();
    if (!(std::abs(det) > 1e-6)) return false;
    const Eigen::Matrix2d composed = a * dA.inverse();
    const Eigen::Vector2d moved = c - composed * dp.tail<2>();
    last_step = (moved - c).norm();
    a = composed;
    c = moved;
    if (!a.allFinite() || !c.allFinite()) return false;
    if (last_step < params.epsilon_px) break;
  }
  const double det = a.determinant();
  if (last_step > 0.1 || !(det > 0.25 && det < 4.0)) return false;
  *A = a;
  *t = c;
  return true;
}

}  // namespace vins::frontend
