// `vins init-bench`: the DRT paper's initialization protocol on a sequence with ground truth.
// A window starts every --step seconds (default 0.5); each has --keyframes keyframes (default
// 10) about --interval seconds apart (default 0.22): the paper's protocol, independent of the
// run's own initializer.window_keyframes / initializer.keyframe_interval_s, which init-bench
// refuses in --set so that nobody believes they changed the benchmark (published tracker
// frames nearest to the target times). Every method runs on every window; every window is counted:
// a window without enough data or without excitation is reported as such, never dropped.
//
// Excitation is judged once per window, independently of the methods: std-dev of the mean
// accelerations with the gyro corrected by the ground-truth bias, against
// initializer.min_excitation. A success is a claimed success with scale error < 10 % and
// gravity error < 3 deg; a claimed success outside those bounds is a "wrong_success".
// A benchmark, not a test: it prints numbers and asserts nothing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "app/command_runner.h"
#include "app/commands.h"
#include "app/evaluation.h"
#include "app/json.h"
#include "app/run_pipeline.h"
#include "config/config.h"
#include "datasets/euroc_reader.h"
#include "datasets/input_error.h"
#include "factors/imu_preintegration.h"
#include "factors/rotation.h"
#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"
#include "initial/init_window.h"
#include "initial/initializer.h"

