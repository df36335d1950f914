#include "datasets/mcap_reader.h"

#include <zlib.h>

#include <cstdio>
#include <cstring>

#include "datasets/decompress.h"
#include "datasets/input_error.h"

namespace vins::datasets {

namespace {

constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
constexpr std::uint8_t kOpHeader = 0x01;
constexpr std::uint8_t kOpFooter = 0x02;
constexpr std::uint8_t kOpSchema = 0x03;
constexpr std::uint8_t kOpChannel = 0x04;
constexpr std::uint8_t kOpMessage = 0x05;
constexpr std::uint8_t kOpChunk = 0x06;
constexpr std::uint8_t kOpDataEnd = 0x0f;
constexpr std::size_t kRecordPrefix = 9;  // opcode, uint64 content length
constexpr std::size_t kFooterContent = 8 + 8 + 4;
/// A record the reader holds in memory at most: a chunk of the largest uncompressed size, with
/// room for its fields.
constexpr std::uint64_t kMaxRecordBytes = kMaxUncompressedBytes + (std::uint64_t{1} << 20);

template <typename T>
T le(const std::uint8_t* p) {
  T v = 0;
  std::memcpy(&v, p, sizeof(T));  // little-endian hosts only (x86-64, arm64)
  return v;
}

/// Reads the fields of one record's content; `fail` is called (and must throw) past its end.
class Fields {
 public:
  Fields(const std::uint8_t* p, std::size_t n, std::function<void(const std::string&)> fail)
      : p_(p), n_(n), fail_(std::move(fail)) {}
  template <typename T>
  T get(const char* what) {
    need(sizeof(T), what);
    const T v = le<T>(p_ + at_);
    at_ += sizeof(T);
    return v;
  }
  std::string string(const char* what) {
    const auto len = get<std::uint32_t>(what);
    need(len, what);
    std::string s(reinterpret_cast<const char*>(p_ + at_), len);
    at_ += len;
    return s;
  }
  /// Skips a uint32 length-prefixed field (bytes or a map).
  void skip32(const char* what) {
    const auto len = get<std::uint32_t>(what);
    need(len, what);
    at_ += len;
  }
  std::size_t at() const { return at_; }
  std::size_t left() const { return n_ - at_; }
  void need(std::uint64_t k, const char* what) const {
    if (k > n_ - at_) fail_(std::string("its ") + what + " runs past the record");
  }
  void skip(std::size_t k) { at_ += k; }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::function<void(const std::string&)> fail_;
  std::size_t at_ = 0;
};

std::string record_name(std::uint8_t op) {
  switch (op) {
    case kOpSchema:
      return "Schema record";
    case kOpChannel:
      return "Channel record";
    case kOpMessage:
      return "Message record";
    case kOpChunk:
      return "Chunk record";
    default: {
      char text[32];
      std::snprintf(text, sizeof(text), "record of op 0x%02x", op);
      return text;
    }
  }
}

}  // namespace

McapReader::McapReader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
  if (!in_) throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot open the file");
  in_.seekg(0, std::ios::end);
  size_ = static_cast<std::uint64_t>(in_.tellg());
  in_.seekg(0);
  std::uint8_t magic[8] = {};
  in_.read(reinterpret_cast<char*>(magic), 8);
  if (!in_ || std::memcmp(magic, kMagic, 8) != 0) {
    throw InputError(InputErrorKind::kMalformedRow, path, 0,
                     std::memcmp(magic, kMagic, 5) == 0
                         ? "an MCAP file of major version '" + std::string(1, char(magic[5])) +
                               "' (vins reads version 0)"
                         : "not an MCAP file (no MCAP magic)");
  }
  // A complete file ends in the Footer record and the magic.
  if (size_ >= 8 + kRecordPrefix + kFooterContent + 8) {
    std::uint8_t tail[kRecordPrefix + kFooterContent + 8];
    in_.seekg(static_cast<std::streamoff>(size_ - sizeof(tail)));
    in_.read(reinterpret_cast<char*>(tail), sizeof(tail));
    if (in_ && std::memcmp(tail + sizeof(tail) - 8, kMagic, 8) == 0 && tail[0] == kOpFooter &&
        le<std::uint64_t>(tail + 1) == kFooterContent) {
      has_footer_ = true;
      summary_start_ = le<std::uint64_t>(tail + kRecordPrefix);
      if (summary_start_ >= size_) {
        fail(size_ - sizeof(tail), "the footer's summary_start " + std::to_string(summary_start_) +
                                       " is past the end of the file");
      }
    }
  }
  in_.clear();
  in_.seekg(8);
  Record header;
  if (!next(&header) || header.op != kOpHeader) fail(8, "expected the Header record");
  first_record_ = static_cast<std::uint64_t>(in_.tellg());
  if (summary_start_ != 0 && summary_start_ < first_record_) {
    fail(size_ - (kRecordPrefix + kFooterContent + 8), "the footer's summary_start " +
                                                           std::to_string(summary_start_) +
                                                           " is before the first record");
  }
}

