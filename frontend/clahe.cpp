#include "frontend/clahe.h"

#include "frontend/cpu_features.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#include <immintrin.h>
#define VINS_CLAHE_AVX2 1
#endif

namespace vins::frontend {
namespace {

constexpr int kBins = 256;

/// v rounded to the nearest integer (ties to even, as cvRound) and clamped to [0, 255].
std::uint8_t round_to_u8(float v) {
  const long r = std::lrint(v);
  return static_cast<std::uint8_t>(std::clamp(r, 0L, 255L));
}

/// Pixel x of one row: out[x] = round((b0 wx1 + b1 wx) wy1 + (b2 wx1 + b3 wx) wy), where
/// b0..b3 are the bytes of words[x] (low to high), for x in [0, n).
void blend_row(const std::uint32_t* __restrict words, const float* __restrict wx,
               const float* __restrict wx1, float wy, float wy1, int n,
               std::uint8_t* __restrict out) {
  int x = 0;
#if defined(__SSE2__)
  const __m128i low = _mm_set1_epi32(0xFF);
  const __m128 vy = _mm_set1_ps(wy), vy1 = _mm_set1_ps(wy1);
  const auto four = [&](int i) {
    const __m128i w = _mm_loadu_si128(reinterpret_cast<const __m128i*>(words + i));
    const __m128 f0 = _mm_cvtepi32_ps(_mm_and_si128(w, low));
    const __m128 f1 = _mm_cvtepi32_ps(_mm_and_si128(_mm_srli_epi32(w, 8), low));
    const __m128 f2 = _mm_cvtepi32_ps(_mm_and_si128(_mm_srli_epi32(w, 16), low));
    const __m128 f3 = _mm_cvtepi32_ps(_mm_srli_epi32(w, 24));
    const __m128 a = _mm_loadu_ps(wx1 + i), b = _mm_loadu_ps(wx + i);
    const __m128 top = _mm_add_ps(_mm_mul_ps(f0, a), _mm_mul_ps(f1, b));
    const __m128 bottom = _mm_add_ps(_mm_mul_ps(f2, a), _mm_mul_ps(f3, b));
    return _mm_cvtps_epi32(_mm_add_ps(_mm_mul_ps(top, vy1), _mm_mul_ps(bottom, vy)));
  };
  for (; x + 16 <= n; x += 16) {
    const __m128i lo = _mm_packs_epi32(four(x), four(x + 4));
    const __m128i hi = _mm_packs_epi32(four(x + 8), four(x + 12));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + x), _mm_packus_epi16(lo, hi));
  }
#endif
  for (; x < n; ++x) {
    const std::uint32_t w = words[x];
    const float top =
        static_cast<float>(w & 0xFFU) * wx1[x] + static_cast<float>((w >> 8) & 0xFFU) * wx[x];
    const float bottom =
        static_cast<float>((w >> 16) & 0xFFU) * wx1[x] + static_cast<float>(w >> 24) * wx[x];
    out[x] = round_to_u8(top * wy1 + bottom * wy);
  }
}

#if defined(VINS_CLAHE_AVX2)
/// Words i..i+7 of blend_row with AVX2 (no FMA: the same products and sums), rounded.
__attribute__((target("avx2"))) inline __m256i blend_8(const std::uint32_t* words, const float* wx,
                                                       const float* wx1, __m256 vy, __m256 vy1,
                                                       int i) {
  const __m256i low = _mm256_set1_epi32(0xFF);
  const __m256i w = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(words + i));
  const __m256 f0 = _mm256_cvtepi32_ps(_mm256_and_si256(w, low));
  const __m256 f1 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(w, 8), low));
  const __m256 f2 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(w, 16), low));
  const __m256 f3 = _mm256_cvtepi32_ps(_mm256_srli_epi32(w, 24));
  const __m256 a = _mm256_loadu_ps(wx1 + i), b = _mm256_loadu_ps(wx + i);
  const __m256 top = _mm256_add_ps(_mm256_mul_ps(f0, a), _mm256_mul_ps(f1, b));
  const __m256 bottom = _mm256_add_ps(_mm256_mul_ps(f2, a), _mm256_mul_ps(f3, b));
  return _mm256_cvtps_epi32(_mm256_add_ps(_mm256_mul_ps(top, vy1), _mm256_mul_ps(bottom, vy)));
}

