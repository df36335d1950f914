// Writing PNG files byte by byte for tests, from the format's specification (ISO/IEC 15948):
// chunks with their CRCs, IHDR with any field values, and zlib-compressed image data.
#pragma once

#include <zlib.h>

#include <cstdint>
#include <string>

#include <gtest/gtest.h>

namespace vins::datasets::testing {

inline const std::string kPngSignature("\x89PNG\r\n\x1a\n", 8);

inline void put32(std::string* s, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) s->push_back(static_cast<char>((v >> shift) & 0xff));
}

/// A chunk: length, type, data and the CRC of type and data.
inline std::string chunk(const std::string& type, const std::string& data) {
  std::string c;
  put32(&c, static_cast<std::uint32_t>(data.size()));
  const std::string body = type + data;
  c += body;
  put32(&c, static_cast<std::uint32_t>(
                crc32(0L, reinterpret_cast<const Bytef*>(body.data()), body.size())));
  return c;
}

/// An IHDR chunk (compression and filter method 0).
inline std::string ihdr(std::uint32_t width, std::uint32_t height, int depth = 8, int colour = 0,
                        int interlace = 0) {
  std::string d;
  put32(&d, width);
  put32(&d, height);
  d += static_cast<char>(depth);
  d += static_cast<char>(colour);
  d += '\0';  // deflate
  d += '\0';  // adaptive filtering
  d += static_cast<char>(interlace);
  return chunk("IHDR", d);
}

/// raw as one zlib stream.
inline std::string deflate(const std::string& raw, int level = 6) {
  uLongf size = compressBound(raw.size());
  std::string out(size, '\0');
  EXPECT_EQ(compress2(reinterpret_cast<Bytef*>(out.data()), &size,
                      reinterpret_cast<const Bytef*>(raw.data()), raw.size(), level),
            Z_OK);
  out.resize(size);
  return out;
}

}  // namespace vins::datasets::testing