namespace vins::app {
namespace {

constexpr double kMaxScaleError = 0.10;  ///< success bound on the scale error [-]
constexpr double kMaxGravityDeg = 3.0;   ///< success bound on the gravity error [deg]

/// Ground truth interpolated at t_ns (linear in p, v; slerp in q; nearest for biases).
bool gt_at(const std::vector<factors::NavState>& gt, std::int64_t t_ns, factors::NavState* out) {
  if (gt.size() < 2 || t_ns < gt.front().t_ns || t_ns > gt.back().t_ns) return false;
  auto it = std::lower_bound(gt.begin(), gt.end(), t_ns,
                             [](const factors::NavState& s, std::int64_t t) { return s.t_ns < t; });
  if (it == gt.begin()) {
    *out = *it;
    return true;
  }
  const factors::NavState& b = *it;
  const factors::NavState& a = *(it - 1);
  if (b.t_ns - a.t_ns > 100000000) return false;  // > 0.1 s gap in the ground truth
  const double u = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  *out = u < 0.5 ? a : b;
  out->t_ns = t_ns;
  out->p_w_b = (1.0 - u) * a.p_w_b + u * b.p_w_b;
  out->v_w_b = (1.0 - u) * a.v_w_b + u * b.v_w_b;
  out->q_w_b = a.q_w_b.slerp(u, b.q_w_b).normalized();
  return true;
}

/// Errors of one method on one window.
struct WindowRow {
  int window = 0;
  double t0_s = 0.0;
  bool excited = false;
  double excitation = 0.0;
  std::string method;
  std::string outcome;  ///< success | wrong_success | failed | no_data
  std::string reason;   ///< the initializer's failure reason (or why no data)
  double gyro_bias_error_pct = NAN;
  double gyro_bias_error_rad_s = NAN;
  double gyro_bias_angle_deg = NAN;
  double gravity_deg = NAN;
  double velocity_rmse = NAN;
  double scale_error = NAN;
  double position_rmse = NAN;
  double rotation_deg = NAN;
  double time_ms = NAN;             ///< CPU time of initialize() (the machine may be shared)
  double wall_ms = NAN;             ///< wall time of initialize()
  double scale_error_signed = NAN;  ///< Sim3 scale of the fit estimate -> truth minus 1
  // Predicted errors of the DRT solve (initializer's observability check).
  bool predicted = false;
  double pred_scale = NAN;                ///< bound: bias part + noise part [-]
  double pred_scale_bias = NAN;           ///< worst |scale error| over |ba| <= acc_bias_bound
  double pred_scale_noise = NAN;          ///< noise std-dev of the scale error
  double pred_scale_true_ba = NAN;        ///< signed scale error predicted with the true ba
  double pred_gravity_deg = NAN;          ///< bound: bias part + noise part [deg]
  double pred_gravity_bias_deg = NAN;     ///< worst gravity error over |ba| <= acc_bias_bound
  double pred_gravity_noise_deg = NAN;    ///< noise RMS of the gravity error
  double pred_gravity_true_ba_deg = NAN;  ///< gravity error predicted with the true ba
  Eigen::Vector3d pred_dscale_dba = Eigen::Vector3d::Constant(NAN);  ///< body axes [1/(m/s^2)]
  // Same window solved without the check (only when the check rejected it).
  std::string unchecked_outcome;        ///< success | wrong_success | failed
  double unchecked_scale_error = NAN;   ///< |scale - 1| of the unchecked solve
  double unchecked_scale_signed = NAN;  ///< signed scale error of the unchecked solve
  double unchecked_gravity_deg = NAN;   ///< gravity error of the unchecked solve
};

void fill_errors(const initial::InitResult& r, const std::vector<factors::NavState>& truth,
                 WindowRow* row) {
  const Eigen::Vector3d bg_gt = truth.front().bg;
  // Relative error and angle say nothing about a (near) zero true bias (vins sim --gyr-bias
  // 0,0,0, where it only random-walks): null below 1e-3 rad/s (0.06 deg/s, small for a MEMS
  // gyroscope); the absolute error is always reported.
  constexpr double kMinBiasRadS = 1e-3;
  row->gyro_bias_error_rad_s = (r.bg - bg_gt).norm();
  if (bg_gt.norm() >= kMinBiasRadS) {
    row->gyro_bias_error_pct = 100.0 * row->gyro_bias_error_rad_s / bg_gt.norm();
    row->gyro_bias_angle_deg = factors::angle_between_deg(r.bg, bg_gt);
  }
  const Eigen::Matrix3d Re0 = r.states.front().q_w_b.toRotationMatrix();
  const Eigen::Matrix3d Rg0 = truth.front().q_w_b.toRotationMatrix();
  row->gravity_deg = factors::angle_between_deg(Re0.transpose() * Eigen::Vector3d::UnitZ(),
                                                Rg0.transpose() * Eigen::Vector3d::UnitZ());
  double sv = 0.0;
  double sr = 0.0;
  std::vector<Eigen::Vector3d> pe;
  std::vector<Eigen::Vector3d> pg;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const Eigen::Matrix3d Rek = r.states[k].q_w_b.toRotationMatrix();
    const Eigen::Matrix3d Rgk = truth[k].q_w_b.toRotationMatrix();
    sv += (Re0.transpose() * r.states[k].v_w_b - Rg0.transpose() * truth[k].v_w_b).squaredNorm();
    const Eigen::AngleAxisd d((Rg0.transpose() * Rgk).transpose() * (Re0.transpose() * Rek));
    sr += d.angle() * d.angle();
    pe.push_back(r.states[k].p_w_b);
    pg.push_back(truth[k].p_w_b);
  }
  const double n = static_cast<double>(truth.size());
  row->velocity_rmse = std::sqrt(sv / n);
  row->rotation_deg = std::sqrt(sr / n) * 180.0 / M_PI;
  const Similarity3 sim = umeyama_alignment(pe, pg, true);
  row->scale_error = std::abs(sim.scale - 1.0);
  row->scale_error_signed = sim.scale - 1.0;
  const Similarity3 se3 = umeyama_alignment(pe, pg, false);
  double sp = 0.0;
  for (std::size_t k = 0; k < pe.size(); ++k) sp += (se3.apply(pe[k]) - pg[k]).squaredNorm();
  row->position_rmse = std::sqrt(sp / n);
}

double percentile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

JsonValue row_json(const WindowRow& r) {
  JsonValue o = JsonValue::object();
  o.set("window", r.window);
  o.set("t0_s", r.t0_s);
  o.set("excited", r.excited);
  o.set("excitation", r.excitation);
  o.set("method", r.method);
  o.set("outcome", r.outcome);
  o.set("reason", r.reason);
  o.set("gyro_bias_error_pct", r.gyro_bias_error_pct);
  o.set("gyro_bias_error_rad_s", r.gyro_bias_error_rad_s);
  o.set("gyro_bias_angle_deg", r.gyro_bias_angle_deg);
  o.set("gravity_deg", r.gravity_deg);
  o.set("velocity_rmse", r.velocity_rmse);
  o.set("scale_error", r.scale_error);
  o.set("position_rmse", r.position_rmse);
  o.set("rotation_deg", r.rotation_deg);
  o.set("time_ms", r.time_ms);
  o.set("wall_ms", r.wall_ms);
  o.set("scale_error_signed", r.scale_error_signed);
  if (r.predicted) {
    o.set("pred_scale", r.pred_scale);
    o.set("pred_scale_bias", r.pred_scale_bias);
    o.set("pred_scale_noise", r.pred_scale_noise);
    o.set("pred_scale_true_ba", r.pred_scale_true_ba);
    o.set("pred_gravity_deg", r.pred_gravity_deg);
    o.set("pred_gravity_bias_deg", r.pred_gravity_bias_deg);
    o.set("pred_gravity_noise_deg", r.pred_gravity_noise_deg);
    o.set("pred_gravity_true_ba_deg", r.pred_gravity_true_ba_deg);
    JsonValue d = JsonValue::array();
    for (int i = 0; i < 3; ++i) d.push(r.pred_dscale_dba(i));
    o.set("pred_dscale_dba", d);
  }
  if (!r.unchecked_outcome.empty()) {
    o.set("unchecked_outcome", r.unchecked_outcome);
    o.set("unchecked_scale_error", r.unchecked_scale_error);
    o.set("unchecked_scale_signed", r.unchecked_scale_signed);
    o.set("unchecked_gravity_deg", r.unchecked_gravity_deg);
  }
  return o;
}

/// Copies the initializer's error prediction and evaluates it at the true ba.
void fill_prediction(const initial::InitResult& r, const factors::NavState& truth0, double g_norm,
                     WindowRow* row) {
  const initial::ErrorPrediction& p = r.diagnostics.prediction;
  if (!p.valid) return;
  row->predicted = true;
  row->pred_scale = p.scale;
  row->pred_scale_bias = p.scale_bias;
  row->pred_scale_noise = p.scale_noise;
  row->pred_scale_true_ba = p.dscale_dba.dot(truth0.ba);
  row->pred_dscale_dba = p.dscale_dba.transpose();
  row->pred_gravity_deg = p.gravity_deg;
  row->pred_gravity_bias_deg = p.gravity_bias_deg;
  row->pred_gravity_noise_deg = p.gravity_noise_deg;
  // Tangential part of dG at the true ba (direction error to first order).
  const Eigen::Vector3d u = r.diagnostics.gravity_unrefined.normalized();
  const Eigen::Vector3d dG = p.dgravity_dba * truth0.ba;
  row->pred_gravity_true_ba_deg = (dG - u * u.dot(dG)).norm() / g_norm * 180.0 / M_PI;
}

/// Pearson correlation of the finite pairs (NAN with fewer than 3).
double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double sa = 0.0, sb = 0.0, saa = 0.0, sbb = 0.0, sab = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) {
    if (!std::isfinite(a[i]) || !std::isfinite(b[i])) continue;
    sa += a[i];
    sb += b[i];
    saa += a[i] * a[i];
    sbb += b[i] * b[i];
    sab += a[i] * b[i];
    ++n;
  }
  if (n < 3) return NAN;
  const double cov = sab - sa * sb / n;
  const double va = saa - sa * sa / n;
  const double vb = sbb - sb * sb / n;
  return va > 0.0 && vb > 0.0 ? cov / std::sqrt(va * vb) : NAN;
}

}  // namespace

