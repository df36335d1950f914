#include "estimator/window_factors.h"

#include <cmath>
#include <set>

#include <ceres/autodiff_cost_function.h>

#include "factors/imu_factor.h"
#include "factors/projection_factor.h"

namespace vins::estimator {

namespace {

/// Position and world yaw of a pose block pinned to reference values (autodiff). The yaw
/// residual is the z component of the world-frame rotation error 2 vec(q q0^-1): exactly the
/// unobservable rotation about gravity, and blind to tilt. (An Euler-angle yaw would couple the
/// two near pitch +-90 deg, which is where a EuRoC-mounted IMU's x axis points up.)
struct GaugeResidual {
  GaugeResidual(const double* pose, double weight)
      : q0_inv_(Eigen::Quaterniond(pose[6], pose[3], pose[4], pose[5]).normalized().conjugate()),
        weight_(weight) {
    for (int k = 0; k < 3; ++k) p0_[k] = pose[k];
  }

  template <typename T>
  bool operator()(const T* pose, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(weight_) * (pose[k] - T(p0_[k]));
    const Eigen::Quaternion<T> q(pose[6], pose[3], pose[4], pose[5]);
    const Eigen::Quaternion<T> d = q * q0_inv_.cast<T>();
    const T sign = d.w() < T(0) ? T(-2) : T(2);
    r[3] = T(weight_) * sign * d.z();
    return true;
  }

  double p0_[3];
  Eigen::Quaterniond q0_inv_;
  double weight_;
};

/// Extrinsic [p, q] held near a reference: [(p - p0) / sigma_p, 2 vec(q0^-1 q) / sigma_q].
struct ExtrinsicPriorResidual {
  ExtrinsicPriorResidual(const Eigen::Isometry3d& T_ref, double sigma_p, double sigma_q)
      : p0_(T_ref.translation()),
        q0_inv_(Eigen::Quaterniond(T_ref.linear()).normalized().conjugate()),
        inv_sigma_p_(sigma_p > 0.0 ? 1.0 / sigma_p : 0.0),
        inv_sigma_q_(sigma_q > 0.0 ? 1.0 / sigma_q : 0.0) {}

  template <typename T>
  bool operator()(const T* pose, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(inv_sigma_p_) * (pose[k] - T(p0_[k]));
    const Eigen::Quaternion<T> q(pose[6], pose[3], pose[4], pose[5]);
    const Eigen::Quaternion<T> d = q0_inv_.cast<T>() * q;
    const T sign = d.w() < T(0) ? T(-2) : T(2);
    r[3] = T(inv_sigma_q_) * sign * d.x();
    r[4] = T(inv_sigma_q_) * sign * d.y();
    r[5] = T(inv_sigma_q_) * sign * d.z();
    return true;
  }

  Eigen::Vector3d p0_;
  Eigen::Quaterniond q0_inv_;
  double inv_sigma_p_;
  double inv_sigma_q_;
};

constexpr double kGaugeWeight = 1e3;  // 1 mm / 1 mrad

/// Accelerometer part of a speed-bias block [v, ba, bg] scaled by 1 / sigma (autodiff).
struct AccBiasPriorResidual {
  explicit AccBiasPriorResidual(double inv_sigma) : inv_sigma_(inv_sigma) {}

  template <typename T>
  bool operator()(const T* speed_bias, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(inv_sigma_) * speed_bias[3 + k];
    return true;
  }

