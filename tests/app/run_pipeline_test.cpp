// app::run_pipeline in-process: RunRequest::replace_observations decides what the estimator
// sees of each published frame, and only that; an extrinsic that the first window pins is
// refined there (calibration.extrinsic_first_window_ratio); a camera gap is bridged and
// reported; IMU-rate poses follow every sample; the trajectory continues across a reset; and
// the run summary's calibration and data lines (format_run_summary).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "app/evaluation.h"
#include "app/pipeline_test_util.h"
#include "app/run_pipeline.h"
#include "config/config.h"
#include "datasets/csv.h"
#include "datasets/euroc_reader.h"
#include "datasets/input_error.h"
#include "datasets/simulator.h"
#include "datasets/trajectory_io.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

double number(const JsonValue& o, const char* key) {
  const JsonValue* v = o.find(key);
  return v ? v->number() : -1.0;
}

/// A fresh folder with a simulated sequence in data/, and a request to run on it with the
/// simulation's config (no progress, no evaluation; output_dir left to the caller).
RunRequest simulated_request(const fs::path& dir, const std::string& trajectory, std::uint64_t seed,
                             double duration_s, double rolling_shutter_readout_s = 0.0) {
  fs::remove_all(dir);
  datasets::SimOptions o;
  o.trajectory = trajectory;
  o.duration_s = duration_s;
  o.seed = seed;
  o.rolling_shutter_readout_s = rolling_shutter_readout_s;
  datasets::Simulator(o).write((dir / "data").string());
  return vins::test::sim_config_request((dir / "data").string());
}

TEST(RunPipeline, ReplacedObservationsAreWhatTheEstimatorSees) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_test_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "figure8", 4, 5.0);

  request.output_dir = (dir / "plain").string();
  const JsonValue plain = run_pipeline(request);
  ASSERT_GT(number(plain, "poses_written"), 0.0);

  int calls = 0;
  request.output_dir = (dir / "same").string();
  request.replace_observations = [&calls](const frontend::FrameFeatures& f) {
    ++calls;
    return f;
  };
  const JsonValue same = run_pipeline(request);
  EXPECT_EQ(calls, number(plain, "frames_published"));
  EXPECT_EQ(number(same, "poses_written"), number(plain, "poses_written"));

  request.output_dir = (dir / "none").string();
  request.replace_observations = [](const frontend::FrameFeatures& f) {
    frontend::FrameFeatures empty;
    empty.t_ns = f.t_ns;
    return empty;
  };
  const JsonValue none = run_pipeline(request);
  EXPECT_EQ(number(none, "poses_written"), 0.0);
  EXPECT_FALSE(none.find("initialized")->boolean());
  fs::remove_all(dir);
}

/// ATE (posyaw) of a run's trajectory.csv against the dataset's ground truth.
double ate_m(const fs::path& data, const fs::path& run) {
  const auto gt = datasets::read_euroc_state_csv(
      (data / "mav0" / "state_groundtruth_estimate0" / "data.csv").string());
  const auto est = datasets::read_euroc_state_csv((run / "trajectory.csv").string());
  return evaluate(gt, est, EvalOptions{}).ate_m.rmse;
}

// fast_rotation's first window pins the extrinsic (sigmas 0.3-0.8 cm, 0.04-0.07 deg against
// the 2 cm / 5 deg prior). Refined from 3 deg / 3 cm, it is free and settled in that window;
// waiting for the next keyframe (then the first marginalization) left the first poses 10 cm
// off. Measured: ATE 0.36 cm (3.82 cm without), 0.036 deg and 0.92 cm from the truth at the
// initialization's frame (Cauchy loss; 0.44 / 4.08 cm with Huber).
TEST(RunPipeline, AnExtrinsicPinnedByTheFirstWindowIsRefinedThere) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_first_window_extrinsic_test_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "fast_rotation", 2, 4.0);
  const datasets::EurocDataset data = datasets::EurocDataset::open((dir / "data").string());
  request.config.camera_source = config::CameraSource::kConfig;
  request.config.camera = data.camera().calib;
  const Eigen::Vector3d axis = Eigen::Vector3d::Ones().normalized();
  request.config.T_b_c = data.camera().T_b_c;
  request.config.T_b_c.linear() *= Eigen::AngleAxisd(3.0 * M_PI / 180.0, axis).toRotationMatrix();
  request.config.T_b_c.translation() += 0.03 * axis;
  request.config.estimator.calibration.extrinsic = estimator::ExtrinsicMode::kRefine;

  request.output_dir = (dir / "early").string();
  run_pipeline(request);
  request.config.estimator.calibration.extrinsic_first_window_ratio = 0.0;
  request.output_dir = (dir / "late").string();
  run_pipeline(request);
  const double ate_early = ate_m(dir / "data", dir / "early");
  const double ate_late = ate_m(dir / "data", dir / "late");
  std::printf("first-window extrinsic: ATE %.2f cm (free from the first prior: %.2f cm)\n",
              100 * ate_early, 100 * ate_late);
  EXPECT_LT(ate_early, 0.01);
  EXPECT_GT(ate_late, 2.0 * ate_early);
  // The first calibration sample (the initialization's frame) is already near the truth.
  const datasets::CsvTable csv = datasets::read_table((dir / "early" / "calibration.csv").string());
  ASSERT_FALSE(csv.rows.empty());
  const datasets::CsvRow& first = csv.rows.front();
  Eigen::Vector3d t;
  for (int k = 0; k < 3; ++k) t(k) = datasets::parse_double(csv, first, 2 + k);
  const Eigen::Quaterniond q(
      datasets::parse_double(csv, first, 8), datasets::parse_double(csv, first, 5),
      datasets::parse_double(csv, first, 6), datasets::parse_double(csv, first, 7));
  const Eigen::Quaterniond q_true(data.camera().T_b_c.linear());
  std::printf("at the initialization: %.3f deg, %.2f cm from the truth\n",
              q.normalized().angularDistance(q_true) * 180.0 / M_PI,
              100 * (t - data.camera().T_b_c.translation()).norm());
  EXPECT_LT(q.normalized().angularDistance(q_true) * 180.0 / M_PI, 0.2);
  EXPECT_LT((t - data.camera().T_b_c.translation()).norm(), 0.015);
  fs::remove_all(dir);
}

