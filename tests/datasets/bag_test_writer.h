// Writing ROS 1 bags (format 2.0) for tests, from the format's specification
// (http://wiki.ros.org/Bags/Format/2.0): the version line, a 4096-byte bag header record,
// chunks of connection and message records each followed by its index data records, and at
// index_pos the connection records and chunk info records. Messages are serialized as ROS 1
// does (little-endian, uint32-prefixed strings and arrays).
#pragma once

#include <bzlib.h>
#include <lz4frame.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "factors/imu_types.h"

namespace vins::test {

class BagTestWriter {
 public:
  using Bytes = std::vector<std::uint8_t>;

  /// Chunks are closed once their data passes chunk_bytes; `compression` is what their
  /// headers say: "bz2" chunks are compressed with bzip2, "lz4" ones as an LZ4 frame with a
  /// content checksum (as roslz4 writes them), any other name is written as is.
  explicit BagTestWriter(std::size_t chunk_bytes = 200000, std::string compression = "none")
      : chunk_bytes_(chunk_bytes), compression_(std::move(compression)) {}

  /// Adds a connection; returns its id.
  std::uint32_t connection(const std::string& topic, const std::string& type) {
    const auto id = static_cast<std::uint32_t>(connections_.size());
    connections_.push_back({topic, type});
    return id;
  }

  /// A message on connection `id`, received at receive_ns.
  void message(std::uint32_t id, std::int64_t receive_ns, const Bytes& data) {
    if (!announced_.count(id)) {
      append_record(&chunk_, connection_header(id), connection_data(id));
      announced_[id] = true;
    }
    chunk_index_[id].push_back({receive_ns, static_cast<std::uint32_t>(chunk_.size())});
    Bytes header;
    field(&header, "op", Bytes{0x02});
    field(&header, "conn", u32(id));
    field(&header, "time", time(receive_ns));
    append_record(&chunk_, header, data);
    chunk_start_ = chunk_count_ == 0 ? receive_ns : std::min(chunk_start_, receive_ns);
    chunk_end_ = std::max(chunk_end_, receive_ns);
    ++chunk_count_;
    if (chunk_.size() >= chunk_bytes_) close_chunk();
  }

  /// The file as `rosbag record` leaves it when it is stopped: no index (index_pos 0), and the
  /// open chunk's header written with size 0 and no data, its records after it at the top level.
  Bytes recording_stopped() {
    Bytes open_chunk;
    Bytes header;
    field(&header, "op", Bytes{0x05});
    field(&header, "compression", Bytes{'n', 'o', 'n', 'e'});
    field(&header, "size", u32(0));
    append_record(&open_chunk, header, Bytes{});
    append(&open_chunk, chunk_);
    return file_with(0, open_chunk);
  }

  /// The whole file.
  Bytes finish() {
    close_chunk();
    Bytes index;
    for (std::uint32_t id = 0; id < connections_.size(); ++id) {
      append_record(&index, connection_header(id), connection_data(id));
    }
    for (const ChunkInfo& info : chunk_infos_) {
      Bytes header, data;
      field(&header, "op", Bytes{0x06});
      field(&header, "ver", u32(1));
      field(&header, "chunk_pos", u64(info.pos));
      field(&header, "start_time", time(info.start));
      field(&header, "end_time", time(info.end));
      field(&header, "count", u32(static_cast<std::uint32_t>(info.counts.size())));
      for (const auto& [id, count] : info.counts) {
        append(&data, u32(id));
        append(&data, u32(count));
      }
      append_record(&index, header, data);
    }
    return file_with(13 + 4096 + body_.size(), index);
  }

  /// The version line, the bag header with index_pos, the closed chunks, then `tail`.
  Bytes file_with(std::uint64_t index_pos, const Bytes& tail) const {
    const std::string version = "#ROSBAG V2.0\n";
    Bytes file(version.begin(), version.end());
    Bytes header;
    field(&header, "op", Bytes{0x03});
    field(&header, "index_pos", u64(index_pos));
    field(&header, "conn_count", u32(static_cast<std::uint32_t>(connections_.size())));
    field(&header, "chunk_count", u32(static_cast<std::uint32_t>(chunk_infos_.size())));
    const Bytes padding(4096 - 8 - header.size(), ' ');
    append_record(&file, header, padding);
    append(&file, body_);
    append(&file, tail);
    return file;
  }

