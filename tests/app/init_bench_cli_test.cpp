// `vins init-bench` as a user calls it: the paper's window geometry by default, its own flags to
// change it, one-line usage errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "app/cli_test_util.h"

namespace {

using vins::test::json_number;
using Result = vins::test::CliResult;

namespace fs = std::filesystem;

const std::string kSimConfig = std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml";

/// A usage error is one line that points to the command's help.
const std::string kHelp = " (see 'vins init-bench --help')\n";

// A 3 s figure8 (61 frames, 0 to 3.0 s), rendered once for the whole suite.
class InitBenchCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs the cases of this suite in parallel processes.
    dir_ = fs::temp_directory_path() /
           ("vins_init_bench_cli_test_" + std::to_string(static_cast<long>(getpid())));
    fs::remove_all(dir_);
    const Result sim = vins::test::run_vins(
        "sim --trajectory figure8 --duration 3 --seed 11 --quiet --output " + dir_.string());
    ASSERT_EQ(sim.code, 0) << sim.out;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string base() {
    return "init-bench --config " + kSimConfig + " --dataset " + dir_.string() +
           " --method drt_tight ";
  }
  static fs::path dir_;
};

fs::path InitBenchCli::dir_;

TEST_F(InitBenchCli, DefaultsToThePaperProtocolWhateverTheRunsWindow) {
  const Result r = vins::test::run_vins(base() + "--json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(json_number(r.out, "window_keyframes"), 10.0);
  EXPECT_EQ(json_number(r.out, "keyframe_interval_s"), 0.22);
  // Windows of 9 x 0.22 = 1.98 s starting every 0.5 s within [0, 3] s: at 0, 0.5, 1.0 -> 3.
  EXPECT_EQ(json_number(r.out, "windows"), 3.0) << r.out;
}

TEST_F(InitBenchCli, ASequenceShorterThanOneWindowIsAnError) {
  const Result r = vins::test::run_vins(base() + "--keyframes 10 --interval 0.5");
  EXPECT_EQ(r.code, 17);
  EXPECT_EQ(r.out, "vins init-bench: error: " + (dir_ / "mav0" / "cam0" / "data.csv").string() +
                       ": the tracked frames span less than one window (10 keyframes 0.5 s "
                       "apart)\n");
}

TEST_F(InitBenchCli, GroundTruthThatCoversNoWindowIsAnError) {
  const fs::path copy = dir_.string() + "_shifted_gt";
  fs::remove_all(copy);
  fs::copy(dir_, copy, fs::copy_options::recursive);
  const fs::path gt = copy / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  std::ifstream in(gt);
  std::ostringstream shifted;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != '#') {
      const std::size_t comma = line.find(',');
      line =
          std::to_string(std::stoll(line.substr(0, comma)) + 1000000000000LL) + line.substr(comma);
    }
    shifted << line << '\n';
  }
  in.close();
  std::ofstream(gt) << shifted.str();
  const Result r = vins::test::run_vins("init-bench --config " + kSimConfig + " --dataset " +
                                        copy.string() + " --method drt_tight");
  fs::remove_all(copy);
  EXPECT_EQ(r.code, 17);
  EXPECT_EQ(r.out.rfind("vins init-bench: error: " + gt.string() +
                            ": none of the 3 windows can be evaluated: no ground truth at a "
                            "keyframe time (ground truth spans [",
                        0),
            0u)
      << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
}

TEST_F(InitBenchCli, KeyframesAndIntervalFlagsSetTheWindow) {
  const Result r = vins::test::run_vins(base() + "--json --keyframes 8 --interval 0.15");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(json_number(r.out, "window_keyframes"), 8.0);
  EXPECT_EQ(json_number(r.out, "keyframe_interval_s"), 0.15);
  // 7 x 0.15 = 1.05 s per window: starts at 0, 0.5, 1.0, 1.5 -> 4 windows.
  EXPECT_EQ(json_number(r.out, "windows"), 4.0) << r.out;
}

TEST_F(InitBenchCli, BadWindowFlagsAreUsageErrors) {
  Result r = vins::test::run_vins(base() + "--keyframes 3");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "vins init-bench: option '--keyframes' must be in [4, 30]" + kHelp);
  r = vins::test::run_vins(base() + "--interval 0");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "vins init-bench: option '--interval' must be in [0.02, 2] s" + kHelp);
}

TEST_F(InitBenchCli, RefusesTheRunsWindowKeysInSet) {
  const Result r = vins::test::run_vins(base() + "--set initializer.keyframe_interval_s=0.3");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "vins init-bench: the window geometry comes from --keyframes and "
            "--interval, not from --set initializer.keyframe_interval_s" +
                kHelp);
}

TEST_F(InitBenchCli, ObservabilityCheckFlag) {
  Result r = vins::test::run_vins(base() + "--check-observability maybe");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "vins init-bench: option '--check-observability' must be on or off" + kHelp);
  r = vins::test::run_vins(base() + "--set initializer.check_observability=true");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "vins init-bench: the observability check comes from --check-observability on|off, "
            "not from --set initializer.check_observability" +
                kHelp);
  r = vins::test::run_vins(base() + "--json --check-observability on");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"check_observability\": true"), std::string::npos) << r.out;
  // drt_tight estimates the accelerometer bias by default: the check does not apply to it.
  EXPECT_NE(r.out.find("\"check_observability_applies_to\": []"), std::string::npos) << r.out;
  EXPECT_EQ(json_number(r.out, "acc_bias_bound"), 0.15);
  EXPECT_EQ(json_number(r.out, "max_predicted_scale_error"), 0.10);
  // Off by default (the initializer option), so the default run is the unchecked one.
  r = vins::test::run_vins(base() + "--json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"check_observability\": false"), std::string::npos);
  EXPECT_EQ(json_number(r.out, "rejected_ill_conditioned"), 0.0);
}

}  // namespace

namespace {

// A zero true gyroscope bias has no relative error: the percentage and the angle are null, the
// absolute error in rad/s is reported instead of a division by zero.
TEST(InitBenchCliZeroBias, RelativeGyroBiasErrorIsNullForAZeroTrueBias) {
  const fs::path dir = fs::temp_directory_path() /
                       ("vins_init_bench_zero_bias_" + std::to_string(static_cast<long>(getpid())));
  fs::remove_all(dir);
  const Result sim = vins::test::run_vins(
      "sim --trajectory figure8 --duration 3 --seed 11 --gyr-bias 0,0,0 --quiet --output " +
      dir.string());
  ASSERT_EQ(sim.code, 0) << sim.out;
  const Result r = vins::test::run_vins("init-bench --config " + kSimConfig + " --dataset " +
                                        dir.string() + " --method drt_tight --json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("\"median_gyro_bias_error_pct\": null"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("\"gyro_bias_error_pct\": 1"), std::string::npos) << r.out;
  const double abs_error = json_number(r.out, "median_gyro_bias_error_rad_s");
  EXPECT_GE(abs_error, 0.0);
  EXPECT_LT(abs_error, 0.01);
  fs::remove_all(dir);
}

}  // namespace