TEST(RunPipeline, ACameraGapIsBridgedAndReported) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_gap_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "figure8", 2, 10.0);
  request.evaluate = true;
  // Drop the images of 5.0-6.0 s (rows 100..119; line 1 is the header): one 1.05 s gap.
  const fs::path csv = dir / "data/mav0/cam0/data.csv";
  std::vector<std::string> lines;
  {
    std::ifstream in(csv);
    for (std::string line; std::getline(in, line);) lines.push_back(line);
  }
  ASSERT_EQ(lines.size(), 202u);
  lines.erase(lines.begin() + 101, lines.begin() + 121);
  {
    std::ofstream out(csv);
    for (const std::string& line : lines) out << line << '\n';
  }
  request.output_dir = (dir / "run").string();
  const JsonValue summary = run_pipeline(request);
  const JsonValue& report = *summary.find("dataset_report");
  EXPECT_EQ(number(report, "camera_gaps"), 1.0);
  EXPECT_NEAR(number(report, "longest_camera_gap_s"), 1.05, 1e-9);
  EXPECT_EQ(summary.find("resets")->size(), 0u);
  // Every frame from the initialization (1.35 s) on has a pose: 181 frames, 27 before it.
  EXPECT_EQ(number(summary, "poses_written"), 181.0 - 27.0);
  const JsonValue& eval = *summary.find("evaluation");
  std::printf("camera gap of 1.05 s: ATE %.2f cm\n", 100 * number(eval, "ate_rmse_m"));
  EXPECT_LT(number(eval, "ate_rmse_m"), 0.03);  // 1.50 cm; 1.45 cm without the gap
  fs::remove_all(dir);
}

/// The first column (time [ns]) of a EuRoC csv.
std::vector<std::int64_t> csv_times(const fs::path& csv) {
  std::vector<std::int64_t> times;
  std::ifstream in(csv);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] != '#')
      times.push_back(std::stoll(line.substr(0, line.find(','))));
  }
  return times;
}

std::string file_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(RunPipeline, ImuRatePosesCarryTheEstimateToEverySample) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_imu_rate_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "figure8", 2, 8.0);
  request.output_dir = (dir / "frames").string();
  run_pipeline(request);
  EXPECT_FALSE(fs::exists(dir / "frames" / "trajectory_imu.tum"));
  request.config.output.write_imu_rate = true;
  request.output_dir = (dir / "imu").string();
  const JsonValue summary = run_pipeline(request);
  // Switching it on changes nothing else.
  EXPECT_EQ(file_text(dir / "imu" / "trajectory.tum"),
            file_text(dir / "frames" / "trajectory.tum"));

  // One pose per IMU sample after the first estimate, at the sample's time: the sample at the
  // initializing frame's time arrives before that frame's estimate.
  const auto frames = datasets::read_tum((dir / "imu" / "trajectory.tum").string()).states;
  const auto imu_rate = datasets::read_tum((dir / "imu" / "trajectory_imu.tum").string()).states;
  std::vector<std::int64_t> expected;
  for (const std::int64_t t : csv_times(dir / "data" / "mav0" / "imu0" / "data.csv")) {
    if (t > frames.front().t_ns && t <= frames.back().t_ns) expected.push_back(t);
  }
  ASSERT_EQ(imu_rate.size(), expected.size());
  EXPECT_EQ(number(summary, "imu_rate_poses_written"), static_cast<double>(expected.size()));
  for (std::size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(imu_rate[i].t_ns, expected[i]);

  const auto gt = datasets::read_euroc_state_csv(
      (dir / "data" / "mav0" / "state_groundtruth_estimate0" / "data.csv").string());
  const double ate_frames = evaluate(gt, frames, EvalOptions{}).ate_m.rmse;
  const double ate_imu = evaluate(gt, imu_rate, EvalOptions{}).ate_m.rmse;
  std::printf("figure8 8 s: ATE %.2f cm at frame rate, %.2f cm at IMU rate (%zu poses)\n",
              100 * ate_frames, 100 * ate_imu, imu_rate.size());
  EXPECT_LT(ate_imu, 1.2 * ate_frames);
  EXPECT_LT(ate_imu, 0.02);
  fs::remove_all(dir);
}

