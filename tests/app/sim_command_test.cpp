// `vins sim` as a user calls it: usage errors, exit codes, and a short sequence in a temp dir.
#include <gtest/gtest.h>

#include "app/cli_test_util.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Result = vins::test::CliResult;

Result run_sim(const std::string& args) { return vins::test::run_vins("sim " + args); }
std::string slurp(const fs::path& p) { return vins::test::read_file(p); }

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("vins_sim_cmd_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  return d;
}

TEST(SimCommand, HelpListsTheOptions) {
  const Result r = run_sim("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* opt :
       {"--trajectory NAME", "--trajectory-file FILE", "--duration S", "--seed N", "--output DIR",
        "--no-noise", "--time-offset-ms MS", "figure8", "random_long"}) {
    EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
  }
}

TEST(SimCommand, BadCommandLinesExit2WithOneLine) {
  Result r = run_sim("--trajectory figure8");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("missing required option '--output'"), std::string::npos) << r.out;
  r = run_sim("--trajectory loop --output /tmp/x");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("trajectory 'loop' is not a built-in"), std::string::npos) << r.out;
  r = run_sim("--duration soon --output /tmp/x");
  EXPECT_EQ(r.code, 2);
  r = run_sim("--gyr-bias 1,2 --output /tmp/x");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--gyr-bias"), std::string::npos) << r.out;
  r = run_sim("--trajectory figure8 --trajectory-file f.txt --output /tmp/x");
  EXPECT_EQ(r.code, 2);
  // Options the chosen trajectory would ignore, and values that are not a sequence: the
  // whole output is one line.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--trajectory figure8 --static-duration 1",
       "option '--static-duration' applies to --trajectory static_start only"},
      {"--file-start 3", "option '--file-start' applies to --trajectory-file only"},
      {"--duration 1e-9", "option '--duration' is shorter than one camera period (1 / --cam-rate)"},
      {"--start-time-ns -1", "option '--start-time-ns' must be in [0, 4e18] ns"},
      {"--seed ''", "option '--seed' needs a non-empty value (N)"},
      {"--occluder-rows 40 --occluder-swing-hz 2",
       "option '--occluder-swing-hz' needs --occluder-swing"},
      {"--dark-from 3", "option '--dark-from' needs --dark-for"},
      {"--dark-for 3", "option '--dark-for' needs --dark-from"},
  };
  for (const auto& [args, message] : cases) {
    r = run_sim(args + " --output /tmp/x");
    EXPECT_EQ(r.code, 2) << args;
    EXPECT_EQ(r.out, "vins sim: " + message + " (see 'vins sim --help')\n");
  }
  r = run_sim("--output ''");  // would write mav0/ into the current folder
  EXPECT_EQ(r.out,
            "vins sim: option '--output' needs a non-empty value (DIR) (see 'vins sim "
            "--help')\n");
}

TEST(SimCommand, MissingTrajectoryFileIsBadInput) {
  const fs::path dir = temp_dir("missing");
  const Result r = run_sim("--trajectory-file /nonexistent/gt.txt --output " + dir.string());
  EXPECT_EQ(r.code, 10) << r.out;
  EXPECT_NE(r.out.find("/nonexistent/gt.txt"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

TEST(SimCommand, WritesAEurocFolder) {
  const fs::path dir = temp_dir("figure8");
  const Result r = run_sim(
      "--trajectory figure8 --duration 1 --seed 3 --time-offset-ms 5 "
      "--gyr-bias 0,0,0 --acc-bias 0,0,0 --no-noise --output " +
      dir.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("\r"), std::string::npos);  // no progress line when not on a terminal
  const fs::path mav0 = dir / "mav0";
  for (const char* f : {"cam0/data.csv", "cam0/sensor.yaml", "imu0/data.csv", "imu0/sensor.yaml",
                        "state_groundtruth_estimate0/data.csv", "body.yaml", "sim_truth.yaml"}) {
    EXPECT_TRUE(fs::exists(mav0 / f)) << f;
  }
  std::size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(mav0 / "cam0" / "data")) {
    pngs += e.path().extension() == ".png";
  }
  EXPECT_EQ(pngs, 21u);  // every capture: the IMU starts before the first stamp
  const std::string truth = slurp(mav0 / "sim_truth.yaml");
  EXPECT_NE(truth.find("seed: 3\n"), std::string::npos);
  EXPECT_NE(truth.find("time_offset_s: 0.005\n"), std::string::npos);
  EXPECT_NE(truth.find("noise: false\n"), std::string::npos);
  EXPECT_NE(truth.find("initial_gyr_bias: [0, 0, 0]\n"), std::string::npos);
  const std::string imu = slurp(mav0 / "imu0" / "data.csv");
  EXPECT_EQ(std::count(imu.begin(), imu.end(), '\n'), 203);  // header + 1 + 201 samples
  fs::remove_all(dir);
}

}  // namespace

namespace {

TEST(SimCommand, RendersThroughTheCameraOfAConfig) {
  const fs::path dir = temp_dir("camera_config");
  fs::create_directories(dir);
  std::ofstream(dir / "rig.yaml")
      << "camera:\n"
         "  width: 640\n"
         "  height: 400\n"
         "  model: omni\n"
         "  xi: 1.2\n"
         "  intrinsics: [760, 758, 320, 200]\n"
         "  distortion: [-0.05, 0.01, 0.0001, -0.0001]\n"
         "  T_b_c: [0, 0, 1, 0.05, -1, 0, 0, 0.01, 0, -1, 0, 0, 0, 0, 0, 1]\n"
         "imu:\n"
         "  acc_n: 0.004\n"
         "  gyr_n: 0.0003\n"
         "  acc_w: 0.006\n"
         "  gyr_w: 4.0e-5\n";
  const Result r = run_sim("--trajectory figure8 --duration 0.5 --seed 3 --quiet --camera-config " +
                           (dir / "rig.yaml").string() + " --output " + (dir / "seq").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string yaml = slurp(dir / "seq" / "mav0" / "cam0" / "sensor.yaml");
  EXPECT_NE(yaml.find("resolution: [640, 400]\ncamera_model: omni\n"
                      "intrinsics: [1.2, 760, 758, 320, 200] #xi, fu, fv, cu, cv\n"),
            std::string::npos)
      << yaml;
  EXPECT_NE(yaml.find("data: [0, 0, 1, 0.05, \n"), std::string::npos) << yaml;

  std::ofstream(dir / "from_dataset.yaml") << "camera: from_dataset\nimu:\n  acc_n: 0.004\n"
                                              "  gyr_n: 0.0003\n  acc_w: 0.006\n  gyr_w: 4.0e-5\n";
  const Result bad =
      run_sim("--trajectory figure8 --duration 0.5 --camera-config " +
              (dir / "from_dataset.yaml").string() + " --output " + (dir / "x").string());
  EXPECT_EQ(bad.code, 3);
  EXPECT_EQ(bad.out, "vins sim: error: " + (dir / "from_dataset.yaml").string() +
                         ": camera: --camera-config needs a camera section, not from_dataset\n");
  fs::remove_all(dir);
}

}  // namespace
