// `vins eval`: compare an estimated trajectory with ground truth (ATE, RPE, drift, plot).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "app/command_runner.h"
#include "app/commands.h"
#include "app/evaluation.h"
#include "app/json.h"
#include "app/plot.h"
#include "datasets/euroc_writer.h"
#include "datasets/input_error.h"
#include "datasets/trajectory_io.h"

namespace vins::app {

namespace {

namespace fs = std::filesystem;

/// Parses "a,b,c" into positive numbers within [min, max] (`range` says so in words); throws
/// UsageError naming the option.
std::vector<double> parse_positive_list(const std::string& option, const std::string& text,
                                        double min, double max, const std::string& range) {
  std::vector<double> values;
  if (!text.empty() && text.back() == ',') {
    throw UsageError("option '--" + option + "' expects comma-separated positive numbers, got '" +
                     text + "' (a trailing comma)");
  }
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      const double v = std::stod(item, &used);
      if (used == item.size() && v > 0.0 && std::isfinite(v)) {
        values.push_back(v);
        continue;
      }
    } catch (const std::exception&) {
    }
    throw UsageError("option '--" + option + "' expects comma-separated positive numbers, got '" +
                     text + "'");
  }
  if (values.empty()) {
    throw UsageError("option '--" + option + "' expects comma-separated positive numbers");
  }
  std::stringstream again(text);
  for (const double v : values) {
    std::getline(again, item, ',');
    if (!(v >= min && v <= max))
      throw UsageError("option '--" + option + "': " + item + " is outside " + range);
  }
  return values;
}

JsonValue file_json(const datasets::TrajectoryFile& f) {
  JsonValue j = JsonValue::object();
  j.set("path", f.path);
  j.set("format", datasets::to_string(f.format));
  j.set("time_unit", datasets::to_string(f.unit));
  j.set("columns", f.columns);
  j.set("poses", f.states.size());
  return j;
}

std::string file_name(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

/// The matched poses of each result, one csv row each: the estimate's number (1-based), the
/// ground-truth stamp, the ground-truth and aligned estimate positions and rotations, and the
/// position and rotation errors. Quaternions with w >= 0; numbers in the shortest text that
/// reads back.
void write_errors(const std::string& path, const std::vector<EvalResult>& results) {
  std::ofstream out = datasets::open_output(path);
  out << "estimate,t_ns,gt_x_m,gt_y_m,gt_z_m,gt_qw,gt_qx,gt_qy,gt_qz,est_x_m,est_y_m,est_z_m,"
         "est_qw,est_qx,est_qy,est_qz,pos_err_m,rot_err_deg\n";
  const auto write_rotation = [&out](const Eigen::Quaterniond& q) {
    const Eigen::Vector4d c = (q.w() < 0.0 ? -1.0 : 1.0) * q.coeffs();  // x y z w
    for (const int k : {3, 0, 1, 2}) out << ',' << datasets::number_text(c[k]);
  };
  for (std::size_t i = 0; i < results.size(); ++i) {
    for (const MatchedPose& m : results[i].matches) {
      out << i + 1 << ',' << m.t_ns;
      for (int k = 0; k < 3; ++k) out << ',' << datasets::number_text(m.p_gt[k]);
      write_rotation(m.q_gt);
      for (int k = 0; k < 3; ++k) out << ',' << datasets::number_text(m.p_est[k]);
      write_rotation(m.q_est);
      out << ',' << datasets::number_text(m.pos_err_m) << ','
          << datasets::number_text(m.rot_err_deg) << '\n';
    }
  }
  datasets::check_written(out, path);
}

/// Checks, before anything is read, that `path` can take the --errors csv: its folder exists, it
/// is not a folder, and it is none of the files read (it is written after them).
void check_errors_path(const std::string& path, const std::vector<std::string>& inputs) {
  const fs::path p(path);
  std::error_code ec;
  const fs::path folder = p.parent_path();
  if (!folder.empty() && !fs::is_directory(folder, ec)) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path, 0,
                               "folder " + folder.string() + " does not exist");
  }
  if (fs::is_directory(p, ec)) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path, 0,
                               "is a folder, not a file name");
  }
  for (const std::string& input : inputs) {
    if (fs::exists(p, ec) && fs::equivalent(p, input, ec)) {
      throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path, 0,
                                 "is one of the files read: --errors needs another file");
    }
  }
}

/// evaluate(), its EvalError turned into the InputError of the file it is about.
EvalResult evaluate_files(const datasets::TrajectoryFile& gt, const datasets::TrajectoryFile& est,
                          const EvalOptions& options) {
  try {
    return evaluate(gt.states, est.states, options);
  } catch (const EvalError& e) {
    const bool about_gt = e.subject() == EvalError::Subject::kGroundTruth;
    throw datasets::InputError(datasets::InputErrorKind::kNoData, about_gt ? gt.path : est.path, 0,
                               std::string(e.what()) + " [ground truth: " + gt.describe() +
                                   "; estimate: " + est.describe() + "]");
  }
}