  static void save(const std::string& path, const Bytes& bytes) {
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  }

  // sensor_msgs serialization.

  static Bytes imu(const factors::ImuSample& s, std::uint32_t seq) {
    Bytes b = ros_header(seq, s.t_ns, "imu4");
    for (double q : {0.0, 0.0, 0.0, 1.0}) append(&b, f64(q));
    for (int i = 0; i < 9; ++i) append(&b, f64(i == 0 ? -1.0 : 0.0));
    for (int i = 0; i < 3; ++i) append(&b, f64(s.gyr[i]));
    for (int i = 0; i < 9; ++i) append(&b, f64(0.0));
    for (int i = 0; i < 3; ++i) append(&b, f64(s.acc[i]));
    for (int i = 0; i < 9; ++i) append(&b, f64(0.0));
    return b;
  }

  /// sensor_msgs/Image of a continuous 8-bit image with `channels` channels.
  static Bytes image(const cv::Mat& m, const std::string& encoding, std::int64_t stamp_ns,
                     std::uint32_t seq) {
    Bytes b = ros_header(seq, stamp_ns, "cam0");
    append(&b, u32(static_cast<std::uint32_t>(m.rows)));
    append(&b, u32(static_cast<std::uint32_t>(m.cols)));
    append(&b, string(encoding));
    b.push_back(0);  // is_bigendian
    const auto step = static_cast<std::uint32_t>(m.cols * m.elemSize());
    append(&b, u32(step));
    append(&b, u32(step * static_cast<std::uint32_t>(m.rows)));
    for (int r = 0; r < m.rows; ++r)
      b.insert(b.end(), m.ptr<std::uint8_t>(r), m.ptr<std::uint8_t>(r) + step);
    return b;
  }

  /// sensor_msgs/CompressedImage in `format` ("png", "jpeg").
  static Bytes compressed_image(const cv::Mat& m, const std::string& format, std::int64_t stamp_ns,
                                std::uint32_t seq) {
    Bytes b = ros_header(seq, stamp_ns, "cam0");
    append(&b, string(format));
    std::vector<std::uint8_t> encoded;
    cv::imencode("." + format, m, encoded);
    append(&b, u32(static_cast<std::uint32_t>(encoded.size())));
    append(&b, encoded);
    return b;
  }

 private:
  struct ChunkInfo {
    std::uint64_t pos = 0;
    std::int64_t start = 0, end = 0;
    std::map<std::uint32_t, std::uint32_t> counts;
  };

