#include "datasets/png_gray.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "datasets/image_check.h"

namespace vins::datasets {
namespace {

using Bytes = std::vector<unsigned char>;

constexpr std::array<unsigned char, 8> kSignature = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
constexpr int kGroup = 4;  // rows inflated and (if all Paeth) unfiltered together

std::uint32_t be32(const unsigned char* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}

/// Reads the whole file into *bytes (its capacity is reused); errno tells why it could not.
bool read_file(const std::string& path, Bytes* bytes) {
  const std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"),
                                                          &std::fclose);
  if (!f) return false;
  if (std::fseek(f.get(), 0, SEEK_END) != 0) return false;
  const long size = std::ftell(f.get());
  if (size < 0 || std::fseek(f.get(), 0, SEEK_SET) != 0) return false;
  bytes->resize(static_cast<std::size_t>(size));
  return std::fread(bytes->data(), 1, bytes->size(), f.get()) == bytes->size();
}

/// Ancillary chunks that do not change the pixels cv::imread(IMREAD_GRAYSCALE) returns.
bool harmless_ancillary(const unsigned char* type) {
  static constexpr std::array<const char*, 5> kTypes = {"tEXt", "zTXt", "iTXt", "tIME", "pHYs"};
  for (const char* t : kTypes) {
    if (std::memcmp(type, t, 4) == 0) return true;
  }
  return false;
}

/// Paeth predictor of PNG (ISO/IEC 15948 section 9.4) without branches.
inline int paeth(int a, int b, int c) {
  const int pa = std::abs(b - c);
  const int pb = std::abs(a - c);
  const int pc = std::abs(a + b - 2 * c);
  const int bc = pb <= pc ? b : c;
  return (pa <= pb && pa <= pc) ? a : bc;
}

/// Reverses the Paeth filter of K consecutive rows at once: row r runs r pixels behind row r - 1
/// (whose pixels x - 1 and x are all it needs), so the K serial chains overlap in the CPU.
/// raw[r]: the filtered pixels of row r; out[r]: its output; prev: the row above row 0.
template <int K>
void unpaeth_rows(const unsigned char* const* raw, const unsigned char* prev, int width,
                  unsigned char* const* out) {
  int a[K] = {}, c[K] = {};
  const auto step = [&](int r, int x) {
    const unsigned char* above = r == 0 ? prev : out[r - 1];
    const int b = above[x];
    a[r] = (raw[r][x] + paeth(a[r], b, c[r])) & 0xff;
    out[r][x] = static_cast<unsigned char>(a[r]);
    c[r] = b;
  };
  for (int x = 0; x < width + K - 1; ++x) {
    if (x >= K - 1 && x < width) {
      for (int r = 0; r < K; ++r) step(r, x - r);
    } else {  // the first and last K - 1 steps: some rows not started or already done
      for (int r = 0; r < K; ++r) {
        if (x - r >= 0 && x - r < width) step(r, x - r);
      }
    }
  }
}

/// Reverses the filter of one row of one-byte pixels (prev: the row above, zeros for the first).
bool unfilter_row(int filter, const unsigned char* raw, const unsigned char* prev, int width,
                  unsigned char* out) {
  switch (filter) {
    case 0:
      std::memcpy(out, raw, static_cast<std::size_t>(width));
      return true;
    case 1: {
      unsigned char a = 0;
      for (int x = 0; x < width; ++x) out[x] = a = static_cast<unsigned char>(raw[x] + a);
      return true;
    }
    case 2:
      for (int x = 0; x < width; ++x) out[x] = static_cast<unsigned char>(raw[x] + prev[x]);
      return true;
    case 3: {
      int a = 0;
      for (int x = 0; x < width; ++x) {
        a = (raw[x] + ((a + prev[x]) >> 1)) & 0xff;
        out[x] = static_cast<unsigned char>(a);
      }
      return true;
    }
    case 4:
      unpaeth_rows<1>(&raw, prev, width, &out);
      return true;
    default:
      return false;
  }
}

/// The IDAT payloads as one zlib stream, inflated a row at a time.
class IdatStream {
 public:
  explicit IdatStream(std::vector<std::pair<const unsigned char*, std::size_t>> parts)
      : parts_(std::move(parts)) {
    ok_ = inflateInit(&z_) == Z_OK;
  }
  IdatStream(const IdatStream&) = delete;
  IdatStream& operator=(const IdatStream&) = delete;
  ~IdatStream() {
    if (ok_) inflateEnd(&z_);
  }

  /// Fills out[0, n) from the stream; false on a zlib error or an early end of the stream.
  bool read(unsigned char* out, std::size_t n) {
    if (!ok_ || ended_) return false;
    z_.next_out = out;
    z_.avail_out = static_cast<uInt>(n);
    while (z_.avail_out > 0) {
      if (z_.avail_in == 0) {
        if (!refill()) return false;
        continue;
      }
      const int status = inflate(&z_, Z_NO_FLUSH);
      if (status == Z_STREAM_END) {
        ended_ = true;
        return z_.avail_out == 0;
      }
      if (status != Z_OK) return false;
    }
    return true;
  }

  /// True if the stream ends here (after all of the image data), as libpng requires.
  bool at_end() {
    if (ended_) return true;
    unsigned char extra = 0;  // reading one more byte must hit the end of the stream
    return !read(&extra, 1) && ended_ && z_.avail_out == 1;
  }

