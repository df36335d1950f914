// Importing a VINS-Mono or VINS-Fusion configuration (OpenCV "%YAML:1.0" files with camodocal
// camera keys) as a vins-drt Config, for users who come with a rig already set up for VINS.
// Every key of the file is either converted or reported with the reason it is not; what cannot
// be honoured (a MEI camera, stereo, vision only) is an error naming the file, key and line.
#pragma once

#include <string>
#include <vector>

#include "config/config.h"

namespace vins::config {

/// The two layouts: VINS-Mono keeps the camera in the config (extrinsicRotation /
/// extrinsicTranslation); VINS-Fusion points to a camera file (cam0_calib, body_T_cam0).
enum class VinsFormat { kVinsMono, kVinsFusion };

/// "VINS-Mono" or "VINS-Fusion".
std::string to_string(VinsFormat format);

/// A converted VINS configuration.
struct VinsImport {
  VinsFormat format = VinsFormat::kVinsMono;
  std::string camera_file;  ///< VINS-Fusion's cam0_calib, resolved; empty for VINS-Mono
  Config config;            ///< vins-drt defaults with the converted values
  /// The file to write: a header naming the source, then the converted keys, each commented
  /// with the VINS key it came from.
  YamlSelection yaml;
  /// What became of each key of the VINS file(s), in file order, one or more lines per key:
  /// "KEY = VALUE -> our.key (remark)", "KEY: not converted (why)", then the keys set to VINS's
  /// defaults because the file does not give them.
  std::vector<std::string> report;
};

/// Reads and converts the VINS config at `path` (and, for VINS-Fusion, its cam0_calib file,
/// relative to the config's folder). Throws ConfigError naming the file, the VINS key and its
/// line: a missing or malformed key, an unsupported camera model, stereo, vision only, or a
/// converted value that vins-drt rejects (with the vins-drt key).
VinsImport import_vins_config(const std::string& path);

}  // namespace vins::config