// The camera sees nothing for 1.6 s: the estimator resets, and initializes again once it sees.
// With failure.continue_after_reset the IMU carries the last pose to the new window's oldest
// frame, whose yaw and origin align the new world frame: measured ATE 2.81 cm over the whole
// run (0.55 s carried), against 2.17 m when each initialization starts a frame of its own.
TEST(RunPipeline, TheTrajectoryContinuesAcrossAReset) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_reset_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "figure8", 1, 16.0);
  request.evaluate = true;
  const std::int64_t t0 = datasets::EurocDataset::open(request.dataset_dir).images().front().t_ns;
  const vins::test::BlindResetRuns runs = vins::test::run_blind_reset(request, t0, dir);
  request.replace_observations = vins::test::blind_between(t0, 8.0, 9.6);  // the runs below
  const JsonValue& continued = runs.continued;
  const JsonValue& restarted = runs.restarted;

  ASSERT_EQ(continued.find("resets")->size(), 1u);
  const JsonValue& reset = continued.find("resets")->at(0);
  EXPECT_TRUE(reset.find("continued")->boolean());
  EXPECT_GT(number(reset, "bridged_s"), 0.0);
  EXPECT_LT(number(reset, "bridged_s"), 2.0);
  EXPECT_FALSE(restarted.find("resets")->at(0).find("continued")->boolean());
  const double ate_continued = number(*continued.find("evaluation"), "ate_rmse_m");
  const double ate_restarted = number(*restarted.find("evaluation"), "ate_rmse_m");
  std::printf(
      "camera blind for 1.6 s: ATE %.2f cm continued (%.2f s on the IMU), %.2f cm "
      "restarted\n",
      100 * ate_continued, number(reset, "bridged_s"), 100 * ate_restarted);
  EXPECT_LT(ate_continued, 0.04);
  EXPECT_GT(ate_restarted, 10.0 * ate_continued);
  // A carried velocity that disagrees with the new initialization's is not carried on: then the
  // poses after the reset are those of the restarted run.
  request.config.estimator.failure.continue_after_reset = true;
  request.config.estimator.failure.max_bridge_velocity_error = 1e-6;
  request.output_dir = (dir / "disagreeing").string();
  const JsonValue disagreeing = run_pipeline(request);
  EXPECT_FALSE(disagreeing.find("resets")->at(0).find("continued")->boolean());
  EXPECT_EQ(number(disagreeing.find("resets")->at(0), "bridged_s"), number(reset, "bridged_s"));
  EXPECT_EQ(file_text(dir / "disagreeing" / "trajectory.tum"),
            file_text(dir / "restarted" / "trajectory.tum"));
  // failure.max_bridge_s bounds the carry to the new window's oldest frame (0.55 s here), not
  // to the initialization, which comes more than a second after the last pose: 0.6 s still
  // continues, 0.5 s does not.
  request.config.estimator.failure.max_bridge_velocity_error = 1.0;
  request.config.estimator.failure.max_bridge_s = 0.6;
  request.output_dir = (dir / "bounded").string();
  const JsonValue bounded = run_pipeline(request);
  EXPECT_TRUE(bounded.find("resets")->at(0).find("continued")->boolean());
  EXPECT_EQ(file_text(dir / "bounded" / "trajectory.tum"),
            file_text(dir / "continued" / "trajectory.tum"));
  request.config.estimator.failure.max_bridge_s = 0.5;
  request.output_dir = (dir / "too_long").string();
  const JsonValue too_long = run_pipeline(request);
  EXPECT_FALSE(too_long.find("resets")->at(0).find("continued")->boolean());
  EXPECT_EQ(file_text(dir / "too_long" / "trajectory.tum"),
            file_text(dir / "restarted" / "trajectory.tum"));
  // The poses before the reset are the same either way.
  const auto a = datasets::read_tum((dir / "continued" / "trajectory.tum").string()).states;
  const auto b = datasets::read_tum((dir / "restarted" / "trajectory.tum").string()).states;
  const std::int64_t reset_ns = t0 + static_cast<std::int64_t>(number(reset, "t_s") * 1e9);
  std::size_t before = 0;
  for (; before < a.size() && a[before].t_ns < reset_ns; ++before) {
    ASSERT_EQ(a[before].p_w_b, b[before].p_w_b);
  }
  EXPECT_GT(before, 100u);
  fs::remove_all(dir);
}

