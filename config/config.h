// The whole configuration of a run, loaded from one YAML file (plus --set overrides).
// This folder is the only user of yaml-cpp; every error names the file and the key path.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "estimator/estimator_options.h"
#include "factors/imu_options.h"
#include "frontend/camera_model.h"
#include "frontend/tracker_options.h"
#include "initial/initializer_options.h"
#include "loop/loop_options.h"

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
  /// trajectory_imu.tum: the newest estimate propagated to every IMU sample
  bool write_imu_rate = false;
  /// landmarks.csv: the triangulated point of every track as it leaves the window
  bool write_landmarks = false;
  /// trajectory_smoothed.tum: every pose once the window is done with it (fixed lag)
  bool write_smoothed = false;
  /// pose_covariance.csv: the marginal covariance of every written pose
  bool write_covariance = false;
};

/// Which pixels of a tracker mask image are ignored: VINS-Mono's fisheye mask ignores black,
/// OpenVINS's masks ignore white, so a config must say.
enum class MaskIgnores {
  kUnset,  ///< no mask (or not said: an error with a mask)
  kBlack,  ///< gray levels below 128 are ignored (VINS-Mono)
  kWhite,  ///< gray levels 128 and above are ignored (OpenVINS)
};

/// `tracker.mask`: an image of the pixels where no feature is tracked.
struct TrackerMask {
  std::string file;  ///< absolute path; empty: no mask
  MaskIgnores ignores = MaskIgnores::kUnset;
  std::string origin;  ///< where tracker.mask was given: the config file or "--set"
  int line = 0;        ///< its line in that file (0: --set, or not given)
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
  TrackerMask tracker_mask;
  initial::InitializerOptions initializer;
  estimator::EstimatorOptions estimator;
  loop::LoopOptions loop;
  OutputOptions output;
};

/// Loads `path` and applies `overrides` ("dotted.key=value", value in YAML syntax).
/// Throws ConfigError naming the file (or "--set") and the full key path.
Config load_config(const std::string& path, const std::vector<std::string>& overrides = {});

/// A key whose value a module rejects, with the module's message.
struct KeyProblem {
  std::string key;      ///< dotted path, e.g. tracker.max_features
  std::string message;  ///< e.g. "must be > 0"
};

/// The first key of `config` (in module order) whose value its module rejects; what
/// load_config() reports for a file. nullopt when every value is valid.
std::optional<KeyProblem> first_invalid_key(const Config& config);

/// The usable pixels of config.tracker_mask for a camera of width x height px (255 usable, 0
/// ignored), or an empty image without a mask: what FeatureTracker takes. Throws ConfigError
/// naming where tracker.mask was given, the key and the file: unreadable, not 8-bit, colour,
/// another size, or no usable pixel.
cv::Mat tracker_usable_pixels(const Config& config, int width, int height);

/// The effective configuration as YAML text that load_config() reads back to the same Config.
std::string to_yaml(const Config& config);

/// What to_yaml() writes of a Config: comment lines first, then the keys of `keys` (every key
/// when empty), each with its trailing comment when that is not empty.
struct YamlSelection {
  std::vector<std::string> header;          ///< lines written first, each starting with '#'
  std::map<std::string, std::string> keys;  ///< dotted key -> trailing comment
};

/// The keys `selection` names, in config order, after its header.
std::string to_yaml(const Config& config, const YamlSelection& selection);

/// Every key load_config() accepts, as dotted paths (for docs and tests).
std::vector<std::string> known_keys();

/// Name of an initializer method as written in the config (drt_tight, drt_loose, sfm).
std::string method_name(initial::InitMethod method);

/// Name of a tracker.mask_ignores value as written in the config (unset, black, white).
std::string mask_ignores_name(MaskIgnores ignores);

}  // namespace vins::config
