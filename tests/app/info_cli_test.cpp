// `vins info`: the report of a dataset (the real V1_01 clip, a simulated sequence with ground
// truth and gaps), its JSON, and bad data as the same errors `vins run` gives.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/cli_test_util.h"

namespace {

namespace fs = std::filesystem;
using vins::test::read_file;
using vins::test::run_vins;

const std::string kClip = std::string(VINS_SHARED_DATA_DIR) + "/euroc_v101_static_clip";

TEST(InfoCli, TheRealClipIsDescribedAsRunReadsIt) {
  const auto r = run_vins("info --check-images --dataset " + kClip);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out,
            "dataset      " + kClip +
                "\n"
                "camera       752x480 pinhole radial-tangential, fu fv cu cv 458.654, 457.296, "
                "367.215, 248.375, distortion -0.283408, 0.0739591, 0.00019359, 1.76187e-05\n"
                "             field of view 93.0 x 59.6 deg, 53.9 deg off the axis at most\n"
                "             T_b_c: rotation 89.155 deg, translation (-0.0216, -0.0647, 0.0098) "
                "m\n"
                "images       95 over 4.70 s from 1403715273.262 s, 20.00 Hz measured (median), "
                "20 Hz in cam0/sensor.yaml\n"
                "             0 gap(s) over 2.5 frame periods, longest interval 0.050 s\n"
                "imu          29120 samples over 145.60 s from 1403715273.262 s, 200.00 Hz "
                "measured (median), 200 Hz in imu0/sensor.yaml\n"
                "             noise: gyroscope 0.00017 rad/s/sqrt(Hz), random walk 1.94e-05; "
                "accelerometer 0.002 m/s^2/sqrt(Hz), random walk 0.003\n"
                "             0 gap(s) over 2.5 sample periods, longest interval 0.0050 s, within "
                "imu.max_gap_s 0.05 s\n"
                "overlap      every image inside the IMU span\n"
                "groundtruth  none (vins run will not evaluate)\n"
                "check        all 95 images decoded, 752x480\n");
}

class InfoSimCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("vins_info_cli_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    const auto sim = run_vins("sim --trajectory figure8 --duration 2 --seed 1 --quiet --output " +
                              (dir_ / "seq").string());
    ASSERT_EQ(sim.code, 0) << sim.out;
  }
  void TearDown() override { fs::remove_all(dir_); }

  static std::vector<std::string> lines_of(const fs::path& file) {
    std::ifstream in(file);
    std::vector<std::string> lines;
    std::string line;
    while (std::getline(in, line)) lines.push_back(line);
    return lines;
  }

  /// Rewrites cam0/data.csv without the rows listed (1-based data rows).
  void drop_image_rows(const std::vector<int>& rows) {
    const fs::path csv = dir_ / "seq" / "mav0" / "cam0" / "data.csv";
    const std::vector<std::string> lines = lines_of(csv);
    std::ofstream out(csv);
    int data_row = 0;
    for (const std::string& l : lines) {
      if (!l.empty() && l[0] != '#' &&
          std::find(rows.begin(), rows.end(), ++data_row) != rows.end())
        continue;
      out << l << '\n';
    }
  }

  fs::path dir_;
};