// A unified-model (omni, MEI) camera: the simulator renders through the same model, the
// sensor.yaml carries it (camera_model omni, Kalibr's [xi, fu, fv, cu, cv]) and the run reads it.
TEST(RunPipeline, AnOmniCameraIsTrackedThroughItsModel) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_omni_" + std::to_string(getpid()));
  fs::remove_all(dir);
  datasets::SimOptions o;
  o.trajectory = "figure8";
  o.duration_s = 10.0;
  o.seed = 2;
  o.camera.projection = frontend::ProjectionModel::kOmni;
  o.camera.xi = 1.0;
  o.camera.intrinsics << 917.0, 915.0, 367.2, 248.4;  // EuRoC's field of view at xi = 1
  o.camera.distortion << -0.05, 0.01, 1e-4, -1e-4;
  datasets::Simulator(o).write((dir / "data").string());
  const datasets::EurocDataset data = datasets::EurocDataset::open((dir / "data").string());
  EXPECT_EQ(data.camera().calib.projection, frontend::ProjectionModel::kOmni);
  EXPECT_EQ(data.camera().calib.xi, 1.0);

  RunRequest request;
  request.config =
      config::load_config(std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml");
  request.dataset_dir = (dir / "data").string();
  request.show_progress = false;
  request.evaluate = true;
  request.output_dir = (dir / "run").string();
  const JsonValue summary = run_pipeline(request);
  const double ate = number(*summary.find("evaluation"), "ate_rmse_m");
  std::printf("omni camera (xi 1), figure8 10 s: ATE %.2f cm\n", 100 * ate);
  EXPECT_EQ(summary.find("resets")->size(), 0u);
  EXPECT_LT(ate, 0.03);

  // A wide one (rays up to 130 deg off the axis in the corners): no feature is published
  // where the lift to the normalized plane fails.
  fs::remove_all(dir / "data");
  o.camera.intrinsics << 300.0, 300.0, 367.2, 248.4;
  datasets::Simulator(o).write((dir / "data").string());
  request.output_dir = (dir / "wide").string();
  request.save_tracks = true;
  const JsonValue wide = run_pipeline(request);
  const std::string tracks = file_text(dir / "wide" / "tracks.csv");
  EXPECT_GT(tracks.size(), 100000u);
  EXPECT_EQ(tracks.find("nan"), std::string::npos);
  const double ate_wide = number(*wide.find("evaluation"), "ate_rmse_m");
  std::printf("wide omni camera (xi 1, fu 300), figure8 10 s: ATE %.2f cm\n", 100 * ate_wide);
  EXPECT_LT(ate_wide, 0.05);
  fs::remove_all(dir);
}

// The double sphere, the extended unified model (Kalibr's ds and eucm) and the fov model:
// rendered through the model, carried by the sensor.yaml (the model's two parameters leading the
// intrinsics, distortion_model none; fov's one coefficient) and read back by the run. All are
// TUM-VI-like 512x512 fisheyes (the double sphere and fov see beyond 90 deg in the corners).
TEST(RunPipeline, DoubleSphereEucmAndFovCamerasAreTrackedThroughTheirModels) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_ds_" + std::to_string(getpid()));
  fs::remove_all(dir);
  datasets::SimOptions o;
  o.trajectory = "figure8";
  o.duration_s = 10.0;
  o.seed = 2;
  o.camera.width = 512;
  o.camera.height = 512;
  o.camera.distortion.setZero();
  frontend::CameraCalibration ds = o.camera;
  ds.projection = frontend::ProjectionModel::kDoubleSphere;
  ds.xi = -0.18;
  ds.alpha = 0.59;
  ds.intrinsics << 158.3, 158.2, 254.3, 256.4;
  frontend::CameraCalibration eucm = o.camera;
  eucm.projection = frontend::ProjectionModel::kEucm;
  eucm.alpha = 0.6;
  eucm.beta = 1.05;
  eucm.intrinsics << 190.0, 190.0, 254.3, 256.4;
  frontend::CameraCalibration fov = o.camera;
  fov.distortion_model = frontend::DistortionModel::kFov;
  fov.distortion << 0.95, 0.0, 0.0, 0.0;
  fov.intrinsics << 190.0, 190.5, 254.3, 256.4;
  for (const frontend::CameraCalibration& camera : {ds, eucm, fov}) {
    const std::string name = camera.distortion_model == frontend::DistortionModel::kFov
                                 ? "fov"
                                 : frontend::to_string(camera.projection);
    o.camera = camera;
    fs::remove_all(dir / "data");
    datasets::Simulator(o).write((dir / "data").string());
    const datasets::EurocDataset data = datasets::EurocDataset::open((dir / "data").string());
    const frontend::CameraCalibration& read = data.camera().calib;
    EXPECT_EQ(read.projection, camera.projection);
    EXPECT_EQ(read.xi, camera.xi);
    EXPECT_EQ(read.alpha, camera.alpha);
    EXPECT_EQ(read.beta, camera.beta);
    EXPECT_EQ(read.intrinsics, camera.intrinsics);
    EXPECT_EQ(read.distortion_model, camera.distortion_model);
    EXPECT_EQ(read.distortion, camera.distortion);

    RunRequest request;
    request.config =
        config::load_config(std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml");
    request.dataset_dir = (dir / "data").string();
    request.show_progress = false;
    request.evaluate = true;
    request.save_tracks = true;
    request.output_dir = (dir / name).string();
    const JsonValue summary = run_pipeline(request);
    EXPECT_EQ(file_text(dir / name / "tracks.csv").find("nan"), std::string::npos) << name;
    const double ate = number(*summary.find("evaluation"), "ate_rmse_m");
    std::printf("%s camera (TUM-VI-like), figure8 10 s: ATE %.2f cm\n", name.c_str(), 100 * ate);
    EXPECT_EQ(summary.find("resets")->size(), 0u) << name;
    EXPECT_LT(ate, 0.03) << name;
  }
  fs::remove_all(dir);
}

