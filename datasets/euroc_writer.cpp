#include "datasets/euroc_writer.h"

#include <charconv>

#include <opencv2/imgcodecs.hpp>

#include "datasets/input_error.h"

namespace vins::datasets {

namespace {

std::string matrix_data(const Eigen::Matrix4d& T, const std::string& indent) {
  std::string s = "[";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      s += number_text(T(r, c));
      if (r < 3 || c < 3) s += ", ";
    }
    if (r < 3) s += "\n" + indent;
  }
  return s + "]";
}

}  // namespace

std::string number_text(double value) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), value);
  return std::string(buf, res.ptr);
}

std::ofstream open_output(const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot create file");
  return out;
}

void check_written(std::ofstream& out, const std::string& path) {
  out.flush();
  if (!out) throw InputError(InputErrorKind::kMissingPath, path, 0, "write failed");
}

void write_camera_sensor_yaml(const std::string& path, const frontend::CameraCalibration& c,
                              const Eigen::Matrix4d& T_b_c, double rate_hz,
                              const std::string& comment) {
  // Kalibr's layout: the model's own parameters lead the intrinsics.
  std::string lead_values, lead_names;
  if (c.projection == frontend::ProjectionModel::kOmni) {
    lead_values = number_text(c.xi) + ", ";
    lead_names = "xi, ";
  } else if (c.projection == frontend::ProjectionModel::kDoubleSphere) {
    lead_values = number_text(c.xi) + ", " + number_text(c.alpha) + ", ";
    lead_names = "xi, alpha, ";
  } else if (c.projection == frontend::ProjectionModel::kEucm) {
    lead_values = number_text(c.alpha) + ", " + number_text(c.beta) + ", ";
    lead_names = "alpha, beta, ";
  }
  std::ofstream out = open_output(path);
  out << "%YAML:1.0\n"
      << "# General sensor definitions.\n"
      << "sensor_type: camera\n"
      << "comment: " << comment << "\n\n"
      << "# Sensor extrinsics wrt. the body-frame.\n"
      << "T_BS:\n  cols: 4\n  rows: 4\n  data: " << matrix_data(T_b_c, "         ") << "\n\n"
      << "# Camera specific definitions.\n"
      << "rate_hz: " << number_text(rate_hz) << "\n"
      << "resolution: [" << c.width << ", " << c.height << "]\n"
      << "camera_model: " << frontend::to_string(c.projection) << "\n"
      << "intrinsics: [" << lead_values << number_text(c.intrinsics[0]) << ", "
      << number_text(c.intrinsics[1]) << ", " << number_text(c.intrinsics[2]) << ", "
      << number_text(c.intrinsics[3]) << "] #" << lead_names << "fu, fv, cu, cv\n";
  if (frontend::has_no_distortion(c.projection)) {
    out << "distortion_model: none\n"
        << "distortion_coefficients: []\n";
  } else if (c.distortion_model == frontend::DistortionModel::kFov) {
    out << "distortion_model: fov\n"
        << "distortion_coefficients: [" << number_text(c.distortion[0]) << "] #w\n";
  } else {
    out << "distortion_model: " << frontend::to_string(c.distortion_model) << "\n"
        << "distortion_coefficients: [" << number_text(c.distortion[0]) << ", "
        << number_text(c.distortion[1]) << ", " << number_text(c.distortion[2]) << ", "
        << number_text(c.distortion[3]) << "]\n";
  }
  check_written(out, path);
}

void write_imu_sensor_yaml(const std::string& path, const factors::ImuNoiseOptions& noise,
                           double rate_hz, const std::string& comment) {
  std::ofstream out = open_output(path);
  out << "%YAML:1.0\n"
      << "#Default imu sensor yaml file\n"
      << "sensor_type: imu\n"
      << "comment: " << comment << "\n\n"
      << "# Sensor extrinsics wrt. the body-frame.\n"
      << "T_BS:\n  cols: 4\n  rows: 4\n  data: "
      << matrix_data(Eigen::Matrix4d::Identity(), "         ") << "\n"
      << "rate_hz: " << number_text(rate_hz) << "\n\n"
      << "# inertial sensor noise model parameters (static)\n"
      << "gyroscope_noise_density: " << number_text(noise.gyr_n)
      << "     # [ rad / s / sqrt(Hz) ]   ( gyro \"white noise\" )\n"
      << "gyroscope_random_walk: " << number_text(noise.gyr_w)
      << "       # [ rad / s^2 / sqrt(Hz) ] ( gyro bias diffusion )\n"
      << "accelerometer_noise_density: " << number_text(noise.acc_n)
      << "  # [ m / s^2 / sqrt(Hz) ]   ( accel \"white noise\" )\n"
      << "accelerometer_random_walk: " << number_text(noise.acc_w)
      << "    # [ m / s^3 / sqrt(Hz) ].  ( accel bias diffusion )\n";
  check_written(out, path);
}

void write_imu_csv(const std::string& path, const std::vector<factors::ImuSample>& samples) {
  std::ofstream out = open_output(path);
  out << "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
         "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
  std::string line;
  for (const auto& m : samples) {
    line = std::to_string(m.t_ns);
    for (int i = 0; i < 3; ++i) line += "," + number_text(m.gyr[i]);
    for (int i = 0; i < 3; ++i) line += "," + number_text(m.acc[i]);
    line += '\n';
    out << line;
  }
  check_written(out, path);
}

void write_image_list(const std::string& path, const std::vector<std::int64_t>& stamps_ns) {
  std::ofstream out = open_output(path);
  out << "#timestamp [ns],filename\n";
  for (const std::int64_t t : stamps_ns) out << t << ',' << t << ".png\n";
  check_written(out, path);
}

void write_png(const std::string& path, const cv::Mat& image, int compression) {
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, compression})) {
    throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot encode image");
  }
  std::ofstream out = open_output(path);
  out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  check_written(out, path);
}

}  // namespace vins::datasets
