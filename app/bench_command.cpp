// `vins bench`: the end-to-end benchmark of issue 8. Generates a fixed suite of simulated
// sequences (fixed seeds, EuRoC-like noise and calibration), runs the whole pipeline on each
// in-process (run_pipeline), evaluates against the ground truth with SE3 and 4-DoF (posyaw)
// alignment and prints a table; the JSON goes to WORK/bench_results.json (and to stdout with
// --json). Timing uses the thread CPU clock (robust to other load) and the wall clock.
// A benchmark, not a test: it prints numbers and the target checks, and asserts nothing.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/bench_common.h"
#include "app/calibration_bench.h"
#include "app/command_runner.h"
#include "app/commands.h"
#include "app/evaluation.h"
#include "app/json.h"
#include "app/run_pipeline.h"
#include "app/version.h"
#include "config/config.h"
#include "datasets/input_error.h"
#include "datasets/simulator.h"
#include "datasets/trajectory_io.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

/// One sequence of the suite.
struct SequenceSpec {
  std::string name;              ///< row label and folder name
  datasets::SimOptions options;  ///< what to simulate
  /// calibration.rolling_shutter_readout_s of the run (the configuration's when not set).
  std::optional<double> readout_s;
  /// The run's tracker mask ignores the image rows from this one down (none when not set).
  std::optional<int> mask_from_row;
  bool loop = false;                ///< the run closes loops (loop.enable)
  std::optional<int> max_features;  ///< tracker.max_features of the run (the config's if not set)
};

/// A sequence of a suite (loop closure off, the configuration's features).
SequenceSpec sequence(const std::string& name, const datasets::SimOptions& options,
                      std::optional<double> readout_s, std::optional<int> mask_from_row) {
  SequenceSpec spec;
  spec.name = name;
  spec.options = options;
  spec.readout_s = readout_s;
  spec.mask_from_row = mask_from_row;
  return spec;
}

datasets::SimOptions builtin(const std::string& trajectory, double duration_s, std::uint64_t seed) {
  datasets::SimOptions o;
  o.trajectory = trajectory;
  o.duration_s = duration_s;
  o.seed = seed;
  return o;
}

/// A recorded trajectory of shared_data/groundtruth flown in the simulator (duration 0: all).
datasets::SimOptions recorded(const std::string& shared_data, const std::string& file,
                              double duration_s, std::uint64_t seed) {
  const fs::path path = fs::path(shared_data) / "groundtruth" / file;
  if (!fs::is_regular_file(path)) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path.string(), 0,
                               "real trajectory for the benchmark not found (give --shared-data "
                               "DIR, the folder holding groundtruth/)");
  }
  datasets::SimOptions o;
  o.trajectory_file = path.string();
  o.duration_s = duration_s;
  o.seed = seed;
  return o;
}

/// The rolling-shutter suite: each motion with a global shutter, then with a 30 ms readout run
/// as a global shutter and with the readout modelled.
std::vector<SequenceSpec> rolling_shutter_suite(const std::string& shared_data) {
  constexpr double kReadoutS = 0.03;
  const std::vector<std::pair<std::string, datasets::SimOptions>> motions{
      {"figure8", builtin("figure8", 20.0, 2)},
      {"fastrot", builtin("fast_rotation", 20.0, 2)},
      {"v101", recorded(shared_data, "V1_01_easy_body_tum_20hz.txt", 60.0, 5)},
      {"mh04", recorded(shared_data, "MH_04_difficult_body_tum_200hz.txt", 40.0, 3)}};
  std::vector<SequenceSpec> specs;
  for (const auto& [name, options] : motions) {
    datasets::SimOptions rolling = options;
    rolling.rolling_shutter_readout_s = kReadoutS;
    specs.push_back(sequence(name + "_gs", options, 0.0, std::nullopt));
    specs.push_back(sequence(name + "_rs0", rolling, 0.0, std::nullopt));
    specs.push_back(sequence(name + "_rs", rolling, kReadoutS, std::nullopt));
  }
  return specs;
}

