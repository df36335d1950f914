#include "app/calibration_bench.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "app/bench_common.h"
#include "app/run_pipeline.h"
#include "datasets/csv.h"
#include "datasets/euroc_reader.h"
#include "datasets/sim_exact_tracks.h"
#include "datasets/simulator.h"
#include "datasets/trajectory_io.h"
#include "estimator/estimator_options.h"
#include "factors/rotation.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kPerturbRotationDeg = 3.0;    ///< refine: start rotation error [deg]
constexpr double kPerturbTranslationM = 0.03;  ///< refine: start translation error [m]
constexpr double kCalibrateWithinS = 10.0;     ///< calibrate: seconds of motion allowed
constexpr double kTdToleranceMs = 0.5;         ///< issue 9: td within this [ms]
constexpr double kTdAteRatio = 1.2;            ///< issue 9: ATE with an offset [x reference]
constexpr double kRefineRotationDeg = 0.3;     ///< issue 9: refined rotation within [deg]
constexpr double kRefineTranslationCm = 1.0;   ///< issue 9: refined translation within [cm]
constexpr double kRefineAteRatio = 1.5;        ///< issue 9: ATE when refining [x reference]
constexpr double kCalibrateRotationDeg = 0.5;  ///< issue 9: hand-eye rotation within [deg]

/// A simulated sequence of one seed and what the runs compare against.
struct Sequence {
  fs::path dir;
  double td_s = 0.0;  ///< true offset [s]
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  frontend::CameraCalibration camera;
  double motion_start_s = 0.0;
  std::vector<factors::NavState> gt;
  std::shared_ptr<const datasets::Simulator> sim;
};

/// calibration.csv: t, td, t_bc (3), q_bc (4), sigma td, sigma t_bc (3), sigma R_bc (3).
constexpr std::size_t kCalibrationCsvColumns = 16;

/// One calibration estimate of calibration.csv.
struct CsvSample {
  double t_s = 0.0;
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  std::optional<Eigen::Vector3d> sigma_t_m;  ///< translation sigmas, when computed
};

std::vector<CsvSample> read_calibration_csv(const fs::path& path) {
  const datasets::CsvTable table = datasets::read_table(path.string());
  std::vector<CsvSample> out;
  for (const datasets::CsvRow& row : table.rows) {
    datasets::expect_columns(table, row, kCalibrationCsvColumns);
    CsvSample s;
    s.t_s = datasets::parse_double(table, row, 0);
    Eigen::Vector3d t;
    for (int k = 0; k < 3; ++k) t(k) = datasets::parse_double(table, row, 2 + k);
    const Eigen::Quaterniond q(
        datasets::parse_double(table, row, 8), datasets::parse_double(table, row, 5),
        datasets::parse_double(table, row, 6), datasets::parse_double(table, row, 7));
    s.T_b_c.linear() = q.normalized().toRotationMatrix();
    s.T_b_c.translation() = t;
    if (!row.fields[10].empty()) {
      Eigen::Vector3d sigma;
      for (int k = 0; k < 3; ++k) sigma(k) = datasets::parse_double(table, row, 10 + k);
      s.sigma_t_m = sigma;
    }
    out.push_back(s);
  }
  return out;
}

Sequence simulate(const fs::path& dir, const CalibrationBenchOptions& options, std::uint64_t seed,
                  double td_s) {
  datasets::SimOptions o;
  o.trajectory = options.trajectory;
  o.trajectory_file = options.trajectory_file;
  o.duration_s = options.duration_s;
  o.seed = seed;
  o.time_offset_s = td_s;
  auto sim = std::make_shared<const datasets::Simulator>(o);
  sim->write(dir.string());
  Sequence s;
  s.sim = sim;
  s.dir = dir;
  s.td_s = td_s;
  s.motion_start_s = motion_start_s(*sim);
  const datasets::EurocDataset data = datasets::EurocDataset::open(dir.string());
  s.T_b_c = data.camera().T_b_c;
  s.camera = data.camera().calib;
  s.gt = datasets::read_euroc_state_csv(
      (dir / "mav0" / "state_groundtruth_estimate0" / "data.csv").string());
  return s;
}

