#include "config/yaml_source.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "config/config_error.h"
#include "datasets/euroc_writer.h"
#include "datasets/sensor_yaml.h"

namespace vins::config {

namespace {

std::string read_text(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ConfigError(path, "", "is a folder, not a config file");
  }
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec)) {
    throw ConfigError(path, "", "is not a regular file (a device or a pipe), not a config file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(path, "", "cannot open the config file");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  if (const int line = datasets::yaml_nesting_overflow_line(text)) {
    throw ConfigError(path, "line " + std::to_string(line),
                      "malformed YAML: nested deeper than " +
                          std::to_string(datasets::kMaxYamlNesting) + " levels");
  }
  // OpenCV-style "%YAML:1.0" first lines (as in VINS-Mono configs) are not YAML 1.2: blank it.
  if (text.rfind("%YAML:", 0) == 0) {
    text.replace(0, text.find('\n'), "");
  }
  return text;
}

double orthogonality_error(const Eigen::Matrix3d& R) {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
}

}  // namespace

std::string describe(const Leaf& leaf, const std::string& key) {
  return leaf.line > 0 ? key + " (line " + std::to_string(leaf.line) + ")" : key;
}

void flatten(const YAML::Node& node, const std::string& prefix, const std::string& origin,
             std::map<std::string, Leaf>& out, int key_line) {
  if (node.IsMap()) {
    std::map<std::string, int> seen;  // key -> line, within this map
    for (const auto& kv : node) {
      if (!kv.first.IsScalar()) {
        throw ConfigError(origin, prefix, "map keys must be plain names");
      }
      const std::string key = prefix.empty() ? kv.first.Scalar() : prefix + "." + kv.first.Scalar();
      const int line = kv.first.Mark().line + 1;
      const auto [first, fresh] = seen.emplace(kv.first.Scalar(), line);
      if (!fresh) {
        throw ConfigError(
            origin, key + " (line " + std::to_string(line) + ")",
            "duplicate key (first given on line " + std::to_string(first->second) + ")");
      }
      flatten(kv.second, key, origin, out, line);
    }
    return;
  }
  if (prefix.empty()) {
    throw ConfigError(origin, "", "the top level must be a map of sections");
  }
  if (node.IsNull()) {
    throw ConfigError(origin, prefix, "has no value");
  }
  out[prefix] = Leaf{node, key_line > 0 ? key_line : node.Mark().line + 1, origin};
}

