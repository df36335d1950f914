// Readers of EuRoC/Kalibr `sensor.yaml` files (cam0, imu0), which start with OpenCV's
// `%YAML:1.0` line. Read with cv::FileStorage (yaml-cpp is reserved for config/); every
// problem is an InputError kCalibration naming the file and the key.
#pragma once

#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/imu_options.h"
#include "frontend/camera_model.h"

namespace vins::datasets {

/// YAML parsers recurse per nesting level, and a few thousand levels overflow the stack. The
/// deepest real config or sensor file nests a handful. A nesting over kMaxYamlNesting levels
/// (flow brackets, block indentation and compact '- ' items counted together) is refused.
inline constexpr int kMaxYamlNesting = 64;

/// The 1-based line where `text` first nests deeper than kMaxYamlNesting, or 0 (a fast scan
/// that skips quoted strings and comments, for the check before a YAML parser sees the text).
int yaml_nesting_overflow_line(const std::string& text);

/// A camera as described by cam0/sensor.yaml.
struct CameraSensor {
  frontend::CameraCalibration calib;  ///< resolution, intrinsics, distortion model and coefficients
  /// Camera pose in the body (IMU) frame: T_BS with its rotation re-orthonormalized (EurocDataset
  /// composes it with imu0's T_BS when that is not the identity).
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  double rate_hz = 0.0;                                     ///< nominal frame rate [Hz]
  Eigen::Matrix4d T_BS_file = Eigen::Matrix4d::Identity();  ///< T_BS exactly as in the file
};

/// An IMU as described by imu0/sensor.yaml.
struct ImuSensor {
  /// acc_n, gyr_n, acc_w, gyr_w from the file's noise densities; g_norm keeps its default.
  factors::ImuNoiseOptions noise;
  double rate_hz = 0.0;  ///< nominal sample rate [Hz]
  /// IMU pose in the dataset's body frame (T_BS re-orthonormalized; identity for EuRoC).
  Eigen::Isometry3d T_b_s = Eigen::Isometry3d::Identity();
  Eigen::Matrix4d T_BS_file = Eigen::Matrix4d::Identity();  ///< T_BS exactly as in the file
};

/// Reads a camera sensor.yaml (pinhole with radial-tangential, equidistant or fov distortion;
/// omni; ds; eucm). Throws InputError:
/// kMissingPath if the file is missing, kCalibration for malformed YAML or a missing/invalid key.
CameraSensor read_camera_sensor(const std::string& path);

/// Reads an IMU sensor.yaml (noise densities, rate_hz, T_BS). Errors as read_camera_sensor().
ImuSensor read_imu_sensor(const std::string& path);

}  // namespace vins::datasets
