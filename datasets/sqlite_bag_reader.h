// rosbag2's SQLite storage (.db3, the default before Iron) read without ROS: the topics table,
// and the messages table in insertion order; messages that rosbag2 compressed one by one
// (compression_mode: message) are zstd frames and are decompressed. Every problem is an
// InputError naming the file and the message's row id.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "datasets/ros_message.h"

struct sqlite3;

namespace vins::datasets {

class SqliteBagReader : public RosRecording {
 public:
  /// Opens the database read-only and checks it has rosbag2's topics and messages tables.
  explicit SqliteBagReader(const std::string& path);
  ~SqliteBagReader() override;
  SqliteBagReader(const SqliteBagReader&) = delete;
  SqliteBagReader& operator=(const SqliteBagReader&) = delete;

  const std::string& path() const override { return path_; }
  std::vector<RosTopic> topics() override { return topics_; }
  void for_each_message(const std::function<void(const RosMessage&)>& visit) override;

 private:
  [[noreturn]] void fail(const std::string& message) const;

  std::string path_;
  sqlite3* db_ = nullptr;
  std::vector<RosTopic> topics_;
  std::vector<std::int64_t> topic_ids_;  ///< the topics table's id of each of topics_
};

}  // namespace vins::datasets
