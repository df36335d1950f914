// The estimator on exact tracks, and the KLT tracks' drift measured against them.
//
// Exact tracks (datasets::SimExactTracks) keep the KLT tracker's ids and lifetimes on a rendered
// `vins sim` figure8, but each observation is the exact projection of the landmark under the
// track's first pixel. An observation is dropped where that landmark is hidden, and so is the
// rest of a track once the KLT position is more than 3 px away from it (lost, or sliding on a
// T-junction).
//
// What this separates: on the frame-to-frame KLT tracks figure8's time offset ended 0.9-1.3 ms
// off and the trajectory was shrunk by 0.5 %; on exact tracks the same estimator recovers td
// within 0.2 ms with a scale within 0.05 %. Those errors came from the tracks' drift (measured
// below, with and without the tracker's affine refinement that now removes most of it), not
// from the estimator's model (initial/CALIBRATION.md).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "app/evaluation.h"
#include "config/config.h"
#include "datasets/sim_exact_tracks.h"
#include "datasets/simulator.h"
#include "estimator/estimator.h"
#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"

namespace vins {
namespace {

constexpr double kTrueTimeOffsetS = 0.005;
constexpr double kLostTrackPx = 3.0;
constexpr double kWhiteNoisePx = 0.3;

/// Statistics of the KLT positions minus the exact ones.
struct Drift {
  std::vector<double> step;  ///< |change of the drift| from one image to the next [px]
  double sum_age20 = 0.0;    ///< sum of |drift| over observations 20-24 images old [px]
  int count_age20 = 0;
  double sum_e_v = 0.0;  ///< sum of drift . image velocity [px^2/s]
  double sum_v_v = 0.0;  ///< sum of |image velocity|^2 [px^2/s^2]
};

/// A tracker's observations compared with the exact ones (datasets::SimExactTracks), image by
/// image.
class TrackComparison {
 public:
  TrackComparison(const datasets::Simulator& sim, const frontend::TrackerOptions& options)
      : sim_(sim),
        tracker_(options, frontend::make_camera(sim.options().camera)),
        exact_(sim, kLostTrackPx) {}

  /// Tracks image i; returns the exact observations of the tracks.
  frontend::FrameFeatures track(std::size_t i, const cv::Mat& image) {
    const frontend::FrameFeatures f = tracker_.track(sim_.frames()[i].stamp_ns, image);
    tracked_.push_back(f);
    const frontend::FrameFeatures exact = exact_.replace(f);
    std::map<std::uint64_t, Eigen::Vector2d> tracked_uv;
    for (const frontend::FeatureObservation& o : f.features) tracked_uv[o.id] = o.uv;
    current_.clear();
    const double dt = 1.0 / sim_.options().cam_rate_hz;
    for (const frontend::FeatureObservation& o : exact.features) {
      const Eigen::Vector2d e = tracked_uv.at(o.id) - o.uv;
      if (o.track_length >= 20 && o.track_length < 25) {
        drift_.sum_age20 += e.norm();
        ++drift_.count_age20;
      }
      const auto p = previous_.find(o.id);
      if (p != previous_.end()) {
        drift_.step.push_back((e - p->second.second).norm());
        const Eigen::Vector2d v = (o.uv - p->second.first) / dt;
        drift_.sum_e_v += e.dot(v);
        drift_.sum_v_v += v.squaredNorm();
      }
      current_[o.id] = {o.uv, e};
    }
    previous_.swap(current_);
    return exact;
  }

  const Drift& drift() const { return drift_; }
  /// The tracker's own output, per image so far.
  const std::vector<frontend::FrameFeatures>& tracked() const { return tracked_; }

