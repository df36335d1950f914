// tracker.mask as a user runs it: `vins sim --occluder-rows` puts a part of the vehicle in view,
// `vins run` with a mask over it tracks nothing there, in either polarity, and a mask that does
// not fit the camera stops the run before it starts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/cli_test_util.h"

namespace {

namespace fs = std::filesystem;
using vins::test::json_number;
using vins::test::read_file;
using Result = vins::test::CliResult;

constexpr int kOccluderRows = 80;
constexpr int kMaskedFromRow = 390;  // the panel starts at row 400: a 10 px margin

class TrackerMaskCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() /
           ("vins_tracker_mask_" + std::to_string(static_cast<long>(getpid())));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const Result sim = vins::test::run_vins(
        "sim --trajectory figure8 --duration 10 --seed 3 --quiet --occluder-rows " +
        std::to_string(kOccluderRows) + " --output " + (dir_ / "seq").string());
    ASSERT_EQ(sim.code, 0) << sim.out;
    EXPECT_NE(read_file(dir_ / "seq" / "mav0" / "sim_truth.yaml").find("\noccluder_rows: 80\n"),
              std::string::npos);
    // VINS-Mono's polarity (black ignored) and OpenVINS's (white ignored), the same pixels.
    cv::Mat black(480, 752, CV_8UC1, cv::Scalar(255));
    black.rowRange(kMaskedFromRow, 480).setTo(0);
    ASSERT_TRUE(cv::imwrite((dir_ / "mask_black.png").string(), black));
    ASSERT_TRUE(cv::imwrite((dir_ / "mask_white.png").string(), 255 - black));
    ASSERT_TRUE(cv::imwrite((dir_ / "mask_small.png").string(), black(cv::Rect(0, 0, 640, 480))));
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static Result run(const std::string& name, const std::string& extra) {
    return vins::test::run_vins("run --quiet --config " + std::string(VINS_SOURCE_DIR) +
                                "/config/sim/sim_mono_imu.yaml --dataset " +
                                (dir_ / "seq").string() + " --output " + (dir_ / name).string() +
                                " " + extra);
  }
  static std::string mask_args(const std::string& file, const std::string& ignores) {
    return "--set tracker.mask=" + (dir_ / file).string() +
           " --set tracker.mask_ignores=" + ignores;
  }
  /// Rows of tracks.csv (t_ns,id,u,v,x_norm,y_norm) whose v is at or below `row` - 0.5.
  static int observations_from_row(const fs::path& tracks_csv, int row, int* total) {
    std::ifstream in(tracks_csv);
    std::string line;
    std::getline(in, line);  // header
    int count = 0;
    *total = 0;
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::string field;
      for (int k = 0; k < 4; ++k) std::getline(ss, field, ',');
      ++*total;
      if (std::stod(field) >= row - 0.5) ++count;
    }
    return count;
  }
  static fs::path dir_;
};

fs::path TrackerMaskCli::dir_;