  double inv_sigma_;
};

}  // namespace

WindowFactors::WindowFactors(const EstimatorOptions& options, const factors::ImuNoiseOptions& noise,
                             double focal_length_px)
    : options_(options),
      G_(0.0, 0.0, noise.g_norm),
      focal_length_px_(focal_length_px),
      td0_s_(options.calibration.time_offset_s),
      estimate_td_(options.calibration.time_offset == TimeOffsetMode::kEstimate),
      td_block_(estimate_td_ || options.calibration.rolling_shutter_readout_s > 0.0) {}

std::shared_ptr<ceres::CostFunction> WindowFactors::imu(
    const factors::ImuPreintegration& preint) const {
  return std::make_shared<factors::ImuFactor>(
      std::make_shared<const factors::ImuPreintegration>(preint), G_);
}

std::vector<VisualTerm> WindowFactors::visual(const Track& track,
                                              const WindowBlocks& blocks) const {
  std::vector<VisualTerm> terms;
  if (blocks.inv_depth.count(track.id) == 0) return terms;
  const FrameId anchor = track.anchor();
  if (blocks.pose.count(anchor) == 0) return terms;
  const TrackObservation& obs_i = track.observations.begin()->second;
  const auto cut_of = [&blocks, this](FrameId id) {
    const auto it = blocks.td_cut_s.find(id);
    return it == blocks.td_cut_s.end() ? td0_s_ : it->second;
  };
  const double weight = focal_length_px_ / options_.solver.pixel_sigma;
  for (auto it = std::next(track.observations.begin()); it != track.observations.end(); ++it) {
    if (blocks.pose.count(it->first) == 0) continue;
    // In pixels: the focal length times the plane's error (a pinhole), or times its angle (a
    // fisheye, whose pixels follow the angle), at the observation.
    const Eigen::Matrix2d sqrt_info =
        options_.pixels_follow_angle
            ? Eigen::Matrix2d(weight * angular_metric(it->second.at_frame()))
            : Eigen::Matrix2d(weight * Eigen::Matrix2d::Identity());
    VisualTerm term;
    term.track_id = track.id;
    term.anchor = anchor;
    term.frame = it->first;
    if (td_block_) {
      // A rolling shutter's observation is first moved back from its row's capture to the
      // frame time (shift, from the states), then by the time offset as any other.
      term.cost = std::make_shared<factors::ProjectionTdFactor>(
          obs_i.at_frame(), it->second.at_frame(), obs_i.velocity, it->second.velocity,
          cut_of(anchor), cut_of(it->first), sqrt_info);
    } else {
      term.cost = std::make_shared<factors::ProjectionFactor>(obs_i.xy, it->second.xy, sqrt_info);
    }
    terms.push_back(std::move(term));
  }
  return terms;
}

std::vector<double*> WindowFactors::block_pointers(const VisualTerm& term,
                                                   WindowBlocks& blocks) const {
  std::vector<double*> p{blocks.pose.at(term.anchor), blocks.pose.at(term.frame), blocks.extrinsic,
                         blocks.inv_depth.at(term.track_id)};
  if (td_block_) p.push_back(blocks.td);
  return p;
}

std::vector<factors::BlockKey> WindowFactors::block_keys(const VisualTerm& term) const {
  using factors::BlockKind;
  std::vector<factors::BlockKey> keys{{term.anchor, BlockKind::kPose, 0},
                                      {term.frame, BlockKind::kPose, 0},
                                      {0, BlockKind::kExtrinsic, 0},
                                      {0, BlockKind::kInverseDepth, term.track_id}};
  if (td_block_) keys.push_back({0, BlockKind::kTimeOffset, 0});
  return keys;
}

std::shared_ptr<ceres::LossFunction> WindowFactors::visual_loss() const {
  const double scale = options_.solver.robust_loss_scale_px / options_.solver.pixel_sigma;
  if (options_.solver.robust_loss == "huber") return std::make_shared<ceres::HuberLoss>(scale);
  if (options_.solver.robust_loss == "cauchy") return std::make_shared<ceres::CauchyLoss>(scale);
  return nullptr;
}

std::shared_ptr<ceres::CostFunction> WindowFactors::extrinsic_prior(
    const Eigen::Isometry3d& T_b_c_ref) const {
  const CalibrationOptions& c = options_.calibration;
  if (c.extrinsic == ExtrinsicMode::kFixed) return nullptr;
  if (!(c.extrinsic_prior_rotation_deg > 0.0) && !(c.extrinsic_prior_translation_m > 0.0))
    return nullptr;
  return std::make_shared<ceres::AutoDiffCostFunction<ExtrinsicPriorResidual, 6, 7>>(
      std::make_unique<ExtrinsicPriorResidual>(T_b_c_ref, c.extrinsic_prior_translation_m,
                                               c.extrinsic_prior_rotation_deg * M_PI / 180.0)
          .release());
}

std::shared_ptr<ceres::CostFunction> WindowFactors::gauge(const double* pose_block) const {
  return std::make_shared<ceres::AutoDiffCostFunction<GaugeResidual, 4, 7>>(
      std::make_unique<GaugeResidual>(pose_block, kGaugeWeight).release());
}

WindowTerms WindowFactors::window_terms(
    const SlidingWindow& window, const FeatureManager& features, WindowBlocks& blocks,
    const std::shared_ptr<const factors::MarginalizationPrior>& prior, const Calibration& calib,
    bool estimate_extrinsic) const {
  using factors::BlockKind;
  WindowTerms out;
  const factors::BlockKey extrinsic_key{0, BlockKind::kExtrinsic, 0};
  if (estimate_extrinsic) {
    if (std::shared_ptr<ceres::CostFunction> cost = extrinsic_prior(calib.T_b_c_prior))
      out.terms.push_back({std::move(cost), nullptr, {extrinsic_key}, {blocks.extrinsic}});
  }
  for (int k = 1; k < window.size(); ++k) {
    const WindowFrame& f = window.at(k);
    if (!f.preint) continue;
    const FrameId i = window.at(k - 1).id;
    out.terms.push_back({imu(*f.preint),
                         nullptr,
                         {WindowBlocks::pose_key(i), WindowBlocks::speed_bias_key(i),
                          WindowBlocks::pose_key(f.id), WindowBlocks::speed_bias_key(f.id)},
                         {blocks.pose.at(i), blocks.speed_bias.at(i), blocks.pose.at(f.id),
                          blocks.speed_bias.at(f.id)}});
  }
  const std::shared_ptr<ceres::LossFunction> loss = visual_loss();
  std::set<const double*> depths;  // inverse depths some visual term uses
  for (const auto& [id, track] : features.tracks()) {
    for (VisualTerm& term : visual(track, blocks)) {
      std::vector<factors::BlockKey> keys = block_keys(term);
      std::vector<double*> values = block_pointers(term, blocks);
      depths.insert(blocks.inv_depth.at(id));
      out.terms.push_back({std::move(term.cost), loss, std::move(keys), std::move(values)});
      ++out.visual_terms;
    }
  }
  if (prior != nullptr) {
    std::vector<double*> values;
    bool complete = true;
    for (const factors::BlockKey& key : prior->keys) {
      double* p = blocks.block(key);
      const bool present = p != nullptr && (key.kind != BlockKind::kTimeOffset || td_block_) &&
                           (key.kind != BlockKind::kInverseDepth || depths.count(p) > 0);
      complete = complete && present;
      values.push_back(p);
    }
    if (complete) {
      out.terms.push_back(
          {std::make_shared<factors::MarginalizationFactor>(prior), nullptr, prior->keys, values});
      out.used_prior = true;
    }
  }
  if (!out.used_prior && window.size() > 0) {
    const FrameId oldest = window.at(0).id;
    out.terms.push_back({gauge(blocks.pose.at(oldest)),
                         nullptr,
                         {WindowBlocks::pose_key(oldest)},
                         {blocks.pose.at(oldest)}});
    if (std::shared_ptr<ceres::CostFunction> ba_prior = acc_bias_prior()) {
      out.terms.push_back({std::move(ba_prior),
                           nullptr,
                           {WindowBlocks::speed_bias_key(oldest)},
                           {blocks.speed_bias.at(oldest)}});
    }
  }
  return out;
}

std::shared_ptr<ceres::CostFunction> WindowFactors::acc_bias_prior() const {
  const double sigma = options_.solver.init_acc_bias_sigma;
  if (!(sigma > 0.0)) return nullptr;
  return std::make_shared<ceres::AutoDiffCostFunction<AccBiasPriorResidual, 3, 9>>(
      std::make_unique<AccBiasPriorResidual>(1.0 / sigma).release());
}

}  // namespace vins::estimator
