// MCAP files (https://mcap.dev/spec), the storage of ROS 2 bags since Iron, read without ROS:
// Schema, Channel and Message records in file order, at the top level or in chunks that are
// uncompressed or compressed with zstd or lz4, their CRCs checked. A file whose recording was
// stopped (no footer) is read up to its cut record. Every problem is an InputError naming the
// file and the byte of the record.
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

class McapReader : public RosRecording {
 public:
  /// Opens the file and checks its magic and Header record; throws InputError.
  explicit McapReader(const std::string& path);

  const std::string& path() const override { return path_; }
  /// The channels of the summary section, or of the whole file when it has none.
  std::vector<RosTopic> topics() override;
  void for_each_message(const std::function<void(const RosMessage&)>& visit) override;
  std::optional<std::uint64_t> cut_at() const override { return cut_at_; }

 private:
  struct Record {
    std::uint8_t op = 0;
    std::uint64_t offset = 0;  ///< of the record (its opcode)
    std::vector<std::uint8_t> content;
  };
  /// The next record; false at the end of the file, or at a cut record of a file without a
  /// footer (cut_at_ set).
  bool next(Record* record);
  /// The records of a chunk, decompressed and CRC-checked.
  void parse_chunk(const Record& chunk, const std::function<void(const RosMessage&)>* visit);
  /// Schema, Channel and Message records; others are skipped.
  void handle(std::uint8_t op, const std::uint8_t* p, std::size_t n, std::uint64_t offset,
              const std::function<void(const RosMessage&)>* visit);
  [[noreturn]] void fail(std::uint64_t offset, const std::string& message) const;

  std::string path_;
  std::ifstream in_;
  std::uint64_t size_ = 0;
  std::uint64_t first_record_ = 0;      ///< the record after the Header
  std::uint64_t summary_start_ = 0;     ///< from the footer (0: no summary section or no footer)
  bool has_footer_ = false;             ///< the file ends in a footer and the magic
  bool summary_incomplete_ = false;     ///< its summary has channels whose schemas it lacks
  std::vector<std::uint8_t> inflated_;  ///< a zstd-compressed message, decompressed
  std::optional<std::uint64_t> cut_at_;
  std::map<std::uint16_t, std::string> schemas_;  ///< schema id -> its name (the message type)
  std::map<std::uint16_t, RosTopic> channels_;
};

}  // namespace vins::datasets
