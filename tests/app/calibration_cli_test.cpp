// Online calibration through the `vins` command (issue 9): `vins run` with the extrinsic refined
// and the time offset estimated reports them in summary.json and calibration.csv, and
// `--write-calibration FILE` writes a config that `vins run --config FILE` accepts with exactly
// the calibrated values.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "app/cli_test_util.h"
#include "config/config.h"
#include "datasets/euroc_reader.h"
#include "factors/rotation.h"

namespace {

namespace fs = std::filesystem;
using vins::test::json_number;
using vins::test::read_file;
using vins::test::run_vins;

const std::string kSimConfig = std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml";

double angle_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return vins::factors::rotation_angle_deg(a.linear(), b.linear());
}

/// An empty folder under the temp dir, per process: other build trees may run the same test at
/// the same time.
fs::path fresh_dir(const std::string& prefix) {
  const fs::path dir = fs::temp_directory_path() / (prefix + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// `vins sim` fast_rotation, 4 s, seed 2, at td_ms, into dir/sim<td_ms>.
fs::path fast_rotation_4s(const fs::path& dir, int td_ms) {
  const fs::path data = dir / ("sim" + std::to_string(td_ms));
  const auto sim =
      run_vins("sim --trajectory fast_rotation --duration 4 --seed 2 --quiet --time-offset-ms " +
               std::to_string(td_ms) + " --output " + data.string());
  EXPECT_EQ(sim.code, 0) << sim.out;
  return data;
}

/// `vins run` with td estimated (and `extra` options) on data into out.
vins::test::CliResult run_estimating_td(const fs::path& data, const fs::path& out,
                                        const std::string& extra = "") {
  return run_vins("run --quiet --config " + kSimConfig + " --dataset " + data.string() +
                  " --output " + out.string() +
                  " --set output.write_plot=false --set calibration.time_offset=estimate" + extra);
}

/// Row `index` (0 = the first after the header) of calibration.csv, "" when there is none.
std::string calibration_csv_row(const fs::path& out, int index) {
  const std::string csv = read_file(out / "calibration.csv");
  std::size_t begin = csv.find('\n') + 1;
  for (int i = 0; i < index && begin < csv.size(); ++i) begin = csv.find('\n', begin) + 1;
  if (begin == 0 || begin >= csv.size()) return "";
  return csv.substr(begin, csv.find('\n', begin) - begin);
}

/// Row `index` of calibration.csv: its time and td.
std::pair<std::string, double> calibration_row(const fs::path& out, int index) {
  const std::string row = calibration_csv_row(out, index);
  if (row.empty()) return {"", std::nan("")};
  const std::size_t comma = row.find(',');
  return {row.substr(0, comma), std::stod(row.substr(comma + 1))};
}

/// The camera-in-body pose of calibration.csv row `index` (t_bc in columns 3-5, q_bc x y z w in
/// 6-9).
Eigen::Isometry3d calibration_row_extrinsic(const fs::path& out, int index) {
  std::istringstream row(calibration_csv_row(out, index));
  std::vector<double> v;
  for (std::string cell; v.size() < 9 && std::getline(row, cell, ',');)
    v.push_back(std::stod(cell));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (v.size() < 9) return T;
  T.translation() = Eigen::Vector3d(v[2], v[3], v[4]);
  T.linear() = Eigen::Quaterniond(v[8], v[5], v[6], v[7]).normalized().toRotationMatrix();
  return T;
}

TEST(CalibrationCli, ReportsAndWritesCalibrationThatRoundTrips) {
  const fs::path dir = fresh_dir("vins_calibration_cli_test_");
  const fs::path data = dir / "sim";
  ASSERT_EQ(run_vins("sim --trajectory figure8 --duration 8 --seed 2 --time-offset-ms 5 --quiet "
                     "--output " +
                     data.string())
                .code,
            0);
  const fs::path out = dir / "run";
  const fs::path written = dir / "calibrated.yaml";
  const auto r = run_vins("run --quiet --no-eval --config " + kSimConfig + " --dataset " +
                          data.string() + " --output " + out.string() +
                          " --set calibration.extrinsic=refine"
                          " --set calibration.time_offset=estimate --write-calibration " +
                          written.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string summary = read_file(out / "summary.json");
  EXPECT_NE(summary.find("\"extrinsic_mode\": \"refine\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"time_offset_converged_at_s\""), std::string::npos);
  EXPECT_NE(summary.find("\"extrinsic_converged_at_s\""), std::string::npos);
  EXPECT_NE(summary.find("\"T_b_c_sigma\""), std::string::npos);
  EXPECT_NE(summary.find("\"time_offset_sigma_s\""), std::string::npos);
  const std::string csv = read_file(out / "calibration.csv");
  ASSERT_FALSE(csv.empty());
  EXPECT_NE(csv.find("sigma_td_s, sigma_t_bc x y z [m], sigma_R_bc x y z [deg]"),
            std::string::npos);

  // The written file is a complete config holding the final values.
  const vins::config::Config calibrated = vins::config::load_config(written.string());
  EXPECT_EQ(calibrated.camera_source, vins::config::CameraSource::kConfig);
  EXPECT_EQ(calibrated.estimator.calibration.extrinsic, vins::estimator::ExtrinsicMode::kFixed);
  const double td = json_number(summary, "time_offset_s");
  EXPECT_NEAR(calibrated.estimator.calibration.time_offset_s, td, 1e-9);
  // td converges slowly on figure8 (app/BENCHMARKS.md): only its direction is checked here.
  EXPECT_GT(td, 0.0);
  EXPECT_LT(td, 0.0075);
  const Eigen::Isometry3d T_dataset =
      vins::datasets::EurocDataset::open(data.string()).camera().T_b_c;
  EXPECT_NEAR(angle_deg(calibrated.T_b_c, T_dataset), json_number(summary, "rotation_change_deg"),
              1e-6);
  EXPECT_NEAR((calibrated.T_b_c.translation() - T_dataset.translation()).norm(),
              json_number(summary, "translation_change_m"), 1e-9);

  // ... which `vins run --config` accepts: it starts from exactly those values.
  const fs::path again = dir / "again";
  const auto r2 = run_vins("run --quiet --no-eval --config " + written.string() + " --dataset " +
                           data.string() + " --output " + again.string() + " --end 3");
  ASSERT_EQ(r2.code, 0) << r2.out;
  const std::string summary2 = read_file(again / "summary.json");
  EXPECT_NEAR(json_number(summary2, "time_offset_s_initial"), td, 1e-9);
  EXPECT_NEAR(json_number(summary2, "rotation_change_deg"), 0.0, 1e-12);
  EXPECT_EQ(vins::config::to_yaml(vins::config::load_config((again / "config.yaml").string())),
            vins::config::to_yaml(calibrated));
  fs::remove_all(dir);
}

// Issue 9's time-offset target on the V1_01 trajectory flown in the simulator (20 s from 4 s
// into the file, where the drone takes off): td = +5 ms and -10 ms recovered within 0.5 ms
// with no reset and an ATE under 1 cm (3 mm without offset; the ATE ratio and the figure8
// results, where td is barely observable, are in app/BENCHMARKS.md).
TEST(CalibrationCli, RecoversTheTimeOffsetOnTheV101Trajectory) {
  const fs::path dir = fresh_dir("vins_time_offset_cli_test_");
  const std::string trajectory =
      std::string(VINS_SHARED_DATA_DIR) + "/groundtruth/V1_01_easy_body_tum_20hz.txt";
  auto simulate_and_run = [&](int td_ms) {
    const fs::path data = dir / ("sim" + std::to_string(td_ms));
    const auto sim = run_vins("sim --trajectory-file " + trajectory +
                              " --file-start 4 --duration 20 --seed 5 --quiet --time-offset-ms " +
                              std::to_string(td_ms) + " --output " + data.string());
    EXPECT_EQ(sim.code, 0) << sim.out;
    const fs::path out = dir / ("run" + std::to_string(td_ms));
    const auto r = run_vins("run --quiet --config " + kSimConfig + " --dataset " + data.string() +
                            " --output " + out.string() + " --set output.write_plot=false" +
                            " --set calibration.time_offset=estimate");
    EXPECT_EQ(r.code, 0) << r.out;
    return read_file(out / "summary.json");
  };
  for (const int td_ms : {5, -10}) {
    const std::string summary = simulate_and_run(td_ms);
    EXPECT_NE(summary.find("\"resets\": []"), std::string::npos) << summary;
    EXPECT_NEAR(json_number(summary, "time_offset_s"), td_ms * 1e-3, 0.5e-3) << "td " << td_ms;
    EXPECT_LT(json_number(summary, "ate_rmse_m"), 0.01) << "td " << td_ms;
    // The reported sigma is small here, and the estimate lies within a few sigmas of the truth.
    const double sigma = json_number(summary, "time_offset_sigma_s");
    EXPECT_GT(sigma, 0.0) << "td " << td_ms;
    EXPECT_LT(sigma, 0.2e-3) << "td " << td_ms;
    EXPECT_LT(std::abs(json_number(summary, "time_offset_s") - td_ms * 1e-3), 4.0 * sigma)
        << "td " << td_ms;
    EXPECT_NE(summary.find("\"time_offset_converged\": true"), std::string::npos) << summary;
    EXPECT_GT(json_number(summary, "time_offset_released_at_s"), 0.0) << "td " << td_ms;
  }
  fs::remove_all(dir);
}

// Where the first window already pins td (fast rotation: its sigma is below the release
// threshold at the initialization), the first window is solved until td stops moving, so that
// the first poses do not carry the start value's error. Measured (4 s, td -10 ms): the first pose
// at 1.350 s (IMU clock), td -9.95 ms one frame later, ATE 0.17 cm (thirteenth session, Cauchy
// loss; -9.93 ms and 0.28 cm with Huber, -9.83 ms with the former 0.5 ms re-cut threshold);
// with one solve per frame td was -6.96 ms one frame later and the ATE 3.07 cm.
TEST(CalibrationCli, AnObservableTimeOffsetIsSettledAtTheInitialization) {
  const fs::path dir = fresh_dir("vins_time_offset_settle_test_");
  const fs::path out = dir / "run";
  const auto r = run_estimating_td(fast_rotation_4s(dir, -10), out);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string summary = read_file(out / "summary.json");
  EXPECT_NE(summary.find("\"resets\": []"), std::string::npos) << summary;
  EXPECT_NEAR(json_number(summary, "time_offset_released_at_s"), 1.35, 1e-9) << summary;
  EXPECT_LT(json_number(summary, "ate_rmse_m"), 0.01) << summary;
  // calibration.csv: the initialization's row, then the next frame's.
  const auto [t, td] = calibration_row(out, 1);
  EXPECT_EQ(t, "1.4");
  EXPECT_NEAR(td, -0.010, 0.5e-3);
  fs::remove_all(dir);
}

// Far from the start value the initialization itself is wrong. At -40 ms the window pins td,
// but its solves from the start td move td slowly (-17 ms one frame later) and, initialized
// again there, stop in a local minimum (-13 ms); at -45 ms the window does not pin td at the
// start td (sigma 5.6 ms). The keyframes are also initialized at the minimum of the DRT gyro
// cost over the td range. Measured (4 s): -39.97 / -44.97 ms in the 1.35 s row, ATE 0.18 / 0.18
// cm; before, td 0 in that row and ATE 15.3 / 27.8 cm (30 s at -45 ms: a reset and 2.6 m).
TEST(CalibrationCli, ATimeOffsetFarFromItsStartIsFoundAtTheInitialization) {
  const fs::path dir = fresh_dir("vins_time_offset_far_test_");
  for (const int td_ms : {-40, -45}) {
    const fs::path out = dir / ("run" + std::to_string(td_ms));
    const auto r = run_estimating_td(fast_rotation_4s(dir, td_ms), out);
    ASSERT_EQ(r.code, 0) << r.out;
    const std::string summary = read_file(out / "summary.json");
    EXPECT_NE(summary.find("\"resets\": []"), std::string::npos) << summary;
    EXPECT_NEAR(json_number(summary, "time_offset_released_at_s"), 1.35, 1e-9) << summary;
    EXPECT_LT(json_number(summary, "ate_rmse_m"), 0.01) << summary;
    const auto [t, td] = calibration_row(out, 0);
    EXPECT_EQ(t, "1.35") << "td " << td_ms;
    EXPECT_NEAR(td, td_ms * 1e-3, 0.5e-3) << "td " << td_ms;
  }
  fs::remove_all(dir);
}

// Both unknown at once: refined from a 3 deg / 3 cm-off extrinsic with td estimated, 30 ms off.
// The first window does not pin the lever arm, so the extrinsic was held there, and its 3 deg
// pulled td (-4.95 ms in the first row); the initializations near -30 ms failed and the run
// started far off. Now the window is first solved with the extrinsic and td free until both stop,
// and the keyframes are initialized again there. Measured (4 s): -29.95 ms and R_bc 0.03 deg off
// in the 1.5 s row, ATE 0.49 cm; before, -4.95 ms and 3 deg there, ATE 38 cm.
TEST(CalibrationCli, ARotationOffItsStartIsSolvedWithTheTimeOffsetAtTheInitialization) {
  const fs::path dir = fresh_dir("vins_time_offset_rotation_test_");
  const fs::path data = fast_rotation_4s(dir, -30);
  const vins::datasets::EurocDataset dataset = vins::datasets::EurocDataset::open(data.string());
  vins::config::Config start = vins::config::load_config(kSimConfig);
  start.camera_source = vins::config::CameraSource::kConfig;
  start.camera = dataset.camera().calib;
  const Eigen::Vector3d axis = Eigen::Vector3d::Ones().normalized();
  start.T_b_c = dataset.camera().T_b_c;
  start.T_b_c.linear() =
      start.T_b_c.linear() * Eigen::AngleAxisd(3.0 * M_PI / 180.0, axis).toRotationMatrix();
  start.T_b_c.translation() += 0.03 * axis;
  const fs::path config = dir / "start.yaml";
  std::ofstream(config) << vins::config::to_yaml(start);
  const fs::path out = dir / "run";
  const auto r = run_vins("run --quiet --config " + config.string() + " --dataset " +
                          data.string() + " --output " + out.string() +
                          " --set output.write_plot=false --set calibration.extrinsic=refine"
                          " --set calibration.time_offset=estimate");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string summary = read_file(out / "summary.json");
  EXPECT_NE(summary.find("\"resets\": []"), std::string::npos) << summary;
  EXPECT_LT(json_number(summary, "ate_rmse_m"), 0.01) << summary;
  const auto [t, td] = calibration_row(out, 0);
  EXPECT_EQ(t, "1.5");
  EXPECT_NEAR(td, -0.030, 0.5e-3);
  EXPECT_LT(angle_deg(calibration_row_extrinsic(out, 0), dataset.camera().T_b_c), 0.3);
  fs::remove_all(dir);
}

// td is bounded to time_offset_s +- time_offset_range_s (50 ms). An offset beyond it stops at the
// bound, where the value says nothing about the truth: the summary says so, td is not
// "converged", and --write-calibration writes nothing (exit 4). With the range widened the same
// run finds it. Measured (fast_rotation 4 s at -70 ms): -50.000 ms at the bound; with 0.1 s
// -70.007 ms, ATE 0.30 cm.
TEST(CalibrationCli, ATimeOffsetStoppedByItsBoundIsNotWritten) {
  const fs::path dir = fresh_dir("vins_time_offset_bound_test_");
  const fs::path data = fast_rotation_4s(dir, -70);
  const fs::path file = dir / "calibrated.yaml";
  const auto bounded =
      run_estimating_td(data, dir / "bounded", " --write-calibration " + file.string());
  EXPECT_EQ(bounded.code, 4) << bounded.out;
  EXPECT_EQ(bounded.out, "vins run: error: --write-calibration " + file.string() +
                             ": not written, the time offset ended at its bound "
                             "(calibration.time_offset_s +- calibration.time_offset_range_s): "
                             "widen the range and run again\n");
  EXPECT_FALSE(fs::exists(file));
  const std::string summary = read_file(dir / "bounded" / "summary.json");
  EXPECT_NEAR(json_number(summary, "time_offset_s"), -0.050, 1e-6) << summary;
  EXPECT_NE(summary.find("\"time_offset_at_bound\": true"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"time_offset_converged\": false"), std::string::npos) << summary;

  const auto widened = run_estimating_td(
      data, dir / "widened",
      " --set calibration.time_offset_range_s=0.1 --write-calibration " + file.string());
  EXPECT_EQ(widened.code, 0) << widened.out;
  const std::string wide = read_file(dir / "widened" / "summary.json");
  EXPECT_NEAR(json_number(wide, "time_offset_s"), -0.070, 0.5e-3) << wide;
  EXPECT_NE(wide.find("\"time_offset_at_bound\": false"), std::string::npos) << wide;
  EXPECT_LT(json_number(wide, "ate_rmse_m"), 0.01) << wide;
  EXPECT_TRUE(fs::exists(file));
  fs::remove_all(dir);
}

// A run that dies on bad input keeps the calibration it estimated: calibration.csv is appended
// and flushed per frame, like the trajectory (it used to be written at the end, so nothing).
// The smoothed trajectory gets the window's poses before the error goes on.
TEST(CalibrationCli, ARunThatDiesKeepsItsCalibrationHistory) {
  const fs::path dir = fresh_dir("vins_calibration_dies_test_");
  const fs::path data = dir / "sim";
  ASSERT_EQ(
      run_vins("sim --trajectory figure8 --duration 6 --seed 3 --quiet --output " + data.string())
          .code,
      0);
  // Image 100 of 121 (4.95 s) cannot be decoded.
  const fs::path list = data / "mav0" / "cam0" / "data.csv";
  const std::string rows = read_file(list);
  std::size_t line_start = 0;
  for (int line = 1; line < 101; ++line) line_start = rows.find('\n', line_start) + 1;
  const std::string name = rows.substr(
      rows.find(',', line_start) + 1, rows.find('\n', line_start) - rows.find(',', line_start) - 1);
  std::ofstream(data / "mav0" / "cam0" / "data" / name) << "not a png";
  const fs::path out = dir / "run";
  const auto r =
      run_vins("run --quiet --no-eval --config " + kSimConfig + " --dataset " + data.string() +
               " --output " + out.string() +
               " --set calibration.time_offset=estimate --set output.write_smoothed=true");
  EXPECT_EQ(r.code, 14) << r.out;
  const std::string csv = read_file(out / "calibration.csv");
  const std::string tum = read_file(out / "trajectory.tum");
  const auto lines = [](const std::string& text) {
    return std::count(text.begin(), text.end(), '\n');
  };
  // One row per tracked frame in both, up to the frame before the broken image.
  EXPECT_GT(lines(csv), 40) << csv;
  EXPECT_EQ(lines(csv), lines(tum));
  EXPECT_EQ(lines(read_file(out / "trajectory_smoothed.tum")), lines(tum));
  const std::string last = csv.substr(csv.rfind('\n', csv.size() - 2) + 1);
  EXPECT_NEAR(std::stod(last.substr(0, last.find(','))), 4.90, 1e-9) << last;
  fs::remove_all(dir);
}

}  // namespace
