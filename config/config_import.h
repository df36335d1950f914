// Importing another tool's configuration as a vins-drt Config, for users who come with a rig
// already set up: a VINS-Mono or VINS-Fusion config (OpenCV "%YAML:1.0" files with camodocal
// camera keys), a Kalibr calibration (camchain + IMU yaml, as OpenVINS reads them too), or a
// Basalt calibration (JSON). Every key of the files is either converted or reported with the
// reason it is not; what cannot be honoured (a SCARAMUZZA camera, stereo, vision only) is an
// error naming the file, key and line.
#pragma once

#include <string>
#include <vector>

#include "config/config.h"

namespace vins::config {

/// A converted configuration.
struct ImportedConfig {
  std::string format;              ///< "VINS-Mono", "VINS-Fusion", "Kalibr" or "Basalt"
  std::vector<std::string> files;  ///< the files read, in report order
  Config config;                   ///< vins-drt defaults with the converted values
  /// The file to write: a header naming the sources, then the converted keys, each commented
  /// with the key it came from.
  YamlSelection yaml;
  /// What became of each key of the files, in file order, one or more lines per key:
  /// "KEY = VALUE -> our.key (remark)", "KEY: not converted (why)", then the keys set to the
  /// tool's defaults because the files do not give them.
  std::vector<std::string> report;
};

/// Reads and converts the VINS config at `path` (and, for VINS-Fusion, its cam0_calib file,
/// relative to the config's folder). Throws ConfigError naming the file, the VINS key and its
/// line: a missing or malformed key, an unsupported camera model, stereo, vision only, or a
/// converted value that vins-drt rejects (with the vins-drt key).
ImportedConfig import_vins_config(const std::string& path);

/// Reads and converts a Kalibr camchain (cam0 of `camchain`: intrinsics, distortion, T_cam_imu
/// or OpenVINS's T_imu_cam, timeshift_cam_imu) and a Kalibr IMU yaml (noise densities, at the
/// top level or under imu0). Throws ConfigError like import_vins_config().
ImportedConfig import_kalibr_config(const std::string& camchain, const std::string& imu);

/// Reads and converts a Basalt calibration (calibration.json, cereal's "value0"): the first
/// camera's type and intrinsics (pinhole, ds, eucm, ucm as eucm with beta 1, kb4 as
/// equidistant, fov), resolution and T_imu_cam, the IMU noise and bias densities,
/// cam_time_offset_ns. Throws ConfigError like import_vins_config().
ImportedConfig import_basalt_config(const std::string& path);

}  // namespace vins::config
