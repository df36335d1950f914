// Writing ROS 2 bags for tests, from the specifications: sensor_msgs in CDR (the OMG CDR
// encapsulation ROS 2's middleware uses: a 4-byte header, then each primitive aligned to its
// size from the end of that header, strings counting their NUL); MCAP files
// (https://mcap.dev/spec: magic, Header, chunks of Schema / Channel / Message records, Data End,
// a summary section with the Schema and Channel records, Footer, magic); and rosbag2's SQLite
// tables (topics, messages).
#pragma once

#include <lz4frame.h>
#include <sqlite3.h>
#include <zlib.h>
#include <zstd.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <Eigen/Geometry>

#include "factors/imu_types.h"

namespace vins::test {

using Bytes = std::vector<std::uint8_t>;

/// A CDR message under construction. xcdr2: the XCDR2 encapsulation (0x0007), whose alignment
/// is at most 4 bytes.
class CdrWriter {
 public:
  explicit CdrWriter(bool xcdr2 = false) : max_align_(xcdr2 ? 4 : 8) {
    bytes_ = {0x00, static_cast<std::uint8_t>(xcdr2 ? 0x07 : 0x01), 0x00, 0x00};
  }
  void u8(std::uint8_t v) { bytes_.push_back(v); }
  void u32(std::uint32_t v) { put(&v, 4); }
  void f64(double v) { put(&v, 8); }
  void string(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
  }
  void sequence(const std::uint8_t* p, std::size_t n) {
    u32(static_cast<std::uint32_t>(n));
    bytes_.insert(bytes_.end(), p, p + n);
  }
  void header(std::int64_t stamp_ns, const std::string& frame) {
    u32(static_cast<std::uint32_t>(stamp_ns / 1000000000));
    u32(static_cast<std::uint32_t>(stamp_ns % 1000000000));
    string(frame);
  }
  const Bytes& bytes() const { return bytes_; }

 private:
  void put(const void* v, std::size_t n) {
    const std::size_t a = std::min(n, max_align_);
    while ((bytes_.size() - 4) % a != 0) bytes_.push_back(0);
    const auto* p = static_cast<const std::uint8_t*>(v);
    bytes_.insert(bytes_.end(), p, p + n);
  }
  std::size_t max_align_;
  Bytes bytes_;
};

/// sensor_msgs/msg/Imu.
inline Bytes cdr_imu(const factors::ImuSample& s, bool xcdr2 = false) {
  CdrWriter w(xcdr2);
  w.header(s.t_ns, "imu4");
  for (double q : {0.0, 0.0, 0.0, 1.0}) w.f64(q);
  for (int i = 0; i < 9; ++i) w.f64(i == 0 ? -1.0 : 0.0);
  for (int i = 0; i < 3; ++i) w.f64(s.gyr[i]);
  for (int i = 0; i < 9; ++i) w.f64(0.0);
  for (int i = 0; i < 3; ++i) w.f64(s.acc[i]);
  for (int i = 0; i < 9; ++i) w.f64(0.0);
  return w.bytes();
}

/// sensor_msgs/msg/Image of a continuous 8-bit image.
inline Bytes cdr_image(const cv::Mat& m, const std::string& encoding, std::int64_t stamp_ns,
                       bool xcdr2 = false) {
  CdrWriter w(xcdr2);
  w.header(stamp_ns, "cam0");
  w.u32(static_cast<std::uint32_t>(m.rows));
  w.u32(static_cast<std::uint32_t>(m.cols));
  w.string(encoding);
  w.u8(0);  // is_bigendian
  const auto step = static_cast<std::uint32_t>(m.cols * m.elemSize());
  w.u32(step);
  w.sequence(m.ptr<std::uint8_t>(0), step * static_cast<std::size_t>(m.rows));
  return w.bytes();
}

/// sensor_msgs/msg/CompressedImage in `format` ("png", "jpeg").
inline Bytes cdr_compressed_image(const cv::Mat& m, const std::string& format,
                                  std::int64_t stamp_ns) {
  CdrWriter w;
  w.header(stamp_ns, "cam0");
  w.string(format);
  std::vector<std::uint8_t> encoded;
  cv::imencode("." + format, m, encoded);
  w.sequence(encoded.data(), encoded.size());
  return w.bytes();
}

/// geometry_msgs/msg/PoseStamped, PoseWithCovarianceStamped, TransformStamped or
/// nav_msgs/msg/Odometry (`type` without the package) of a pose at stamp_ns.
inline Bytes cdr_pose(const std::string& type, std::int64_t stamp_ns, const Eigen::Vector3d& p,
                      const Eigen::Quaterniond& q) {
  CdrWriter w;
  w.header(stamp_ns, "world");
  if (type == "TransformStamped" || type == "Odometry") w.string("body");
  for (int i = 0; i < 3; ++i) w.f64(p[i]);
  for (double v : {q.x(), q.y(), q.z(), q.w()}) w.f64(v);
  if (type == "PoseWithCovarianceStamped" || type == "Odometry") {
    for (int i = 0; i < 36; ++i) w.f64(i % 7 == 0 ? 0.01 : 0.0);
  }
  if (type == "Odometry") {
    for (int i = 0; i < 6 + 36; ++i) w.f64(0.0);  // twist and its covariance
  }
  return w.bytes();
}

/// An MCAP file of ROS 2 messages (profile ros2, message encoding cdr, ros2msg schemas).
class McapTestWriter {
 public:
  /// compression: "", "zstd" or "lz4" (an LZ4 frame); chunks close once their records pass
  /// chunk_bytes.
  explicit McapTestWriter(std::string compression = "", std::size_t chunk_bytes = 400000)
      : compression_(std::move(compression)), chunk_bytes_(chunk_bytes) {}