TEST(RunPipeline, ARollingShutterIsModelledByItsReadoutTime) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_rs_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "figure8", 2, 10.0, 0.03);
  request.evaluate = true;
  request.output_dir = (dir / "global").string();
  const JsonValue global = run_pipeline(request);
  request.config.estimator.calibration.rolling_shutter_readout_s = 0.03;
  request.output_dir = (dir / "rolling").string();
  const JsonValue rolling = run_pipeline(request);
  const double ate_global = number(*global.find("evaluation"), "ate_rmse_m");
  const double ate_rolling = number(*rolling.find("evaluation"), "ate_rmse_m");
  std::printf("30 ms rolling shutter, figure8 10 s: ATE %.2f cm modelled, %.2f cm as global\n",
              100 * ate_rolling, 100 * ate_global);
  EXPECT_EQ(rolling.find("resets")->size(), 0u);
  // 1.34 cm; the same motion with a global shutter gives 1.45 cm, read as one here 4.01 cm.
  EXPECT_LT(ate_rolling, 0.02);
  EXPECT_GT(ate_global, 2.0 * ate_rolling);
  fs::remove_all(dir);
}

TEST(RunPipeline, InitTimeCountsFromTheFirstProcessedFrame) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_start_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "figure8", 3, 6.0);
  request.start_s = 1.0;
  request.output_dir = (dir / "run").string();
  const JsonValue summary = run_pipeline(request);
  const datasets::EurocDataset data = datasets::EurocDataset::open(request.dataset_dir);
  const std::vector<factors::NavState> poses =
      datasets::read_tum((dir / "run" / "trajectory.tum").string()).states;
  ASSERT_FALSE(poses.empty());
  const std::int64_t first_processed = data.images().at(20).t_ns;  // 1.0 s at 20 Hz
  EXPECT_NEAR(number(summary, "init_time_s"),
              static_cast<double>(poses.front().t_ns - first_processed) * 1e-9, 1e-9);
  EXPECT_LT(number(summary, "init_time_s"), 2.0);
  fs::remove_all(dir);
}

TEST(RunPipeline, AStopRequestEndsTheRunWithEveryOutputWritten) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_stop_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "figure8", 3, 6.0);
  request.output_dir = (dir / "run").string();
  request.evaluate = true;
  request.config.estimator.calibration.time_offset = estimator::TimeOffsetMode::kEstimate;
  request.write_calibration = (dir / "calibrated.yaml").string();
  int asked = 0;
  request.stop_requested = [&asked]() { return ++asked > 60; };
  const JsonValue summary = run_pipeline(request);
  EXPECT_EQ(asked, 61);
  // The values of a run cut short would pass for calibrated ones: not written.
  EXPECT_EQ(summary.find("calibration_not_written")->text(),
            "the run was interrupted before the end of its data");
  EXPECT_FALSE(fs::exists(dir / "calibrated.yaml"));
  EXPECT_TRUE(summary.find("interrupted")->boolean());
  EXPECT_EQ(number(summary, "frames"), 121.0);
  EXPECT_EQ(number(summary, "frames_processed"), 60.0);
  EXPECT_DOUBLE_EQ(number(summary, "processed_span_s"), 2.95);  // frames 0-59 at 20 Hz
  const std::vector<factors::NavState> poses =
      datasets::read_tum((dir / "run" / "trajectory.tum").string()).states;
  ASSERT_GE(poses.size(), 20u);
  EXPECT_EQ(number(summary, "poses_written"), static_cast<double>(poses.size()));
  const JsonValue* evaluation = summary.find("evaluation");
  ASSERT_NE(evaluation, nullptr);
  EXPECT_EQ(number(*evaluation, "matched"), static_cast<double>(poses.size()));
  EXPECT_NE(format_run_summary(summary).find("frames        60 of 121 processed (interrupted), "),
            std::string::npos)
      << format_run_summary(summary);
  fs::remove_all(dir);
}