/// blend_row for the first 16-pixel blocks with AVX2; returns the number of pixels done.
__attribute__((target("avx2"))) int blend_row_avx2(const std::uint32_t* words, const float* wx,
                                                   const float* wx1, float wy, float wy1, int n,
                                                   std::uint8_t* out) {
  const __m256 vy = _mm256_set1_ps(wy), vy1 = _mm256_set1_ps(wy1);
  int x = 0;
  for (; x + 16 <= n; x += 16) {
    const __m256i a = blend_8(words, wx, wx1, vy, vy1, x);
    const __m256i b = blend_8(words, wx, wx1, vy, vy1, x + 8);
    // packs works per 128-bit lane: put the four 64-bit quarters back in pixel order.
    const __m256i halves = _mm256_permute4x64_epi64(_mm256_packs_epi32(a, b), 0xD8);
    _mm_storeu_si128(
        reinterpret_cast<__m128i*>(out + x),
        _mm_packus_epi16(_mm256_castsi256_si128(halves), _mm256_extracti128_si256(halves, 1)));
  }
  return x;
}

#endif

}  // namespace

Clahe::Clahe(double clip_limit, int tiles) : clip_limit_(clip_limit), tiles_(tiles) {
  if (!(clip_limit > 0.0)) throw std::invalid_argument("Clahe: clip_limit must be > 0");
  if (tiles < 1) throw std::invalid_argument("Clahe: tiles must be >= 1");
}

void Clahe::tile_luts(const cv::Mat& src, int tile_w, int tile_h) {
  const int n = tiles_;
  const double area = static_cast<double>(tile_w) * tile_h;
  const float lut_scale = static_cast<float>((kBins - 1) / area);
  const int clip = std::max(static_cast<int>(clip_limit_ * area / kBins), 1);
  luts_.resize(static_cast<std::size_t>(n) * n * kBins);
  hist_.resize(static_cast<std::size_t>(n) * 2 * kBins);
  for (int ty = 0; ty < n; ++ty) {
    std::fill(hist_.begin(), hist_.end(), 0);
    for (int y = ty * tile_h; y < (ty + 1) * tile_h; ++y) {
      const std::uint8_t* row = src.ptr<std::uint8_t>(y);
      for (int tx = 0; tx < n; ++tx) {
        // Two interleaved histograms: fewer stalls on runs of equal pixels.
        int* __restrict h0 = hist_.data() + static_cast<std::size_t>(tx) * 2 * kBins;
        int* __restrict h1 = h0 + kBins;
        const std::uint8_t* p = row + tx * tile_w;
        int x = 0;
        for (; x + 1 < tile_w; x += 2) {
          ++h0[p[x]];
          ++h1[p[x + 1]];
        }
        if (x < tile_w) ++h0[p[x]];
      }
    }
    for (int tx = 0; tx < n; ++tx) {
      const int* h0 = hist_.data() + static_cast<std::size_t>(tx) * 2 * kBins;
      int h[kBins];
      int clipped = 0;
      for (int i = 0; i < kBins; ++i) {
        h[i] = h0[i] + h0[kBins + i];
        if (h[i] > clip) {
          clipped += h[i] - clip;
          h[i] = clip;
        }
      }
      // The clipped counts go back evenly, the remainder one each at a regular step.
      const int batch = clipped / kBins;
      int residual = clipped - batch * kBins;
      for (int i = 0; i < kBins; ++i) h[i] += batch;
      if (residual != 0) {
        const int step = std::max(kBins / residual, 1);
        for (int i = 0; i < kBins && residual > 0; i += step, --residual) ++h[i];
      }
      std::uint8_t* lut = luts_.data() + (static_cast<std::size_t>(ty) * n + tx) * kBins;
      int sum = 0;
      for (int i = 0; i < kBins; ++i) {
        sum += h[i];
        lut[i] = round_to_u8(static_cast<float>(sum) * lut_scale);
      }
    }
  }
}