void McapReader::fail(std::uint64_t offset, const std::string& message) const {
  throw InputError(InputErrorKind::kMalformedRow, path_, 0,
                   "byte " + std::to_string(offset) + ": " + message);
}

bool McapReader::next(Record* record) {
  const auto offset = static_cast<std::uint64_t>(in_.tellg());
  const std::uint64_t end = has_footer_ ? size_ - 8 : size_;
  if (offset >= end) return false;
  record->offset = offset;
  const auto cut = [&](const std::string& message) {
    if (has_footer_ || first_record_ == 0) fail(offset, message + " (truncated file?)");
    cut_at_ = offset;
    return false;
  };
  std::uint8_t prefix[kRecordPrefix];
  if (end - offset < kRecordPrefix) return cut("a record's opcode and length are cut");
  in_.read(reinterpret_cast<char*>(prefix), kRecordPrefix);
  record->op = prefix[0];
  const auto length = le<std::uint64_t>(prefix + 1);
  if (length > end - offset - kRecordPrefix) {
    return cut("its " + record_name(record->op) + " (" + std::to_string(length) +
               " bytes) runs past the end of the file");
  }
  // Only the records the reader uses are read; others (attachments, indexes, metadata) are
  // skipped.
  const bool used = record->op == kOpHeader || record->op == kOpFooter || record->op == kOpSchema ||
                    record->op == kOpChannel || record->op == kOpMessage || record->op == kOpChunk;
  if (!used) {
    record->content.clear();
    in_.seekg(static_cast<std::streamoff>(length), std::ios::cur);
    return true;
  }
  if (length > kMaxRecordBytes) {
    fail(offset, "a " + record_name(record->op) + " of " + std::to_string(length) +
                     " bytes (at most " + std::to_string(kMaxRecordBytes) + ")");
  }
  record->content.resize(length);
  in_.read(reinterpret_cast<char*>(record->content.data()), static_cast<std::streamsize>(length));
  if (!in_) fail(offset, "cannot read the record");
  return true;
}

void McapReader::handle(std::uint8_t op, const std::uint8_t* p, std::size_t n, std::uint64_t offset,
                        const std::function<void(const RosMessage&)>* visit) {
  Fields f(p, n,
           [&](const std::string& why) { fail(offset, "a " + record_name(op) + ": " + why); });
  if (op == kOpSchema) {
    const auto id = f.get<std::uint16_t>("id");
    const std::string name = f.string("name");
    if (id != 0) schemas_[id] = name;
  } else if (op == kOpChannel) {
    const auto id = f.get<std::uint16_t>("id");
    const auto schema = f.get<std::uint16_t>("schema_id");
    RosTopic topic;
    topic.name = f.string("topic");
    topic.encoding = f.string("message_encoding");
    if (schema != 0) {
      const auto found = schemas_.find(schema);
      if (found == schemas_.end()) {
        // A summary may repeat the channels without their schemas (the mcap writers'
        // noRepeatedSchemas): the data section has them.
        if (visit == nullptr) {
          summary_incomplete_ = true;
          return;
        }
        fail(offset, "channel " + topic.name + " refers to schema " + std::to_string(schema) +
                         " before its Schema record");
      }
      topic.type = found->second;
    }
    channels_[id] = topic;
  } else if (op == kOpMessage && visit != nullptr) {
    const auto channel = f.get<std::uint16_t>("channel_id");
    f.get<std::uint32_t>("sequence");
    const auto log_time = f.get<std::uint64_t>("log_time");
    f.get<std::uint64_t>("publish_time");
    const auto found = channels_.find(channel);
    if (found == channels_.end()) {
      fail(offset,
           "a message on channel " + std::to_string(channel) + " before its Channel record");
    }
    RosMessage m;
    m.topic = &found->second;
    m.receive_ns = static_cast<std::int64_t>(log_time);
    m.data = p + f.at();
    m.size = f.left();
    m.where = "at byte " + std::to_string(offset);
    inflate_message(path_, &m, &inflated_);  // rosbag2's compression_mode message
    (*visit)(m);
  }
}

