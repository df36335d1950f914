#include "datasets/decompress.h"

#include <bzlib.h>
#include <lz4frame.h>
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_decompressBound
#include <zstd.h>

#include <algorithm>
#include <cstdint>
#include <memory>

namespace vins::datasets {

namespace {

/// Output is produced in blocks of this size and appended, so that memory follows what the
/// data really holds, not what a header claims.
constexpr std::size_t kBlock = std::size_t{1} << 18;

std::string too_large(std::size_t size) {
  return "claims " + std::to_string(size) + " bytes uncompressed (at most " +
         std::to_string(kMaxUncompressedBytes) + ")";
}

std::string wrong_size(std::size_t got, std::size_t size) {
  return "decompresses to " + std::to_string(got) + " bytes, not its " + std::to_string(size);
}

std::string more_than(std::size_t size) {
  return "decompresses to more than its " + std::to_string(size) + " bytes";
}

/// Room for what a claim of `size` bytes may need, without trusting a large claim.
void reserve(std::vector<std::uint8_t>* out, std::size_t size, std::size_t n) {
  out->clear();
  out->reserve(std::min(size, 8 * n + kBlock));
}

}  // namespace

std::string decompress_bz2(const std::uint8_t* in, std::size_t n, std::size_t size,
                           std::vector<std::uint8_t>* out) {
  if (size > kMaxUncompressedBytes) return too_large(size);
  reserve(out, size, n);
  bz_stream s{};
  if (BZ2_bzDecompressInit(&s, 0, 0) != BZ_OK) return "cannot start a bzip2 decompression";
  const std::unique_ptr<bz_stream, int (*)(bz_stream*)> end(&s, BZ2_bzDecompressEnd);
  s.next_in = const_cast<char*>(reinterpret_cast<const char*>(in));
  s.avail_in = static_cast<unsigned int>(n);
  std::vector<std::uint8_t> block(kBlock);
  int rc = BZ_OK;
  while (rc == BZ_OK) {
    s.next_out = reinterpret_cast<char*>(block.data());
    s.avail_out = static_cast<unsigned int>(block.size());
    rc = BZ2_bzDecompress(&s);
    out->insert(out->end(), block.data(), block.data() + (block.size() - s.avail_out));
    if (out->size() > size) return more_than(size);
    if (rc == BZ_OK && s.avail_in == 0 && s.avail_out != 0) rc = BZ_UNEXPECTED_EOF;
  }
  if (rc != BZ_STREAM_END) {
    return "does not decompress to its " + std::to_string(size) + " bytes (bzip2 error " +
           std::to_string(rc) + ")";
  }
  if (s.avail_in != 0) return "has " + std::to_string(s.avail_in) + " bytes after its bz2 stream";
  if (out->size() != size) return wrong_size(out->size(), size);
  return "";
}

std::string decompress_lz4(const std::uint8_t* in, std::size_t n, std::size_t size,
                           std::vector<std::uint8_t>* out) {
  if (size > kMaxUncompressedBytes) return too_large(size);
  // An LZ4 sequence expands at most 255-fold, plus a frame's few bytes of framing.
  if (size > 255 * n + 64) {
    return "claims " + std::to_string(size) + " bytes uncompressed, more than its " +
           std::to_string(n) + " bytes of LZ4 can hold";
  }
  reserve(out, size, n);
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION))) {
    return "cannot start an LZ4 decompression";
  }
  const std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> dctx(
      raw, LZ4F_freeDecompressionContext);
  std::vector<std::uint8_t> block(kBlock);
  std::size_t in_at = 0, hint = 1;
  while (hint != 0 && in_at < n) {
    std::size_t in_n = n - in_at;
    std::size_t out_n = block.size();
    hint = LZ4F_decompress(dctx.get(), block.data(), &out_n, in + in_at, &in_n, nullptr);
    if (LZ4F_isError(hint)) {
      return std::string("does not decompress (LZ4 frame: ") + LZ4F_getErrorName(hint) + ")";
    }
    in_at += in_n;
    out->insert(out->end(), block.data(), block.data() + out_n);
    if (out->size() > size) return more_than(size);
  }
  if (hint != 0) return "does not decompress (LZ4 frame cut short)";
  if (in_at != n) return "has " + std::to_string(n - in_at) + " bytes after its LZ4 frame";
  if (out->size() != size) return wrong_size(out->size(), size);
  return "";
}

std::string decompress_zstd(const std::uint8_t* in, std::size_t n, std::size_t size,
                            std::vector<std::uint8_t>* out) {
  if (size != SIZE_MAX && size > kMaxUncompressedBytes) return too_large(size);
  // What the frames can hold at most (from their headers and block counts).
  const unsigned long long can_hold = ZSTD_decompressBound(in, n);
  if (ZSTD_isError(can_hold) == 0 && size != SIZE_MAX && size > can_hold) {
    return "claims " + std::to_string(size) + " bytes uncompressed, more than its " +
           std::to_string(n) + " bytes of zstd can hold";
  }
  const std::size_t bound =
      size != SIZE_MAX
          ? size
          : static_cast<std::size_t>(std::min<unsigned long long>(
                kMaxUncompressedBytes, ZSTD_isError(can_hold) ? kMaxUncompressedBytes : can_hold));
  const std::unique_ptr<ZSTD_DCtx, decltype(&ZSTD_freeDCtx)> dctx(ZSTD_createDCtx(), ZSTD_freeDCtx);
  if (!dctx) return "cannot start a zstd decompression";
  const unsigned long long content = ZSTD_getFrameContentSize(in, n);
  // A frame header's content size is a claim too: the reservation stays within what the
  // compressed bytes make likely, and the output grows past it only as the data produces it.
  reserve(out, content <= bound ? static_cast<std::size_t>(content) : bound, n);
  ZSTD_inBuffer input{in, n, 0};
  std::vector<std::uint8_t> block(ZSTD_DStreamOutSize());
  std::size_t left = 0;
  for (;;) {
    ZSTD_outBuffer output{block.data(), block.size(), 0};
    left = ZSTD_decompressStream(dctx.get(), &output, &input);
    if (ZSTD_isError(left)) {
      return std::string("does not decompress (zstd: ") + ZSTD_getErrorName(left) + ")";
    }
    out->insert(out->end(), block.data(), block.data() + output.pos);
    if (out->size() > bound) return size != SIZE_MAX ? more_than(size) : too_large(out->size());
    // Done when the input is used up and either a frame just ended or the decoder did not stop
    // for room (asking again at a frame's end would start reading a next frame).
    if (input.pos == input.size && (left == 0 || output.pos < output.size)) break;
  }
  if (left != 0) return "does not decompress (zstd frame cut short)";
  if (size != SIZE_MAX && out->size() != size) return wrong_size(out->size(), size);
  return "";
}

bool is_zstd_frame(const std::uint8_t* in, std::size_t n) {
  return n >= 4 && in[0] == 0x28 && in[1] == 0xb5 && in[2] == 0x2f && in[3] == 0xfd;
}

}  // namespace vins::datasets
