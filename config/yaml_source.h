// Reading YAML files for the config folder: the flattened key tree with line numbers, and the
// checks shared by vins-drt configs and imported VINS-Mono / VINS-Fusion configs. Internal to
// config/ (the only user of yaml-cpp).
#pragma once

#include <yaml-cpp/yaml.h>

#include <map>
#include <string>

#include <Eigen/Geometry>

namespace vins::config {

/// A leaf of the YAML tree, with the line it came from (1-based; 0 for --set values).
struct Leaf {
  YAML::Node node;
  int line = 0;
  std::string origin;  ///< file name or "--set"
};

/// "key (line N)", or the key alone for a leaf without a line (--set).
std::string describe(const Leaf& leaf, const std::string& key);

/// Flattens maps into dotted keys below `prefix`; sequences and scalars are leaves. Throws
/// ConfigError for duplicate keys, non-scalar map keys, null values and a top level that is
/// not a map.
void flatten(const YAML::Node& node, const std::string& prefix, const std::string& origin,
             std::map<std::string, Leaf>& out);

/// The one YAML document of the file at `path` (an OpenCV-style "%YAML:1.0" first line is
/// accepted); throws ConfigError for a missing file, a folder, malformed YAML or a second
/// document.
YAML::Node load_yaml_file(const std::string& path);

/// The shortest text that reads back to exactly `value` ("0.08", not "0.080000000000000002").
std::string shortest_text(double value);

/// Why a 4x4 matrix is not a camera pose in the body frame (last row [0, 0, 0, 1], a rotation
/// to 1e-5, a translation within 100 m); empty when it is one.
std::string pose_problem(const Eigen::Matrix4d& m);

/// The pose of a matrix that passed pose_problem(); its rotation is re-orthonormalized only
/// when visibly off, so that written values read back exactly.
Eigen::Isometry3d pose_from_matrix(const Eigen::Matrix4d& m);

}  // namespace vins::config
