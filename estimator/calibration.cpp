#include "estimator/calibration.h"

#include <cmath>
#include <map>
#include <stdexcept>

#include "factors/rotation.h"

namespace vins::estimator {

HandEyeBootstrap::HandEyeBootstrap(int pair_depth, const initial::ExtrinsicRotationOptions& options)
    : pair_depth_(pair_depth), calibrator_(options) {
  if (pair_depth < 1) throw std::invalid_argument("HandEyeBootstrap: pair_depth must be >= 1");
}

int HandEyeBootstrap::add_keyframe(const std::vector<frontend::FeatureObservation>& features,
                                   const factors::ImuPreintegration* from_previous) {
  if (from_previous == nullptr) keyframes_.clear();
  Keyframe kf;
  kf.features = features;
  if (from_previous != nullptr) {
    kf.gamma_from_previous = from_previous->gamma();
    kf.dgamma_dbg_from_previous = from_previous->jacobian().block<3, 3>(3, 12);
  }
  std::map<std::uint64_t, Eigen::Vector2d> current;
  for (const frontend::FeatureObservation& o : features) current[o.id] = o.xy;

  int added = 0;
  // Walk back over the previous keyframes, chaining the gyro rotation and its bias Jacobian:
  // gamma_{a,k} = gamma_{a,k-1} gamma_{k-1,k}, J_{a,k} = R_{k-1,k}^T J_{a,k-1} + J_{k-1,k}
  // (right perturbation, gamma(bg) ~ gamma Exp(J bg)); built here from the newest side.
  Eigen::Quaterniond gamma = Eigen::Quaterniond::Identity();
  Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
  const Keyframe* later = &kf;
  for (int back = 1; back <= pair_depth_ && back <= static_cast<int>(keyframes_.size()); ++back) {
    // Prepend the interval (earlier -> later): gamma' = g gamma, J' = R(gamma)^T J_g + J.
    const Eigen::Quaterniond g = later->gamma_from_previous;
    J = gamma.toRotationMatrix().transpose() * later->dgamma_dbg_from_previous + J;
    gamma = (g * gamma).normalized();
    const Keyframe& earlier = keyframes_[keyframes_.size() - static_cast<std::size_t>(back)];
    later = &earlier;

    std::vector<Eigen::Vector2d> xy_k, xy_k1;
    for (const frontend::FeatureObservation& o : earlier.features) {
      const auto it = current.find(o.id);
      if (it == current.end()) continue;
      xy_k.push_back(o.xy);
      xy_k1.push_back(it->second);
    }
    const std::optional<Eigen::Quaterniond> q_c =
        initial::relative_rotation_from_points(xy_k, xy_k1);
    if (!q_c) {
      ++visual_failures_;
      continue;
    }
    calibrator_.add_pair(*q_c, gamma, J);
    ++added;
  }
  keyframes_.push_back(std::move(kf));
  while (static_cast<int>(keyframes_.size()) > pair_depth_) keyframes_.pop_front();

  if (!converged_ && calibrator_.q_b_c()) {
    recent_.push_back(*calibrator_.q_b_c());
    while (static_cast<int>(recent_.size()) > kStableKeyframes) recent_.pop_front();
    bool stable = calibrator_.converged() && static_cast<int>(recent_.size()) == kStableKeyframes;
    for (const Eigen::Quaterniond& q : recent_) {
      stable = stable && factors::rotation_angle_deg(q, recent_.back()) <= kStableDeg;
    }
    converged_ = stable;
  }
  return added;
}

bool CalibrationHistory::close(const CalibrationSample& a, const CalibrationSample& b,
                               const SettleTest& test) {
  if (test.extrinsic) {
    if (factors::rotation_angle_deg(a.T_b_c.linear(), b.T_b_c.linear()) > test.rotation_deg)
      return false;
    if ((a.T_b_c.translation() - b.T_b_c.translation()).norm() > test.translation_m) return false;
  }
  if (test.time_offset && std::abs(a.td_s - b.td_s) > test.time_offset_s) return false;
  return true;
}

const CalibrationSample* CalibrationHistory::last_with_extrinsic_sigma() const {
  for (auto it = samples_.rbegin(); it != samples_.rend(); ++it) {
    if (it->sigma && it->sigma->translation_m && it->sigma->rotation_rad) return &*it;
  }
  return nullptr;
}

const CalibrationSample* CalibrationHistory::last_with_time_offset_sigma() const {
  for (auto it = samples_.rbegin(); it != samples_.rend(); ++it) {
    if (it->sigma && it->sigma->time_offset_s) return &*it;
  }
  return nullptr;
}

std::optional<std::int64_t> CalibrationHistory::settled_at(const SettleTest& test) const {
  if (samples_.empty()) return std::nullopt;
  const CalibrationSample& last = samples_.back();
  std::size_t k = samples_.size() - 1;
  while (k > 0 && close(samples_[k - 1], last, test)) --k;
  return samples_[k].t_ns;
}

bool CalibrationHistory::settled_for(std::int64_t window_ns, const SettleTest& test) const {
  if (samples_.size() < 2) return false;
  const CalibrationSample& last = samples_.back();
  if (last.t_ns - samples_.front().t_ns < window_ns) return false;
  for (std::size_t k = samples_.size(); k-- > 0;) {
    if (!close(samples_[k], last, test)) return false;
    if (last.t_ns - samples_[k].t_ns >= window_ns) return true;
  }
  return false;
}

bool estimates_calibration(const CalibrationOptions& options) {
  return options.time_offset == TimeOffsetMode::kEstimate ||
         options.extrinsic != ExtrinsicMode::kFixed;
}

bool time_offset_at_bound(const CalibrationOptions& options, double td_s) {
  constexpr double kToleranceS = 1e-6;
  return std::abs(td_s - options.time_offset_s) >= options.time_offset_range_s - kToleranceS;
}

SettleTest settle_test(const CalibrationOptions& options) {
  SettleTest t;
  t.extrinsic = options.extrinsic != ExtrinsicMode::kFixed;
  t.time_offset = options.time_offset == TimeOffsetMode::kEstimate;
  t.rotation_deg = options.settle_rotation_deg;
  t.translation_m = options.settle_translation_m;
  t.time_offset_s = options.settle_time_offset_s;
  return t;
}

}  // namespace vins::estimator
