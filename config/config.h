// The whole configuration of a run, loaded from one YAML file (plus --set overrides).
// This folder is the only user of yaml-cpp; every error names the file and the key path.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "estimator/estimator_options.h"
#include "factors/imu_options.h"
#include "frontend/camera_model.h"
#include "frontend/tracker_options.h"
#include "initial/initializer_options.h"

namespace vins::config {

/// Where the camera calibration comes from.
enum class CameraSource {
  kConfig,   ///< the `camera:` section of the config file
  kDataset,  ///< `camera: from_dataset`: the dataset's mav0/cam0/sensor.yaml
};

/// What `vins run` writes besides the summary.
struct OutputOptions {
  bool write_tum = true;    ///< trajectory.tum
  bool write_csv = true;    ///< trajectory.csv (EuRoC state layout)
  bool write_plot = false;  ///< trajectory.png (needs ground truth)
};

/// Everything a run needs, each module's options in its own struct.
struct Config {
  std::string source_file;  ///< the file it was loaded from
  CameraSource camera_source = CameraSource::kConfig;
  frontend::CameraCalibration camera;                       ///< valid when camera_source == kConfig
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();  ///< camera pose in body
  factors::ImuNoiseOptions imu;
  double imu_max_gap_s = 0.05;  ///< imu.max_gap_s: longest IMU gap a dataset may have (0: any)
  frontend::TrackerOptions tracker;
  initial::InitializerOptions initializer;
  estimator::EstimatorOptions estimator;
  OutputOptions output;
};

/// Loads `path` and applies `overrides` ("dotted.key=value", value in YAML syntax).
/// Throws ConfigError naming the file (or "--set") and the full key path.
Config load_config(const std::string& path, const std::vector<std::string>& overrides = {});

/// The effective configuration as YAML text that load_config() reads back to the same Config.
std::string to_yaml(const Config& config);

/// Every key load_config() accepts, as dotted paths (for docs and tests).
std::vector<std::string> known_keys();

/// Name of an initializer method as written in the config (drt_tight, drt_loose, sfm).
std::string method_name(initial::InitMethod method);

}  // namespace vins::config