int init_bench_command(const std::vector<std::string>& args) {
  ArgParser parser("init-bench",
                   "Runs the initializers on overlapping windows of a sequence with ground truth\n"
                   "(a window every --step s, --keyframes keyframes about --interval s apart:\n"
                   "the paper's protocol, whatever the config's initializer window is) and\n"
                   "reports, per method, success rate over the excited windows, error\n"
                   "medians/percentiles and time. Every window is counted. --json prints\n"
                   "{methods: {...}, windows: [...]} to stdout.");
  parser.add_value("config", "FILE", "configuration (tracker, IMU noise, initializer options)",
                   true);
  parser.add_value("dataset", "DIR", "EuRoC/ASL folder with state_groundtruth_estimate0", true);
  parser.add_value("method", "M", "drt_tight | drt_loose | sfm | all (default all)");
  parser.add_value("set", "KEY=VALUE", "override a config key", false, true);
  parser.add_value("step", "S", "seconds between window starts (default 0.5)");
  parser.add_value("keyframes", "N", "keyframes per window (default 10)");
  parser.add_value("interval", "S", "target keyframe spacing in s (default 0.22)");
  parser.add_value("check-observability", "on|off",
                   "DRT observability check (default: the initializer "
                   "option check_observability, off)");
  parser.add_flag("json", "print only the JSON object");
  return run_guarded("init-bench", parser, args, [&parser]() {
    for (const std::string& kv : parser.get_all("set")) {
      for (const char* key : {"initializer.window_keyframes", "initializer.keyframe_interval_s"}) {
        if (kv.rfind(std::string(key) + "=", 0) == 0) {
          throw UsageError(std::string("the window geometry comes from --keyframes "
                                       "and --interval, not from --set ") +
                           key);
        }
      }
      // The check applies per method, and init-bench runs the methods of --method.
      if (kv.rfind("initializer.check_observability=", 0) == 0) {
        throw UsageError(
            "the observability check comes from --check-observability on|off, not from --set "
            "initializer.check_observability");
      }
    }
    config::Config cfg = config::load_config(parser.get("config"), parser.get_all("set"));
    std::vector<initial::InitMethod> methods;
    const std::string mname = parser.get("method", "all");
    if (mname == "all") {
      methods = {initial::InitMethod::kDrtTight, initial::InitMethod::kDrtLoose,
                 initial::InitMethod::kSfm};
    } else {
      initial::InitMethod m;
      if (!initial::parse_init_method(mname, &m)) {
        throw UsageError("option '--method' must be drt_tight, drt_loose, sfm or all");
      }
      methods = {m};
    }
    const double step_s = parser.get_double("step", 0.5);
    if (!(step_s >= 0.05 && step_s <= 60.0))
      throw UsageError("option '--step' must be in [0.05, 60] s");
    const long long keyframes = parser.get_int("keyframes", 10);
    if (!(keyframes >= 4 && keyframes <= 30))
      throw UsageError("option '--keyframes' must be in [4, 30]");
    const double interval_s = parser.get_double("interval", 0.22);
    if (!(interval_s >= 0.02 && interval_s <= 2.0))
      throw UsageError("option '--interval' must be in [0.02, 2] s");
    if (parser.has("check-observability")) {
      const std::string v = parser.get("check-observability");
      if (v != "on" && v != "off")
        throw UsageError("option '--check-observability' must be on or off");
      cfg.initializer.check_observability = v == "on";
    }
    cfg.initializer.window_keyframes = static_cast<int>(keyframes);
    cfg.initializer.keyframe_interval_s = interval_s;
    const bool json_only = parser.has("json");

    const datasets::EurocDataset data =
        datasets::EurocDataset::open(parser.get("dataset"), sensor_fallback(cfg));
    data.check_imu_gaps(cfg.imu_max_gap_s);
    if (!data.ground_truth() || data.ground_truth()->size() < 2) {
      throw datasets::InputError(datasets::InputErrorKind::kMissingPath, data.mav0_dir(), 0,
                                 "init-bench needs state_groundtruth_estimate0/data.csv");
    }
    const std::vector<factors::NavState>& gt = *data.ground_truth();
    frontend::CameraCalibration calib = cfg.camera;
    Eigen::Isometry3d T_b_c = cfg.T_b_c;
    if (cfg.camera_source == config::CameraSource::kDataset) {
      calib = data.camera().calib;
      T_b_c = data.camera().T_b_c;
    }
    const std::shared_ptr<const frontend::CameraModel> camera = frontend::make_camera(calib);

    // Track the whole sequence once; keep the published frames.
    cv::setNumThreads(1);
    frontend::FeatureTracker tracker(cfg.tracker, camera,
                                     config::tracker_usable_pixels(cfg, calib.width, calib.height));
    std::vector<frontend::FrameFeatures> frames;
    for (std::size_t i = 0; i < data.images().size(); ++i) {
      const std::int64_t t = data.images()[i].t_ns;
      if (t < data.imu().front().t_ns || t > data.imu().back().t_ns) continue;
      frontend::FrameFeatures f = tracker.track(t, data.load_image(i));
      if (tracker.last_published()) frames.push_back(std::move(f));
    }

    const initial::InitializerOptions& base = cfg.initializer;
    const int nkf = base.window_keyframes;
    const std::int64_t interval_ns =
        static_cast<std::int64_t>(std::llround(base.keyframe_interval_s * 1e9));
    const std::int64_t step_ns = static_cast<std::int64_t>(std::llround(step_s * 1e9));
    std::vector<WindowRow> rows;
    int num_windows = 0;
    if (!frames.empty()) {
      const std::int64_t t_first = frames.front().t_ns;
      const std::int64_t t_last = frames.back().t_ns;
      for (std::int64_t t0 = t_first; t0 + interval_ns * (nkf - 1) <= t_last; t0 += step_ns) {
        const int w = num_windows++;
        WindowRow proto;
        proto.window = w;
        proto.t0_s = 1e-9 * static_cast<double>(t0 - t_first);
        // Keyframes: the published frame nearest to each target time, strictly increasing.
        initial::InitWindow window;
        window.T_b_c = T_b_c;
        window.g_norm = cfg.imu.g_norm;
        std::vector<factors::NavState> truth;
        std::string no_data;
        std::size_t next = 0;
        for (int k = 0; k < nkf && no_data.empty(); ++k) {
          const std::int64_t target = t0 + interval_ns * k;
          auto it = std::lower_bound(
              frames.begin() + static_cast<long>(next), frames.end(), target,
              [](const frontend::FrameFeatures& f, std::int64_t t) { return f.t_ns < t; });
          std::size_t idx = static_cast<std::size_t>(it - frames.begin());
          if (idx > next &&
              (idx == frames.size() || target - frames[idx - 1].t_ns < frames[idx].t_ns - target)) {
            --idx;
          }
          if (idx >= frames.size() || std::llabs(frames[idx].t_ns - target) > interval_ns / 2) {
            no_data = "no frame near a keyframe time";
            break;
          }
          factors::NavState s;
          if (!gt_at(gt, frames[idx].t_ns, &s)) {
            no_data = "no ground truth at a keyframe time";
            break;
          }
          truth.push_back(s);
          window.keyframes.push_back({frames[idx].t_ns, frames[idx].features});
          next = idx + 1;
        }
        if (no_data.empty()) {
          try {
            for (int k = 0; k + 1 < nkf; ++k) {
              window.preint.push_back(factors::ImuPreintegration::from_samples(
                  data.imu(), window.keyframes[k].t_ns, window.keyframes[k + 1].t_ns, cfg.imu,
                  Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
            }
          } catch (const std::exception& e) {
            no_data = std::string("imu: ") + e.what();
          }
        }
        if (no_data.empty()) {
          proto.excitation = initial::window_excitation(window, truth.front().bg);
          proto.excited = proto.excitation >= base.min_excitation;
        }
        for (initial::InitMethod m : methods) {
          WindowRow row = proto;
          row.method = initial::to_string(m);
          if (!no_data.empty()) {
            row.outcome = "no_data";
            row.reason = no_data;
            rows.push_back(row);
            continue;
          }
          initial::InitializerOptions opt = base;
          opt.method = m;
          try {
            const initial::InitResult r = initial::initialize(window, opt);
            row.time_ms = r.diagnostics.cpu_ms;
            row.wall_ms = r.diagnostics.time_ms;
            row.reason = initial::to_string(r.reason);
            fill_prediction(r, truth.front(), window.g_norm, &row);
            if (r.success) {
              fill_errors(r, truth, &row);
              row.outcome = row.scale_error < kMaxScaleError && row.gravity_deg < kMaxGravityDeg
                                ? "success"
                                : "wrong_success";
            } else {
              row.outcome = "failed";
            }
            if (r.reason == initial::InitFailure::kIllConditioned) {
              // What the rejected solve would have given: the check's hindsight.
              initial::InitializerOptions unchecked = opt;
              unchecked.check_observability = false;
              const initial::InitResult u = initial::initialize(window, unchecked);
              if (u.success) {
                WindowRow tmp = row;
                fill_errors(u, truth, &tmp);
                row.unchecked_scale_error = tmp.scale_error;
                row.unchecked_scale_signed = tmp.scale_error_signed;
                row.unchecked_gravity_deg = tmp.gravity_deg;
                row.unchecked_outcome =
                    tmp.scale_error < kMaxScaleError && tmp.gravity_deg < kMaxGravityDeg
                        ? "success"
                        : "wrong_success";
              } else {
                row.unchecked_outcome = "failed";
              }
            }
          } catch (const std::exception& e) {
            row.outcome = "failed";
            row.reason = std::string("error: ") + e.what();
          }
          rows.push_back(row);
        }
      }
    }

    const std::string gt_csv =
        (std::filesystem::path(data.mav0_dir()) / "state_groundtruth_estimate0" / "data.csv")
            .string();
    if (num_windows == 0) {
      std::ostringstream msg;
      msg << "the tracked frames span less than one window (" << nkf << " keyframes "
          << base.keyframe_interval_s << " s apart)";
      throw datasets::InputError(
          datasets::InputErrorKind::kNoData,
          (std::filesystem::path(data.mav0_dir()) / "cam0" / "data.csv").string(), 0, msg.str());
    }
    if (std::all_of(rows.begin(), rows.end(),
                    [](const WindowRow& r) { return r.outcome == "no_data"; })) {
      throw datasets::InputError(datasets::InputErrorKind::kNoData, gt_csv, 0,
                                 "none of the " + std::to_string(num_windows) +
                                     " windows can be evaluated: " + rows.front().reason +
                                     " (ground truth spans [" + std::to_string(gt.front().t_ns) +
                                     ", " + std::to_string(gt.back().t_ns) + "] ns, the frames [" +
                                     std::to_string(frames.front().t_ns) + ", " +
                                     std::to_string(frames.back().t_ns) + "] ns)");
    }

    // Per-method summary.
    JsonValue jmethods = JsonValue::object();
    char buf[512];
    std::string table;
    std::snprintf(buf, sizeof(buf), "%-10s %7s %7s %7s %7s %7s %7s %8s %8s %8s %8s %8s %8s %8s\n",
                  "method", "windows", "excited", "success", "rate", "wrong", "illcond", "grav50",
                  "grav90", "scale50", "scale90", "bg%50", "vel50", "ms50");
    table += buf;
    for (initial::InitMethod m : methods) {
      const std::string name = initial::to_string(m);
      int windows = 0, excited = 0, successes = 0, wrong = 0, claimed_unexcited = 0,
          rejected_low = 0, rejected_ill = 0, ill_would_succeed = 0, ill_would_be_wrong = 0,
          covered = 0, solved = 0;
      // Predicted vs actual over every solved excited window (claimed or rejected by the check).
      std::vector<double> pred_true, actual_signed, pred_bound, actual_abs;
      std::vector<double> grav, scale, bias, bias_abs, bias_angle, vel, pos, rot, time_ms, wall_ms;
      std::map<std::string, int> reasons;
      for (const WindowRow& r : rows) {
        if (r.method != name) continue;
        ++windows;
        if (std::isfinite(r.time_ms)) time_ms.push_back(r.time_ms);
        if (std::isfinite(r.wall_ms)) wall_ms.push_back(r.wall_ms);
        if (r.outcome == "failed") ++reasons[r.reason];
        if (r.reason == "low_excitation") ++rejected_low;
        if (!r.excited) {
          if (r.outcome == "success" || r.outcome == "wrong_success") ++claimed_unexcited;
          continue;
        }
        ++excited;
        if (r.reason == "ill_conditioned") {
          ++rejected_ill;
          if (r.unchecked_outcome == "success") ++ill_would_succeed;
          if (r.unchecked_outcome == "wrong_success") ++ill_would_be_wrong;
        }
        const double act =
            std::isfinite(r.scale_error_signed) ? r.scale_error_signed : r.unchecked_scale_signed;
        if (r.predicted && std::isfinite(act)) {
          pred_true.push_back(r.pred_scale_true_ba);
          actual_signed.push_back(act);
          pred_bound.push_back(r.pred_scale);
          actual_abs.push_back(std::abs(act));
          ++solved;
          if (std::abs(act) <= r.pred_scale) ++covered;
        }
        if (r.outcome == "success") ++successes;
        if (r.outcome == "wrong_success") ++wrong;
        if (r.outcome == "success" || r.outcome == "wrong_success") {
          grav.push_back(r.gravity_deg);
          scale.push_back(r.scale_error);
          bias.push_back(r.gyro_bias_error_pct);
          bias_abs.push_back(r.gyro_bias_error_rad_s);
          bias_angle.push_back(r.gyro_bias_angle_deg);
          vel.push_back(r.velocity_rmse);
          pos.push_back(r.position_rmse);
          rot.push_back(r.rotation_deg);
        }
      }
      const double rate = excited > 0 ? static_cast<double>(successes) / excited : NAN;
      JsonValue o = JsonValue::object();
      o.set("windows", windows);
      o.set("excited_windows", excited);
      o.set("successes", successes);
      o.set("success_rate", rate);
      o.set("wrong_successes", wrong);
      o.set("claimed_on_unexcited", claimed_unexcited);
      o.set("rejected_low_excitation", rejected_low);
      o.set("rejected_ill_conditioned", rejected_ill);
      o.set("ill_conditioned_unchecked_success", ill_would_succeed);
      o.set("ill_conditioned_unchecked_wrong", ill_would_be_wrong);
      o.set("success_rate_of_claims",
            successes + wrong > 0 ? static_cast<double>(successes) / (successes + wrong) : NAN);
      o.set("success_rate_not_ill_conditioned",
            excited - rejected_ill > 0 ? static_cast<double>(successes) / (excited - rejected_ill)
                                       : NAN);
      o.set("predicted_windows", solved);
      o.set("corr_pred_true_ba_vs_actual_scale", correlation(pred_true, actual_signed));
      o.set("corr_pred_bound_vs_abs_scale", correlation(pred_bound, actual_abs));
      o.set("pred_bound_covers_actual_scale",
            solved > 0 ? static_cast<double>(covered) / solved : NAN);
      o.set("median_gravity_deg", percentile(grav, 0.5));
      o.set("p90_gravity_deg", percentile(grav, 0.9));
      o.set("median_scale_error", percentile(scale, 0.5));
      o.set("p90_scale_error", percentile(scale, 0.9));
      o.set("median_gyro_bias_error_pct", percentile(bias, 0.5));
      o.set("p90_gyro_bias_error_pct", percentile(bias, 0.9));
      o.set("median_gyro_bias_error_rad_s", percentile(bias_abs, 0.5));
      o.set("median_gyro_bias_angle_deg", percentile(bias_angle, 0.5));
      o.set("median_velocity_rmse", percentile(vel, 0.5));
      o.set("median_position_rmse", percentile(pos, 0.5));
      o.set("median_rotation_deg", percentile(rot, 0.5));
      o.set("median_time_ms", percentile(time_ms, 0.5));
      o.set("p90_time_ms", percentile(time_ms, 0.9));
      o.set("median_wall_ms", percentile(wall_ms, 0.5));
      JsonValue jr = JsonValue::object();
      for (const auto& [k, v] : reasons) jr.set(k, v);
      o.set("failures", jr);
      jmethods.set(name, o);
      std::snprintf(buf, sizeof(buf),
                    "%-10s %7d %7d %7d %6.1f%% %7d %7d %8.3f %8.3f %8.4f %8.4f %8.2f %8.4f %8.3f\n",
                    name.c_str(), windows, excited, successes, 100.0 * rate, wrong, rejected_ill,
                    percentile(grav, 0.5), percentile(grav, 0.9), percentile(scale, 0.5),
                    percentile(scale, 0.9), percentile(bias, 0.5), percentile(vel, 0.5),
                    percentile(time_ms, 0.5));
      table += buf;
    }
    JsonValue json = JsonValue::object();
    json.set("dataset", parser.get("dataset"));
    json.set("config", parser.get("config"));
    json.set("tracker_mask",
             cfg.tracker_mask.file.empty() ? JsonValue() : JsonValue(cfg.tracker_mask.file));
    json.set("tracker_mask_ignores",
             cfg.tracker_mask.file.empty()
                 ? JsonValue()
                 : JsonValue(config::mask_ignores_name(cfg.tracker_mask.ignores)));
    json.set("window_step_s", step_s);
    json.set("window_keyframes", nkf);
    json.set("keyframe_interval_s", base.keyframe_interval_s);
    json.set("min_excitation", base.min_excitation);
    json.set("check_observability", base.check_observability);
    // The methods the check applies to: DRT solves that hold the accelerometer bias at zero.
    JsonValue checked = JsonValue::array();
    for (const initial::InitMethod m : methods) {
      if (base.check_observability && base.observability_check_applies(m)) {
        checked.push(initial::to_string(m));
      }
    }
    json.set("check_observability_applies_to", checked);
    json.set("acc_bias_bound", base.acc_bias_bound);
    json.set("max_predicted_scale_error", base.max_predicted_scale_error);
    json.set("max_predicted_gravity_deg", base.max_predicted_gravity_deg);
    json.set("num_windows", num_windows);
    json.set("methods", jmethods);
    JsonValue jw = JsonValue::array();
    for (const WindowRow& r : rows) jw.push(row_json(r));
    json.set("windows", jw);
    if (json_only) {
      std::cout << json.dump(2) << '\n';
    } else {
      std::cout << "init-bench: " << parser.get("dataset") << "\n  " << num_windows
                << " windows (every " << step_s << " s, " << nkf << " keyframes ~"
                << base.keyframe_interval_s << " s apart), " << frames.size()
                << " tracked frames; success = scale error < 10 % and gravity < 3 deg\n\n"
                << table
                << "\n  rate = successes / excited windows; grav [deg], scale [-], bg% [%], vel "
                   "[m/s] over claimed successes on excited windows; ms = CPU time of initialize() "
                   "over all attempts\n";
      for (const initial::InitMethod m : methods) {
        if (!base.check_observability || base.observability_check_applies(m)) continue;
        std::cout << "  the observability check does not apply to " << initial::to_string(m)
                  << (m == initial::InitMethod::kSfm
                          ? " (no DRT solve)\n"
                          : " while it estimates the accelerometer bias (--set "
                            "initializer.estimate_acc_bias=false for the paper's form)\n");
      }
    }
    return 0;
  });
}

}  // namespace vins::app
