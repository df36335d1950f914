#include "datasets/rosbag_reader.h"

#include <cstring>

#include "datasets/decompress.h"
#include "datasets/input_error.h"

namespace vins::datasets {

namespace {

constexpr char kVersionLine[] = "#ROSBAG V2.0\n";
constexpr std::uint8_t kOpMessage = 0x02;
constexpr std::uint8_t kOpBagHeader = 0x03;
constexpr std::uint8_t kOpChunk = 0x05;
constexpr std::uint8_t kOpConnection = 0x07;
std::uint32_t u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

/// The name=value fields of a record header (or of a connection header in a record's data);
/// empty with *error set when they do not parse.
std::map<std::string, std::string> parse_fields(const std::uint8_t* p, std::size_t n,
                                                std::string* error) {
  std::map<std::string, std::string> fields;
  std::size_t at = 0;
  while (at < n) {
    if (n - at < 4) {
      *error = "a header field length runs past the header";
      return {};
    }
    const std::uint32_t len = u32(p + at);
    at += 4;
    if (len > n - at) {
      *error = "a header field runs past the header";
      return {};
    }
    const std::string field(reinterpret_cast<const char*>(p + at), len);
    at += len;
    const auto eq = field.find('=');
    if (eq == std::string::npos) {
      *error = "a header field has no '='";
      return {};
    }
    fields[field.substr(0, eq)] = field.substr(eq + 1);
  }
  return fields;
}

}  // namespace

BagReader::BagReader(const std::string& path) : path_(path), in_(path, std::ios::binary) {
  if (!in_) throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot open the bag");
  in_.seekg(0, std::ios::end);
  size_ = static_cast<std::uint64_t>(in_.tellg());
  in_.seekg(0);
  char line[sizeof(kVersionLine) - 1] = {};
  in_.read(line, sizeof(line));
  if (!in_ || std::memcmp(line, kVersionLine, sizeof(line)) != 0) {
    throw InputError(InputErrorKind::kMalformedRow, path, 0,
                     std::string(line, line + sizeof(line)).rfind("#ROSBAG V", 0) == 0
                         ? "not a version 2.0 bag (re-record or `rosbag fix` it)"
                         : "not a ROS bag (no '#ROSBAG V2.0' first line)");
  }
  Record header;
  if (!next(&header) || header.header["op"] != std::string(1, static_cast<char>(kOpBagHeader))) {
    fail(sizeof(kVersionLine) - 1, "expected the bag header record");
  }
  const std::string& index_pos = header.header["index_pos"];
  if (index_pos.size() != 8) fail(sizeof(kVersionLine) - 1, "the bag header has no index_pos");
  const auto* p = reinterpret_cast<const std::uint8_t*>(index_pos.data());
  index_pos_ = static_cast<std::uint64_t>(u32(p)) | (static_cast<std::uint64_t>(u32(p + 4)) << 32);
  if (index_pos_ > size_) {
    throw InputError(InputErrorKind::kMalformedRow, path, 0,
                     "truncated: its index is at byte " + std::to_string(index_pos_) +
                         " of a file of " + std::to_string(size_) + " bytes (copy it again)");
  }
  first_record_ = static_cast<std::uint64_t>(in_.tellg());
}

void BagReader::read_connections() {
  if (index_pos_ == 0) {
    for_each_message([](const RosMessage&) {});
    return;
  }
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(index_pos_));
  Record record;
  while (next(&record)) {
    if (static_cast<std::uint8_t>(record.header["op"][0]) == kOpConnection) {
      add_connection(record.header, record.data.data(), record.data.size(), record.offset);
    }
  }
}

void BagReader::fail(std::uint64_t offset, const std::string& message) const {
  throw InputError(InputErrorKind::kMalformedRow, path_, 0,
                   "byte " + std::to_string(offset) + ": " + message);
}

bool BagReader::next(Record* record) {
  const std::uint64_t offset = static_cast<std::uint64_t>(in_.tellg());
  if (offset == size_) return false;
  record->offset = offset;
  // A recording that was stopped (no index) may end in a cut record: the records before it are
  // read, the cut is reported (cut_at). In an indexed bag a cut record is an error.
  const auto cut = [&](const std::string& message) {
    if (index_pos_ != 0 || offset < first_record_) fail(offset, message + " (truncated bag?)");
    cut_at_ = offset;
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(size_));
    return false;
  };
  const auto read_block = [&](std::vector<std::uint8_t>* bytes, const char* what) {
    std::uint8_t len_bytes[4];
    if (!in_.read(reinterpret_cast<char*>(len_bytes), 4)) {
      return cut(std::string("the record's ") + what + " length runs past the end of the file");
    }
    const std::uint32_t len = u32(len_bytes);
    const std::uint64_t here = static_cast<std::uint64_t>(in_.tellg());
    if (len > size_ - here) {
      return cut(std::string("the record's ") + what + " (" + std::to_string(len) +
                 " bytes) runs past the end of the file");
    }
    bytes->resize(len);
    in_.read(reinterpret_cast<char*>(bytes->data()), len);
    return true;
  };
  std::vector<std::uint8_t> header;
  if (!read_block(&header, "header")) return false;
  std::string error;
  record->header = parse_fields(header.data(), header.size(), &error);
  if (!error.empty()) fail(offset, error);
  if (record->header["op"].size() != 1) fail(offset, "the record has no op field");
  record->data_offset = static_cast<std::uint64_t>(in_.tellg()) + 4;
  return read_block(&record->data, "data");
}

