// `vins bench`: the benchmark command runs end to end and its figures add up, for the quick
// suite (issues 3 and 8) and for the calibration suite (issue 9) on a short sequence.
#include <gtest/gtest.h>

#include "app/cli_test_util.h"
#include "app/version.h"

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using vins::test::json_number;
using vins::test::read_file;
using vins::test::run_vins;

TEST(BenchCommand, QuickSuiteReportsConsistentFigures) {
  const fs::path work = fs::temp_directory_path() / "vins_bench_command_test";
  fs::remove_all(work);
  const vins::test::CliResult r =
      run_vins("bench --suite quick --json --work " + work.string() + " --config " +
               std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml --shared-data " +
               std::string(VINS_SHARED_DATA_DIR));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string json = read_file(work / "bench_results.json");
  ASSERT_FALSE(json.empty());
  EXPECT_NE(json.find("\"source_commit\": \"" + std::string(vins::app::source_commit()) + "\""),
            std::string::npos);
  // figure8 10 s at 20 Hz: 201 frames, all processed, spanning 10 s of data.
  EXPECT_EQ(json_number(json, "frames_processed"), 201.0);
  EXPECT_DOUBLE_EQ(json_number(json, "data_span_s"), 10.0);
  const double cpu_s = json_number(json, "thread_cpu_s");
  ASSERT_GT(cpu_s, 0.0);
  EXPECT_NEAR(json_number(json, "rtf_cpu"), 10.0 / cpu_s, 1e-6);
  EXPECT_NEAR(json_number(json, "ms_per_frame_cpu"), 1000.0 * cpu_s / 201.0, 1e-6);
  EXPECT_EQ(json_number(json, "resets"), 0.0);
  // The smoothed trajectory is evaluated beside trajectory.tum (first ATE: SE3, then posyaw).
  const auto smoothed = json.find("\"eval_smoothed_posyaw\"");
  ASSERT_NE(smoothed, std::string::npos) << json;
  const double ate_smoothed = json_number(json.substr(smoothed), "ate_rmse_m");
  const double ate_posyaw = json_number(json.substr(json.find("\"eval_posyaw\"")), "ate_rmse_m");
  EXPECT_GT(ate_smoothed, 0.0);
  EXPECT_LT(ate_smoothed, ate_posyaw);
  fs::remove_all(work);
}