void Clahe::apply(const cv::Mat& src, cv::Mat* dst) {
  if (src.empty() || src.type() != CV_8UC1) {
    throw std::invalid_argument("Clahe: need a non-empty 8-bit single-channel image");
  }
  if (src.data == dst->data) throw std::invalid_argument("Clahe: dst must not be src");
  const int n = tiles_;
  if (src.cols % n != 0 || src.rows % n != 0) {
    if (!fallback_) fallback_ = cv::createCLAHE(clip_limit_, cv::Size(n, n));
    fallback_->apply(src, *dst);
    return;
  }
  const int tile_w = src.cols / n, tile_h = src.rows / n;
  tile_luts(src, tile_w, tile_h);

  // Pair index p in [0, n] stands for the tiles (max(p - 1, 0), min(p, n - 1)).
  const int pairs = n + 1;
  packed_.resize(static_cast<std::size_t>(pairs) * pairs * kBins);
  for (int py = 0; py < pairs; ++py) {
    const int y1 = std::max(py - 1, 0), y2 = std::min(py, n - 1);
    for (int px = 0; px < pairs; ++px) {
      const int x1 = std::max(px - 1, 0), x2 = std::min(px, n - 1);
      const std::uint8_t* a = luts_.data() + (static_cast<std::size_t>(y1) * n + x1) * kBins;
      const std::uint8_t* b = luts_.data() + (static_cast<std::size_t>(y1) * n + x2) * kBins;
      const std::uint8_t* c = luts_.data() + (static_cast<std::size_t>(y2) * n + x1) * kBins;
      const std::uint8_t* d = luts_.data() + (static_cast<std::size_t>(y2) * n + x2) * kBins;
      std::uint32_t* out = packed_.data() + (static_cast<std::size_t>(py) * pairs + px) * kBins;
      for (int v = 0; v < kBins; ++v) {
        out[v] = static_cast<std::uint32_t>(a[v]) | (static_cast<std::uint32_t>(b[v]) << 8) |
                 (static_cast<std::uint32_t>(c[v]) << 16) |
                 (static_cast<std::uint32_t>(d[v]) << 24);
      }
    }
  }

  // Column weights in OpenCV's float arithmetic (tile centres at (i + 0.5) tile_w).
  const int cols = src.cols;
  column_offset_.resize(static_cast<std::size_t>(cols));
  wx_.resize(static_cast<std::size_t>(cols));
  wx1_.resize(static_cast<std::size_t>(cols));
  const float inv_w = 1.0F / static_cast<float>(tile_w);
  for (int x = 0; x < cols; ++x) {
    const float t = static_cast<float>(x) * inv_w - 0.5F;
    const int t1 = static_cast<int>(std::floor(t));
    wx_[x] = t - static_cast<float>(t1);
    wx1_[x] = 1.0F - wx_[x];
    column_offset_[x] = std::min(t1 + 1, n) * kBins;
  }

  dst->create(src.size(), CV_8UC1);
  row_words_.resize(static_cast<std::size_t>(cols));
  const float inv_h = 1.0F / static_cast<float>(tile_h);
#if defined(VINS_CLAHE_AVX2)
  const bool avx2 = cpu_has_avx2();
#endif
  for (int y = 0; y < src.rows; ++y) {
    const float t = static_cast<float>(y) * inv_h - 0.5F;
    const int t1 = static_cast<int>(std::floor(t));
    const float wy = t - static_cast<float>(t1);
    const float wy1 = 1.0F - wy;
    const std::uint32_t* plane =
        packed_.data() + static_cast<std::size_t>(std::min(t1 + 1, n)) * pairs * kBins;
    const std::uint8_t* s = src.ptr<std::uint8_t>(y);
    std::uint32_t* __restrict words = row_words_.data();
    const int* __restrict offset = column_offset_.data();
    for (int x = 0; x < cols; ++x) words[x] = plane[offset[x] + s[x]];
    std::uint8_t* out = dst->ptr<std::uint8_t>(y);
    int done = 0;
#if defined(VINS_CLAHE_AVX2)
    if (avx2) done = blend_row_avx2(words, wx_.data(), wx1_.data(), wy, wy1, cols, out);
#endif
    blend_row(words + done, wx_.data() + done, wx1_.data() + done, wy, wy1, cols - done,
              out + done);
  }
}

}  // namespace vins::frontend
