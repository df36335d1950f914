// ROS 1 bag files (format 2.0, http://wiki.ros.org/Bags/Format/2.0) read without ROS: the
// records in file order, the messages of uncompressed and bz2-compressed chunks, and the three
// sensor_msgs types a visual-inertial recording has (Imu, Image, CompressedImage). Every problem is
// an InputError naming the bag and the byte offset of the record.
#pragma once

#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "factors/imu_types.h"

namespace vins::datasets {

/// A connection: one topic with its message type.
struct BagConnection {
  std::string topic;
  std::string type;  ///< e.g. sensor_msgs/Imu
};

/// One message: its connection, the recorder's receive time and the serialized bytes.
struct BagMessage {
  const BagConnection* connection = nullptr;
  std::int64_t receive_ns = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::uint64_t offset =
      0;  ///< byte of the message record in the file (of its chunk if compressed)
};

class BagReader {
 public:
  /// Opens the bag and checks its version line and bag header record; throws InputError.
  explicit BagReader(const std::string& path);

  /// Reads the connection records of the index section at the end of the bag (where the bag
  /// header points); a bag without an index (a recording that was stopped) is scanned whole.
  void read_connections();

  /// Calls `visit` for every message, in file order, from the first record on. An lz4 chunk
  /// (not read: `rosbag decompress` the bag first), a bz2 chunk that does not decompress, a
  /// record that runs past the end or a malformed header throws InputError.
  void for_each_message(const std::function<void(const BagMessage&)>& visit);

  /// Connections by id (complete after for_each_message).
  const std::map<std::uint32_t, BagConnection>& connections() const { return connections_; }
  /// After for_each_message on a bag without an index (a recording that was stopped): the byte
  /// of the cut record it ended in, whose messages are lost; nullopt when it ended cleanly.
  std::optional<std::uint64_t> cut_at() const { return cut_at_; }
  const std::string& path() const { return path_; }

 private:
  struct Record {
    std::map<std::string, std::string> header;
    std::vector<std::uint8_t> data;
    std::uint64_t offset = 0;       ///< of the record
    std::uint64_t data_offset = 0;  ///< of its data
  };
  /// The next record of the file; false at the end of the file.
  bool next(Record* record);
  /// The records of a bz2-compressed chunk (its data is handed to bzip2 in place).
  std::vector<std::uint8_t> decompress_bz2(Record& chunk) const;
  /// The connection and message records of a chunk's (uncompressed) data; data_offset: where
  /// the data is in the file when it is the file's own bytes.
  void parse_records(const std::vector<std::uint8_t>& bytes, std::uint64_t chunk_offset,
                     std::optional<std::uint64_t> data_offset,
                     const std::function<void(const BagMessage&)>& visit);
  void visit_message(const std::map<std::string, std::string>& header, const std::uint8_t* data,
                     std::size_t size, std::uint64_t offset,
                     const std::function<void(const BagMessage&)>& visit) const;
  void add_connection(const std::map<std::string, std::string>& header, const std::uint8_t* data,
                      std::size_t size, std::uint64_t offset);
  [[noreturn]] void fail(std::uint64_t offset, const std::string& message) const;

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::uint64_t first_record_ = UINT64_MAX;  ///< the record after the bag header (none yet)
  std::uint64_t index_pos_ = 0;              ///< the bag header's index_pos (0: not indexed)
  std::optional<std::uint64_t> cut_at_;
  std::map<std::uint32_t, BagConnection> connections_;
};

/// sensor_msgs/Imu: angular velocity and linear acceleration at the header stamp. Throws
/// InputError (naming the bag and message offset) for a message that is too short.
factors::ImuSample decode_imu(const BagReader& bag, const BagMessage& message);

/// sensor_msgs/Image (mono8, 8UC1, rgb8, bgr8, rgba8, bgra8) or sensor_msgs/CompressedImage
/// (any format OpenCV decodes) as an 8-bit gray image; *stamp_ns receives the header stamp.
/// Throws InputError for other encodings (16-bit, Bayer), a truncated or undecodable image.
cv::Mat decode_gray_image(const BagReader& bag, const BagMessage& message, std::int64_t* stamp_ns);

}  // namespace vins::datasets