TEST_F(InfoSimCli, GroundTruthGapsAndJson) {
  drop_image_rows({10, 11, 12});  // a 0.2 s camera gap after the 9th image
  const auto r = run_vins("info --dataset " + (dir_ / "seq").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("images       38 over 2.00 s from 1400000000.000 s, 20.00 Hz measured "
                       "(median), 20 Hz in cam0/sensor.yaml\n"
                       "             1 gap(s) over 2.5 frame periods, longest interval 0.200 s "
                       "(cam0/data.csv line 11)\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("groundtruth  " + (dir_ / "seq").string() +
                       "/mav0/state_groundtruth_estimate0/data.csv: 401 poses, 200.0 Hz, "
                       "covering 100.0 % of the span of the images inside the IMU's\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("check "), std::string::npos);

  const auto j = run_vins("info --json --dataset " + (dir_ / "seq").string());
  ASSERT_EQ(j.code, 0) << j.out;
  for (const char* key : {"\"camera\": {", "\"images\": {", "\"imu\": {", "\"groundtruth\": {",
                          "\"measured_rate_hz\": 20,", "\"gaps\": 1,", "\"longest_gap_line\": 11,",
                          "\"checked\": false", "\"samples\": 401,",
                          "\"first_t_ns\": 1400000000000000000,", "\"max_gap_s\": 0.05"}) {
    EXPECT_NE(j.out.find(key), std::string::npos) << key << "\n" << j.out;
  }
}

// A double sphere camera: vins sim renders through a config's ds camera, its sensor.yaml carries
// the model (Kalibr's [xi, alpha, fu, fv, cu, cv], distortion none) and info reads it as run does.
TEST_F(InfoSimCli, ADoubleSphereCameraIsDescribedWithItsParameters) {
  const fs::path config = dir_ / "ds.yaml";
  std::ofstream(config) << "camera:\n"
                           "  width: 512\n"
                           "  height: 512\n"
                           "  model: ds\n"
                           "  xi: -0.18\n"
                           "  alpha: 0.59\n"
                           "  intrinsics: [158.3, 158.2, 254.3, 256.4]\n"
                           "  T_b_c: [0, -1, 0, 0.02, 1, 0, 0, -0.06, 0, 0, 1, 0.01, 0, 0, 0, 1]\n"
                           "imu:\n  acc_n: 0.002\n  gyr_n: 0.0002\n  acc_w: 0.003\n"
                           "  gyr_w: 2.0e-5\n";
  const auto sim = run_vins("sim --trajectory figure8 --duration 1 --seed 1 --quiet --output " +
                            (dir_ / "ds").string() + " --camera-config " + config.string());
  ASSERT_EQ(sim.code, 0) << sim.out;
  const std::string yaml = read_file(dir_ / "ds" / "mav0" / "cam0" / "sensor.yaml");
  EXPECT_NE(yaml.find("camera_model: ds\n"
                      "intrinsics: [-0.18, 0.59, 158.3, 158.2, 254.3, 256.4] #xi, alpha, fu, fv, "
                      "cu, cv\n"
                      "distortion_model: none\n"
                      "distortion_coefficients: []\n"),
            std::string::npos)
      << yaml;
  const auto r = run_vins("info --check-images --dataset " + (dir_ / "ds").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("camera       512x512 ds none (xi -0.18, alpha 0.59), fu fv cu cv 158.300, "
                       "158.200, 254.300, 256.400, distortion 0, 0, 0, 0\n"
                       "             field of view 151.4 x 151.5 deg, 114.9 deg off the axis at "
                       "most\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("check        all 21 images decoded, 512x512\n"), std::string::npos)
      << r.out;
  const auto j = run_vins("info --json --dataset " + (dir_ / "ds").string());
  ASSERT_EQ(j.code, 0) << j.out;
  for (const char* key : {"\"projection\": \"ds\"", "\"xi\": -0.18", "\"alpha\": 0.59",
                          "\"distortion_model\": \"none\"", "\"image_circle\": false"}) {
    EXPECT_NE(j.out.find(key), std::string::npos) << key << "\n" << j.out;
  }

  // With alpha 0.7 and f 120 px the image circle lies inside the image: the edges on the
  // principal point's row and column have no ray, and the circle's edge is 106.0 deg off the axis.
  std::string text = read_file(config);
  text.replace(text.find("alpha: 0.59"), 11, "alpha: 0.7");
  text.replace(text.find("[158.3, 158.2,"), 14, "[120, 120,");
  std::ofstream(config) << text;
  ASSERT_EQ(run_vins("sim --trajectory figure8 --duration 1 --seed 1 --quiet --output " +
                     (dir_ / "circle").string() + " --camera-config " + config.string())
                .code,
            0);
  const auto circle = run_vins("info --dataset " + (dir_ / "circle").string());
  EXPECT_NE(
      circle.out.find("             field of view - x - deg (an image circle inside the image: "
                      "some border pixels have no ray), 106.0 deg off the axis at most\n"),
      std::string::npos)
      << circle.out;
  const auto circle_json = run_vins("info --json --dataset " + (dir_ / "circle").string());
  EXPECT_NE(circle_json.out.find("\"horizontal\": null"), std::string::npos) << circle_json.out;
  EXPECT_NE(circle_json.out.find("\"image_circle\": true"), std::string::npos) << circle_json.out;
}

// An IMU gap over imu.max_gap_s is run's error (exit 18); a config that accepts it passes.
TEST_F(InfoSimCli, AnImuGapIsCheckedAgainstTheConfigsLimit) {
  const fs::path csv = dir_ / "seq" / "mav0" / "imu0" / "data.csv";
  const std::vector<std::string> lines = lines_of(csv);
  std::ofstream out(csv);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (i >= 101 && i < 119) continue;  // 18 samples: a 0.095 s gap before line 102
    out << lines[i] << '\n';
  }
  out.close();
  const auto r = run_vins("info --dataset " + (dir_ / "seq").string());
  EXPECT_EQ(r.code, 18) << r.out;
  EXPECT_EQ(r.out, "vins info: error: " + csv.string() +
                       ":102: IMU gap of 0.095 s before this sample (imu.max_gap_s is 0.05 s; 1 "
                       "gap(s) longer than 2.5 sample periods in the file)\n");
  const auto relaxed = run_vins("info --config " + std::string(VINS_SOURCE_DIR) +
                                "/config/sim/sim_mono_imu.yaml --set imu.max_gap_s=0.1 --dataset " +
                                (dir_ / "seq").string());
  EXPECT_EQ(relaxed.code, 0) << relaxed.out;
  EXPECT_NE(relaxed.out.find("1 gap(s) over 2.5 sample periods, longest interval 0.0950 s "
                             "(imu0/data.csv line 102), within imu.max_gap_s 0.1 s\n"),
            std::string::npos)
      << relaxed.out;
  EXPECT_EQ(run_vins("info --set imu.max_gap_s=0.1 --dataset " + (dir_ / "seq").string()).out,
            "vins info: option '--set' needs --config (see 'vins info --help')\n");
}

TEST_F(InfoSimCli, BadImagesAreTheErrorsOfRun) {
  const fs::path data = dir_ / "seq" / "mav0" / "cam0" / "data";
  std::vector<fs::path> pngs;
  for (const auto& e : fs::directory_iterator(data)) pngs.push_back(e.path());
  std::sort(pngs.begin(), pngs.end());
  // Without --check-images the images are not opened.
  std::ofstream(pngs[5], std::ios::binary | std::ios::trunc) << "not a png";
  EXPECT_EQ(run_vins("info --dataset " + (dir_ / "seq").string()).code, 0);
  const auto broken = run_vins("info --check-images --dataset " + (dir_ / "seq").string());
  EXPECT_EQ(broken.code, 14) << broken.out;
  EXPECT_NE(broken.out.find("vins info: error: "), std::string::npos) << broken.out;
  EXPECT_NE(broken.out.find(pngs[5].filename().string()), std::string::npos) << broken.out;

  ASSERT_TRUE(cv::imwrite(pngs[5].string(), cv::Mat(240, 376, CV_8UC1, cv::Scalar(128))));
  const auto small = run_vins("info --check-images --dataset " + (dir_ / "seq").string());
  EXPECT_EQ(small.code, 15) << small.out;
  EXPECT_NE(small.out.find("image is 376x240 but"), std::string::npos) << small.out;

  const auto missing = run_vins("info --dataset " + (dir_ / "nothing").string());
  EXPECT_EQ(missing.code, 10) << missing.out;
  EXPECT_EQ(run_vins("info").code, 2);
}

}  // namespace