/// The occluder suite: each motion in the clear, with a part of the vehicle in the bottom 80
/// rows (`vins sim --occluder-rows 80`), with that occluder masked with a 10 px margin, and the
/// same two with the part swinging sideways (`--occluder-swing 40`, 0.5 Hz).
std::vector<SequenceSpec> occluder_suite(const std::string& shared_data) {
  constexpr int kOccluderRows = 80;
  constexpr int kMarginPx = 10;
  constexpr double kSwingPx = 40.0;
  const std::vector<std::pair<std::string, datasets::SimOptions>> motions{
      {"figure8", builtin("figure8", 30.0, 1)},
      {"fastrot", builtin("fast_rotation", 30.0, 2)},
      {"random_long", builtin("random_long", 60.0, 4)},
      {"v101", recorded(shared_data, "V1_01_easy_body_tum_20hz.txt", 60.0, 5)},
      {"mh04", recorded(shared_data, "MH_04_difficult_body_tum_200hz.txt", 40.0, 3)}};
  std::vector<SequenceSpec> specs;
  for (const auto& [name, options] : motions) {
    datasets::SimOptions occluded = options;
    occluded.occluder_rows = kOccluderRows;
    datasets::SimOptions swinging = occluded;
    swinging.occluder_swing_px = kSwingPx;
    const int mask_from = options.camera.height - kOccluderRows - kMarginPx;
    specs.push_back(sequence(name + "_clear", options, std::nullopt, std::nullopt));
    specs.push_back(sequence(name + "_occ", occluded, std::nullopt, std::nullopt));
    specs.push_back(sequence(name + "_mask", occluded, std::nullopt, mask_from));
    specs.push_back(sequence(name + "_swing", swinging, std::nullopt, std::nullopt));
    specs.push_back(sequence(name + "_swing_mask", swinging, std::nullopt, mask_from));
  }
  return specs;
}

/// The loop suite: motions that revisit their places, each with loop closure on, as the
/// configuration tracks (150 features) and with 50 features (an odometry that drifts more).
/// figure8_dark has the lights out from 12 to 24 s, longer than the IMU bridges a reset
/// (failure.max_bridge_s, 10 s): the poses after it start a frame of their own, which loops
/// found by appearance join to the first.
std::vector<SequenceSpec> loop_suite(const std::string& shared_data) {
  datasets::SimOptions dark = builtin("figure8", 45.0, 1);
  dark.dark_from_s = 12.0;
  dark.dark_duration_s = 12.0;
  const std::vector<std::pair<std::string, datasets::SimOptions>> motions{
      {"figure8", builtin("figure8", 30.0, 1)},
      {"figure8_dark", dark},
      {"random_long", builtin("random_long", 180.0, 4)},
      {"v101", recorded(shared_data, "V1_01_easy_body_tum_20hz.txt", 0.0, 5)}};
  std::vector<SequenceSpec> specs;
  for (const auto& [name, options] : motions) {
    SequenceSpec spec = sequence(name, options, std::nullopt, std::nullopt);
    spec.loop = true;
    specs.push_back(spec);
    spec.name = name + "_f50";
    spec.max_features = 50;
    specs.push_back(spec);
  }
  return specs;
}

/// The sequences of a suite. The real trajectories need `shared_data`.
std::vector<SequenceSpec> make_suite(const std::string& suite, const std::string& shared_data) {
  std::vector<SequenceSpec> specs;
  if (suite == "quick") {
    specs.push_back(
        sequence("figure8_10s", builtin("figure8", 10.0, 1), std::nullopt, std::nullopt));
    return specs;
  }
  if (suite == "rolling_shutter") return rolling_shutter_suite(shared_data);
  if (suite == "occluder") return occluder_suite(shared_data);
  if (suite == "loop") return loop_suite(shared_data);
  specs.push_back(sequence("figure8", builtin("figure8", 30.0, 1), std::nullopt, std::nullopt));
  specs.push_back(
      sequence("fast_rotation", builtin("fast_rotation", 30.0, 2), std::nullopt, std::nullopt));
  datasets::SimOptions still = builtin("static_start", 30.0, 3);
  still.static_duration_s = 5.0;
  specs.push_back(sequence("static_start", still, std::nullopt, std::nullopt));
  specs.push_back(
      sequence("random_long", builtin("random_long", 180.0, 4), std::nullopt, std::nullopt));
  specs.push_back(sequence("v101_traj",
                           recorded(shared_data, "V1_01_easy_body_tum_20hz.txt", 0.0, 5),
                           std::nullopt, std::nullopt));
  return specs;
}

