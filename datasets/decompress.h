// The compressions robot recordings use: bz2 and lz4 chunks in ROS 1 bags, zstd and lz4 chunks
// in MCAP files, zstd messages in rosbag2 SQLite files. Each returns an empty string on success
// and otherwise why it failed, for the caller to name where.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace vins::datasets {

/// The most a compressed block may claim to hold uncompressed (1 GiB: rosbag's chunks are
/// 768 kB, a 20 Mpx colour image 60 MB).
constexpr std::size_t kMaxUncompressedBytes = std::size_t{1} << 30;

/// Decompresses n bytes that hold exactly `size` bytes uncompressed into *out, one bz2 stream.
/// Every decompressor grows its output as the data produces it, so a size claimed in a
/// damaged header costs no memory.
std::string decompress_bz2(const std::uint8_t* in, std::size_t n, std::size_t size,
                           std::vector<std::uint8_t>* out);

/// One LZ4 frame (what roslz4 and MCAP write), nothing after it.
std::string decompress_lz4(const std::uint8_t* in, std::size_t n, std::size_t size,
                           std::vector<std::uint8_t>* out);

/// One or more zstd frames; size is the expected size, or SIZE_MAX when not known (then at most
/// kMaxUncompressedBytes).
std::string decompress_zstd(const std::uint8_t* in, std::size_t n, std::size_t size,
                            std::vector<std::uint8_t>* out);

/// True when the bytes start with a zstd frame's magic number.
bool is_zstd_frame(const std::uint8_t* in, std::size_t n);

}  // namespace vins::datasets