/// Cases with `time_offset: estimate`.
bool estimates_td(const std::string& name) {
  return name.rfind("td", 0) == 0 || name == "refine+td";
}

/// Cases with `extrinsic: refine`, from the perturbed start.
bool refines(const std::string& name) { return name == "refine" || name == "refine+td"; }

/// The configuration of one case, from the base configuration.
config::Config case_config(const config::Config& base, const std::string& name,
                           const Sequence& seq) {
  config::Config c = base;
  c.output.write_plot = false;
  c.output.write_smoothed = true;
  estimator::CalibrationOptions& cal = c.estimator.calibration;
  cal.extrinsic = estimator::ExtrinsicMode::kFixed;
  cal.time_offset = estimator::TimeOffsetMode::kFixed;
  cal.time_offset_s = 0.0;
  c.camera_source = config::CameraSource::kConfig;
  c.camera = seq.camera;
  c.T_b_c = seq.T_b_c;
  if (estimates_td(name)) cal.time_offset = estimator::TimeOffsetMode::kEstimate;
  if (refines(name)) {
    cal.extrinsic = estimator::ExtrinsicMode::kRefine;
    const Eigen::Vector3d axis = Eigen::Vector3d::Ones().normalized();
    c.T_b_c.linear() =
        seq.T_b_c.linear() *
        Eigen::AngleAxisd(kPerturbRotationDeg * M_PI / 180.0, axis).toRotationMatrix();
    c.T_b_c.translation() = seq.T_b_c.translation() + kPerturbTranslationM * axis;
  }
  if (name == "calibrate") {
    cal.extrinsic = estimator::ExtrinsicMode::kCalibrate;
    c.T_b_c.linear().setIdentity();
  }
  return c;
}

/// The reference run's ATE of trajectory.tum and of trajectory_smoothed.tum (NaN before it).
struct ReferenceAte {
  double realtime_m = kNan;
  double smoothed_m = kNan;
};