/// Several estimates of one ground truth: the comparison table (or JSON), and the comparison
/// plot. The later estimates take the first one's RPE lengths, so that their drifts are over
/// the same segments.
int compare_estimates(const ArgParser& parser, EvalOptions options) {
  const auto gt = datasets::read_trajectory(parser.get("groundtruth"));
  std::vector<datasets::TrajectoryFile> estimates;
  std::vector<EvalResult> results;
  std::vector<std::string> labels;
  for (const std::string& path : parser.get_all("estimate")) {
    estimates.push_back(datasets::read_trajectory(path));
    results.push_back(evaluate_files(gt, estimates.back(), options));
    labels.push_back(path);
    if (results.size() == 1 && options.rpe_lengths_m.empty()) {
      // The first estimate's default lengths, for all (those within the accepted range; none
      // when its path was too short for any: then each estimate takes its own).
      for (const RpeEntry& e : results.front().rpe) {
        if (e.kind == RpeEntry::Kind::kDistance && e.delta >= kMinRpeLengthM &&
            e.delta <= kMaxRpeLengthM) {
          options.rpe_lengths_m.push_back(e.delta);
        }
      }
    }
  }
  if (parser.has("errors")) write_errors(parser.get("errors"), results);
  if (parser.has("plot")) {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < labels.size(); ++i) {
      names.push_back(std::to_string(i + 1) + ": " + file_name(labels[i]));
    }
    write_png(render_comparison_plot(results, names, "estimates vs " + file_name(gt.path)),
              parser.get("plot"));
  }
  if (parser.has("json")) {
    JsonValue j = JsonValue::object();
    j.set("groundtruth", file_json(gt));
    JsonValue list = JsonValue::array();
    for (std::size_t i = 0; i < results.size(); ++i) {
      JsonValue one = to_json(results[i]);
      one.set("estimate", file_json(estimates[i]));
      list.push(one);
    }
    j.set("estimates", list);
    if (parser.has("plot")) j.set("plot", parser.get("plot"));
    if (parser.has("errors")) j.set("errors", parser.get("errors"));
    std::cout << j.dump(2) << '\n';
    return 0;
  }
  std::cout << "ground truth " << gt.path << "\n             " << gt.describe() << '\n';
  for (std::size_t i = 0; i < estimates.size(); ++i) {
    std::cout << "estimate " << i + 1 << std::string(i + 1 < 10 ? 3 : 2, ' ') << estimates[i].path
              << "\n             " << estimates[i].describe() << '\n';
  }
  std::cout << format_comparison(results, labels);
  if (parser.has("plot")) std::cout << "plot         " << parser.get("plot") << '\n';
  if (parser.has("errors")) std::cout << "errors       " << parser.get("errors") << '\n';
  return 0;
}

}  // namespace

