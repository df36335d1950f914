// open_ros_recording: which reader a file or rosbag2 folder needs.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <tuple>

#include "datasets/input_error.h"
#include "datasets/mcap_reader.h"
#include "datasets/ros_message.h"
#include "datasets/rosbag_reader.h"
#include "datasets/sqlite_bag_reader.h"

namespace vins::datasets {

namespace {

namespace fs = std::filesystem;

/// A rosbag2 bag split into several files: their messages one file after the other, each
/// named by its file.
class SplitRecording : public RosRecording {
 public:
  SplitRecording(std::string path, std::vector<std::unique_ptr<RosRecording>> files)
      : path_(std::move(path)), files_(std::move(files)) {}
  const std::string& path() const override { return path_; }
  std::vector<RosTopic> topics() override {
    std::vector<RosTopic> out;
    std::set<std::pair<std::string, std::string>> seen;
    for (const auto& file : files_) {
      for (const RosTopic& t : file->topics()) {
        if (seen.insert({t.name, t.type}).second) out.push_back(t);
      }
    }
    return out;
  }
  void for_each_message(const std::function<void(const RosMessage&)>& visit) override {
    for (std::size_t i = 0; i < files_.size(); ++i) {
      const std::string name = fs::path(files_[i]->path()).filename().string();
      files_[i]->for_each_message([&](const RosMessage& m) {
        RosMessage named = m;
        named.where = "in " + name + " " + m.where;
        visit(named);
      });
      // The recorder goes on to the next file only once a file is complete.
      if (i + 1 < files_.size() && files_[i]->cut_at()) {
        throw InputError(InputErrorKind::kMalformedRow, files_[i]->path(), 0,
                         "cut at byte " + std::to_string(*files_[i]->cut_at()) +
                             ", yet later files of the bag follow (a damaged copy?)");
      }
    }
  }
  std::optional<std::uint64_t> cut_at() const override { return files_.back()->cut_at(); }