 private:
  const datasets::Simulator& sim_;
  frontend::FeatureTracker tracker_;
  datasets::SimExactTracks exact_;
  std::map<std::uint64_t, std::pair<Eigen::Vector2d, Eigen::Vector2d>> previous_, current_;
  Drift drift_;
  std::vector<frontend::FrameFeatures> tracked_;
};

struct Sequence {
  std::unique_ptr<datasets::Simulator> sim;
  std::vector<frontend::FrameFeatures> exact;  // one per image, from the default tracker
  std::vector<frontend::FrameFeatures> noisy;  // the same with 0.3 px of white noise
  Drift drift;                                 // of the default tracker
  Drift drift_lk_only;                         // of the same tracker without the refinement
};

std::string config_path() { return std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml"; }

/// The figure8 sequence (20 s, EuRoC IMU noise, td = +5 ms) tracked once for all tests.
const Sequence& sequence() {
  static const Sequence s = [] {
    Sequence out;
    datasets::SimOptions options;
    options.trajectory = "figure8";
    options.duration_s = 20.0;
    options.seed = 1;
    options.time_offset_s = kTrueTimeOffsetS;
    out.sim = std::make_unique<datasets::Simulator>(options);
    const datasets::Simulator& sim = *out.sim;
    const config::Config cfg = config::load_config(config_path());
    frontend::TrackerOptions lk_only = cfg.tracker;
    lk_only.affine_refinement = false;
    TrackComparison refined(sim, cfg.tracker), unrefined(sim, lk_only);
    for (std::size_t i = 0; i < sim.frames().size(); ++i) {
      const cv::Mat image = sim.render_frame(i);
      out.exact.push_back(refined.track(i, image));
      unrefined.track(i, image);
    }
    datasets::SimExactTracks noisy(sim, kLostTrackPx, kWhiteNoisePx);
    for (const frontend::FrameFeatures& f : refined.tracked())
      out.noisy.push_back(noisy.replace(f));
    out.drift = refined.drift();
    out.drift_lk_only = unrefined.drift();
    return out;
  }();
  return s;
}

struct RunResult {
  double ate_m = 0.0;       ///< position RMSE after the 4-DoF alignment [m]
  double sim3_scale = 0.0;  ///< scale of the 7-DoF alignment [-]
  double td_s = 0.0;        ///< final time offset [s]
  bool td_released = false;
  std::size_t poses = 0;
};

/// The `vins run` loop over the exact tracks (or their noisy version), with the simulation's
/// config and `overrides`.
RunResult run_estimator(const std::vector<std::string>& overrides, bool noisy = false) {
  const Sequence& s = sequence();
  const datasets::Simulator& sim = *s.sim;
  const config::Config cfg = config::load_config(config_path(), overrides);
  estimator::Estimator est(cfg.estimator, cfg.initializer, cfg.imu, sim.T_b_c(),
                           sim.options().camera.intrinsics[0]);
  const estimator::CalibrationOptions& calib = cfg.estimator.calibration;
  const auto td_ns = static_cast<std::int64_t>(std::llround(calib.time_offset_s * 1e9));
  const std::int64_t ahead_ns =
      calib.time_offset == estimator::TimeOffsetMode::kEstimate
          ? static_cast<std::int64_t>(std::llround(calib.time_offset_range_s * 1e9))
          : 0;
  const std::vector<factors::ImuSample>& imu = sim.imu();
  std::vector<factors::NavState> estimate;
  std::size_t next_imu = 0;
  for (const frontend::FrameFeatures& f : noisy ? s.noisy : s.exact) {
    const std::int64_t t_imu = f.t_ns + td_ns;
    if (t_imu < imu.front().t_ns || t_imu > imu.back().t_ns) continue;
    while (next_imu < imu.size() && (next_imu == 0 || imu[next_imu - 1].t_ns < t_imu + ahead_ns)) {
      est.add_imu(imu[next_imu++]);
    }
    const estimator::FrameResult r = est.add_frame(f);
    if (!r.state) continue;
    factors::NavState state = *r.state;
    state.t_ns = f.t_ns + static_cast<std::int64_t>(std::llround(est.time_offset_s() * 1e9));
    if (!estimate.empty() && state.t_ns <= estimate.back().t_ns) {
      state.t_ns = estimate.back().t_ns + 1;
    }
    estimate.push_back(state);
  }
  std::vector<factors::NavState> truth;
  for (const datasets::SimFrame& fr : sim.frames()) truth.push_back(sim.true_state(fr.capture_ns));
  const app::Association a = app::associate(truth, estimate, 0.01);
  std::vector<Eigen::Vector3d> est_p, true_p;
  for (std::size_t k = 0; k < a.gt_index.size(); ++k) {
    est_p.push_back(estimate[a.est_index[k]].p_w_b);
    true_p.push_back(truth[a.gt_index[k]].p_w_b);
  }
  RunResult out;
  out.poses = est_p.size();
  if (est_p.size() < 3) return out;
  const app::Similarity3 S = app::pos_yaw_alignment(est_p, true_p);
  double sum2 = 0.0;
  for (std::size_t k = 0; k < est_p.size(); ++k)
    sum2 += (S.apply(est_p[k]) - true_p[k]).squaredNorm();
  out.ate_m = std::sqrt(sum2 / static_cast<double>(est_p.size()));
  out.sim3_scale = app::umeyama_alignment(est_p, true_p, true).scale;
  out.td_s = est.time_offset_s();
  out.td_released = est.time_offset_released_ns().has_value();
  return out;
}

struct DriftSummary {
  double p50 = 0.0, p90 = 0.0;  ///< of the per-image change [px]
  double age20 = 0.0;           ///< mean |drift| 20-24 images after the start [px]
  double lag_s = 0.0;           ///< drift = -lag * image velocity, least squares [s]
};

DriftSummary summarize(const Drift& d, const char* name) {
  EXPECT_GE(d.step.size(), 40000u) << name;
  EXPECT_GE(d.count_age20, 2000) << name;
  std::vector<double> step = d.step;
  std::sort(step.begin(), step.end());
  DriftSummary out;
  out.p50 = step[step.size() / 2];
  out.p90 = step[step.size() * 9 / 10];
  out.age20 = d.sum_age20 / std::max(1, d.count_age20);
  // A constant lag would look like a time offset.
  out.lag_s = -d.sum_e_v / d.sum_v_v;
  std::printf(
      "%s: drift per image p50 %.4f px, p90 %.4f px; |drift| at 20-24 images %.3f px; "
      "lag %.3f ms\n",
      name, out.p50, out.p90, out.age20, 1e3 * out.lag_s);
  return out;
}

TEST(ExactTracks, KltDriftAgainstTheTruth) {
  const DriftSummary refined = summarize(sequence().drift, "refined");
  const DriftSummary lk_only = summarize(sequence().drift_lk_only, "LK only");
  // Measured (seed 1, 20 s): LK only p50 0.044 px, p90 0.110 px, 0.56 px at 20-24 images
  // (0.67 px with the former 21 px window and epsilon 0.003); with the affine refinement
  // 0.021 px, 0.075 px and 0.15 px (the same with failed tracks ended or re-anchored). No lag
  // in either (-0.05 to -0.11 ms).
  EXPECT_LT(lk_only.age20, 0.9);
  EXPECT_LT(refined.p50, 0.03);
  EXPECT_LT(refined.p90, 0.1);
  EXPECT_LT(refined.age20, 0.3);
  EXPECT_LT(refined.age20, 0.5 * lk_only.age20);
  EXPECT_LT(std::abs(refined.lag_s), 0.0005);
  EXPECT_LT(std::abs(lk_only.lag_s), 0.0005);
}

TEST(ExactTracks, TheEstimatorIsAccurateWithTheTrueCalibration) {
  const RunResult r = run_estimator({"calibration.time_offset_s=0.005"});
  std::printf("exact tracks, td fixed at the truth: %zu poses, ATE %.2f cm, sim3 scale %.4f\n",
              r.poses, 100.0 * r.ate_m, r.sim3_scale);
  ASSERT_GE(r.poses, 350u);
  // Measured 0.54 cm and 1.0005 (the KLT tracks of `vins run`: 1.43 cm and 0.995).
  EXPECT_LT(r.ate_m, 0.008);
  EXPECT_NEAR(r.sim3_scale, 1.0, 0.002);
}

TEST(ExactTracks, TheEstimatorRecoversTheTimeOffset) {
  const RunResult r = run_estimator({"calibration.time_offset=estimate"});
  std::printf("exact tracks, td estimated from 0: %zu poses, ATE %.2f cm, td %.3f ms\n", r.poses,
              100.0 * r.ate_m, 1e3 * r.td_s);
  ASSERT_GE(r.poses, 350u);
  EXPECT_TRUE(r.td_released);
  // Measured +5.02 ms and 0.52 cm with the predicted velocities (twelfth session; +4.91 ms and
  // 0.53 cm with velocities differenced from the tracks, +4.81 ms before the tenth session).
  EXPECT_NEAR(r.td_s, kTrueTimeOffsetS, 0.0004);
  EXPECT_LT(r.ate_m, 0.010);
}

TEST(ExactTracks, TrackNoiseDoesNotBiasTheTimeOffset) {
  // White noise of 0.3 px on every observation, as real KLT tracks have. Velocities differenced
  // from the tracks carried that noise and pulled td far off: -25 to -29 ms on 8 s of figure8
  // (initial/CALIBRATION.md); the velocities predicted from the states carry none of it.
  // Measured +5.35 ms, ATE 0.64 cm against 0.62 cm with td fixed at the truth (Cauchy loss;
  // +5.43 ms, 0.62 / 0.60 cm with Huber).
  const RunResult fixed = run_estimator({"calibration.time_offset_s=0.005"}, true);
  const RunResult r = run_estimator({"calibration.time_offset=estimate"}, true);
  std::printf(
      "0.3 px noise: td fixed at the truth ATE %.2f cm; td estimated from 0: %.3f ms, "
      "ATE %.2f cm\n",
      100.0 * fixed.ate_m, 1e3 * r.td_s, 100.0 * r.ate_m);
  ASSERT_GE(r.poses, 350u);
  EXPECT_TRUE(r.td_released);
  EXPECT_NEAR(r.td_s, kTrueTimeOffsetS, 0.0005);
  EXPECT_LT(r.ate_m, 1.2 * fixed.ate_m);
}

}  // namespace
}  // namespace vins
