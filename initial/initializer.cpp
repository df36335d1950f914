#include "initial/initializer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "factors/cpu_clock.h"
#include "factors/rotation.h"
#include "initial/drt_velocity_gravity.h"
#include "initial/gyro_bias_drt.h"
#include "initial/sfm_initializer.h"
#include "initial/window_data.h"

namespace vins::initial {

std::string to_string(InitFailure reason) {
  switch (reason) {
    case InitFailure::kNone:
      return "none";
    case InitFailure::kLowExcitation:
      return "low_excitation";
    case InitFailure::kTooFewFeatures:
      return "too_few_features";
    case InitFailure::kImplausibleScale:
      return "implausible_scale";
    case InitFailure::kImplausibleGravity:
      return "implausible_gravity";
    case InitFailure::kNotConverged:
      return "not_converged";
    case InitFailure::kIllConditioned:
      return "ill_conditioned";
  }
  return "unknown";
}

namespace {

using factors::thread_cpu_ms;

double excitation_of(const std::vector<ImuInterval>& intervals,
                     const std::vector<Eigen::Matrix3d>& R_0k) {
  if (intervals.size() < 2) return 0.0;
  std::vector<Eigen::Vector3d> a;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < intervals.size(); ++k) {
    if (!(intervals[k].dt > 0.0)) continue;
    a.push_back(R_0k[k] * intervals[k].beta / intervals[k].dt);
    mean += a.back();
  }
  if (a.size() < 2) return 0.0;
  mean /= static_cast<double>(a.size());
  double var = 0.0;
  for (const auto& v : a) var += (v - mean).squaredNorm();
  return std::sqrt(var / static_cast<double>(a.size() - 1));
}

double median_parallax_deg(const std::map<std::uint64_t, Track>& tracks,
                           const std::vector<Eigen::Matrix3d>& R_0k) {
  std::vector<double> angles;
  for (const auto& [id, t] : tracks) {
    if (t.size() < 2) continue;
    const Eigen::Vector3d a = R_0k[t.front().frame] * t.front().bearing_b;
    const Eigen::Vector3d b = R_0k[t.back().frame] * t.back().bearing_b;
    angles.push_back(factors::angle_between_deg(a, b));
  }
  if (angles.empty()) return 0.0;
  std::nth_element(angles.begin(), angles.begin() + angles.size() / 2, angles.end());
  return angles[angles.size() / 2];
}

DrtGyroCost gyro_cost_of(const std::map<std::uint64_t, Track>& tracks,
                         const std::vector<ImuInterval>& intervals,
                         const InitializerOptions& options) {
  return DrtGyroCost(build_gyro_pairs(tracks, intervals, options.min_pair_features),
                     options.gyro_robust_scale);
}

InitResult fail(InitResult r, InitFailure reason) {
  r.success = false;
  r.reason = reason;
  r.states.clear();
  r.landmarks_w.clear();
  return r;
}

}  // namespace

double window_excitation(const InitWindow& window, const Eigen::Vector3d& bg) {
  const auto intervals = make_intervals(window, bg);
  return excitation_of(intervals, chain_rotations(intervals));
}

std::optional<GyroBiasResult> window_gyro_bias(const InitWindow& window,
                                               const InitializerOptions& options) {
  const int n = static_cast<int>(window.keyframes.size());
  if (n < 3 || static_cast<int>(window.preint.size()) != n - 1)
    throw std::invalid_argument(
        "window_gyro_bias: needs >= 3 keyframes and one preintegration per gap");
  const DrtGyroCost cost =
      gyro_cost_of(make_tracks(window), make_intervals(window, Eigen::Vector3d::Zero()), options);
  if (cost.num_pairs() < n - 1) return std::nullopt;
  return solve_gyro_bias_drt(cost, options.gyro_max_iterations);
}