YAML::Node load_yaml_file(const std::string& path) {
  try {
    const std::vector<YAML::Node> documents = YAML::LoadAll(read_text(path));
    if (documents.size() > 1) {
      throw ConfigError(path, "",
                        "more than one YAML document (the second starts at line " +
                            std::to_string(documents[1].Mark().line + 1) + "); give one per file");
    }
    return documents.empty() ? YAML::Node() : documents.front();
  } catch (const YAML::Exception& e) {
    throw ConfigError(path, "",
                      "malformed YAML at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

std::string shortest_text(double value) {
  std::string text = datasets::number_text(value);
  // "1e-04" -> "1e-4": the exponent without its leading zeros (sensor.yaml files keep them).
  const auto e = text.find('e');
  if (e != std::string::npos) {
    const std::size_t digits = e + 2;
    while (digits + 1 < text.size() && text[digits] == '0') text.erase(digits, 1);
  }
  return text;
}

std::string pose_problem(const Eigen::Matrix4d& m) {
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
    return "last row must be [0, 0, 0, 1]";
  }
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const double orth = orthogonality_error(R);
  if (orth > 1e-5 || R.determinant() < 0.0) {
    std::ostringstream msg;
    msg << "the rotation part is not a rotation (|R^T R - I| = " << orth
        << ", det = " << R.determinant() << ")";
    return msg.str();
  }
  // A camera 100 m from its IMU is a unit mix-up (mm written as m), not a rig.
  const double distance = m.block<3, 1>(0, 3).norm();
  if (!(distance <= 100.0)) {
    std::ostringstream msg;
    msg << "the translation is " << distance << " m from the body frame (at most 100 m)";
    return msg.str();
  }
  return "";
}

Eigen::Isometry3d pose_from_matrix(const Eigen::Matrix4d& m) {
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() =
      orthogonality_error(R) > 1e-12 ? Eigen::Quaterniond(R).normalized().toRotationMatrix() : R;
  pose.translation() = m.block<3, 1>(0, 3);
  return pose;
}

YamlFile::YamlFile(const std::string& path, MapLists map_lists) : path_(path) {
  const YAML::Node root = load_yaml_file(path);
  if (!root.IsMap()) throw ConfigError(path, "", "the top level must be a map of keys");
  flatten(root, "", path, leaves_);
  // Basalt's per-camera T_imu_cam and intrinsics: each entry under its index (a list within an
  // entry too), the list keeping its line for messages.
  bool again = map_lists == MapLists::kIndexed;
  while (again) {
    again = false;
    std::vector<std::string> lists;
    for (const auto& [key, leaf] : leaves_) {
      if (!leaf.node.IsSequence() || leaf.node.size() == 0) continue;
      bool maps = true;
      for (const auto& item : leaf.node) maps = maps && item.IsMap();
      if (maps) lists.push_back(key);
    }
    for (const std::string& key : lists) {
      const Leaf list = leaves_.at(key);
      leaves_.erase(key);
      lines_[key] = list.line;
      for (std::size_t i = 0; i < list.node.size(); ++i) {
        flatten(list.node[i], key + "." + std::to_string(i), path, leaves_);
      }
      again = true;
    }
  }
  for (const auto& kv : root) {
    top_keys_.push_back(kv.first.Scalar());
    lines_[kv.first.Scalar()] = kv.first.Mark().line + 1;
  }
}

std::vector<std::string> YamlFile::children(const std::string& key) const {
  // A child's place is its first leaf's (line, column): keys of a one-line map (JSON's
  // {"px": 0, "py": 0}) keep their order too.
  std::map<std::string, std::pair<int, int>> first;
  const std::string prefix = key + ".";
  for (auto it = leaves_.lower_bound(prefix);
       it != leaves_.end() && it->first.rfind(prefix, 0) == 0; ++it) {
    const std::string rest = it->first.substr(prefix.size());
    const std::string name = rest.substr(0, rest.find('.'));
    const std::pair<int, int> at{it->second.line, it->second.node.Mark().column};
    const auto [entry, fresh] = first.emplace(name, at);
    if (!fresh) entry->second = std::min(entry->second, at);
  }
  std::map<std::pair<int, int>, std::string> by_place;
  for (const auto& [name, at] : first) by_place[at] = name;
  std::vector<std::string> out;
  for (const auto& [at, name] : by_place) out.push_back(name);
  return out;
}

bool YamlFile::has(const std::string& key) const {
  if (leaves_.count(key)) return true;
  const auto after = leaves_.lower_bound(key + ".");
  return after != leaves_.end() && after->first.rfind(key + ".", 0) == 0;
}

std::string YamlFile::where(const std::string& key) const {
  const auto leaf = leaves_.find(key);
  if (leaf != leaves_.end()) return describe(leaf->second, key);
  const auto top = lines_.find(key);
  if (top != lines_.end()) return key + " (line " + std::to_string(top->second) + ")";
  // A map: the line of its first leaf.
  int first = 0;
  const std::string prefix = key + ".";
  for (auto it = leaves_.lower_bound(prefix);
       it != leaves_.end() && it->first.rfind(prefix, 0) == 0; ++it) {
    if (it->second.line > 0 && (first == 0 || it->second.line < first)) first = it->second.line;
  }
  return first > 0 ? key + " (line " + std::to_string(first) + ")" : key;
}

void YamlFile::fail(const std::string& key, const std::string& message) const {
  throw ConfigError(path_, where(key), message);
}

std::string YamlFile::scalar(const std::string& key) const {
  const Leaf& l = leaf(key);
  if (!l.node.IsScalar()) fail(key, "expected a single value");
  return l.node.Scalar();
}

double YamlFile::number(const std::string& key) const { return parse_number(key, scalar(key)); }

int YamlFile::integer(const std::string& key) const {
  const double d = number(key);
  if (d != std::floor(d) || std::abs(d) > 1e9) {
    fail(key, "expected an integer, got '" + scalar(key) + "'");
  }
  return static_cast<int>(d);
}

bool YamlFile::flag(const std::string& key) const {
  const std::string s = scalar(key);
  if (s != "0" && s != "1") fail(key, "expected 0 or 1, got '" + s + "'");
  return s == "1";
}

std::vector<double> YamlFile::numbers(const std::string& key, std::size_t n) const {
  const Leaf& l = leaf(key);
  const std::string shape =
      "expected a list of " + std::to_string(n) + (n == 1 ? " number" : " numbers");
  if (!l.node.IsSequence() || l.node.size() != n) fail(key, shape);
  std::vector<double> out;
  for (const auto& item : l.node) {
    if (!item.IsScalar()) fail(key, shape);
    out.push_back(parse_number(key, item.Scalar()));
  }
  return out;
}

bool YamlFile::is_list(const std::string& key) const { return leaf(key).node.IsSequence(); }

std::size_t YamlFile::list_size(const std::string& key) const {
  const Leaf& l = leaf(key);
  if (!l.node.IsSequence()) fail(key, "expected a list");
  return l.node.size();
}

std::vector<double> YamlFile::numbers_in(const std::string& key, std::size_t index,
                                         std::size_t n) const {
  const Leaf& l = leaf(key);
  const std::string shape = "expected a list of lists of " + std::to_string(n) + " numbers";
  if (!l.node.IsSequence() || l.node.size() <= index) fail(key, shape);
  const YAML::Node entry = l.node[index];
  if (!entry.IsSequence() || entry.size() != n) fail(key, shape);
  std::vector<double> out;
  for (const auto& item : entry) {
    if (!item.IsScalar()) fail(key, shape);
    out.push_back(parse_number(key, item.Scalar()));
  }
  return out;
}

Eigen::MatrixXd YamlFile::opencv_matrix(const std::string& key, int rows, int cols) const {
  if (!has(key)) throw ConfigError(path_, key, "missing required key");
  if (leaves_.count(key)) {
    fail(key, "expected an OpenCV matrix (rows, cols, dt, data), got a single value");
  }
  const int r = integer(key + ".rows");
  const int c = integer(key + ".cols");
  if (r != rows || c != cols) {
    fail(key, "expected a " + std::to_string(rows) + "x" + std::to_string(cols) + " matrix, got " +
                  std::to_string(r) + "x" + std::to_string(c));
  }
  const std::vector<double> v = numbers(key + ".data", static_cast<std::size_t>(rows * cols));
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows * cols; ++i) m(i / cols, i % cols) = v[static_cast<std::size_t>(i)];
  return m;
}

Eigen::MatrixXd YamlFile::row_list(const std::string& key, int rows, int cols) const {
  const Leaf& l = leaf(key);
  const std::string shape =
      "expected " + std::to_string(rows) + " rows of " + std::to_string(cols) + " numbers";
  if (!l.node.IsSequence() || l.node.size() != static_cast<std::size_t>(rows)) fail(key, shape);
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const YAML::Node row = l.node[static_cast<std::size_t>(r)];
    if (!row.IsSequence() || row.size() != static_cast<std::size_t>(cols)) fail(key, shape);
    for (int c = 0; c < cols; ++c) {
      const YAML::Node item = row[static_cast<std::size_t>(c)];
      if (!item.IsScalar()) fail(key, shape);
      m(r, c) = parse_number(key, item.Scalar());
    }
  }
  return m;
}

const Leaf& YamlFile::leaf(const std::string& key) const {
  const auto it = leaves_.find(key);
  if (it == leaves_.end()) {
    if (has(key)) fail(key, "expected a value, got a map");
    throw ConfigError(path_, key, "missing required key");
  }
  return it->second;
}

std::optional<double> parse_finite_number(const std::string& text, std::string* why) {
  errno = 0;
  char* end = nullptr;
  const double d = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(d)) {
    *why = "expected a finite number, got '" + text + "'";
    return std::nullopt;
  }
  if (errno == ERANGE && std::abs(d) < 1.0) {
    *why = "'" + text +
           "' is too close to 0 to be held exactly (a double's smallest normal "
           "magnitude is 2.2e-308)";
    return std::nullopt;
  }
  return d;
}

double YamlFile::parse_number(const std::string& key, const std::string& s) const {
  std::string why;
  if (const std::optional<double> d = parse_finite_number(s, &why)) return *d;
  fail(key, why);
}

}  // namespace vins::config
