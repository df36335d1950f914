#include "datasets/sqlite_bag_reader.h"

#include <sqlite3.h>

#include <algorithm>

#include "datasets/input_error.h"

namespace vins::datasets {

namespace {

/// A prepared statement, finalized when it goes.
using Statement = std::unique_ptr<sqlite3_stmt, decltype(&sqlite3_finalize)>;

std::string column_text(sqlite3_stmt* s, int column) {
  const unsigned char* text = sqlite3_column_text(s, column);
  return text == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(text));
}

}  // namespace

SqliteBagReader::SqliteBagReader(const std::string& path) : path_(path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    const std::string why = db_ != nullptr ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot open the database: " + why);
  }
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT id, name, type, serialization_format FROM topics", -1, &raw,
                         nullptr) != SQLITE_OK) {
    const std::string why = sqlite3_errmsg(db_);
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError(InputErrorKind::kMalformedRow, path, 0,
                     "not a rosbag2 database (its topics table: " + why + ")");
  }
  const Statement statement(raw, sqlite3_finalize);
  int rc = SQLITE_ROW;
  while ((rc = sqlite3_step(raw)) == SQLITE_ROW) {
    topic_ids_.push_back(sqlite3_column_int64(raw, 0));
    topics_.push_back({column_text(raw, 1), column_text(raw, 2), column_text(raw, 3)});
  }
  if (rc != SQLITE_DONE) fail("reading the topics table: " + std::string(sqlite3_errmsg(db_)));
}

SqliteBagReader::~SqliteBagReader() { sqlite3_close(db_); }

void SqliteBagReader::fail(const std::string& message) const {
  throw InputError(InputErrorKind::kMalformedRow, path_, 0, message);
}

void SqliteBagReader::for_each_message(const std::function<void(const RosMessage&)>& visit) {
  sqlite3_stmt* raw = nullptr;
  if (sqlite3_prepare_v2(db_, "SELECT id, topic_id, timestamp, data FROM messages ORDER BY id", -1,
                         &raw, nullptr) != SQLITE_OK) {
    fail("not a rosbag2 database (its messages table: " + std::string(sqlite3_errmsg(db_)) + ")");
  }
  const Statement statement(raw, sqlite3_finalize);
  std::vector<std::uint8_t> inflated;
  int rc = SQLITE_ROW;
  while ((rc = sqlite3_step(raw)) == SQLITE_ROW) {
    RosMessage m;
    const std::int64_t id = sqlite3_column_int64(raw, 0);
    m.where = "with id " + std::to_string(id);
    const std::int64_t topic_id = sqlite3_column_int64(raw, 1);
    const auto topic = std::find(topic_ids_.begin(), topic_ids_.end(), topic_id);
    if (topic == topic_ids_.end()) {
      fail("message with id " + std::to_string(id) + " is on topic id " + std::to_string(topic_id) +
           ", which the topics table does not have");
    }
    m.topic = &topics_[static_cast<std::size_t>(topic - topic_ids_.begin())];
    m.receive_ns = sqlite3_column_int64(raw, 2);
    m.data = static_cast<const std::uint8_t*>(sqlite3_column_blob(raw, 3));
    m.size = static_cast<std::size_t>(sqlite3_column_bytes(raw, 3));
    inflate_message(path_, &m, &inflated);
    visit(m);
  }
  if (rc != SQLITE_DONE) fail("reading the messages table: " + std::string(sqlite3_errmsg(db_)));
}

}  // namespace vins::datasets