InitResult initialize(const InitWindow& window, const InitializerOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = thread_cpu_ms();
  const auto errors = options.validate();
  if (!errors.empty()) throw std::invalid_argument("initializer options: " + errors.front());
  const int n = static_cast<int>(window.keyframes.size());
  if (n < 3 || static_cast<int>(window.preint.size()) != n - 1) {
    throw std::invalid_argument(
        "initialization window needs >= 3 keyframes and one preintegration per gap");
  }
  InitResult result;
  auto finish = [&](InitResult r, InitFailure reason) {
    r = reason == InitFailure::kNone ? r : fail(std::move(r), reason);
    r.success = reason == InitFailure::kNone;
    r.reason = reason;
    r.diagnostics.time_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    r.diagnostics.cpu_ms = thread_cpu_ms() - cpu_start;
    return r;
  };

  const auto tracks = make_tracks(window);
  const auto t_s = relative_times(window);
  int seen3 = 0;
  for (const auto& [id, t] : tracks) seen3 += t.size() >= 3 ? 1 : 0;
  result.diagnostics.num_features = seen3;
  if (seen3 < options.min_features) return finish(result, InitFailure::kTooFewFeatures);

  const Eigen::Vector3d p_b_c = window.T_b_c.translation();
  DrtSolveParams params;
  params.g_norm = window.g_norm;
  params.max_gravity_error = options.max_gravity_error;
  params.min_ray_sine = std::sin(options.min_feature_angle_deg * M_PI / 180.0);
  params.min_features = options.min_features;
  params.estimate_acc_bias = options.estimate_acc_bias && options.method == InitMethod::kDrtTight;
  params.acc_bias_prior = options.acc_bias_prior;
  params.acc_bias_bound = options.acc_bias_bound;

  // DRT gyro bias: rotation only (no accelerometer, no translation needed). The sfm baseline
  // uses it only for the excitation check below and estimates its own bias.
  const auto intervals0 = make_intervals(window, Eigen::Vector3d::Zero());
  const DrtGyroCost cost = gyro_cost_of(tracks, intervals0, options);
  result.diagnostics.num_pairs = cost.num_pairs();
  if (cost.num_pairs() < n - 1) return finish(result, InitFailure::kTooFewFeatures);
  const GyroBiasResult gb = solve_gyro_bias_drt(cost, options.gyro_max_iterations);
  result.diagnostics.gyro_cost_initial = gb.initial_cost;
  result.diagnostics.gyro_cost_final = gb.final_cost;
  const bool drt_bias_ok =
      gb.converged && gb.bg.allFinite() && gb.bg.norm() <= options.max_gyro_bias;
  const Eigen::Vector3d bg_drt = drt_bias_ok ? gb.bg : Eigen::Vector3d::Zero();
  const auto intervals_drt = make_intervals(window, bg_drt);
  const auto R_drt = chain_rotations(intervals_drt);

  // Excitation, before any velocity/gravity/scale solve: with bias-corrected rotations the
  // spread of the mean accelerations is not inflated by gyro drift.
  result.diagnostics.excitation = excitation_of(intervals_drt, R_drt);
  result.diagnostics.parallax_deg = median_parallax_deg(tracks, R_drt);
  if (result.diagnostics.excitation < options.min_excitation)
    return finish(result, InitFailure::kLowExcitation);

  VelocityGravityResult vg;
  std::vector<Eigen::Matrix3d> R_0k;
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();
  if (options.method == InitMethod::kSfm) {
    const SfmOutput sfm = run_sfm_initializer(window, tracks, intervals0, options);
    result.diagnostics.gravity_unrefined = sfm.vg.G_unconstrained;
    result.diagnostics.scale_unrefined = sfm.vg.scale_unconstrained;
    result.bg = sfm.bg;
    if (sfm.reason != InitFailure::kNone) return finish(result, sfm.reason);
    vg = sfm.vg;
    R_0k = sfm.R_0k;
    bg = sfm.bg;
  } else {
    bg = bg_drt;
    result.bg = gb.bg;
    if (!drt_bias_ok) return finish(result, InitFailure::kNotConverged);
    R_0k = R_drt;
    vg = options.method == InitMethod::kDrtTight
             ? solve_drt_tight(tracks, intervals_drt, R_0k, t_s, p_b_c, params)
             : solve_drt_loose(tracks, intervals_drt, R_0k, p_b_c, params);
    result.diagnostics.gravity_unrefined = vg.G_unconstrained;
    result.diagnostics.scale_unrefined = vg.scale_unconstrained;
    result.diagnostics.num_constraints = vg.num_constraints;
    result.diagnostics.prediction = vg.prediction;
    if (vg.reason != InitFailure::kNone) return finish(result, vg.reason);
    // Observability: the solve is only claimed when the window determines scale and gravity
    // to within the limits whatever the (unmodelled) accelerometer bias up to the bound is.
    if (options.check_observability && vg.prediction.valid &&
        (vg.prediction.scale > options.max_predicted_scale_error ||
         vg.prediction.gravity_deg > options.max_predicted_gravity_deg))
      return finish(result, InitFailure::kIllConditioned);
  }
  result.scale = vg.scale;
  for (const auto& v : vg.v_b0) {
    if (!v.allFinite() || v.norm() > options.max_speed)
      return finish(result, InitFailure::kImplausibleScale);
  }

  // Gravity-aligned world: R_w_0 G = (0, 0, g), first yaw 0, first position 0.
  Eigen::Matrix3d R_w_0 = factors::rotation_between(vg.G.normalized(), Eigen::Vector3d::UnitZ());
  const double yaw = factors::yaw_of(R_w_0);
  R_w_0 = Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_w_0;
  result.states.resize(n);
  for (int k = 0; k < n; ++k) {
    factors::NavState& s = result.states[k];
    s.t_ns = window.keyframes[k].t_ns;
    s.p_w_b = R_w_0 * (vg.p_b0[k] - vg.p_b0[0]);
    s.q_w_b = Eigen::Quaterniond(R_w_0 * R_0k[k]).normalized();
    s.v_w_b = R_w_0 * vg.v_b0[k];
    s.ba = vg.ba;
    s.bg = bg;
  }

  // Triangulate every feature seen at least twice with the metric poses.
  int good3 = 0;
  for (const auto& [id, t] : tracks) {
    if (t.size() < 2) continue;
    std::vector<Eigen::Vector3d> centres;
    std::vector<Eigen::Vector3d> dirs;
    for (const auto& o : t) {
      const factors::NavState& s = result.states[o.frame];
      const Eigen::Matrix3d R = s.q_w_b.toRotationMatrix();
      centres.push_back(s.p_w_b + R * p_b_c);
      dirs.push_back(R * o.bearing_b);
    }
    Eigen::Vector3d X;
    if (triangulate_rays(centres, dirs, &X)) {
      result.landmarks_w[id] = X;
      if (t.size() >= 3) ++good3;
    }
  }
  if (good3 < options.min_features) return finish(result, InitFailure::kTooFewFeatures);
  return finish(result, InitFailure::kNone);
}

}  // namespace vins::initial
