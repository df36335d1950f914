// config/tumvi/tumvi_mono_imu.yaml on a TUM VI-like recording: figure8 rendered through its
// 512x512 equidistant fisheye and extrinsic, with the images as 16-bit PNGs, the ground truth
// as TUM VI ships it (mav0/mocap0/data.csv, poses only, at the start and the end), and no
// sensor.yaml files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/cli_test_util.h"
#include "datasets/trajectory_io.h"

namespace {

namespace fs = std::filesystem;
using vins::test::read_file;
using vins::test::run_vins;

double json_number(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return -1.0;
  return std::stod(json.substr(at + key.size() + 4));
}

TEST(TumViConfig, RunsOnATumViLikeRecordingAndEvaluatesAgainstMocap) {
  const fs::path dir = fs::temp_directory_path() / ("vins_tumvi_" + std::to_string(getpid()));
  fs::remove_all(dir);
  const std::string config = std::string(VINS_SOURCE_DIR) + "/config/tumvi/tumvi_mono_imu.yaml";
  const auto sim =
      run_vins("sim --trajectory figure8 --duration 20 --seed 2 --quiet --camera-config " + config +
               " --output " + (dir / "seq").string());
  ASSERT_EQ(sim.code, 0) << sim.out;
  const fs::path mav0 = dir / "seq" / "mav0";

  // TUM VI's ground truth: mav0/mocap0/data.csv, ns and the IMU's pose (q as w x y z), at the
  // start and the end of the recording only.
  const auto truth = vins::datasets::read_euroc_state_csv(
      (mav0 / "state_groundtruth_estimate0" / "data.csv").string());
  fs::remove_all(mav0 / "state_groundtruth_estimate0");
  fs::create_directories(mav0 / "mocap0");
  {
    std::ofstream out(mav0 / "mocap0" / "data.csv");
    out << "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y "
           "[],q_RS_z []\n";
    out.precision(12);
    const std::int64_t t0 = truth.front().t_ns;
    for (const auto& s : truth) {
      const double t = static_cast<double>(s.t_ns - t0) * 1e-9;
      if (t > 8.0 && t < 14.0) continue;
      out << s.t_ns << ',' << s.p_w_b.x() << ',' << s.p_w_b.y() << ',' << s.p_w_b.z() << ','
          << s.q_w_b.w() << ',' << s.q_w_b.x() << ',' << s.q_w_b.y() << ',' << s.q_w_b.z() << '\n';
    }
  }
  // vins info names the file and its hole.
  const auto info = run_vins("info --dataset " + (dir / "seq").string());
  EXPECT_EQ(info.code, 0) << info.out;
  EXPECT_NE(info.out.find("groundtruth  " + (mav0 / "mocap0" / "data.csv").string() +
                          ": 2802 poses, 200.0 Hz, covering 70.0 % of the span of the images "
                          "inside the IMU's; 1 hole(s) over 0.5 s and 10 pose spacings, the "
                          "longest 6.00 s from 1400000008.000 s\n"),
            std::string::npos)
      << info.out;
  const auto eight_bit = run_vins("run --quiet --config " + config + " --dataset " +
                                  (dir / "seq").string() + " --output " + (dir / "run8").string());
  ASSERT_EQ(eight_bit.code, 0) << eight_bit.out;

  // TUM VI's PNGs are 16-bit: v * 257 reads back as v, so the run is the same bit for bit.
  for (const auto& e : fs::directory_iterator(mav0 / "cam0" / "data")) {
    const cv::Mat gray = cv::imread(e.path().string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(gray.type(), CV_8UC1);
    cv::Mat deep;
    gray.convertTo(deep, CV_16UC1, 257.0);
    ASSERT_TRUE(cv::imwrite(e.path().string(), deep));
  }
  ASSERT_EQ(
      cv::imread((mav0 / "cam0" / "data").string() + "/" +
                     fs::directory_iterator(mav0 / "cam0" / "data")->path().filename().string(),
                 cv::IMREAD_UNCHANGED)
          .type(),
      CV_16UC1);
  // Nor need the folder carry sensor.yaml files: the config's camera stands in, the rates are
  // measured from the stamps, and the run says so.
  fs::remove(mav0 / "cam0" / "sensor.yaml");
  fs::remove(mav0 / "imu0" / "sensor.yaml");
  const auto bare = run_vins("info --dataset " + (dir / "seq").string());
  EXPECT_EQ(bare.code, 10) << bare.out;
  EXPECT_EQ(bare.out, "vins info: error: " + (mav0 / "imu0" / "sensor.yaml").string() +
                          ": file does not exist\n");
  const auto with_config =
      run_vins("info --config " + config + " --dataset " + (dir / "seq").string());
  EXPECT_EQ(with_config.code, 0) << with_config.out;
  EXPECT_NE(with_config.out.find("missing      " + (mav0 / "cam0" / "sensor.yaml").string() +
                                 ": the config's camera stands in, its rate measured from the "
                                 "image stamps\n"),
            std::string::npos)
      << with_config.out;
  EXPECT_NE(with_config.out.find("20.00 Hz measured (median), no cam0/sensor.yaml\n"),
            std::string::npos)
      << with_config.out;
  const auto run = run_vins("run --config " + config + " --dataset " + (dir / "seq").string() +
                            " --output " + (dir / "run").string());
  ASSERT_EQ(run.code, 0) << run.out;
  EXPECT_EQ(read_file(dir / "run" / "trajectory.tum"), read_file(dir / "run8" / "trajectory.tum"));
  EXPECT_NE(run.out.find("data          no cam0/sensor.yaml or imu0/sensor.yaml (the config's "
                         "camera, the rates measured from the stamps)\n"),
            std::string::npos)
      << run.out;

  // The evaluation takes mocap0 by itself and names it; the gap in it shows in the coverage.
  const std::string summary = read_file(dir / "run" / "summary.json");
  EXPECT_NE(summary.find("\"groundtruth\": \"" + (mav0 / "mocap0" / "data.csv").string() + "\""),
            std::string::npos)
      << summary;
  EXPECT_NE(run.out.find(", against " + (mav0 / "mocap0" / "data.csv").string() + ": "),
            std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find(" poses matched)\n"), std::string::npos) << run.out;
  const double ate = json_number(summary, "ate_rmse_m");
  std::printf("TUM VI rig, figure8 20 s: ATE %.2f cm against mocap0\n", 100.0 * ate);
  EXPECT_GT(ate, 0.0);
  EXPECT_LT(ate, 0.008);
  // The fisheye's parallax, residuals and outlier test measure angles: on the normalized plane the
  // rays near 90 deg made almost every frame a keyframe (this run: ATE 1.2 cm; 546 of 601 frames
  // on 30 s).
  const double keyframes = json_number(summary, "keyframes");
  std::printf("%.0f keyframes of 401 frames\n", keyframes);
  EXPECT_LT(keyframes, 150.0);
  EXPECT_NE(summary.find("\"resets\": []"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
