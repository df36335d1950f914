// `vins bench --suite quick`: the benchmark command runs end to end and its figures add up.
#include <gtest/gtest.h>

#include "app/cli_test_util.h"

#include <cmath>
#include <filesystem>
#include <string>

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
  // figure8 10 s at 20 Hz: 201 frames, all processed, spanning 10 s of data.
  EXPECT_EQ(json_number(json, "frames_processed"), 201.0);
  EXPECT_DOUBLE_EQ(json_number(json, "data_span_s"), 10.0);
  const double cpu_s = json_number(json, "thread_cpu_s");
  ASSERT_GT(cpu_s, 0.0);
  EXPECT_NEAR(json_number(json, "rtf_cpu"), 10.0 / cpu_s, 1e-6);
  EXPECT_NEAR(json_number(json, "ms_per_frame_cpu"), 1000.0 * cpu_s / 201.0, 1e-6);
  EXPECT_EQ(json_number(json, "resets"), 0.0);
  fs::remove_all(work);
}

}  // namespace