  /// Adds a topic (a schema and a channel); returns the channel id.
  std::uint16_t channel(const std::string& topic, const std::string& type,
                        const std::string& encoding = "cdr") {
    const auto id = static_cast<std::uint16_t>(channels_.size() + 1);
    Bytes schema;
    append(&schema, le<std::uint16_t>(id));
    append(&schema, str(type));
    append(&schema, str("ros2msg"));
    append(&schema, str("# test\n"));
    Bytes channel;
    append(&channel, le<std::uint16_t>(id));
    append(&channel, le<std::uint16_t>(id));  // its schema
    append(&channel, str(topic));
    append(&channel, str(encoding));
    append(&channel, le<std::uint32_t>(0));  // metadata: an empty map
    channels_.push_back({schema, channel});
    return id;
  }

  void message(std::uint16_t channel, std::int64_t log_ns, const Bytes& data) {
    if (!announced_.count(channel)) {
      record(&chunk_, 0x03, channels_[channel - 1u].first);
      record(&chunk_, 0x04, channels_[channel - 1u].second);
      announced_[channel] = true;
    }
    Bytes m;
    append(&m, le<std::uint16_t>(channel));
    append(&m, le<std::uint32_t>(sequence_++));
    append(&m, le<std::uint64_t>(static_cast<std::uint64_t>(log_ns)));
    append(&m, le<std::uint64_t>(static_cast<std::uint64_t>(log_ns)));
    if (zstd_messages) {
      Bytes packed(ZSTD_compressBound(data.size()));
      packed.resize(ZSTD_compress(packed.data(), packed.size(), data.data(), data.size(), 3));
      append(&m, packed);
    } else {
      append(&m, data);
    }
    record(&chunk_, 0x05, m);
    start_ = std::min(start_, static_cast<std::uint64_t>(log_ns));
    end_ = std::max(end_, static_cast<std::uint64_t>(log_ns));
    if (chunk_.size() >= chunk_bytes_) close_chunk();
  }

  /// The whole file; with_summary false leaves the summary section out (summary_start 0).
  Bytes finish(bool with_summary = true) {
    close_chunk();
    Bytes file(kMagic, kMagic + 8);
    Bytes header;
    append(&header, str("ros2"));
    append(&header, str("vins-drt test"));
    record(&file, 0x01, header);
    append(&file, body_);
    record(&file, 0x0f, le<std::uint32_t>(0));  // Data End, no CRC
    std::uint64_t summary_start = 0;
    if (with_summary) {
      summary_start = file.size();
      if (summary_schemas) {
        for (const auto& [schema, channel] : channels_) record(&file, 0x03, schema);
      }
      for (const auto& [schema, channel] : channels_) record(&file, 0x04, channel);
    }
    Bytes footer;
    append(&footer, le<std::uint64_t>(summary_start));
    append(&footer, le<std::uint64_t>(0));
    append(&footer, le<std::uint32_t>(0));
    record(&file, 0x02, footer);
    file.insert(file.end(), kMagic, kMagic + 8);
    return file;
  }

  /// Each message's data as a zstd frame (rosbag2's compression_mode message).
  bool zstd_messages = false;
  /// The summary repeats the schemas (false: its channels only, as mcap's noRepeatedSchemas).
  bool summary_schemas = true;

  template <typename T>
  static Bytes le(T v) {
    Bytes b(sizeof(T));
    std::memcpy(b.data(), &v, sizeof(T));
    return b;
  }
  static void append(Bytes* b, const Bytes& more) { b->insert(b->end(), more.begin(), more.end()); }