/// Targets of issues 3 and 8 that apply to a sequence result.
std::vector<Check> checks_for(const std::string& name, const JsonValue& row) {
  const JsonValue& sim = *row.find("sim");
  const JsonValue& run = *row.find("run");
  const JsonValue& se3 = *row.find("eval_se3");
  const JsonValue& posyaw = *row.find("eval_posyaw");
  std::vector<Check> checks;
  checks.push_back(
      {"issue 3: rendering >= 30 frames per CPU second", num(sim, "fps_cpu"), ">=", 30});
  const JsonValue* pipelined = run.find("pipelined");
  checks.push_back({pipelined && pipelined->boolean()
                        ? "issue 8: real-time factor (CPU of both threads, pipelined) >= 3"
                        : "issue 8: real-time factor (thread CPU) >= 3",
                    num(run, "rtf_cpu"), ">=", 3});
  checks.push_back({"issue 8: every camera frame processed (unprocessed frames)",
                    num(run, "frames") - num(run, "frames_processed"), "==", 0});
  if (name == "figure8") {
    checks.push_back({"issue 8: ATE RMSE SE3 < 0.05 m", num(se3, "ate_rmse_m"), "<", 0.05});
    checks.push_back({"issue 8: init within 1.5 s of motion start [s]",
                      num(run, "init_after_motion_s"), "<=", 1.5});
  }
  if (name == "random_long" || name == "v101_traj") {
    checks.push_back({"issue 8: no reset (resets)", num(run, "resets"), "==", 0});
    checks.push_back({"issue 8: ATE RMSE posyaw < 1 % of distance [%]",
                      num(posyaw, "ate_pct_of_distance"), "<", 1.0});
    checks.push_back(
        {"issue 8: ATE RMSE SE3 < 1 % of distance [%]", num(se3, "ate_pct_of_distance"), "<", 1.0});
  }
  if (name == "static_start") {
    checks.push_back({"issue 8: no init while still (init after motion start [s])",
                      num(run, "init_after_motion_s"), ">=", 0.0});
    checks.push_back({"issue 8: init within 1.5 s after motion starts [s]",
                      num(run, "init_after_motion_s"), "<=", 1.5});
  }
  return checks;
}

/// The result of one sequence: its JSON row and its target checks.
struct BenchRow {
  JsonValue json;             ///< everything measured
  std::vector<Check> checks;  ///< targets that apply to it
};

