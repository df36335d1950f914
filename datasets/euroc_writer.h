// Writing EuRoC/ASL folders: the sensor.yaml files, the IMU csv, the image list and PNG images,
// as `vins sim` and `vins bag-to-euroc` produce them and EurocDataset reads them. Every file
// error is an InputError (kMissingPath) naming the file.
#pragma once

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "factors/imu_options.h"
#include "factors/imu_types.h"
#include "frontend/camera_model.h"

namespace vins::datasets {

/// The shortest text that reads back to exactly `value`.
std::string number_text(double value);

/// Opens `path` for writing (binary, truncated); throws InputError when it cannot.
std::ofstream open_output(const std::string& path);
/// Flushes `out`; throws InputError naming `path` when a write failed (a full disk).
void check_written(std::ofstream& out, const std::string& path);

/// mav0/cam0/sensor.yaml: T_BS = T_b_c, the rate, resolution, camera model (pinhole; omni with
/// Kalibr's [xi, fu, fv, cu, cv]; ds with [xi, alpha, fu, fv, cu, cv] and eucm with [alpha,
/// beta, fu, fv, cu, cv], both with distortion_model none), intrinsics and distortion (fov: the
/// one coefficient [w]), with `comment`.
void write_camera_sensor_yaml(const std::string& path, const frontend::CameraCalibration& camera,
                              const Eigen::Matrix4d& T_b_c, double rate_hz,
                              const std::string& comment);

/// mav0/imu0/sensor.yaml: T_BS = identity (the body frame is the IMU frame), the rate and the
/// noise densities, with `comment`.
void write_imu_sensor_yaml(const std::string& path, const factors::ImuNoiseOptions& noise,
                           double rate_hz, const std::string& comment);

/// mav0/imu0/data.csv: time [ns], gyroscope [rad/s], accelerometer [m/s^2].
void write_imu_csv(const std::string& path, const std::vector<factors::ImuSample>& samples);

/// mav0/cam0/data.csv: time [ns] and "<time>.png" per image.
void write_image_list(const std::string& path, const std::vector<std::int64_t>& stamps_ns);

/// An 8-bit image as a PNG file (encoded in memory, so that a failed write is reported here
/// rather than by libpng), with OpenCV's PNG compression level `compression`.
void write_png(const std::string& path, const cv::Mat& image, int compression);

}  // namespace vins::datasets
