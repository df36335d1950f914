#include "datasets/decompress.h"

#include <bzlib.h>
#include <lz4.h>
#include <lz4frame.h>
#include <zstd.h>

#include <cstdint>
#include <memory>

namespace vins::datasets {

namespace {

std::string too_large(std::size_t size) {
  return "claims " + std::to_string(size) + " bytes uncompressed (at most " +
         std::to_string(kMaxUncompressedBytes) + ")";
}

std::string wrong_size(std::size_t got, std::size_t size) {
  return "decompresses to " + std::to_string(got) + " bytes, not its " + std::to_string(size);
}

}  // namespace

std::string decompress_bz2(const std::uint8_t* in, std::size_t n, std::size_t size,
                           std::vector<std::uint8_t>* out) {
  if (size > kMaxUncompressedBytes) return too_large(size);
  out->assign(size, 0);
  auto produced = static_cast<unsigned int>(size);
  const int rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out->data()), &produced,
                                            const_cast<char*>(reinterpret_cast<const char*>(in)),
                                            static_cast<unsigned int>(n), 0, 0);
  if (rc != BZ_OK || produced != size) {
    return "does not decompress to its " + std::to_string(size) + " bytes (bzip2 error " +
           std::to_string(rc) + ")";
  }
  return "";
}

std::string decompress_lz4(const std::uint8_t* in, std::size_t n, std::size_t size,
                           std::vector<std::uint8_t>* out) {
  if (size > kMaxUncompressedBytes) return too_large(size);
  out->assign(size, 0);
  const bool framed = n >= 4 && in[0] == 0x04 && in[1] == 0x22 && in[2] == 0x4d && in[3] == 0x18;
  if (!framed) {
    const int got =
        LZ4_decompress_safe(reinterpret_cast<const char*>(in), reinterpret_cast<char*>(out->data()),
                            static_cast<int>(n), static_cast<int>(size));
    if (got < 0) return "does not decompress (a damaged LZ4 block)";
    if (static_cast<std::size_t>(got) != size)
      return wrong_size(static_cast<std::size_t>(got), size);
    return "";
  }
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION))) {
    return "cannot start an LZ4 decompression";
  }
  const std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> dctx(
      raw, LZ4F_freeDecompressionContext);
  out->resize(size + 1);  // one byte more, where a frame holding more than `size` shows
  std::size_t in_at = 0, out_at = 0, hint = 1;
  while (hint != 0 && in_at < n && out_at <= size) {
    std::size_t in_n = n - in_at;
    std::size_t out_n = size + 1 - out_at;
    hint = LZ4F_decompress(dctx.get(), out->data() + out_at, &out_n, in + in_at, &in_n, nullptr);
    if (LZ4F_isError(hint)) {
      return std::string("does not decompress (LZ4 frame: ") + LZ4F_getErrorName(hint) + ")";
    }
    in_at += in_n;
    out_at += out_n;
  }
  if (out_at > size) return "decompresses to more than its " + std::to_string(size) + " bytes";
  if (hint != 0) return "does not decompress (LZ4 frame cut short)";
  if (out_at != size) return wrong_size(out_at, size);
  out->resize(size);
  return "";
}

std::string decompress_zstd(const std::uint8_t* in, std::size_t n, std::size_t size,
                            std::vector<std::uint8_t>* out) {
  if (size != SIZE_MAX && size > kMaxUncompressedBytes) return too_large(size);
  const std::unique_ptr<ZSTD_DCtx, decltype(&ZSTD_freeDCtx)> dctx(ZSTD_createDCtx(), ZSTD_freeDCtx);
  if (!dctx) return "cannot start a zstd decompression";
  out->clear();
  out->reserve(size != SIZE_MAX ? size : 4 * n);
  ZSTD_inBuffer input{in, n, 0};
  std::vector<std::uint8_t> block(ZSTD_DStreamOutSize());
  const std::size_t bound = size != SIZE_MAX ? size : kMaxUncompressedBytes;
  std::size_t left = 0;
  for (;;) {
    ZSTD_outBuffer output{block.data(), block.size(), 0};
    left = ZSTD_decompressStream(dctx.get(), &output, &input);
    if (ZSTD_isError(left)) {
      return std::string("does not decompress (zstd: ") + ZSTD_getErrorName(left) + ")";
    }
    out->insert(out->end(), block.data(), block.data() + output.pos);
    if (out->size() > bound) {
      return size != SIZE_MAX ? "decompresses to more than its " + std::to_string(size) + " bytes"
                              : too_large(out->size());
    }
    // Done when the input is used up and the decoder did not stop for room.
    if (input.pos == input.size && output.pos < output.size) break;
  }
  if (left != 0) return "does not decompress (zstd frame cut short)";
  if (size != SIZE_MAX && out->size() != size) return wrong_size(out->size(), size);
  return "";
}

bool is_zstd_frame(const std::uint8_t* in, std::size_t n) {
  return n >= 4 && in[0] == 0x28 && in[1] == 0xb5 && in[2] == 0x2f && in[3] == 0xfd;
}

}  // namespace vins::datasets
