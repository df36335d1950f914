// Test helpers: temporary folders and a small valid EuRoC dataset to mutate.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace vins::datasets::testing {

namespace fs = std::filesystem;

/// The real EuRoC V1_01 clip shipped beside the repository.
inline fs::path real_clip() { return fs::path(VINS_SHARED_DATA_DIR) / "euroc_v101_static_clip"; }

/// A fresh, uniquely named folder under the system temp dir, removed on destruction.
/// mkdtemp(3) makes the name unique (across objects, tests and processes) and creates it.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    std::string name = (fs::temp_directory_path() / ("vins_" + tag + "_XXXXXX")).string();
    if (::mkdtemp(name.data()) == nullptr) {
      throw std::runtime_error("TempDir: cannot create a folder like " + name);
    }
    path_ = name;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

inline void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

/// Lines of a text file without their '\n' (the last empty piece dropped).
inline std::vector<std::string> read_lines(const fs::path& p) {
  std::vector<std::string> lines;
  std::istringstream in(read_text(p));
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

inline void write_lines(const fs::path& p, const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& l : lines) text += l + "\n";
  write_text(p, text);
}

/// Layout of the small dataset written by write_small_dataset().
struct SmallDataset {
  static constexpr std::int64_t kT0 = 1403715273262142976;  ///< first image and IMU time [ns]
  static constexpr std::int64_t kImagePeriod = 50000000;    ///< 20 Hz
  static constexpr std::int64_t kImuPeriod = 5000000;       ///< 200 Hz
  static constexpr int kImages = 4;                         ///< cam0 rows (csv lines 2..5)
  static constexpr int kImuRows = 41;                       ///< imu0 rows (csv lines 2..42)
  static constexpr int kGroundTruthRows = 10;               ///< gt rows (csv lines 2..11)
};

/// One IMU csv row at sample index i (static, gravity along +x as on the real clip).
inline std::string imu_row(std::int64_t t_ns, int i) {
  std::ostringstream out;
  out.precision(17);
  out << t_ns << "," << 0.001 * (i % 3) << "," << 0.0174 << "," << 0.0775 << "," << 9.0875 << ","
      << 0.1307 << "," << -3.6938;
  return out.str();
}

/// Writes a small valid dataset at root/mav0: 4 images 752x480 (20 Hz), 41 IMU samples (200 Hz)
/// from the first image on, 10 ground-truth rows, and copies of the real sensor.yaml files.
inline void write_small_dataset(const fs::path& root) {
  using D = SmallDataset;
  const fs::path mav0 = root / "mav0";
  fs::create_directories(mav0 / "cam0" / "data");
  fs::create_directories(mav0 / "imu0");
  fs::create_directories(mav0 / "state_groundtruth_estimate0");
  fs::copy_file(real_clip() / "mav0/cam0/sensor.yaml", mav0 / "cam0/sensor.yaml");
  fs::copy_file(real_clip() / "mav0/imu0/sensor.yaml", mav0 / "imu0/sensor.yaml");

  std::vector<std::string> cam = {"#timestamp [ns],filename"};
  for (int k = 0; k < D::kImages; ++k) {
    const std::int64_t t = D::kT0 + k * D::kImagePeriod;
    const std::string name = std::to_string(t) + ".png";
    cam.push_back(std::to_string(t) + "," + name);
    cv::Mat image(480, 752, CV_8UC1);
    for (int r = 0; r < image.rows; ++r) {
      for (int c = 0; c < image.cols; ++c) image.at<std::uint8_t>(r, c) = (r + c + 16 * k) % 256;
    }
    cv::imwrite((mav0 / "cam0/data" / name).string(), image);
  }
  write_lines(mav0 / "cam0/data.csv", cam);

  std::vector<std::string> imu = {
      "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
      "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"};
  for (int i = 0; i < D::kImuRows; ++i) imu.push_back(imu_row(D::kT0 + i * D::kImuPeriod, i));
  write_lines(mav0 / "imu0/data.csv", imu);

  std::vector<std::string> gt = {
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
      "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
      "b_a_RS_S_z [m s^-2]"};
  for (int i = 0; i < D::kGroundTruthRows; ++i) {
    gt.push_back(std::to_string(D::kT0 + i * D::kImuPeriod) + "," + std::to_string(0.5 + 0.01 * i) +
                 ",1.996773,0.971104,0.161996,0.789985,-0.205376,0.554528,-0.002276,-0.009616,"
                 "-0.005214,-0.002153,0.020744,0.075806,-0.013337,0.103464,0.093086");
  }
  write_lines(mav0 / "state_groundtruth_estimate0/data.csv", gt);
}

}  // namespace vins::datasets::testing