 private:
  std::string path_;
  std::vector<std::unique_ptr<RosRecording>> files_;
};

/// The file list of a rosbag2 folder's metadata.yaml (its relative_file_paths), empty when it
/// has none. A small reader of that one key: rosbag2 writes it as a block list.
std::vector<std::string> listed_files(const fs::path& metadata) {
  std::ifstream in(metadata);
  std::vector<std::string> files;
  std::string line;
  std::size_t key_indent = std::string::npos;
  while (std::getline(in, line)) {
    const std::size_t indent = line.find_first_not_of(' ');
    if (indent == std::string::npos) continue;
    if (key_indent == std::string::npos) {
      if (line.compare(indent, 20, "relative_file_paths:") == 0) key_indent = indent;
      continue;
    }
    if (indent < key_indent || line[indent] != '-') {
      if (indent <= key_indent) break;
      continue;
    }
    const std::size_t start = line.find_first_not_of(' ', indent + 1);
    if (start == std::string::npos) continue;
    std::string file = line.substr(start);
    if (file.front() == '"' || file.front() == '\'') {
      file = file.substr(1, file.find(file.front(), 1) - 1);  // quoted: up to the closing quote
    } else {
      file = file.substr(0, file.find(" #"));  // unquoted: up to a comment
      while (!file.empty() && (file.back() == ' ' || file.back() == '\r')) file.pop_back();
    }
    files.push_back(file);
  }
  return files;
}

bool has_suffix(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// rosbag2 names a split bag's files <bag>_<index>.<ext>: ordered by stem, then index.
std::tuple<std::string, long long, std::string> split_order(const fs::path& file) {
  const std::string stem = file.stem().string();
  const auto underscore = stem.find_last_of('_');
  if (underscore != std::string::npos && underscore + 1 < stem.size() &&
      stem.find_first_not_of("0123456789", underscore + 1) == std::string::npos &&
      stem.size() - underscore - 1 <= 15) {
    return {stem.substr(0, underscore), std::stoll(stem.substr(underscore + 1)), stem};
  }
  return {stem, -1, stem};
}

/// Throws unless the files (sorted by split_order) are named as rosbag2 names the parts of one
/// split bag: one stem and extension, each with an index.
void check_split_names(const std::string& folder, const std::vector<fs::path>& files) {
  // A file rosbag2 compressed whole is reported as such when it is opened.
  for (const fs::path& file : files) {
    if (file.extension() == ".zstd") return;
  }
  const std::string stem = std::get<0>(split_order(files.front()));
  const std::string ext = files.front().extension().string();
  for (const fs::path& file : files) {
    const auto order = split_order(file);
    if (std::get<1>(order) >= 0 && std::get<0>(order) == stem && file.extension() == ext) continue;
    std::string names;
    for (std::size_t i = 0; i < files.size() && i < 3; ++i) {
      names += (i ? ", " : "") + files[i].filename().string();
    }
    if (files.size() > 3) names += ", ...";
    throw InputError(InputErrorKind::kMissingPath, folder, 0,
                     "a folder of " + std::to_string(files.size()) + " bag files (" + names +
                         ") without metadata.yaml, not named as the parts of one split bag "
                         "(NAME_0" +
                         ext + ", NAME_1" + ext + ", ...): give one file as --bag");
  }
}

std::unique_ptr<RosRecording> open_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot open the file");
  char head[16] = {};
  in.read(head, sizeof(head));
  const auto got = static_cast<std::size_t>(in.gcount());
  const auto starts = [&](const char* magic, std::size_t n) {
    return got >= n && std::memcmp(head, magic, n) == 0;
  };
  if (starts("#ROSBAG", 7)) {
    auto bag = std::make_unique<BagReader>(path);
    bag->read_connections();
    return bag;
  }
  if (starts("\x89MCAP", 5)) return std::make_unique<McapReader>(path);
  if (starts("SQLite format 3", 16)) return std::make_unique<SqliteBagReader>(path);
  if (starts("\x28\xb5\x2f\xfd", 4)) {
    throw InputError(InputErrorKind::kMalformedRow, path, 0,
                     "a zstd-compressed file (rosbag2's compression_mode file): decompress it "
                     "first (`zstd -d`)");
  }
  throw InputError(InputErrorKind::kMalformedRow, path, 0,
                   "not a ROS bag (a ROS 1 .bag, or a ROS 2 bag's .mcap or .db3 file)");
}

}  // namespace

std::unique_ptr<RosRecording> open_ros_recording(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    throw InputError(InputErrorKind::kMissingPath, path, 0, "no such file or folder");
  }
  if (!fs::is_directory(path, ec)) return open_file(path);
  // The files metadata.yaml lists, in its order; without one, the folder's bag files.
  std::vector<fs::path> files;
  const fs::path metadata = fs::path(path) / "metadata.yaml";
  for (const std::string& name : listed_files(metadata)) {
    // rosbag2 metadata up to version 3 prefixes each file with the bag folder's name.
    fs::path file = fs::path(path) / name;
    if (!fs::exists(file, ec)) file = fs::path(path) / fs::path(name).filename();
    if (!fs::exists(file, ec)) {
      throw InputError(InputErrorKind::kMissingPath, metadata.string(), 0,
                       "lists " + name + ", which the folder does not have");
    }
    files.push_back(file);
  }
  if (files.empty()) {
    for (const auto& entry : fs::directory_iterator(path, ec)) {
      const std::string name = entry.path().filename().string();
      if (name[0] == '.') continue;  // hidden, e.g. macOS's ._ files
      if (has_suffix(name, ".mcap") || has_suffix(name, ".db3") || has_suffix(name, ".mcap.zstd") ||
          has_suffix(name, ".db3.zstd")) {
        files.push_back(entry.path());
      }
    }
    std::sort(files.begin(), files.end(),
              [](const fs::path& a, const fs::path& b) { return split_order(a) < split_order(b); });
    // Without metadata.yaml, several files are one split bag only when named as rosbag2 names
    // the parts of one (a folder of separate bags would be read as one, its stamps clashing).
    if (files.size() > 1) check_split_names(path, files);
  }
  if (files.empty()) {
    throw InputError(InputErrorKind::kMissingPath, path, 0,
                     "a folder without .mcap or .db3 files (not a rosbag2 bag)");
  }
  std::vector<std::unique_ptr<RosRecording>> readers;
  for (const fs::path& file : files) readers.push_back(open_file(file.string()));
  if (readers.size() == 1) return std::move(readers.front());
  return std::make_unique<SplitRecording>(path, std::move(readers));
}

}  // namespace vins::datasets