 private:
  /// Points the input at the next IDAT payload; false after the last one.
  bool refill() {
    if (next_ == parts_.size()) return false;
    z_.next_in = const_cast<Bytef*>(parts_[next_].first);  // zlib's API is not const-correct
    z_.avail_in = static_cast<uInt>(parts_[next_].second);
    ++next_;
    return true;
  }

  std::vector<std::pair<const unsigned char*, std::size_t>> parts_;
  std::size_t next_ = 0;
  z_stream z_{};
  bool ok_ = false;
  bool ended_ = false;
};

}  // namespace

bool GrayPngDecoder::decode(const std::string& path, cv::Mat* image) {
  damage_.clear();
  format_ = ImageFormat::kOther;
  errno = 0;
  if (!read_file(path, &file_)) {
    damage_ = std::string("the file cannot be read (") +
              (errno != 0 ? std::strerror(errno) : "a short read") + ")";
    return false;
  }
  return decode_file(image);
}

bool GrayPngDecoder::decode(const unsigned char* data, std::size_t size, cv::Mat* image) {
  damage_.clear();
  format_ = ImageFormat::kOther;
  file_.assign(data, data + size);
  return decode_file(image);
}

bool GrayPngDecoder::decode_file(cv::Mat* image) {
  const std::size_t n = file_.size();
  if (n >= 2 && file_[0] == 0xFF && file_[1] == 0xD8) {
    format_ = ImageFormat::kJpeg;
    damage_ = jpeg_damage(file_.data(), n);
    return false;
  }
  if (n < kSignature.size() || std::memcmp(file_.data(), kSignature.data(), 8) != 0) return false;
  format_ = ImageFormat::kPng;
  if (decode_png(image)) return true;
  damage_ = png_damage(file_.data(), n);
  return false;
}

bool GrayPngDecoder::decode_png(cv::Mat* image) {
  const Bytes& bytes = file_;
  const std::size_t n = bytes.size();

  std::uint32_t width = 0, height = 0;
  std::vector<std::pair<const unsigned char*, std::size_t>> idat;
  bool ended = false;
  for (std::size_t pos = 8; !ended;) {
    if (n - pos < 12) return false;
    const std::uint32_t length = be32(&bytes[pos]);
    if (length > n - pos - 12) return false;
    const unsigned char* type = &bytes[pos + 4];
    const unsigned char* data = type + 4;
    const uLong crc = crc32(crc32(0L, Z_NULL, 0), type, length + 4);
    if (crc != be32(data + length)) return false;
    const bool first = pos == 8;
    if (std::memcmp(type, "IHDR", 4) == 0) {
      if (!first || length != 13) return false;
      width = be32(data);
      height = be32(data + 4);
      // bit depth 8, colour type 0 (grey), deflate, adaptive filtering, no interlace
      if (data[8] != 8 || data[9] != 0 || data[10] != 0 || data[11] != 0 || data[12] != 0)
        return false;
      if (width == 0 || height == 0 || width > kMaxImageSide || height > kMaxImageSide ||
          static_cast<std::uint64_t>(width) * height > kMaxImagePixels)
        return false;
    } else if (first) {
      return false;
    } else if (std::memcmp(type, "IDAT", 4) == 0) {
      idat.emplace_back(data, length);
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      ended = true;
    } else if (!harmless_ancillary(type)) {
      return false;
    }
    pos += 12 + static_cast<std::size_t>(length);
  }
  if (idat.empty()) return false;

  const auto w = static_cast<int>(width);
  const std::size_t stride = static_cast<std::size_t>(width) + 1;  // filter byte + pixels
  rows_.resize(stride * kGroup);
  zeros_.assign(width, 0);
  IdatStream stream(std::move(idat));
  cv::Mat out(static_cast<int>(height), w, CV_8UC1);
  for (int y0 = 0; y0 < out.rows; y0 += kGroup) {
    const int count = std::min(kGroup, out.rows - y0);
    if (!stream.read(rows_.data(), stride * static_cast<std::size_t>(count))) return false;
    const auto raw = [&](int r) { return rows_.data() + stride * static_cast<std::size_t>(r); };
    for (int r = 0; r < count;) {
      const int y = y0 + r;
      const unsigned char* prev = y == 0 ? zeros_.data() : out.ptr<unsigned char>(y - 1);
      if (r + kGroup <= count) {
        bool all_paeth = true;
        for (int k = 0; k < kGroup; ++k) all_paeth = all_paeth && raw(r + k)[0] == 4;
        if (all_paeth) {
          std::array<const unsigned char*, kGroup> in{};
          std::array<unsigned char*, kGroup> dst{};
          for (int k = 0; k < kGroup; ++k) {
            in[k] = raw(r + k) + 1;
            dst[k] = out.ptr<unsigned char>(y + k);
          }
          unpaeth_rows<kGroup>(in.data(), prev, w, dst.data());
          r += kGroup;
          continue;
        }
      }
      if (!unfilter_row(raw(r)[0], raw(r) + 1, prev, w, out.ptr<unsigned char>(y))) return false;
      ++r;
    }
  }
  if (!stream.at_end()) return false;
  *image = out;
  return true;
}

}  // namespace vins::datasets