  static void append(Bytes* b, const Bytes& more) { b->insert(b->end(), more.begin(), more.end()); }
  static Bytes u32(std::uint32_t v) {
    return {static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v >> 8),
            static_cast<std::uint8_t>(v >> 16), static_cast<std::uint8_t>(v >> 24)};
  }
  static Bytes u64(std::uint64_t v) {
    Bytes b = u32(static_cast<std::uint32_t>(v));
    append(&b, u32(static_cast<std::uint32_t>(v >> 32)));
    return b;
  }
  static Bytes f64(double v) {
    Bytes b(8);
    std::memcpy(b.data(), &v, 8);
    return b;
  }
  static Bytes time(std::int64_t ns) {
    Bytes b = u32(static_cast<std::uint32_t>(ns / 1000000000));
    append(&b, u32(static_cast<std::uint32_t>(ns % 1000000000)));
    return b;
  }
  static Bytes string(const std::string& s) {
    Bytes b = u32(static_cast<std::uint32_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
    return b;
  }
  static Bytes ros_header(std::uint32_t seq, std::int64_t stamp_ns, const std::string& frame) {
    Bytes b = u32(seq);
    append(&b, time(stamp_ns));
    append(&b, string(frame));
    return b;
  }
  static void field(Bytes* header, const std::string& name, const Bytes& value) {
    append(header, u32(static_cast<std::uint32_t>(name.size() + 1 + value.size())));
    header->insert(header->end(), name.begin(), name.end());
    header->push_back('=');
    append(header, value);
  }
  static void append_record(Bytes* out, const Bytes& header, const Bytes& data) {
    append(out, u32(static_cast<std::uint32_t>(header.size())));
    append(out, header);
    append(out, u32(static_cast<std::uint32_t>(data.size())));
    append(out, data);
  }
  Bytes connection_header(std::uint32_t id) const {
    Bytes header;
    field(&header, "op", Bytes{0x07});
    field(&header, "conn", u32(id));
    field(&header, "topic", Bytes(connections_[id].first.begin(), connections_[id].first.end()));
    return header;
  }
  Bytes connection_data(std::uint32_t id) const {
    const auto text = [](const std::string& s) { return Bytes(s.begin(), s.end()); };
    Bytes data;
    field(&data, "topic", text(connections_[id].first));
    field(&data, "type", text(connections_[id].second));
    field(&data, "md5sum", text("00000000000000000000000000000000"));
    field(&data, "message_definition", text("# test\n"));
    return data;
  }
  void close_chunk() {
    if (chunk_count_ == 0) return;
    const std::uint64_t pos = 13 + 4096 + body_.size();
    Bytes header;
    field(&header, "op", Bytes{0x05});
    field(&header, "compression", Bytes(compression_.begin(), compression_.end()));
    field(&header, "size", u32(static_cast<std::uint32_t>(chunk_.size())));
    if (compression_ == "bz2") {
      Bytes packed(chunk_.size() + chunk_.size() / 100 + 600);
      unsigned int n = static_cast<unsigned int>(packed.size());
      BZ2_bzBuffToBuffCompress(reinterpret_cast<char*>(packed.data()), &n,
                               reinterpret_cast<char*>(chunk_.data()),
                               static_cast<unsigned int>(chunk_.size()), 9, 0, 0);
      packed.resize(n);
      append_record(&body_, header, packed);
    } else if (compression_ == "lz4") {
      LZ4F_preferences_t prefs{};
      prefs.frameInfo.blockMode = LZ4F_blockIndependent;
      prefs.frameInfo.contentChecksumFlag = LZ4F_contentChecksumEnabled;
      Bytes packed(LZ4F_compressFrameBound(chunk_.size(), &prefs));
      packed.resize(
          LZ4F_compressFrame(packed.data(), packed.size(), chunk_.data(), chunk_.size(), &prefs));
      append_record(&body_, header, packed);
    } else {
      append_record(&body_, header, chunk_);
    }
    ChunkInfo info{pos, chunk_start_, chunk_end_, {}};
    for (const auto& [id, entries] : chunk_index_) {
      Bytes index_header, data;
      field(&index_header, "op", Bytes{0x04});
      field(&index_header, "ver", u32(1));
      field(&index_header, "conn", u32(id));
      field(&index_header, "count", u32(static_cast<std::uint32_t>(entries.size())));
      for (const auto& [t, offset] : entries) {
        append(&data, time(t));
        append(&data, u32(offset));
      }
      append_record(&body_, index_header, data);
      info.counts[id] = static_cast<std::uint32_t>(entries.size());
    }
    chunk_infos_.push_back(info);
    chunk_.clear();
    chunk_index_.clear();
    chunk_count_ = 0;
    chunk_end_ = 0;
  }

  std::size_t chunk_bytes_;
  std::string compression_;
  std::vector<std::pair<std::string, std::string>> connections_;  // topic, type
  std::map<std::uint32_t, bool>
      announced_;  // connections written into a chunk, as rosbag does once
  Bytes chunk_;
  std::map<std::uint32_t, std::vector<std::pair<std::int64_t, std::uint32_t>>> chunk_index_;
  std::int64_t chunk_start_ = 0, chunk_end_ = 0;
  std::size_t chunk_count_ = 0;
  Bytes body_;  // chunks and their index records
  std::vector<ChunkInfo> chunk_infos_;
};

}  // namespace vins::test