/// Simulates, runs and evaluates one sequence.
BenchRow bench_one(const SequenceSpec& spec, const config::Config& cfg, const fs::path& work,
                   bool keep, bool tty, bool pipelined) {
  const fs::path data_dir = work / spec.name / "data";
  const fs::path run_dir = work / spec.name / "run";
  std::error_code ec;
  fs::remove_all(work / spec.name, ec);
  if (tty) std::fprintf(stderr, "vins bench: %s: simulating\n", spec.name.c_str());

  JsonValue row = JsonValue::object();
  row.set("name", spec.name);
  row.set("trajectory", spec.options.trajectory_file.empty()
                            ? spec.options.trajectory
                            : fs::path(spec.options.trajectory_file).filename().string());
  row.set("seed", static_cast<unsigned long long>(spec.options.seed));
  config::Config run_cfg = cfg;
  if (spec.readout_s) run_cfg.estimator.calibration.rolling_shutter_readout_s = *spec.readout_s;
  if (spec.loop) run_cfg.loop.enable = true;
  if (spec.max_features) run_cfg.tracker.max_features = *spec.max_features;
  row.set("max_features", run_cfg.tracker.max_features);
  row.set("sim_rolling_shutter_readout_s", spec.options.rolling_shutter_readout_s);
  row.set("run_rolling_shutter_readout_s", run_cfg.estimator.calibration.rolling_shutter_readout_s);
  row.set("occluder_rows", spec.options.occluder_rows);
  row.set("occluder_swing_px", spec.options.occluder_swing_px);
  row.set("dark_from_s", spec.options.dark_from_s);
  row.set("dark_duration_s", spec.options.dark_duration_s);
  if (spec.mask_from_row) {
    // Black from the row down: VINS-Mono's polarity.
    const fs::path mask_file = fs::absolute(work / spec.name / "mask.png");
    fs::create_directories(mask_file.parent_path(), ec);
    cv::Mat mask(spec.options.camera.height, spec.options.camera.width, CV_8UC1, cv::Scalar(255));
    mask.rowRange(*spec.mask_from_row, mask.rows).setTo(0);
    if (ec || !cv::imwrite(mask_file.string(), mask)) {
      throw datasets::InputError(datasets::InputErrorKind::kMissingPath, mask_file.string(), 0,
                                 "cannot write file");
    }
    run_cfg.tracker_mask =
        config::TrackerMask{mask_file.string(), config::MaskIgnores::kBlack, "vins bench", 0};
    row.set("mask_from_row", *spec.mask_from_row);
  }

  const Stopwatch sim_clock;
  const datasets::Simulator sim(spec.options);
  const double build_cpu = sim_clock.thread_cpu();
  const Stopwatch write_clock;
  sim.write(data_dir.string());
  const double write_cpu = write_clock.thread_cpu();
  const double write_wall = write_clock.wall();
  const double frames = static_cast<double>(sim.frames().size());
  const double motion_s =
      spec.options.trajectory_file.empty() && spec.options.trajectory == "static_start"
          ? spec.options.static_duration_s
          : motion_start_s(sim);
  row.set("duration_s", sim.seconds_since_start(sim.end_ns()));
  row.set("motion_start_s", motion_s);
  JsonValue sim_json = JsonValue::object();
  sim_json.set("frames", sim.frames().size());
  sim_json.set("setup_cpu_s", build_cpu);
  sim_json.set("write_cpu_s", write_cpu);
  sim_json.set("write_wall_s", write_wall);
  sim_json.set("fps_cpu", write_cpu > 0.0 ? frames / write_cpu : kNan);
  sim_json.set("fps_wall", write_wall > 0.0 ? frames / write_wall : kNan);
  row.set("sim", sim_json);

  if (tty) std::fprintf(stderr, "vins bench: %s: running\n", spec.name.c_str());
  RunRequest request;
  request.config = run_cfg;
  request.config.output.write_plot = false;
  request.config.output.write_smoothed = true;
  request.dataset_dir = data_dir.string();
  request.output_dir = run_dir.string();
  request.show_progress = tty;
  request.evaluate = false;
  request.pipelined = pipelined;
  const Stopwatch run_clock;
  const JsonValue summary = run_pipeline(request);
  const double run_thread_cpu = run_clock.thread_cpu();
  const double run_process_cpu = run_clock.process_cpu();
  // Pipelined, the frontend runs on a second thread: the CPU time of both counts.
  const double run_cpu = pipelined ? run_process_cpu : run_thread_cpu;
  const double run_wall = run_clock.wall();

  const double processed = num(summary, "frames_processed");
  const double span = num(summary, "processed_span_s");
  const double init_s = num(summary, "init_time_s");
  const JsonValue* resets = summary.find("resets");
  JsonValue run = JsonValue::object();
  run.set("frames", num(summary, "frames"));
  run.set("frames_processed", processed);
  run.set("poses_written", num(summary, "poses_written"));
  run.set("keyframes", num(summary, "keyframes"));
  const JsonValue* initialized = summary.find("initialized");
  run.set("initialized", initialized && initialized->boolean());
  run.set("init_time_s", init_s);
  run.set("init_after_motion_s", init_s - motion_s);
  if (const JsonValue* method = summary.find("init_method")) run.set("init_method", *method);
  run.set("init_attempts", num(summary, "init_attempts"));
  run.set("resets", resets ? static_cast<unsigned long long>(resets->size()) : 0ULL);
  if (resets) run.set("reset_events", *resets);
  run.set("pipelined", pipelined);
  run.set("thread_cpu_s", run_thread_cpu);
  run.set("process_cpu_s", run_process_cpu);
  run.set("wall_s", run_wall);
  run.set("data_span_s", span);
  run.set("ms_per_frame_cpu", processed > 0 ? 1e3 * run_cpu / processed : kNan);
  run.set("ms_per_frame_wall", processed > 0 ? 1e3 * run_wall / processed : kNan);
  run.set("rtf_cpu", run_cpu > 0.0 ? span / run_cpu : kNan);
  run.set("rtf_wall", run_wall > 0.0 ? span / run_wall : kNan);
  if (const JsonValue* timing = summary.find("timing_ms")) run.set("timing_ms", *timing);
  row.set("run", run);

  std::vector<factors::NavState> estimate;
  const fs::path csv = run_dir / "trajectory.csv";
  if (fs::is_regular_file(csv)) estimate = datasets::read_euroc_state_csv(csv.string());
  const std::vector<factors::NavState> gt = datasets::read_euroc_state_csv(
      (data_dir / "mav0" / "state_groundtruth_estimate0" / "data.csv").string());
  row.set("eval_se3", eval_json(gt, estimate, Alignment::kSe3));
  row.set("eval_posyaw", eval_json(gt, estimate, Alignment::kPosYaw));
  // The fixed-lag smoothed poses, recorded beside (the targets are on trajectory.tum).
  std::vector<factors::NavState> smoothed;
  const fs::path tum = run_dir / "trajectory_smoothed.tum";
  if (fs::is_regular_file(tum)) smoothed = datasets::read_tum(tum.string()).states;
  row.set("eval_smoothed_posyaw", eval_json(gt, smoothed, Alignment::kPosYaw));
  if (run_cfg.loop.enable) {
    // trajectory_loop.tum, keyframes_loop.tum, and the same keyframes as the odometry finalized
    // them (the smoothed rows at their stamps): what the graph changed.
    JsonValue loop = JsonValue::object();
    const JsonValue* loop_summary = summary.find("loop");
    loop.set("keyframes", loop_summary ? num(*loop_summary, "keyframes") : kNan);
    loop.set("loops_accepted", loop_summary ? num(*loop_summary, "loops_accepted") : kNan);
    loop.set("loops_joining_segments",
             loop_summary ? num(*loop_summary, "loops_joining_segments") : kNan);
    const auto read = [&](const char* file) {
      const fs::path path = run_dir / file;
      return fs::is_regular_file(path) ? datasets::read_tum(path.string()).states
                                       : std::vector<factors::NavState>{};
    };
    const std::vector<factors::NavState> keyframes = read("keyframes_loop.tum");
    std::map<std::int64_t, factors::NavState> by_stamp;
    for (const factors::NavState& p : smoothed) by_stamp[p.t_ns] = p;
    std::vector<factors::NavState> odometry_keyframes;
    for (const factors::NavState& k : keyframes) {
      if (const auto it = by_stamp.find(k.t_ns); it != by_stamp.end())
        odometry_keyframes.push_back(it->second);
    }
    loop.set("eval_trajectory_loop_posyaw",
             eval_json(gt, read("trajectory_loop.tum"), Alignment::kPosYaw));
    loop.set("eval_keyframes_loop_posyaw", eval_json(gt, keyframes, Alignment::kPosYaw));
    loop.set("eval_keyframes_odometry_posyaw",
             eval_json(gt, odometry_keyframes, Alignment::kPosYaw));
    row.set("loop", loop);
  }
  std::vector<Check> checks = checks_for(spec.name, row);
  row.set("targets", checks_json(checks));
  if (!keep) fs::remove_all(data_dir, ec);
  return {row, checks};
}