// --pipelined: each run as vins run --pipelined, its CPU figures counting both threads.
TEST(BenchCommand, APipelinedSuiteCountsTheCpuOfBothThreads) {
  const fs::path work = fs::temp_directory_path() / "vins_bench_pipelined_test";
  fs::remove_all(work);
  const vins::test::CliResult r =
      run_vins("bench --suite quick --pipelined --work " + work.string() + " --config " +
               std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml --shared-data " +
               std::string(VINS_SHARED_DATA_DIR));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("(quick suite, "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(", pipelined)\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("issue 8: real-time factor (CPU of both threads, pipelined) >= 3"),
            std::string::npos)
      << r.out;
  const std::string json = read_file(work / "bench_results.json");
  EXPECT_NE(json.find("\"pipelined\": true"), std::string::npos) << json;
  EXPECT_EQ(json.find("\"pipelined\": false"), std::string::npos) << json;
  EXPECT_EQ(json_number(json, "frames_processed"), 201.0);
  const double process_cpu_s = json_number(json, "process_cpu_s");
  ASSERT_GT(process_cpu_s, 0.0);
  EXPECT_GE(process_cpu_s, json_number(json, "thread_cpu_s"));
  EXPECT_NEAR(json_number(json, "rtf_cpu"), 10.0 / process_cpu_s, 1e-6);
  EXPECT_EQ(json_number(json, "resets"), 0.0);
  fs::remove_all(work);
}

/// The JSON text from the object of `name` on (its members come first: json_number finds them).
std::string case_json(const std::string& json, const std::string& name) {
  const auto at = json.find("\"case\": \"" + name + "\"");
  return at == std::string::npos ? std::string() : json.substr(at);
}

TEST(BenchCommand, CalibrationSuiteMeasuresEachCaseAgainstTheReference) {
  const fs::path work = fs::temp_directory_path() / "vins_bench_calibration_test";
  fs::remove_all(work);
  const vins::test::CliResult r =
      run_vins("bench --suite calibration --seed 2 --duration 8 --work " + work.string() +
               " --config " + std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("targets (issue 9), over 1 seed(s) of figure8 8 s:"), std::string::npos)
      << r.out;
  const std::string json = read_file(work / "bench_results.json");
  const std::string reference = case_json(json, "reference");
  ASSERT_FALSE(reference.empty()) << json;
  const double ate_ref = json_number(reference, "ate_posyaw_m");
  EXPECT_GT(ate_ref, 0.0);
  EXPECT_LT(ate_ref, 0.05);
  EXPECT_EQ(json_number(reference, "ate_ratio"), 1.0);

  // The offsets are estimated from 0 in the right direction, errors and ratios add up.
  const std::string minus10 = case_json(json, "td -10ms");
  const double td = json_number(minus10, "time_offset_s");
  EXPECT_LT(td, -0.005);
  EXPECT_GT(td, -0.015);
  EXPECT_NEAR(json_number(minus10, "time_offset_error_ms"), 1e3 * (td + 0.010), 1e-7);
  // (the JSON has 10 significant digits)
  EXPECT_NEAR(json_number(minus10, "ate_ratio"), json_number(minus10, "ate_posyaw_m") / ate_ref,
              1e-8);
  // The same ratio on the smoothed trajectories, recorded beside the targets.
  const double smoothed_ref = json_number(reference, "ate_smoothed_posyaw_m");
  EXPECT_GT(smoothed_ref, 0.0);
  EXPECT_LT(smoothed_ref, ate_ref);
  EXPECT_NEAR(json_number(minus10, "ate_smoothed_ratio"),
              json_number(minus10, "ate_smoothed_posyaw_m") / smoothed_ref, 1e-8);
  EXPECT_NE(r.out.find("recorded beside them: the same ratios on trajectory_smoothed.tum"),
            std::string::npos)
      << r.out;
  EXPECT_NE(json.find("\"smoothed_targets\""), std::string::npos);
  const double td5 = json_number(case_json(json, "td +5ms"), "time_offset_s");
  EXPECT_GT(td5, 0.0025);
  EXPECT_LT(td5, 0.0075);

  // Refinement from 3 deg / 3 cm: the rotation is recovered within 0.3 deg in 8 s; the
  // translation moves towards the truth.
  const std::string refine = case_json(json, "refine");
  EXPECT_LT(json_number(refine, "rotation_error_deg"), 0.3);
  EXPECT_LT(json_number(refine, "translation_error_m"), 0.03);
  // Calibration from the identity: the hand-eye rotation is within 0.5 deg by 10 s of motion.
  const std::string calibrate = case_json(json, "calibrate");
  EXPECT_LT(json_number(calibrate, "hand_eye_converged_at_s"), 8.0);
  EXPECT_LT(json_number(calibrate, "rotation_error_after_10s_motion_deg"), 0.5);
  // Both unknown (refine's start, td from 0 on the -10 ms sequence): measured 0.03 deg and
  // -9.12 ms after 8 s.
  const std::string both = case_json(json, "refine+td");
  EXPECT_LT(json_number(both, "rotation_error_deg"), 0.3);
  EXPECT_LT(json_number(both, "time_offset_s"), -0.005);
  EXPECT_GT(json_number(both, "time_offset_s"), -0.015);
  EXPECT_NEAR(json_number(both, "ate_ratio"), json_number(both, "ate_posyaw_m") / ate_ref, 1e-8);
  fs::remove_all(work);
}

TEST(BenchCommand, CalibrationSuiteOnNoisyExactTracks) {
  const fs::path work = fs::temp_directory_path() / "vins_bench_noisy_exact_test";
  fs::remove_all(work);
  const vins::test::CliResult r = run_vins(
      "bench --suite calibration --seed 2 --duration 8 --tracks exact --track-noise 0.3 "
      "--work " +
      work.string() + " --config " + std::string(VINS_SOURCE_DIR) +
      "/config/sim/sim_mono_imu.yaml");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("over 1 seed(s) of figure8 8 s, exact tracks with 0.30 px noise:"),
            std::string::npos)
      << r.out;
  const std::string json = read_file(work / "bench_results.json");
  EXPECT_EQ(json_number(json, "track_noise_px"), 0.3);
  // td from 0 on +5 / -10 ms within 1.5 ms, under two of td's sigmas after 8 s (0.86 ms; measured
  // +0.66 / +1.02 ms with the Cauchy loss, +0.53 / +0.90 with Huber; -25.8 / -17.3 ms with
  // velocities differenced from the tracks).
  EXPECT_LT(std::abs(json_number(case_json(json, "td +5ms"), "time_offset_error_ms")), 1.5);
  EXPECT_LT(std::abs(json_number(case_json(json, "td -10ms"), "time_offset_error_ms")), 1.5);
  fs::remove_all(work);
}