// --pipelined: the next image's frontend on a second thread. The same input gives the same
// output; the accuracy is the default run's (the gyro prediction's one-frame-older bias changes
// the tracks' search seeds only); a bad image stops the run at the same frame, with every row
// before it written; a stop request still ends the run after the frame at hand.
TEST(RunPipeline, APipelinedRunIsDeterministicAndAsAccurate) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_pipelined_" + std::to_string(getpid()));
  RunRequest request = simulated_request(dir, "figure8", 2, 10.0);
  request.evaluate = true;
  request.config.loop.enable = true;  // the loop closer takes each image from the main thread
  request.output_dir = (dir / "default").string();
  const JsonValue in_turn = run_pipeline(request);
  request.pipelined = true;
  request.output_dir = (dir / "pipelined").string();
  const JsonValue pipelined = run_pipeline(request);
  request.output_dir = (dir / "again").string();
  run_pipeline(request);
  EXPECT_FALSE(in_turn.find("pipelined")->boolean());
  EXPECT_TRUE(pipelined.find("pipelined")->boolean());
  for (const char* file : {"trajectory.tum", "trajectory_loop.tum", "keyframes_loop.tum"}) {
    EXPECT_EQ(file_text(dir / "pipelined" / file), file_text(dir / "again" / file)) << file;
  }
  EXPECT_EQ(number(pipelined, "frames_processed"), number(in_turn, "frames_processed"));
  EXPECT_EQ(number(pipelined, "poses_written"), number(in_turn, "poses_written"));
  EXPECT_EQ(pipelined.find("resets")->size(), 0u);
  const double ate = number(*in_turn.find("evaluation"), "ate_rmse_m");
  const double ate_pipelined = number(*pipelined.find("evaluation"), "ate_rmse_m");
  std::printf("figure8 10 s: ATE %.4f cm in turn, %.4f cm pipelined\n", 100 * ate,
              100 * ate_pipelined);
  EXPECT_NEAR(ate_pipelined, ate, 0.05 * ate);
  ASSERT_NE(pipelined.find("timing_ms")->find("frontend_wait"), nullptr);
  EXPECT_EQ(number(*pipelined.find("timing_ms")->find("frontend_wait"), "count"),
            number(pipelined, "frames_processed") - 1);  // every frame but the first

  // Without the gyro prediction the frontend takes nothing from the estimator: the outputs are
  // the default run's, bit for bit.
  request.config.tracker.gyro_prediction = false;
  for (const bool pipelined_run : {false, true}) {
    request.pipelined = pipelined_run;
    request.output_dir = (dir / (pipelined_run ? "unseeded_pipelined" : "unseeded")).string();
    run_pipeline(request);
  }
  for (const char* file : {"trajectory.tum", "trajectory_loop.tum", "keyframes_loop.tum"}) {
    EXPECT_EQ(file_text(dir / "unseeded_pipelined" / file), file_text(dir / "unseeded" / file))
        << file;
  }
  request.config.tracker.gyro_prediction = true;

  // Image 150 (7.45 s) cannot be decoded: both runs stop there with the same rows written.
  std::ifstream list(dir / "data" / "mav0" / "cam0" / "data.csv");
  std::string line;
  for (int k = 0; k <= 150; ++k) std::getline(list, line);  // the header, then rows 0..149
  std::getline(list, line);
  const std::string name =
      line.substr(line.find(',') + 1, line.find_last_not_of("\r\n") - line.find(','));
  std::ofstream(dir / "data" / "mav0" / "cam0" / "data" / name) << "not a png";
  const auto rows = [](const fs::path& file) {
    const std::string text = file_text(file);
    return std::count(text.begin(), text.end(), '\n');
  };
  std::string errors[2];
  for (const bool pipelined_run : {false, true}) {
    request.pipelined = pipelined_run;
    request.output_dir = (dir / (pipelined_run ? "broken_pipelined" : "broken")).string();
    try {
      run_pipeline(request);
    } catch (const datasets::InputError& e) {
      errors[pipelined_run] = e.what();
    }
  }
  EXPECT_NE(errors[0].find(name), std::string::npos) << errors[0];
  EXPECT_EQ(errors[1], errors[0]);
  EXPECT_EQ(rows(dir / "broken_pipelined" / "trajectory.tum"),
            rows(dir / "broken" / "trajectory.tum"));
  EXPECT_GT(rows(dir / "broken" / "trajectory.tum"), 100);

  int asked = 0;
  request.stop_requested = [&asked]() { return ++asked > 60; };
  request.output_dir = (dir / "stopped").string();
  const JsonValue stopped = run_pipeline(request);
  EXPECT_TRUE(stopped.find("interrupted")->boolean());
  EXPECT_EQ(number(stopped, "frames_processed"), 60.0);
  fs::remove_all(dir);
}