void BagReader::add_connection(const std::map<std::string, std::string>& header,
                               const std::uint8_t* data, std::size_t size, std::uint64_t offset) {
  const auto conn = header.find("conn");
  if (conn == header.end() || conn->second.size() != 4) fail(offset, "connection without an id");
  std::string error;
  const auto fields = parse_fields(data, size, &error);
  if (!error.empty()) fail(offset, "connection header: " + error);
  const auto type = fields.find("type");
  const auto topic = header.find("topic");
  if (type == fields.end() || topic == header.end()) {
    fail(offset, "connection without a topic or type");
  }
  connections_[u32(reinterpret_cast<const std::uint8_t*>(conn->second.data()))] =
      RosTopic{topic->second, type->second, "ros1"};
}

void BagReader::parse_records(const std::vector<std::uint8_t>& bytes, std::uint64_t chunk_offset,
                              std::optional<std::uint64_t> data_offset,
                              const std::function<void(const RosMessage&)>& visit) {
  std::size_t at = 0;
  while (at < bytes.size()) {
    // Uncompressed, a record's own byte in the file; compressed, its chunk's.
    const std::uint64_t offset = data_offset ? *data_offset + at : chunk_offset;
    const auto block = [&](const char* what) {
      if (bytes.size() - at < 4) fail(offset, std::string("chunk: a ") + what + " length is cut");
      const std::uint32_t len = u32(bytes.data() + at);
      at += 4;
      if (len > bytes.size() - at) {
        fail(offset, std::string("chunk: a record's ") + what + " runs past the chunk");
      }
      const std::pair<const std::uint8_t*, std::size_t> b{bytes.data() + at, len};
      at += len;
      return b;
    };
    const auto [h, hn] = block("header");
    const auto [d, dn] = block("data");
    std::string error;
    const auto header = parse_fields(h, hn, &error);
    if (!error.empty()) fail(offset, "chunk: " + error);
    const auto op = header.find("op");
    if (op == header.end() || op->second.size() != 1) fail(offset, "chunk: a record has no op");
    if (static_cast<std::uint8_t>(op->second[0]) == kOpConnection) {
      add_connection(header, d, dn, offset);
    } else if (static_cast<std::uint8_t>(op->second[0]) == kOpMessage) {
      visit_message(header, d, dn, offset, visit);
    }
  }
}

void BagReader::visit_message(const std::map<std::string, std::string>& header,
                              const std::uint8_t* data, std::size_t size, std::uint64_t offset,
                              const std::function<void(const RosMessage&)>& visit) const {
  const auto conn = header.find("conn");
  const auto time = header.find("time");
  if (conn == header.end() || conn->second.size() != 4 || time == header.end() ||
      time->second.size() != 8) {
    fail(offset, "a message without conn or time");
  }
  const auto* c = reinterpret_cast<const std::uint8_t*>(conn->second.data());
  const auto found = connections_.find(u32(c));
  if (found == connections_.end()) {
    fail(offset,
         "a message on connection " + std::to_string(u32(c)) + " before its connection record");
  }
  const auto* t = reinterpret_cast<const std::uint8_t*>(time->second.data());
  RosMessage m;
  m.topic = &found->second;
  m.receive_ns = static_cast<std::int64_t>(u32(t)) * 1000000000 + u32(t + 4);
  m.data = data;
  m.size = size;
  m.where = "at byte " + std::to_string(offset);
  visit(m);
}

std::vector<std::uint8_t> BagReader::decompress(Record& chunk,
                                                const std::string& compression) const {
  const auto size = chunk.header.find("size");
  if (size == chunk.header.end() || size->second.size() != 4) {
    fail(chunk.offset, "a " + compression + " chunk without its uncompressed size");
  }
  const std::size_t n = u32(reinterpret_cast<const std::uint8_t*>(size->second.data()));
  std::vector<std::uint8_t> out;
  const std::string error = compression == "bz2"
                                ? decompress_bz2(chunk.data.data(), chunk.data.size(), n, &out)
                                : decompress_lz4(chunk.data.data(), chunk.data.size(), n, &out);
  if (!error.empty()) fail(chunk.offset, "a " + compression + " chunk " + error);
  return out;
}

std::vector<RosTopic> BagReader::topics() {
  std::vector<RosTopic> out;
  for (const auto& [id, topic] : connections_) out.push_back(topic);
  return out;
}

void BagReader::for_each_message(const std::function<void(const RosMessage&)>& visit) {
  in_.clear();
  in_.seekg(static_cast<std::streamoff>(first_record_));
  cut_at_.reset();
  Record record;
  while (next(&record)) {
    const std::uint8_t op = static_cast<std::uint8_t>(record.header["op"][0]);
    if (op == kOpConnection) {
      add_connection(record.header, record.data.data(), record.data.size(), record.offset);
    } else if (op == kOpMessage) {
      // Outside a chunk: a recording stopped while its chunk was open (rosbag writes the chunk
      // header with size 0 first).
      visit_message(record.header, record.data.data(), record.data.size(), record.offset, visit);
    } else if (op == kOpChunk) {
      const auto compression = record.header.find("compression");
      if (compression == record.header.end()) fail(record.offset, "a chunk without compression");
      if (compression->second == "none") {
        parse_records(record.data, record.offset, record.data_offset, visit);
      } else if (compression->second == "bz2" || compression->second == "lz4") {
        parse_records(decompress(record, compression->second), record.offset, std::nullopt, visit);
      } else {
        fail(record.offset, "a chunk compressed with '" + compression->second +
                                "': vins reads uncompressed, bz2 and lz4 chunks");
      }
    }
  }
}

}  // namespace vins::datasets