TEST(BenchCommand, CalibrationOptionsAreChecked) {
  struct Case {
    std::string args;
    int code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"--suite quick --seed 3", 2,
       "vins bench: option '--seed' applies to the calibration suite only"},
      {"--suite calibration --pipelined", 2,
       "vins bench: option '--pipelined' does not apply to the calibration suite"},
      {"--suite quick --tracks exact", 2,
       "vins bench: option '--tracks' applies to the calibration suite only"},
      {"--suite calibration --seed x1", 2,
       "vins bench: option '--seed' expects a non-negative integer, got 'x1'"},
      {"--suite calibration --seed -1", 2,
       "vins bench: option '--seed' expects a non-negative integer, got '-1'"},
      {"--suite calibration --duration 2", 2,
       "vins bench: option '--duration' must be in [5, 600] s, got '2'"},
      {"--suite calibration --only figure8", 2,
       "vins bench: option '--only' applies to the full and quick suites only"},
      {"--suite calibration --trajectory spiral", 2,
       "vins bench: option '--trajectory' must be one of figure8, fast_rotation, slow_hover, "
       "static_start, random_long, got 'spiral'"},
      {"--suite calibration --trajectory figure8 --trajectory-file x", 2,
       "vins bench: give either --trajectory or --trajectory-file, not both"},
      {"--suite calibration --tracks perfect", 2,
       "vins bench: option '--tracks' must be 'klt' or 'exact', got 'perfect'"},
      {"--suite quick --track-noise 0.3", 2,
       "vins bench: option '--track-noise' applies to the calibration suite only"},
      {"--suite calibration --track-noise 0.3", 2,
       "vins bench: option '--track-noise' needs '--tracks exact'"},
      {"--suite calibration --tracks exact --track-noise -0.1", 2,
       "vins bench: option '--track-noise' must be in [0, 5] px, got '-0.1'"},
      {"--suite calibration --tracks exact --track-noise 6", 2,
       "vins bench: option '--track-noise' must be in [0, 5] px, got '6'"},
      {"--suite long", 2,
       "vins bench: option '--suite' must be 'full', 'quick', 'calibration', 'rolling_shutter', "
       "'occluder' or 'loop', got 'long'"},
  };
  for (const Case& c : cases) {
    const auto r = run_vins("bench " + c.args);
    EXPECT_EQ(r.code, c.code) << c.args;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << ":\n" << r.out;
  }
  const auto missing = run_vins("bench --suite calibration --trajectory-file /nonexistent/gt.csv");
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.out.find("vins bench: error: /nonexistent/gt.csv: trajectory file not found"),
            std::string::npos)
      << missing.out;
}

}  // namespace
