// A ROS bag of a camera and an IMU (ROS 1, or ROS 2 in MCAP or SQLite storage) as a EuRoC/ASL
// folder that `vins run` reads: the images as PNG at their header stamps, the IMU samples, and
// sensor.yaml files from a vins-drt config's camera and IMU noise (a bag has no calibration).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "factors/imu_options.h"
#include "frontend/camera_model.h"

namespace vins::datasets {

struct BagConversionOptions {
  std::string bag;  ///< the .bag, .mcap or .db3 file, or a rosbag2 folder
  /// The folder to write (mav0/ and groundtruth.tum inside; neither may exist yet); created.
  std::string output_dir;
  std::string image_topic;  ///< empty: the bag's one image topic
  std::string imu_topic;    ///< empty: the bag's one IMU topic
  /// An IMU published as two topics (RealSense's accel/sample and gyro/sample): both set, the
  /// acceleration is interpolated linearly at the gyroscope's stamps (imu_topic stays empty).
  std::string accel_topic, gyro_topic;
  /// A motion-capture or other reference pose topic (is_pose_type): written as
  /// OUTPUT/groundtruth.tum for `vins eval`; empty: none.
  std::string groundtruth_topic;
  frontend::CameraCalibration camera;  ///< written to cam0/sensor.yaml; its size is checked
  Eigen::Matrix4d T_b_c = Eigen::Matrix4d::Identity();  ///< camera pose in the IMU frame
  factors::ImuNoiseOptions noise;                       ///< written to imu0/sensor.yaml
  int png_compression = 1;                              ///< OpenCV PNG level, 0..9
};

/// What a conversion wrote.
struct BagConversion {
  std::string image_topic, image_type, imu_topic, imu_type;  ///< imu: the gyroscope's if split
  std::string accel_topic;                                   ///< set when the IMU was two topics
  std::size_t accel_samples = 0;                             ///< the accelerometer topic's messages
  double accel_rate_hz = 0.0;
  /// Gyroscope samples before the first or after the last acceleration, left out.
  std::size_t gyro_outside_accel = 0;
  std::string groundtruth_type;       ///< set with a ground-truth topic
  std::size_t groundtruth_poses = 0;  ///< written to groundtruth.tum
  /// Poses left out: not finite, or an orientation that is no rotation (a tracker that lost
  /// the body).
  std::size_t groundtruth_invalid = 0;
  double groundtruth_rate_hz = 0.0;
  std::size_t images = 0;
  std::size_t imu_samples = 0;
  double image_rate_hz = 0.0;  ///< from the median stamp spacing
  double imu_rate_hz = 0.0;
  std::int64_t first_ns = 0, last_ns = 0;  ///< span of the image stamps
  /// Messages whose stamps were out of arrival order (sorted in the output).
  std::size_t reordered = 0;
  /// A recording that was stopped while it was written and ends in a cut record: its byte; the
  /// messages before it are converted.
  std::optional<std::uint64_t> cut_at;
};

/// Converts, writing each image as it is read, into OUTPUT/bag-to-euroc.partial/, whose files
/// move into OUTPUT at the end; a conversion that fails removes it. Throws InputError naming
/// OUTPUT/mav0 or OUTPUT/groundtruth.tum when it exists, or naming the bag: no such topic
/// (listing the bag's image and IMU topics), two candidate topics, an unsupported image, an image
/// of another size than the camera, two messages with one stamp, a zero stamp, fewer than two
/// images or IMU samples, an accelerometer topic without its gyroscope topic (or the other way
/// round) or with a gap the acceleration cannot be interpolated over.
BagConversion convert_bag_to_euroc(const BagConversionOptions& options);

}  // namespace vins::datasets