/// Runs one case and measures it; `reference` is NaN while the reference itself runs (its
/// ratios are 1; a reference that could not be evaluated makes the others' NaN, not met).
JsonValue run_case(const config::Config& base, const std::string& name, const Sequence& seq,
                   const fs::path& run_dir, const ReferenceAte& reference,
                   const CalibrationBenchOptions& options) {
  const bool progress = options.show_progress;
  if (progress) std::fprintf(stderr, "vins bench: %s: running\n", run_dir.string().c_str());
  RunRequest request;
  request.config = case_config(base, name, seq);
  request.dataset_dir = seq.dir.string();
  request.output_dir = run_dir.string();
  request.show_progress = progress;
  request.evaluate = false;
  if (options.exact_tracks) {
    auto exact = std::make_shared<datasets::SimExactTracks>(*seq.sim, 3.0, options.track_noise_px);
    request.replace_observations = [exact](const frontend::FrameFeatures& f) {
      return exact->replace(f);
    };
  }
  const Stopwatch clock;
  const JsonValue summary = run_pipeline(request);
  JsonValue row = JsonValue::object();
  row.set("case", name);
  row.set("true_time_offset_s", seq.td_s);
  row.set("wall_s", clock.wall());
  row.set("resets", summary.find("resets") ? summary.find("resets")->size() : 0U);
  row.set("init_time_s", num(summary, "init_time_s"));

  std::vector<factors::NavState> estimate;
  const fs::path csv = run_dir / "trajectory.csv";
  if (fs::is_regular_file(csv)) estimate = datasets::read_euroc_state_csv(csv.string());
  const JsonValue eval = eval_json(seq.gt, estimate, Alignment::kPosYaw);
  const double ate = num(eval, "ate_rmse_m");
  row.set("ate_posyaw_m", ate);
  const bool is_reference = name == "reference";  // a reference that failed makes ratios NaN
  row.set("ate_ratio", is_reference ? 1.0 : ate / reference.realtime_m);
  // The fixed-lag smoothed poses (each written when the window is done with it).
  std::vector<factors::NavState> smoothed;
  const fs::path tum = run_dir / "trajectory_smoothed.tum";
  if (fs::is_regular_file(tum)) smoothed = datasets::read_tum(tum.string()).states;
  const double ate_smoothed = num(eval_json(seq.gt, smoothed, Alignment::kPosYaw), "ate_rmse_m");
  row.set("ate_smoothed_posyaw_m", ate_smoothed);
  row.set("ate_smoothed_ratio", is_reference ? 1.0 : ate_smoothed / reference.smoothed_m);

  const JsonValue& cal = *summary.find("calibration");
  if (estimates_td(name)) {
    const double td = num(cal, "time_offset_s");
    row.set("time_offset_s", td);
    row.set("time_offset_error_ms", 1e3 * (td - seq.td_s));
    row.set("time_offset_released_at_s", num(cal, "time_offset_released_at_s"));
    row.set("time_offset_sigma_s", num(cal, "time_offset_sigma_s"));
  }
  const bool extrinsic = refines(name) || name == "calibrate";
  const std::vector<CsvSample> history =
      extrinsic ? read_calibration_csv(run_dir / "calibration.csv") : std::vector<CsvSample>{};
  if (!history.empty()) {
    const Eigen::Isometry3d& last = history.back().T_b_c;
    row.set("rotation_error_deg", factors::rotation_angle_deg(last.linear(), seq.T_b_c.linear()));
    row.set("translation_error_m", (last.translation() - seq.T_b_c.translation()).norm());
    JsonValue axes = JsonValue::array();
    for (int k = 0; k < 3; ++k) axes.push(last.translation()(k) - seq.T_b_c.translation()(k));
    row.set("translation_error_xyz_m", axes);
    // The data's own uncertainty (with the refinement prior): what the sequence can pin.
    for (auto it = history.rbegin(); it != history.rend(); ++it) {
      if (!it->sigma_t_m) continue;
      JsonValue sigma = JsonValue::array();
      for (int k = 0; k < 3; ++k) sigma.push((*it->sigma_t_m)(k));
      row.set("translation_sigma_xyz_m", sigma);
      row.set("translation_sigma_at_s", it->t_s);
      row.set("translation_sigma_norm_m", it->sigma_t_m->norm());
      break;
    }
  }
  if (name == "calibrate") {
    const JsonValue* he = cal.find("hand_eye");
    row.set("hand_eye_converged_at_s", he ? num(*he, "converged_at_s") : kNan);
    const double until = seq.motion_start_s + kCalibrateWithinS;
    double within = kNan;
    for (const CsvSample& s : history) {
      if (s.t_s <= until)
        within = factors::rotation_angle_deg(s.T_b_c.linear(), seq.T_b_c.linear());
    }
    row.set("rotation_error_after_10s_motion_deg", within);
  }
  return row;
}

/// The trajectory's name, or the file name of a recorded one.
std::string sequence_name(const CalibrationBenchOptions& options) {
  return options.trajectory_file.empty() ? options.trajectory
                                         : fs::path(options.trajectory_file).filename().string();
}

std::vector<Check> case_checks(const JsonValue& row) {
  const std::string name = row.find("case")->text();
  std::vector<Check> checks;
  if (name == "td +5ms" || name == "td -10ms") {
    checks.push_back(
        {"|td error| [ms]", std::abs(num(row, "time_offset_error_ms")), "<", kTdToleranceMs});
    checks.push_back({"ATE / reference", num(row, "ate_ratio"), "<=", kTdAteRatio});
  }
  if (name == "refine") {
    checks.push_back(
        {"rotation error [deg]", num(row, "rotation_error_deg"), "<", kRefineRotationDeg});
    checks.push_back({"translation error [cm]", 100.0 * num(row, "translation_error_m"), "<",
                      kRefineTranslationCm});
    checks.push_back({"ATE / reference", num(row, "ate_ratio"), "<=", kRefineAteRatio});
  }
  if (name == "calibrate") {
    checks.push_back({"rotation error after 10 s of motion [deg]",
                      num(row, "rotation_error_after_10s_motion_deg"), "<", kCalibrateRotationDeg});
  }
  return checks;
}