void McapReader::parse_chunk(const Record& chunk,
                             const std::function<void(const RosMessage&)>* visit) {
  Fields f(chunk.content.data(), chunk.content.size(),
           [&](const std::string& why) { fail(chunk.offset, "a Chunk record: " + why); });
  f.get<std::uint64_t>("message_start_time");
  f.get<std::uint64_t>("message_end_time");
  const auto size = f.get<std::uint64_t>("uncompressed_size");
  const auto crc = f.get<std::uint32_t>("uncompressed_crc");
  const std::string compression = f.string("compression");
  const auto n = f.get<std::uint64_t>("records length");
  f.need(n, "records");
  const std::uint8_t* records = chunk.content.data() + f.at();
  std::vector<std::uint8_t> inflated;
  if (compression.empty()) {
    if (n != size) {
      fail(chunk.offset,
           "an uncompressed chunk of " + std::to_string(n) + " bytes says " + std::to_string(size));
    }
  } else if (compression == "zstd" || compression == "lz4") {
    if (size > kMaxUncompressedBytes) {
      fail(chunk.offset, "a " + compression + " chunk claims " + std::to_string(size) +
                             " bytes uncompressed (at most " +
                             std::to_string(kMaxUncompressedBytes) + ")");
    }
    const std::string error = compression == "zstd" ? decompress_zstd(records, n, size, &inflated)
                                                    : decompress_lz4(records, n, size, &inflated);
    if (!error.empty()) fail(chunk.offset, "a " + compression + " chunk " + error);
    records = inflated.data();
  } else {
    fail(chunk.offset, "a chunk compressed with '" + compression +
                           "': vins reads uncompressed, zstd and lz4 chunks");
  }
  if (crc != 0) {
    const auto actual = static_cast<std::uint32_t>(
        crc32_z(crc32(0L, Z_NULL, 0), records, static_cast<z_size_t>(size)));
    if (actual != crc) {
      fail(chunk.offset, "a chunk whose records fail their CRC (damaged file)");
    }
  }
  // Uncompressed, a record is named by its own byte; compressed, by its chunk's.
  const std::uint64_t records_offset = chunk.offset + kRecordPrefix + f.at();
  std::size_t at = 0;
  while (at < size) {
    const std::uint64_t offset = compression.empty() ? records_offset + at : chunk.offset;
    if (size - at < kRecordPrefix) fail(offset, "a chunk ends in a cut record");
    const std::uint8_t op = records[at];
    const auto length = le<std::uint64_t>(records + at + 1);
    if (length > size - at - kRecordPrefix) {
      fail(offset, "a " + record_name(op) + " runs past its chunk");
    }
    handle(op, records + at + kRecordPrefix, length, offset, visit);
    at += kRecordPrefix + length;
  }
}

std::vector<RosTopic> McapReader::topics() {
  if (summary_start_ != 0) {
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(summary_start_));
    Record record;
    while (next(&record) && record.op != kOpFooter) {
      handle(record.op, record.content.data(), record.content.size(), record.offset, nullptr);
    }
  }
  if (channels_.empty() || summary_incomplete_) {
    channels_.clear();
    for_each_message([](const RosMessage&) {});
  }
  std::vector<RosTopic> out;
  for (const auto& [id, topic] : channels_) out.push_back(topic);
  return out;
}

void McapReader::for_each_message(const std::function<void(const RosMessage&)>& visit) {
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(first_record_));
  cut_at_.reset();
  Record record;
  while (next(&record)) {
    if (record.op == kOpDataEnd || record.op == kOpFooter) break;
    if (record.op == kOpChunk) {
      parse_chunk(record, &visit);
    } else {
      handle(record.op, record.content.data(), record.content.size(), record.offset, &visit);
    }
  }
}

}  // namespace vins::datasets