std::string format_table(const std::vector<BenchRow>& rows) {
  std::ostringstream out;
  char buf[512];
  const char* layout = "%-14s %6s %6s %7s %6s %6s %6s %8s %8s %8s %7s %7s %7s %7s %7s %6s %6s\n";
  std::snprintf(buf, sizeof(buf), layout, "sequence", "span", "frames", "sim fps", "init", "+mot",
                "resets", "ATE se3", "ATE 4d", "smoothed", "ATE%d", "drift%", "path", "ms cpu",
                "ms wall", "RTFcpu", "RTFwal");
  out << buf;
  std::snprintf(buf, sizeof(buf), layout, "", "[s]", "", "[cpu]", "[s]", "[s]", "", "[m]", "[m]",
                "[m, 4d]", "[4d]", "[4d]", "[m]", "/frame", "/frame", "", "");
  out << buf;
  for (const BenchRow& r : rows) {
    const JsonValue& sim = *r.json.find("sim");
    const JsonValue& run = *r.json.find("run");
    const JsonValue& se3 = *r.json.find("eval_se3");
    const JsonValue& py = *r.json.find("eval_posyaw");
    const JsonValue& sm = *r.json.find("eval_smoothed_posyaw");
    std::snprintf(
        buf, sizeof(buf), layout, r.json.find("name")->text().c_str(),
        fmt(num(run, "data_span_s"), 1).c_str(), fmt(num(run, "frames_processed"), 0).c_str(),
        fmt(num(sim, "fps_cpu"), 1).c_str(), fmt(num(run, "init_time_s"), 2).c_str(),
        fmt(num(run, "init_after_motion_s"), 2).c_str(), fmt(num(run, "resets"), 0).c_str(),
        fmt(num(se3, "ate_rmse_m"), 4).c_str(), fmt(num(py, "ate_rmse_m"), 4).c_str(),
        fmt(num(sm, "ate_rmse_m"), 4).c_str(), fmt(num(py, "ate_pct_of_distance"), 3).c_str(),
        fmt(num(py, "drift_pct"), 2).c_str(), fmt(num(py, "path_length_m"), 1).c_str(),
        fmt(num(run, "ms_per_frame_cpu"), 2).c_str(), fmt(num(run, "ms_per_frame_wall"), 2).c_str(),
        fmt(num(run, "rtf_cpu"), 2).c_str(), fmt(num(run, "rtf_wall"), 2).c_str());
    out << buf;
  }
  out << "\n(init: s after the first frame to the first pose; +mot: relative to the start of "
         "motion;\n smoothed: trajectory_smoothed.tum, each pose when the window is done with it;"
         "\n ATE%d / drift%: posyaw alignment, % of the distance travelled; ms and RTF: "
         "whole run_pipeline\n on one thread (pipelined: CPU of both threads), PNG decode "
         "included; sim fps: render + PNG write "
         "per CPU second)\n\ntargets:\n";
  for (const BenchRow& r : rows) {
    for (const Check& c : r.checks) {
      std::snprintf(buf, sizeof(buf), "  [%s] %-14s %s: %s (target %s %s)\n",
                    passes(c) ? "  met  " : "NOT met", r.json.find("name")->text().c_str(),
                    c.name.c_str(), fmt(c.value, 3).c_str(), c.op.c_str(),
                    fmt(c.threshold, 2).c_str());
      out << buf;
    }
  }
  return out.str();
}

