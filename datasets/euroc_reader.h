// Reader of EuRoC/ASL folders: mav0/cam0 (data.csv + data/*.png + sensor.yaml), mav0/imu0
// (data.csv + sensor.yaml) and, when present, mav0/state_groundtruth_estimate0/data.csv.
//
// open() reads every csv and yaml and checks that each listed image file exists; images
// themselves are decoded one at a time by load_image() (bounded memory). All bad input is an
// InputError (datasets/input_error.h) with a one-line "FILE:LINE: message".
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "datasets/png_gray.h"
#include "datasets/sensor_yaml.h"
#include "factors/imu_types.h"
#include "factors/nav_state.h"

namespace vins::datasets {

/// One camera frame listed in cam0/data.csv.
struct ImageEntry {
  std::int64_t t_ns = 0;  ///< timestamp [ns]
  std::string path;       ///< full path of the png
};

/// Recoverable oddities found at open(); the pipeline reports and handles them.
struct DatasetReport {
  int imu_gaps = 0;                ///< IMU gaps longer than 2.5 nominal sample periods
  double longest_imu_gap_s = 0.0;  ///< longest gap between consecutive IMU samples [s]
  int longest_imu_gap_line = 0;    ///< imu0/data.csv line of the sample after that gap
  int camera_gaps = 0;  ///< camera gaps: frames more than 2.5 nominal frame periods apart
  double longest_camera_gap_s = 0.0;  ///< longest interval between consecutive frames [s]
  int longest_camera_gap_line = 0;    ///< cam0/data.csv line of the frame after that gap
  int images_before_imu = 0;          ///< images earlier than the first IMU sample (skipped)
  int images_after_imu = 0;           ///< images later than the last IMU sample (skipped)
};

/// What stands in for missing sensor.yaml files: the camera a run's config gives. A folder
/// written without them (a recording's own script; perhaps TUM VI's exports) then opens, with
/// the rates measured from the stamps.
struct SensorFallback {
  frontend::CameraCalibration calib;                        ///< the config's camera
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();  ///< the config's extrinsic
  std::string source;  ///< where they come from (the config file), for messages
};

/// An opened EuRoC/ASL dataset. Cheap to move; holds no decoded image.
class EurocDataset {
 public:
  /// Opens `dir`, the folder containing mav0/ or mav0/ itself. Throws InputError. Without
  /// `fallback`, mav0/cam0/sensor.yaml and mav0/imu0/sensor.yaml are required; with it, a
  /// missing one is replaced: the camera by the fallback's (its rate the images' median
  /// spacing), the IMU by its samples' median rate (noise densities come from the config
  /// anyway). substituted() names what was replaced.
  static EurocDataset open(const std::string& dir,
                           const std::optional<SensorFallback>& fallback = std::nullopt);

  /// The sensor.yaml files open() replaced by the fallback (empty when none).
  const std::vector<std::string>& substituted() const { return substituted_; }

  /// The dataset folder (the one containing mav0/).
  const std::string& root() const { return root_; }
  /// The mav0 folder.
  const std::string& mav0_dir() const { return mav0_; }

  /// Camera frames in strictly increasing time order.
  const std::vector<ImageEntry>& images() const { return images_; }
  /// IMU samples in strictly increasing time order.
  const std::vector<factors::ImuSample>& imu() const { return imu_; }
  /// Ground-truth body states (ns, p, q wxyz, v, bg, ba columns) if the file exists.
  const std::optional<std::vector<factors::NavState>>& ground_truth() const {
    return ground_truth_;
  }
  /// Reference poses to evaluate a run against: the ground truth's, or, when the dataset has
  /// none, TUM VI's mav0/mocap0/data.csv (the IMU's poses from its motion capture, often at the
  /// start and end only), or else a TUM file groundtruth.tum beside mav0/ (what `vins
  /// bag-to-euroc --groundtruth-topic` writes). Poses only, no velocities or biases; nullopt
  /// without any.
  const std::optional<std::vector<factors::NavState>>& reference_poses() const {
    return ground_truth_ ? ground_truth_ : reference_poses_;
  }
  /// The file reference_poses() come from (empty without one).
  const std::string& reference_path() const { return reference_path_; }

  /// cam0 calibration; T_b_c is the camera pose in the IMU (body) frame.
  const CameraSensor& camera() const { return camera_; }
  /// imu0 noise densities, rate and T_BS.
  const ImuSensor& imu_sensor() const { return imu_sensor_; }
  /// Counts of recoverable oddities (IMU and camera gaps, images outside the IMU span).
  const DatasetReport& report() const { return report_; }
  /// Throws InputError kImuGap (naming imu0/data.csv and the line after the gap) when the
  /// longest IMU gap exceeds `max_gap_s` (config `imu.max_gap_s`); 0 accepts any gap.
  void check_imu_gaps(double max_gap_s) const;

  /// Decodes image `index` as 8-bit gray. Throws InputError kImageUnreadable (missing or
  /// undecodable png) or kImageSize (size differs from the calibration); std::out_of_range
  /// for a bad index. 8-bit grayscale PNGs (EuRoC's and `vins sim`'s) take a fast decoder whose
  /// buffers are reused between calls (so one dataset object is not for concurrent loads);
  /// other PNG and JPEG files go to cv::imread once checked (image_check.h), and files of
  /// other formats are kImageUnreadable.
  cv::Mat load_image(std::size_t index) const;

 private:
  EurocDataset() = default;

  std::string root_;
  std::string mav0_;
  std::optional<std::vector<factors::NavState>> reference_poses_;
  std::string reference_path_;
  std::string cam_csv_;
  std::string cam_yaml_;
  std::string camera_size_source_;  ///< "FILE resolution" or the fallback's, for size errors
  std::vector<std::string> substituted_;
  std::vector<ImageEntry> images_;
  std::vector<int> image_lines_;  ///< cam0/data.csv line of each image
  std::string imu_csv_;
  std::vector<factors::ImuSample> imu_;
  std::vector<int> imu_lines_;  ///< imu0/data.csv line of each sample
  std::optional<std::vector<factors::NavState>> ground_truth_;
  CameraSensor camera_;
  ImuSensor imu_sensor_;
  DatasetReport report_;
  mutable GrayPngDecoder png_;  ///< decode buffers only: no observable state
};

}  // namespace vins::datasets
