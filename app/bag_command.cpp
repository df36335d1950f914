// `vins bag-to-euroc`: a ROS bag of a camera and an IMU as a EuRoC/ASL folder for `vins run`.
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/command_runner.h"
#include "app/commands.h"
#include "config/config.h"
#include "config/config_error.h"
#include "datasets/bag_converter.h"

namespace vins::app {

int bag_command(const std::vector<std::string>& args) {
  ArgParser parser(
      "bag-to-euroc",
      "Converts a ROS bag of a camera and an IMU into a EuRoC/ASL folder that `vins run` reads.\n"
      "ROS 1 bags (format 2.0; uncompressed, bz2 or lz4 chunks) and ROS 2 bags (a rosbag2\n"
      "folder, or its .mcap file (uncompressed, zstd or lz4 chunks) or .db3 file) are read:\n"
      "sensor_msgs/Image (mono8, 8UC1, rgb8, bgr8, rgba8, bgra8, 8-bit Bayer, yuv422) or\n"
      "sensor_msgs/CompressedImage as gray PNG files named by their header stamps,\n"
      "sensor_msgs/Imu as imu0/data.csv.\n"
      "A bag has no calibration: the sensor.yaml\n"
      "files take the camera section and the IMU noise of --config (vins import-config writes\n"
      "one from a VINS or Kalibr calibration). Without --image-topic / --imu-topic the bag's\n"
      "only topic of each kind is used.");
  parser.add_value("bag", "PATH", "the .bag, .mcap or .db3 file, or a rosbag2 folder", true);
  parser.add_value("config", "FILE", "a vins-drt config with a camera section", true);
  parser.add_value("output", "DIR", "the EuRoC/ASL folder to write (mav0/ inside)", true);
  parser.add_value("image-topic", "TOPIC", "the camera topic (default: the only image topic)");
  parser.add_value("imu-topic", "TOPIC", "the IMU topic (default: the only IMU topic)");
  parser.add_value("accel-topic", "TOPIC",
                   "an IMU published as two topics (RealSense): the accelerometer's, interpolated "
                   "at the stamps of --gyro-topic");
  parser.add_value("gyro-topic", "TOPIC", "an IMU published as two topics: the gyroscope's");
  parser.add_value("groundtruth-topic", "TOPIC",
                   "a reference pose topic (PoseStamped, PoseWithCovarianceStamped, "
                   "TransformStamped, Odometry: motion capture) written as OUTPUT/groundtruth.tum "
                   "for vins eval");
  parser.add_flag("quiet", "print nothing on success");
  return run_guarded("bag-to-euroc", parser, args, [&parser]() {
    if (parser.get("accel-topic").empty() != parser.get("gyro-topic").empty() ||
        (parser.has("accel-topic") && parser.has("imu-topic"))) {
      throw UsageError("--accel-topic and --gyro-topic go together, without --imu-topic");
    }
    const config::Config cfg = config::load_config(parser.get("config"));
    if (cfg.camera_source != config::CameraSource::kConfig) {
      throw config::ConfigError(parser.get("config"), "camera",
                                "bag-to-euroc needs a camera section (a bag has no calibration "
                                "to take from_dataset)");
    }
    datasets::BagConversionOptions o;
    o.bag = parser.get("bag");
    o.output_dir = parser.get("output");
    o.image_topic = parser.get("image-topic");
    o.imu_topic = parser.get("imu-topic");
    o.accel_topic = parser.get("accel-topic");
    o.gyro_topic = parser.get("gyro-topic");
    o.groundtruth_topic = parser.get("groundtruth-topic");
    o.camera = cfg.camera;
    o.T_b_c = cfg.T_b_c.matrix();
    o.noise = cfg.imu;
    const datasets::BagConversion r = datasets::convert_bag_to_euroc(o);
    if (!parser.has("quiet")) {
      char line[256];
      std::snprintf(line, sizeof(line), "%s (%s): %zu images, %.2f Hz, %.2f s\n",
                    r.image_topic.c_str(), r.image_type.c_str(), r.images, r.image_rate_hz,
                    static_cast<double>(r.last_ns - r.first_ns) * 1e-9);
      std::cout << line;
      std::snprintf(line, sizeof(line), "%s (%s): %zu samples, %.1f Hz\n", r.imu_topic.c_str(),
                    r.imu_type.c_str(), r.imu_samples, r.imu_rate_hz);
      std::cout << line;
      if (!r.accel_topic.empty()) {
        std::snprintf(line, sizeof(line),
                      "%s: %zu samples, %.1f Hz, interpolated at the %zu gyroscope stamps within "
                      "them (%zu outside)\n",
                      r.accel_topic.c_str(), r.accel_samples, r.accel_rate_hz, r.imu_samples,
                      r.gyro_outside_accel);
        std::cout << line;
      }
      if (r.groundtruth_poses > 0) {
        std::snprintf(line, sizeof(line), "%s (%s): %zu poses, %.1f Hz -> groundtruth.tum\n",
                      o.groundtruth_topic.c_str(), r.groundtruth_type.c_str(), r.groundtruth_poses,
                      r.groundtruth_rate_hz);
        std::cout << line;
        if (r.groundtruth_invalid > 0) {
          std::cout << r.groundtruth_invalid
                    << " poses left out: not finite, or an orientation that is no rotation (the "
                       "tracker had lost the body)\n";
        }
      }
      if (r.cut_at) {
        std::cout << "the bag ends in a cut record at byte " << *r.cut_at
                  << " (a recording that was stopped): the messages before it are converted\n";
      }
      if (r.reordered > 0) {
        std::cout << r.reordered << " messages were out of stamp order in the bag (sorted)\n";
      }
      std::cout << "wrote " << o.output_dir << " (run it with: vins run --config "
                << parser.get("config") << " --dataset " << o.output_dir << ")\n";
      if (r.groundtruth_poses > 0) {
        std::cout << "vins run evaluates against the poses of "
                  << (std::filesystem::path(o.output_dir) / "groundtruth.tum").string()
                  << " (they are of the tracked body, not of the IMU: an offset between them "
                     "shows in the error)\n";
      }
    }
    return 0;
  });
}

}  // namespace vins::app