/// The loop suite's table: the odometry's trajectories and the graph's, each ATE posyaw.
std::string format_loop_table(const std::vector<BenchRow>& rows) {
  std::ostringstream out;
  char buf[512];
  const char* layout = "%-16s %6s %5s %6s %6s %6s %8s %8s %9s %8s %8s %7s %7s\n";
  std::snprintf(buf, sizeof(buf), layout, "sequence", "span", "feat", "kfs", "loops", "joins",
                "traj", "smoothed", "traj_loop", "kf odom", "kf loop", "ms cpu", "resets");
  out << buf;
  std::snprintf(buf, sizeof(buf), layout, "", "[s]", "", "", "", "", "[m]", "[m]", "[m]", "[m]",
                "[m]", "/frame", "");
  out << buf;
  for (const BenchRow& r : rows) {
    const JsonValue& run = *r.json.find("run");
    const JsonValue* loop = r.json.find("loop");
    const auto ate = [&](const char* key) {
      const JsonValue* e = loop ? loop->find(key) : nullptr;
      return fmt(e ? num(*e, "ate_rmse_m") : kNan, 4);
    };
    std::snprintf(
        buf, sizeof(buf), layout, r.json.find("name")->text().c_str(),
        fmt(num(run, "data_span_s"), 1).c_str(), fmt(num(r.json, "max_features"), 0).c_str(),
        fmt(loop ? num(*loop, "keyframes") : kNan, 0).c_str(),
        fmt(loop ? num(*loop, "loops_accepted") : kNan, 0).c_str(),
        fmt(loop ? num(*loop, "loops_joining_segments") : kNan, 0).c_str(),
        fmt(num(*r.json.find("eval_posyaw"), "ate_rmse_m"), 4).c_str(),
        fmt(num(*r.json.find("eval_smoothed_posyaw"), "ate_rmse_m"), 4).c_str(),
        ate("eval_trajectory_loop_posyaw").c_str(), ate("eval_keyframes_odometry_posyaw").c_str(),
        ate("eval_keyframes_loop_posyaw").c_str(), fmt(num(run, "ms_per_frame_cpu"), 2).c_str(),
        fmt(num(run, "resets"), 0).c_str());
    out << buf;
  }
  out << "\n(ATE posyaw of: traj trajectory.tum; smoothed trajectory_smoothed.tum; traj_loop "
         "trajectory_loop.tum,\n each pose corrected as written; kf odom the keyframes as the "
         "odometry finalized them (the smoothed\n rows at their stamps); kf loop "
         "keyframes_loop.tum, the keyframes after the last graph solve;\n joins: the loops "
         "that joined two segments (a reset the IMU did not bridge had split them);\n feat: "
         "tracker.max_features; ms: whole run_pipeline on one thread (pipelined: CPU of both "
         "threads),\n loop closure included)\n";
  return out.str();
}

/// The work folder of --work (default vins_bench), created if missing.
fs::path work_folder(const ArgParser& parser) {
  const fs::path work = parser.get("work", "vins_bench");
  std::error_code ec;
  fs::create_directories(work, ec);
  if (!fs::is_directory(work)) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, work.string(), 0,
                               "cannot create the work folder");
  }
  return work;
}

/// The current UTC time as 2026-12-23T12:00:00Z.
std::string utc_now() {
  char date[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof(date), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return date;
}

/// The fields every suite's JSON starts with.
JsonValue result_header(const std::string& suite, const std::string& date,
                        const std::string& config_path) {
  JsonValue result = JsonValue::object();
  result.set("date_utc", date);
  result.set("vins_version", version());
  result.set("source_commit", source_commit());
  result.set("suite", suite);
  result.set("config", config_path);
  result.set("hardware_threads", static_cast<int>(std::thread::hardware_concurrency()));
  result.set("opencv_threads", 1);
  return result;
}

/// The calibration suite's options from the command line (checked before the config loads).
CalibrationBenchOptions calibration_options(const ArgParser& parser) {
  if (parser.has("only")) {
    throw UsageError("option '--only' applies to the full and quick suites only");
  }
  CalibrationBenchOptions options;
  const std::vector<std::string> seeds = parser.get_all("seed");
  if (!seeds.empty()) options.seeds.clear();
  for (const std::string& text : seeds) {
    std::size_t used = 0;
    unsigned long long value = 0;
    try {
      value = std::stoull(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != text.size() || text[0] == '-') {
      throw UsageError("option '--seed' expects a non-negative integer, got '" + text + "'");
    }
    options.seeds.push_back(value);
  }
  if (parser.has("trajectory") && parser.has("trajectory-file")) {
    throw UsageError("give either --trajectory or --trajectory-file, not both");
  }
  options.trajectory = parser.get("trajectory", options.trajectory);
  const std::vector<std::string> names = datasets::builtin_trajectory_names();
  if (std::find(names.begin(), names.end(), options.trajectory) == names.end()) {
    std::string list;
    for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
    throw UsageError("option '--trajectory' must be one of " + list + ", got '" +
                     options.trajectory + "'");
  }
  options.trajectory_file = parser.get("trajectory-file");
  if (!options.trajectory_file.empty() && !fs::is_regular_file(options.trajectory_file)) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, options.trajectory_file, 0,
                               "trajectory file not found");
  }
  const std::string tracks = parser.get("tracks", "klt");
  if (tracks != "klt" && tracks != "exact") {
    throw UsageError("option '--tracks' must be 'klt' or 'exact', got '" + tracks + "'");
  }
  options.exact_tracks = tracks == "exact";
  if (parser.has("track-noise")) {
    if (!options.exact_tracks) throw UsageError("option '--track-noise' needs '--tracks exact'");
    options.track_noise_px = parser.get_double("track-noise", 0.0);
    if (!(options.track_noise_px >= 0.0 && options.track_noise_px <= 5.0)) {
      throw UsageError("option '--track-noise' must be in [0, 5] px, got '" +
                       parser.get("track-noise") + "'");
    }
  }
  options.duration_s = parser.get_double("duration", options.duration_s);
  if (!(options.duration_s >= 5.0 && options.duration_s <= 600.0)) {
    throw UsageError("option '--duration' must be in [5, 600] s, got '" + parser.get("duration") +
                     "'");
  }
  options.keep = parser.has("keep");
  options.show_progress = ::isatty(STDERR_FILENO) != 0;
  return options;
}