/// The summary.json fields format_run_summary reads for a run with estimated calibration.
JsonValue calibrated_summary(bool initialized) {
  JsonValue s = JsonValue::object();
  s.set("frames", 601).set("frames_processed", 601).set("frames_published", 601);
  s.set("mean_features", 150.0).set("initialized", initialized).set("init_time_s", 1.35);
  s.set("init_method", "drt_tight").set("poses_written", 574).set("resets", JsonValue::array());
  s.set("wall_s", 5.0).set("processed_span_s", 30.0).set("realtime_factor", 6.0);
  JsonValue c = JsonValue::object();
  c.set("extrinsic_mode", "calibrate").set("time_offset_mode", "estimate");
  c.set("time_offset_s", -0.0102844).set("time_offset_s_initial", 0.0);
  JsonValue T = JsonValue::array();
  for (const double t : {-0.0203, -0.0594, 0.0195}) {
    JsonValue row = JsonValue::array();
    row.push(1.0).push(0.0).push(0.0).push(t);
    T.push(row);
  }
  JsonValue last = JsonValue::array();
  T.push(last.push(0.0).push(0.0).push(0.0).push(1.0));
  c.set("T_b_c", T).set("rotation_change_deg", 3.0037).set("translation_change_m", 0.02139);
  c.set("extrinsic_converged", false).set("extrinsic_converged_at_s", 20.65);
  JsonValue sigma = JsonValue::object();
  JsonValue st = JsonValue::array();
  st.push(0.011).push(0.0123).push(0.0104);
  JsonValue sr = JsonValue::array();
  sr.push(0.017).push(0.030).push(0.019);
  sigma.set("at_s", 29.85).set("translation_m", st).set("rotation_deg", sr);
  c.set("T_b_c_sigma", sigma);
  c.set("time_offset_released_at_s", 2.35).set("time_offset_sigma_s", 0.000356);
  c.set("time_offset_converged", false).set("time_offset_converged_at_s", JsonValue());
  JsonValue he = JsonValue::object();
  he.set("converged", true).set("converged_at_s", 6.75).set("pairs_used", 89);
  he.set("condition", 0.256);
  c.set("hand_eye", he);
  s.set("calibration", c);
  return s;
}

TEST(RunSummary, PrintsTheEstimatedCalibration) {
  const std::string text = format_run_summary(calibrated_summary(true));
  EXPECT_NE(text.find("\ntime offset   -10.284 ms (start 0.000 ms), sigma 0.356 ms, released at "
                      "2.35 s, not converged\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\nextrinsic     calibrate: moved 3.004 deg and 2.14 cm from the start, "
                      "not converged (free to the end)\n"
                      "              t_bc [-0.0203 -0.0594 0.0195] m, sigma 1.10 / 1.23 / 1.04 "
                      "cm, 0.017 / 0.030 / 0.019 deg\n"
                      "hand-eye      converged at 6.75 s (89 pairs, condition 0.256)\n"),
            std::string::npos)
      << text;
}

TEST(RunSummary, SaysWhenTheTimeOffsetEndedAtItsBound) {
  JsonValue s = calibrated_summary(true);
  JsonValue c = *s.find("calibration");
  c.set("time_offset_s", -0.05).set("time_offset_range_s", 0.05);
  c.set("time_offset_at_bound", true);
  s.set("calibration", c);
  const std::string text = format_run_summary(s);
  EXPECT_NE(text.find("\ntime offset   -50.000 ms (start 0.000 ms), sigma 0.356 ms, released at "
                      "2.35 s, AT ITS BOUND (start +- 50.000 ms: widen "
                      "calibration.time_offset_range_s), not converged\n"),
            std::string::npos)
      << text;
}