int eval_command(const std::vector<std::string>& args) {
  ArgParser parser(
      "eval",
      "Compares an estimated trajectory with ground truth (or several, side by side: repeat "
      "--estimate). Both files may be EuRoC "
      "state csv (state_groundtruth_estimate0, or our trajectory.csv; integer ns) or "
      "TUM text (t x y z qx qy qz qw; t in seconds or nanoseconds, detected). Poses "
      "are body (IMU) poses; they are associated by nearest timestamp, aligned, and "
      "the absolute (ATE) and relative (RPE) errors are reported. Drift = KITTI's average "
      "translational error: translation error / length over the RPE segments of all lengths "
      "together, in %. Exit codes: 0 ok, "
      "2 usage, 10-16 unreadable or malformed file, 17 the trajectories cannot be compared (too "
      "few poses match in time, the message says why: s vs ns, time offset, --max-dt; or sim3 "
      "on an estimate that does not move).");
  parser.add_value("groundtruth", "FILE", "ground-truth trajectory (EuRoC csv or TUM)", true);
  parser.add_value("estimate", "FILE",
                   "estimated trajectory (EuRoC csv or TUM); repeat it to compare several in one "
                   "table and plot",
                   true, true);
  parser.add_value("align", "MODE",
                   "se3 | sim3 (reports scale) | posyaw (4-DoF: position + yaw, default; right "
                   "for VIO) | none");
  parser.add_value("max-dt", "S", "association tolerance in seconds (default 0.01)");
  parser.add_value("t-offset", "S",
                   "add S seconds to every estimate stamp before the association (a ground "
                   "truth on another clock; default 0)");
  parser.add_value("align-first", "S",
                   "fit the alignment to the matched poses of the first S seconds only; the "
                   "errors are still over all poses, so they show the drift from the start "
                   "(default: fit to all)");
  parser.add_value("rpe", "M,M,...",
                   "RPE segment lengths in m (default 10,20,30,40,50 % of the path length)");
  parser.add_value("rpe-dt", "S,S,...", "RPE time deltas in s (default 1)");
  parser.add_value("covariance", "FILE",
                   "the estimate's pose covariances (vins run's pose_covariance.csv, "
                   "output.write_covariance): also report their NEES, the consistency of the "
                   "covariances with the errors (3 when consistent)");
  parser.add_value("plot", "PNG", "write a figure: top-down, x/y/z over time, error over time");
  parser.add_value("errors", "CSV",
                   "write every matched pose: the estimate's number, the ground-truth stamp "
                   "[ns], ground-truth and aligned estimate position [m] and rotation (w x y z), "
                   "position [m] and rotation [deg] error");
  parser.add_flag("json", "print one JSON object instead of the table");
  return run_guarded("eval", parser, args, [&]() {
    EvalOptions options;
    const std::string align = parser.get("align", "posyaw");
    try {
      options.align = parse_alignment(align);
    } catch (const std::invalid_argument&) {
      throw UsageError("option '--align' expects se3, sim3, posyaw or none, got '" + align + "'");
    }
    options.max_dt_s = parser.get_double("max-dt", options.max_dt_s);
    if (!(options.max_dt_s > 0.0)) {
      throw UsageError("option '--max-dt' must be > 0 s");
    }
    if (!(options.max_dt_s <= kMaxAssociationS)) {
      throw UsageError(
          "option '--max-dt' must be at most 10 s (poses further apart in time are "
          "not the same pose)");
    }
    options.t_offset_s = parser.get_double("t-offset", 0.0);
    if (!(std::abs(options.t_offset_s) <= kMaxTimeOffsetS)) {
      throw UsageError("option '--t-offset' must be within +-4e9 s");
    }
    options.align_first_s = parser.get_double("align-first", 0.0);
    if (parser.has("align-first") && !(options.align_first_s > 0.0)) {
      throw UsageError("option '--align-first' must be > 0 s");
    }
    if (parser.has("rpe")) {
      options.rpe_lengths_m = parse_positive_list("rpe", parser.get("rpe"), kMinRpeLengthM,
                                                  kMaxRpeLengthM, "0.001 .. 1e8 m");
    }
    if (parser.has("rpe-dt")) {
      options.rpe_deltas_s = parse_positive_list("rpe-dt", parser.get("rpe-dt"), kMinRpeDeltaS,
                                                 kMaxRpeDeltaS, "0.001 .. 1e6 s");
    }
    if (parser.has("plot")) check_png_path(parser.get("plot"));
    if (parser.has("errors")) {
      std::vector<std::string> inputs = parser.get_all("estimate");
      inputs.push_back(parser.get("groundtruth"));
      if (parser.has("covariance")) inputs.push_back(parser.get("covariance"));
      check_errors_path(parser.get("errors"), inputs);
    }
    if (parser.get_all("estimate").size() > 1) {
      if (parser.has("covariance")) {
        throw UsageError(
            "option '--covariance' needs a single '--estimate' (the covariances "
            "of one trajectory)");
      }
      return compare_estimates(parser, options);
    }
    const auto gt = datasets::read_trajectory(parser.get("groundtruth"));
    const auto est = datasets::read_trajectory(parser.get("estimate"));
    const std::vector<datasets::PoseCovariance> covariances =
        parser.has("covariance") ? datasets::read_pose_covariance(parser.get("covariance"))
                                 : std::vector<datasets::PoseCovariance>{};
    const EvalResult result = evaluate_files(gt, est, options);
    std::optional<NeesResult> consistency;
    if (parser.has("covariance")) {
      try {
        consistency = nees(result, est.states, covariances);
      } catch (const EvalError& e) {
        throw datasets::InputError(datasets::InputErrorKind::kNoData, parser.get("covariance"), 0,
                                   std::string(e.what()) + " [estimate: " + est.describe() + "]");
      }
    }
    if (parser.has("errors")) write_errors(parser.get("errors"), {result});
    if (parser.has("plot")) {
      write_png(render_eval_plot(result, file_name(est.path) + " vs " + file_name(gt.path)),
                parser.get("plot"));
    }
    if (parser.has("json")) {
      JsonValue j = to_json(result);
      j.set("groundtruth", file_json(gt));
      j.set("estimate", file_json(est));
      if (consistency) j.set("nees", to_json(*consistency));
      if (parser.has("plot")) j.set("plot", parser.get("plot"));
      if (parser.has("errors")) j.set("errors", parser.get("errors"));
      std::cout << j.dump(2) << '\n';
      return 0;
    }
    std::cout << "ground truth " << gt.path << "\n             " << gt.describe() << '\n'
              << "estimate     " << est.path << "\n             " << est.describe() << "\n"
              << format_report(result);
    if (consistency) std::cout << format_nees_line(*consistency) << '\n';
    if (parser.has("plot")) std::cout << "plot         " << parser.get("plot") << '\n';
    if (parser.has("errors")) std::cout << "errors       " << parser.get("errors") << '\n';
    return 0;
  });
}

}  // namespace vins::app