/// `--suite calibration` (app/calibration_bench.h).
int calibration_suite(const ArgParser& parser, CalibrationBenchOptions options,
                      const config::Config& cfg, const std::string& config_path) {
  options.work = work_folder(parser);
  cv::setNumThreads(1);
  const std::string date = utc_now();
  const CalibrationBenchResult r = run_calibration_bench(cfg, options);
  JsonValue result = result_header("calibration", date, config_path);
  for (const char* key : {"trajectory", "duration_s", "tracks", "track_noise_px", "seeds", "cases",
                          "targets", "all_targets_met"}) {
    result.set(key, *r.json.find(key));
  }
  {
    std::ofstream out(options.work / "bench_results.json");
    out << result.dump(2) << '\n';
  }
  if (parser.has("json")) {
    std::cout << result.dump(2) << '\n';
  } else {
    std::cout << "vins bench (calibration suite, " << date << ", config " << config_path << ")\n\n"
              << r.table << "\nJSON: " << (options.work / "bench_results.json").string() << '\n';
  }
  return 0;
}

}  // namespace

int bench_command(const std::vector<std::string>& args) {
  ArgParser parser(
      "bench",
      "End-to-end benchmark: simulates a fixed suite of sequences (fixed seeds, EuRoC-like\n"
      "noise and calibration), runs the whole pipeline on each in this process (one thread),\n"
      "evaluates against the ground truth (SE3 and 4-DoF posyaw alignment) and prints a table\n"
      "with the targets of issues 3 and 8. Always writes WORK/bench_results.json.\n"
      "full: figure8 30 s, fast_rotation 30 s, static_start (5 s still + 25 s), random_long\n"
      "180 s, V1_01_easy flown in the simulator (~144 s). quick: figure8 10 s.\n"
      "calibration: issue 9 on figure8 (or --trajectory / --trajectory-file) per --seed: td\n"
      "+5 / -10 ms estimated, extrinsic refined from 3 deg / 3 cm and calibrated from identity,\n"
      "and refined with td -10 ms estimated (both unknown), each against the run with the true\n"
      "calibration fixed; the targets met over the seeds.\n"
      "rolling_shutter: figure8 and fast_rotation 20 s, V1_01 60 s and MH_04 40 s flown, each\n"
      "with a global shutter (_gs), and with a 30 ms readout run as a global shutter (_rs0) and\n"
      "with calibration.rolling_shutter_readout_s = 0.03 (_rs).\n"
      "occluder: figure8 and fast_rotation 30 s, random_long 60 s, V1_01 60 s and MH_04 40 s\n"
      "flown, each in the clear (_clear), with a part of the vehicle in the bottom 80 rows\n"
      "(_occ), with it masked by tracker.mask from row 390 (_mask), and the same two with the\n"
      "part swinging sideways by 40 px at 0.5 Hz (_swing, _swing_mask).");
  parser.add_value("suite", "NAME",
                   "full, quick, calibration, rolling_shutter, occluder or loop (default full)");
  parser.add_value("seed", "N", "calibration suite: a seed of its sequences (default 1)", false,
                   true);
  parser.add_value("trajectory", "NAME",
                   "calibration suite: built-in trajectory (default figure8)");
  parser.add_value("trajectory-file", "FILE",
                   "calibration suite: fly a EuRoC state csv or TUM trajectory instead");
  parser.add_value("duration", "S", "calibration suite: sequence length (default 30)");
  parser.add_value("tracks", "KIND",
                   "calibration suite: klt (default) or exact (the tracks' exact projections)");
  parser.add_value("track-noise", "PX",
                   "calibration suite, exact tracks: white noise on them, sigma per axis [px]");
  parser.add_value("work", "DIR", "work folder for sequences and runs (default vins_bench)");
  parser.add_value("config", "FILE", "configuration (default config/sim/sim_mono_imu.yaml)");
  parser.add_value("set", "KEY=VALUE", "override a config key", false, true);
  parser.add_value("shared-data", "DIR",
                   "folder with groundtruth/V1_01_easy_body_tum_20hz.txt (default ../shared/data)");
  parser.add_value("only", "NAME", "run only this sequence of the suite", false, true);
  parser.add_flag("json", "print only the JSON object");
  parser.add_flag("keep", "keep the simulated datasets (WORK/<sequence>/data)");
  parser.add_flag("pipelined",
                  "run each sequence as vins run --pipelined (the frontend on a second thread; "
                  "the CPU figures then count both threads); not for the calibration suite");
  return run_guarded("bench", parser, args, [&parser]() {
    const std::string suite = parser.get("suite", "full");
    if (suite != "full" && suite != "quick" && suite != "calibration" &&
        suite != "rolling_shutter" && suite != "occluder" && suite != "loop") {
      throw UsageError(
          "option '--suite' must be 'full', 'quick', 'calibration', 'rolling_shutter', "
          "'occluder' or 'loop', got '" +
          suite + "'");
    }
    if (suite != "calibration") {
      for (const char* option :
           {"seed", "duration", "trajectory", "trajectory-file", "tracks", "track-noise"}) {
        if (parser.has(option)) {
          throw UsageError(std::string("option '--") + option +
                           "' applies to the calibration suite only");
        }
      }
    }
    if (suite == "calibration" && parser.has("pipelined")) {
      throw UsageError("option '--pipelined' does not apply to the calibration suite");
    }
    std::optional<CalibrationBenchOptions> calibration;
    if (suite == "calibration") calibration = calibration_options(parser);
    const std::string config_path = parser.get("config", "config/sim/sim_mono_imu.yaml");
    const config::Config cfg = config::load_config(config_path, parser.get_all("set"));
    if (calibration) return calibration_suite(parser, *calibration, cfg, config_path);
    if (suite == "occluder" && !cfg.tracker_mask.file.empty()) {
      throw UsageError(
          "the occluder suite sets tracker.mask itself (its _mask rows); run it with a config "
          "without one");
    }
    std::vector<SequenceSpec> specs =
        make_suite(suite, parser.get("shared-data", "../shared/data"));
    const std::vector<std::string> only = parser.get_all("only");
    if (!only.empty()) {
      std::vector<SequenceSpec> kept;
      for (const std::string& name : only) {
        bool found = false;
        for (const SequenceSpec& s : specs) {
          if (s.name == name) {
            kept.push_back(s);
            found = true;
          }
        }
        if (!found) {
          std::string names;
          for (const SequenceSpec& s : specs) names += (names.empty() ? "" : ", ") + s.name;
          throw UsageError("option '--only': no sequence '" + name + "' in the " + suite +
                           " suite (it has " + names + ")");
        }
      }
      specs = kept;
    }
    const fs::path work = work_folder(parser);
    cv::setNumThreads(1);
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    const std::string date = utc_now();
    JsonValue result = result_header(suite, date, config_path);
    result.set("pipelined", parser.has("pipelined"));
    std::vector<BenchRow> rows;
    JsonValue sequences = JsonValue::array();
    bool all_met = true;
    for (const SequenceSpec& spec : specs) {
      rows.push_back(bench_one(spec, cfg, work, parser.has("keep"), tty, parser.has("pipelined")));
      for (const Check& c : rows.back().checks) all_met = all_met && passes(c);
      sequences.push(rows.back().json);
    }
    result.set("sequences", sequences);
    result.set("all_targets_met", all_met);
    {
      std::ofstream out(work / "bench_results.json");
      out << result.dump(2) << '\n';
    }
    if (parser.has("json")) {
      std::cout << result.dump(2) << '\n';
    } else {
      std::cout << "vins bench (" << suite << " suite, " << date << ", config " << config_path
                << (parser.has("pipelined") ? ", pipelined" : "") << ")\n\n"
                << (suite == "loop" ? format_loop_table(rows) : format_table(rows))
                << "\nJSON: " << (work / "bench_results.json").string() << '\n';
    }
    return 0;
  });
}

}  // namespace vins::app