/// The ATE ratios on the smoothed trajectories (recorded beside the targets, which are
/// on trajectory.tum).
std::vector<Check> smoothed_checks(const JsonValue& row) {
  const std::string name = row.find("case")->text();
  std::vector<Check> checks;
  if (name == "td +5ms" || name == "td -10ms") {
    checks.push_back(
        {"smoothed ATE / reference", num(row, "ate_smoothed_ratio"), "<=", kTdAteRatio});
  }
  if (name == "refine") {
    checks.push_back(
        {"smoothed ATE / reference", num(row, "ate_smoothed_ratio"), "<=", kRefineAteRatio});
  }
  return checks;
}

/// Met counts and worst values of checks over the seeds, in the order they first came.
class CheckTally {
 public:
  void add(const std::string& case_name, const std::vector<Check>& checks) {
    for (const Check& c : checks) {
      const std::string key = case_name + ": " + c.name;
      if (!met_of_.count(key)) order_.push_back(key);
      auto& [met, total] = met_of_[key];
      met += passes(c) ? 1 : 0;
      ++total;
      const double v = std::isfinite(c.value) ? c.value : std::numeric_limits<double>::infinity();
      const auto it = worst_.find(key);
      worst_[key] = it == worst_.end() ? v : std::max(it->second, v);
    }
  }

  /// Appends one line per check to table and one object per check to json; true when every
  /// check was met on every seed.
  bool report(std::ostream& table, JsonValue* json) const {
    bool all_met = true;
    for (const std::string& key : order_) {
      const auto [met, total] = met_of_.at(key);
      all_met = all_met && met == total;
      char buf[256];
      std::snprintf(buf, sizeof(buf), "  [%s] %-50s met on %d of %d, worst %s\n",
                    met == total ? "  met  " : "NOT met", key.c_str(), met, total,
                    fmt(worst_.at(key), 3).c_str());
      table << buf;
      JsonValue t = JsonValue::object();
      t.set("target", key);
      t.set("met", met);
      t.set("seeds", total);
      t.set("worst", worst_.at(key));
      json->push(t);
    }
    return all_met;
  }

 private:
  std::map<std::string, std::pair<int, int>> met_of_;  // "case: target" -> (met, total)
  std::map<std::string, double> worst_;
  std::vector<std::string> order_;
};

std::string format_rows(const std::vector<JsonValue>& rows) {
  std::ostringstream out;
  char buf[256];
  const char* layout = "%-5s %-10s %8s %6s %8s %6s %6s %9s %9s %9s %9s %9s %6s\n";
  std::snprintf(buf, sizeof(buf), layout, "seed", "case", "ATE", "ratio", "smoothed", "ratio",
                "init", "td", "td err", "R err", "t err", "t sigma", "resets");
  out << buf;
  std::snprintf(buf, sizeof(buf), layout, "", "", "[cm]", "", "[cm]", "", "[s]", "[ms]", "[ms]",
                "[deg]", "[cm]", "[cm]", "");
  out << buf;
  for (const JsonValue& r : rows) {
    std::snprintf(
        buf, sizeof(buf), layout, fmt(num(r, "seed"), 0).c_str(), r.find("case")->text().c_str(),
        fmt(100.0 * num(r, "ate_posyaw_m"), 3).c_str(), fmt(num(r, "ate_ratio"), 3).c_str(),
        fmt(100.0 * num(r, "ate_smoothed_posyaw_m"), 3).c_str(),
        fmt(num(r, "ate_smoothed_ratio"), 3).c_str(), fmt(num(r, "init_time_s"), 2).c_str(),
        fmt(1e3 * num(r, "time_offset_s"), 3).c_str(),
        fmt(num(r, "time_offset_error_ms"), 3).c_str(),
        fmt(num(r, "rotation_error_deg"), 3).c_str(),
        fmt(100.0 * num(r, "translation_error_m"), 2).c_str(),
        fmt(100.0 * num(r, "translation_sigma_norm_m"), 2).c_str(),
        fmt(num(r, "resets"), 0).c_str());
    out << buf;
  }
  return out.str();
}

}  // namespace