TEST_F(TrackerMaskCli, NoFeatureIsTrackedOnTheMaskedVehiclePart) {
  const Result plain = run("plain", "--save-tracks");
  ASSERT_EQ(plain.code, 0) << plain.out;
  int total = 0;
  // Without a mask the tracker takes corners of the panel.
  EXPECT_GT(observations_from_row(dir_ / "plain" / "tracks.csv", 400, &total), 300);
  EXPECT_GT(total, 20000);

  const Result black = run("black", "--save-tracks " + mask_args("mask_black.png", "black"));
  ASSERT_EQ(black.code, 0) << black.out;
  EXPECT_EQ(observations_from_row(dir_ / "black" / "tracks.csv", kMaskedFromRow, &total), 0);
  EXPECT_GT(total, 20000);
  const std::string summary = read_file(dir_ / "black" / "summary.json");
  EXPECT_LT(json_number(summary, "ate_rmse_m"), 0.02) << summary;
  EXPECT_EQ(summary.find("\"resets\": [{"), std::string::npos) << summary;
  // The effective config names the mask, so that it reruns the same.
  EXPECT_NE(
      read_file(dir_ / "black" / "config.yaml")
          .find("  mask: \"" + (dir_ / "mask_black.png").string() + "\"\n  mask_ignores: black\n"),
      std::string::npos);

  // The run's config.yaml reruns it the same, mask included.
  const Result rerun = vins::test::run_vins(
      "run --quiet --no-eval --config " + (dir_ / "black" / "config.yaml").string() +
      " --dataset " + (dir_ / "seq").string() + " --output " + (dir_ / "rerun").string());
  ASSERT_EQ(rerun.code, 0) << rerun.out;
  EXPECT_EQ(read_file(dir_ / "rerun" / "trajectory.tum"),
            read_file(dir_ / "black" / "trajectory.tum"));

  // OpenVINS's polarity with the inverted image is the same mask: the same trajectory.
  const Result white = run("white", mask_args("mask_white.png", "white"));
  ASSERT_EQ(white.code, 0) << white.out;
  EXPECT_EQ(read_file(dir_ / "white" / "trajectory.tum"),
            read_file(dir_ / "black" / "trajectory.tum"));

  // track-bench takes the mask from its config and counts the tracks it ends.
  const Result bench =
      vins::test::run_vins("track-bench --json --frames 60 --dataset " + (dir_ / "seq").string() +
                           " --config " + std::string(VINS_SOURCE_DIR) +
                           "/config/sim/sim_mono_imu.yaml " + mask_args("mask_black.png", "black"));
  ASSERT_EQ(bench.code, 0) << bench.out;
  EXPECT_GT(json_number(bench.out, "lost_mask"), 0.0) << bench.out;
  EXPECT_NE(bench.out.find("\"tracker_mask\": \"" + (dir_ / "mask_black.png").string() +
                           "\",\n  \"tracker_mask_ignores\": \"black\""),
            std::string::npos)
      << bench.out;
}

TEST_F(TrackerMaskCli, AMaskThatDoesNotFitStopsTheRunBeforeItStarts) {
  const std::string small = (dir_ / "mask_small.png").string();
  const Result r = run("small", mask_args("mask_small.png", "black"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_EQ(r.out, "vins run: error: --set: tracker.mask: " + small +
                       ": is 640x480 px but the camera is 752x480 px\n");
  EXPECT_FALSE(fs::exists(dir_ / "small"));

  const Result unset = run("unset", "--set tracker.mask=" + small);
  EXPECT_EQ(unset.code, 3) << unset.out;
  EXPECT_EQ(unset.out,
            "vins run: error: --set: tracker.mask_ignores: is required with tracker.mask: black "
            "(VINS-Mono's fisheye mask: black pixels are ignored) or white (OpenVINS's masks: "
            "white pixels are ignored)\n");

  // init-bench and bench take the mask too.
  const Result init =
      vins::test::run_vins("init-bench --config " + std::string(VINS_SOURCE_DIR) +
                           "/config/sim/sim_mono_imu.yaml --dataset " + (dir_ / "seq").string() +
                           " " + mask_args("mask_small.png", "black"));
  EXPECT_EQ(init.code, 3) << init.out;
  EXPECT_EQ(init.out, "vins init-bench: error: --set: tracker.mask: " + small +
                          ": is 640x480 px but the camera is 752x480 px\n");
  const Result init_json = vins::test::run_vins(
      "init-bench --json --method drt_tight --step 5 --config " + std::string(VINS_SOURCE_DIR) +
      "/config/sim/sim_mono_imu.yaml --dataset " + (dir_ / "seq").string() + " " +
      mask_args("mask_black.png", "black"));
  EXPECT_EQ(init_json.code, 0) << init_json.out;
  EXPECT_NE(init_json.out.find("\"tracker_mask\": \"" + (dir_ / "mask_black.png").string() +
                               "\",\n  \"tracker_mask_ignores\": \"black\""),
            std::string::npos)
      << init_json.out;
  const Result bench =
      vins::test::run_vins("bench --suite occluder --config " + std::string(VINS_SOURCE_DIR) +
                           "/config/sim/sim_mono_imu.yaml --work " + (dir_ / "bench").string() +
                           " " + mask_args("mask_black.png", "black"));
  EXPECT_EQ(bench.code, 2) << bench.out;
  EXPECT_EQ(bench.out,
            "vins bench: the occluder suite sets tracker.mask itself (its _mask rows); run it "
            "with a config without one (see 'vins bench --help')\n");
}

}  // namespace
