// ROS 1 bag files (format 2.0, http://wiki.ros.org/Bags/Format/2.0) read without ROS: the
// records in file order and the messages of uncompressed, bz2- and lz4-compressed chunks. Every
// problem is an InputError naming the bag and the byte offset of the record.
#pragma once

#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "datasets/ros_message.h"

namespace vins::datasets {

class BagReader : public RosRecording {
 public:
  /// Opens the bag and checks its version line and bag header record; throws InputError.
  explicit BagReader(const std::string& path);

  /// Reads the connection records of the index section at the end of the bag (where the bag
  /// header points); a bag without an index (a recording that was stopped) is scanned whole.
  void read_connections();

  /// Calls `visit` for every message, in file order, from the first record on. A chunk that
  /// does not decompress, of another compression, a record that runs past the end or a
  /// malformed header throws InputError.
  void for_each_message(const std::function<void(const RosMessage&)>& visit) override;

  /// The connections' topics (read_connections first; complete after for_each_message).
  std::vector<RosTopic> topics() override;
  /// After for_each_message on a bag without an index (a recording that was stopped): the byte
  /// of the cut record it ended in, whose messages are lost; nullopt when it ended cleanly.
  std::optional<std::uint64_t> cut_at() const override { return cut_at_; }
  const std::string& path() const override { return path_; }

 private:
  struct Record {
    std::map<std::string, std::string> header;
    std::vector<std::uint8_t> data;
    std::uint64_t offset = 0;       ///< of the record
    std::uint64_t data_offset = 0;  ///< of its data
  };
  /// The next record of the file; false at the end of the file.
  bool next(Record* record);
  /// The records of a bz2- or lz4-compressed chunk.
  std::vector<std::uint8_t> decompress(Record& chunk, const std::string& compression) const;
  /// The connection and message records of a chunk's (uncompressed) data; data_offset: where
  /// the data is in the file when it is the file's own bytes.
  void parse_records(const std::vector<std::uint8_t>& bytes, std::uint64_t chunk_offset,
                     std::optional<std::uint64_t> data_offset,
                     const std::function<void(const RosMessage&)>& visit);
  void visit_message(const std::map<std::string, std::string>& header, const std::uint8_t* data,
                     std::size_t size, std::uint64_t offset,
                     const std::function<void(const RosMessage&)>& visit) const;
  void add_connection(const std::map<std::string, std::string>& header, const std::uint8_t* data,
                      std::size_t size, std::uint64_t offset);
  [[noreturn]] void fail(std::uint64_t offset, const std::string& message) const;

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::uint64_t first_record_ = UINT64_MAX;  ///< the record after the bag header (none yet)
  std::uint64_t index_pos_ = 0;              ///< the bag header's index_pos (0: not indexed)
  std::optional<std::uint64_t> cut_at_;
  std::map<std::uint32_t, RosTopic> connections_;
};

}  // namespace vins::datasets