CalibrationBenchResult run_calibration_bench(const config::Config& cfg,
                                             const CalibrationBenchOptions& options) {
  const std::vector<std::pair<std::string, double>> offsets = {
      {"td0", 0.0}, {"td+5ms", 0.005}, {"td-10ms", -0.010}};
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"reference", "td0"}, {"td 0", "td0"},      {"td +5ms", "td+5ms"},   {"td -10ms", "td-10ms"},
      {"refine", "td0"},    {"calibrate", "td0"}, {"refine+td", "td-10ms"}};
  std::vector<JsonValue> rows;
  CheckTally tally;
  CheckTally smoothed_tally;
  std::error_code ec;
  for (const std::uint64_t seed : options.seeds) {
    const fs::path seed_dir = options.work / ("seed" + std::to_string(seed));
    fs::remove_all(seed_dir, ec);
    std::map<std::string, Sequence> sequences;
    for (const auto& [label, td] : offsets) {
      if (options.show_progress) {
        std::fprintf(stderr, "vins bench: seed %llu %s: simulating\n",
                     static_cast<unsigned long long>(seed), label.c_str());
      }
      sequences[label] = simulate(seed_dir / label / "data", options, seed, td);
    }
    ReferenceAte reference_ate;
    for (const auto& [name, label] : cases) {
      std::string folder = name;
      std::replace(folder.begin(), folder.end(), ' ', '_');
      JsonValue row = run_case(cfg, name, sequences.at(label), seed_dir / "runs" / folder,
                               reference_ate, options);
      row.set("seed", static_cast<unsigned long long>(seed));
      if (name == "reference")
        reference_ate = {num(row, "ate_posyaw_m"), num(row, "ate_smoothed_posyaw_m")};
      const std::vector<Check> checks = case_checks(row);
      row.set("targets", checks_json(checks));
      tally.add(name, checks);
      const std::vector<Check> smoothed = smoothed_checks(row);
      row.set("smoothed_targets", checks_json(smoothed));
      smoothed_tally.add(name, smoothed);
      rows.push_back(row);
    }
    if (!options.keep) {
      for (const auto& [label, td] : offsets) fs::remove_all(seed_dir / label, ec);
    }
  }

  CalibrationBenchResult result;
  std::ostringstream table;
  table << format_rows(rows) << "\ntargets (issue 9), over " << options.seeds.size()
        << " seed(s) of " << sequence_name(options) << " " << fmt(options.duration_s, 0) << " s"
        << (options.exact_tracks ? ", exact tracks" : "")
        << (options.track_noise_px > 0.0 ? " with " + fmt(options.track_noise_px, 2) + " px noise"
                                         : std::string())
        << ":\n";
  JsonValue targets = JsonValue::array();
  result.all_met = tally.report(table, &targets);
  table << "recorded beside them: the same ratios on trajectory_smoothed.tum (each pose when the "
           "window is done with it):\n";
  JsonValue smoothed_targets = JsonValue::array();
  smoothed_tally.report(table, &smoothed_targets);
  JsonValue case_array = JsonValue::array();
  for (JsonValue& r : rows) case_array.push(std::move(r));
  JsonValue seeds = JsonValue::array();
  for (const std::uint64_t s : options.seeds) seeds.push(static_cast<unsigned long long>(s));
  result.json = JsonValue::object();
  result.json.set("trajectory", sequence_name(options));
  result.json.set("duration_s", options.duration_s);
  result.json.set("tracks", options.exact_tracks ? "exact" : "klt");
  result.json.set("track_noise_px", options.track_noise_px);
  result.json.set("seeds", seeds);
  result.json.set("cases", case_array);
  result.json.set("targets", targets);
  result.json.set("smoothed_targets", smoothed_targets);
  result.json.set("all_targets_met", result.all_met);
  result.table = table.str();
  return result;
}

}  // namespace vins::app