TEST(RunSummary, SaysWhatWasNeverEstimated) {
  JsonValue s = calibrated_summary(false);
  JsonValue c = *s.find("calibration");
  c.set("time_offset_s", 0.0).set("rotation_change_deg", 0.0).set("translation_change_m", 0.0);
  c.set("T_b_c_sigma", JsonValue()).set("time_offset_released_at_s", JsonValue());
  JsonValue he = *c.find("hand_eye");
  he.set("converged", false).set("converged_at_s", JsonValue()).set("pairs_used", 22);
  he.set("condition", 0.004);
  c.set("hand_eye", he);
  s.set("calibration", c);
  const std::string text = format_run_summary(s);
  EXPECT_NE(text.find("\ntime offset   0.000 ms (start 0.000 ms), never estimated (not "
                      "initialized)\nextrinsic     calibrate: moved 0.000 deg and 0.00 cm from "
                      "the start, never estimated (not initialized)\n              t_bc "
                      "[-0.0203 -0.0594 0.0195] m\nhand-eye      not converged (22 pairs, "
                      "condition 0.004)\n"),
            std::string::npos)
      << text;
}

TEST(RunSummary, NamesTheDatasetsOdditiesOnlyWhenThereAreAny) {
  JsonValue s = calibrated_summary(true);
  JsonValue report = JsonValue::object();
  report.set("imu_gaps", 0).set("longest_imu_gap_s", 0.005).set("camera_gaps", 0);
  report.set("longest_camera_gap_s", 0.05).set("images_outside_imu", 0);
  s.set("dataset_report", report);
  EXPECT_EQ(format_run_summary(s).find("\ndata "), std::string::npos) << format_run_summary(s);

  report.set("camera_gaps", 1).set("longest_camera_gap_s", 10.05);
  s.set("dataset_report", report);
  EXPECT_NE(format_run_summary(s).find("\nresets        0\ndata          1 camera gap (longest "
                                       "10.050 s)\ntime  "),
            std::string::npos)
      << format_run_summary(s);

  report.set("camera_gaps", 2).set("imu_gaps", 3).set("longest_imu_gap_s", 0.015);
  report.set("images_outside_imu", 1);
  s.set("dataset_report", report);
  EXPECT_NE(format_run_summary(s).find("\ndata          2 camera gaps (longest 10.050 s), 3 IMU "
                                       "gaps (longest 0.015 s), 1 image outside the IMU span "
                                       "(skipped)\n"),
            std::string::npos)
      << format_run_summary(s);
}

TEST(RunSummary, SaysWhetherTheTrajectoryContinuesAcrossResets) {
  JsonValue s = calibrated_summary(true);
  const auto reset = [](double bridged_s, bool continued) {
    JsonValue r = JsonValue::object();
    r.set("t_s", 8.45).set("reason", "too few features (0 < 10 for 0.45 s)");
    r.set("bridged_s", bridged_s).set("continued", continued);
    return r;
  };
  JsonValue resets = JsonValue::array();
  resets.push(reset(0.55, true));
  s.set("resets", resets);
  EXPECT_NE(format_run_summary(s).find("\nresets        1 (the trajectory continues across it: "
                                       "the IMU carried the pose for 0.55 s)\n"),
            std::string::npos)
      << format_run_summary(s);
  resets.push(reset(1.25, true));
  s.set("resets", resets);
  EXPECT_NE(format_run_summary(s).find("\nresets        2 (the trajectory continues across "
                                       "each: the IMU carried the pose for at most 1.25 s)\n"),
            std::string::npos)
      << format_run_summary(s);
  resets.push(reset(12.5, false));
  s.set("resets", resets);
  EXPECT_NE(format_run_summary(s).find("\nresets        3 (2 continued by the IMU; after the "
                                       "other the poses are in a new frame or none followed)\n"),
            std::string::npos)
      << format_run_summary(s);
}

TEST(RunSummary, NamesARollingShutterAndItsReadout) {
  JsonValue s = calibrated_summary(true);
  JsonValue c = JsonValue::object();
  c.set("extrinsic_mode", "fixed").set("time_offset_mode", "fixed");
  c.set("rolling_shutter_readout_s", 0.0);
  s.set("calibration", c);
  EXPECT_EQ(format_run_summary(s).find("shutter"), std::string::npos) << format_run_summary(s);
  c.set("rolling_shutter_readout_s", 0.03);
  s.set("calibration", c);
  EXPECT_NE(format_run_summary(s).find("\nshutter       rolling, readout 30.0 ms "
                                       "(calibration.rolling_shutter_readout_s)\n"),
            std::string::npos)
      << format_run_summary(s);
}

TEST(RunSummary, NoCalibrationLinesWhenBothAreFixed) {
  JsonValue s = calibrated_summary(true);
  JsonValue c = JsonValue::object();
  c.set("extrinsic_mode", "fixed").set("time_offset_mode", "fixed");
  s.set("calibration", c);
  const std::string text = format_run_summary(s);
  EXPECT_EQ(text.find("time offset"), std::string::npos) << text;
  EXPECT_EQ(text.find("extrinsic"), std::string::npos) << text;
}

}  // namespace
}  // namespace vins::app