 private:
  static constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
  static Bytes str(const std::string& s) {
    Bytes b(4 + s.size());
    const auto n = static_cast<std::uint32_t>(s.size());
    std::memcpy(b.data(), &n, 4);
    std::memcpy(b.data() + 4, s.data(), s.size());
    return b;
  }
  static void record(Bytes* out, std::uint8_t op, const Bytes& content) {
    out->push_back(op);
    append(out, le<std::uint64_t>(content.size()));
    append(out, content);
  }
  void close_chunk() {
    if (chunk_.empty()) return;
    Bytes packed = chunk_;
    if (compression_ == "zstd") {
      packed.resize(ZSTD_compressBound(chunk_.size()));
      packed.resize(ZSTD_compress(packed.data(), packed.size(), chunk_.data(), chunk_.size(), 3));
    } else if (compression_ == "lz4") {
      LZ4F_preferences_t prefs{};
      packed.resize(LZ4F_compressFrameBound(chunk_.size(), &prefs));
      packed.resize(
          LZ4F_compressFrame(packed.data(), packed.size(), chunk_.data(), chunk_.size(), &prefs));
    }
    Bytes c;
    append(&c, le<std::uint64_t>(start_));
    append(&c, le<std::uint64_t>(end_));
    append(&c, le<std::uint64_t>(chunk_.size()));
    append(&c, le<std::uint32_t>(static_cast<std::uint32_t>(
                   crc32(crc32(0L, Z_NULL, 0), chunk_.data(), static_cast<uInt>(chunk_.size())))));
    append(&c, str(compression_));
    append(&c, le<std::uint64_t>(packed.size()));
    append(&c, packed);
    record(&body_, 0x06, c);
    chunk_.clear();
    start_ = UINT64_MAX;
    end_ = 0;
  }

  std::string compression_;
  std::size_t chunk_bytes_;
  std::vector<std::pair<Bytes, Bytes>> channels_;  // schema and channel records' content
  std::map<std::uint16_t, bool> announced_;
  std::uint32_t sequence_ = 0;
  Bytes chunk_, body_;
  std::uint64_t start_ = UINT64_MAX, end_ = 0;
};

/// rosbag2's SQLite storage: `topics` (name, type, cdr) and `messages` in the order given;
/// zstd_messages compresses each message's data (rosbag2's compression_mode message).
class SqliteTestWriter {
 public:
  struct Message {
    int topic;  ///< index into the topics
    std::int64_t receive_ns;
    Bytes data;
  };
  static void write(const std::string& path,
                    const std::vector<std::pair<std::string, std::string>>& topics,
                    const std::vector<Message>& messages, bool zstd_messages = false) {
    sqlite3* db = nullptr;
    sqlite3_open(path.c_str(), &db);
    sqlite3_exec(db,
                 "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT "
                 "NULL);"
                 "INSERT INTO schema VALUES(3, 'humble');"
                 "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT "
                 "NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
                 "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
                 "timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
                 "BEGIN;",
                 nullptr, nullptr, nullptr);
    sqlite3_stmt* t = nullptr;
    sqlite3_prepare_v2(db, "INSERT INTO topics VALUES(?, ?, ?, 'cdr', '')", -1, &t, nullptr);
    for (std::size_t i = 0; i < topics.size(); ++i) {
      sqlite3_bind_int64(t, 1, static_cast<sqlite3_int64>(i + 1));
      sqlite3_bind_text(t, 2, topics[i].first.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(t, 3, topics[i].second.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_step(t);
      sqlite3_reset(t);
    }
    sqlite3_finalize(t);
    sqlite3_stmt* m = nullptr;
    sqlite3_prepare_v2(db, "INSERT INTO messages(topic_id, timestamp, data) VALUES(?, ?, ?)", -1,
                       &m, nullptr);
    for (const Message& msg : messages) {
      Bytes data = msg.data;
      if (zstd_messages) {
        data.resize(ZSTD_compressBound(msg.data.size()));
        data.resize(ZSTD_compress(data.data(), data.size(), msg.data.data(), msg.data.size(), 3));
      }
      sqlite3_bind_int64(m, 1, msg.topic + 1);
      sqlite3_bind_int64(m, 2, msg.receive_ns);
      sqlite3_bind_blob(m, 3, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
      sqlite3_step(m);
      sqlite3_reset(m);
    }
    sqlite3_finalize(m);
    sqlite3_exec(db, "COMMIT;", nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
};

}  // namespace vins::test
