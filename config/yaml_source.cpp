#include "config/yaml_source.h"

#include <array>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "config/config_error.h"

namespace vins::config {

namespace {

std::string read_text(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ConfigError(path, "", "is a folder, not a config file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(path, "", "cannot open the config file");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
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
             std::map<std::string, Leaf>& out) {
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
      flatten(kv.second, key, origin, out);
    }
    return;
  }
  if (prefix.empty()) {
    throw ConfigError(origin, "", "the top level must be a map of sections");
  }
  if (node.IsNull()) {
    throw ConfigError(origin, prefix, "has no value");
  }
  out[prefix] = Leaf{node, node.Mark().line + 1, origin};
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
  std::array<char, 32> buf{};
  const auto end = std::to_chars(buf.data(), buf.data() + buf.size(), value).ptr;
  std::string text(buf.data(), end);
  // "1e-04" -> "1e-4": the exponent without its leading zeros.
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

}  // namespace vins::config
