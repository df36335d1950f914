#include "estimator/marginalizer.h"

#include <memory>

namespace vins::estimator {

Marginalizer::Marginalizer(const EstimatorOptions& options, const factors::ImuNoiseOptions& noise,
                           double focal_length_px)
    : factors_(options, noise, focal_length_px) {}

void Marginalizer::add_prior(factors::MarginalizationInfo& info, WindowBlocks& blocks) const {
  std::vector<double*> values;
  for (const factors::BlockKey& key : prior_->keys) values.push_back(blocks.block(key));
  info.add_residual(std::make_shared<factors::MarginalizationFactor>(prior_), nullptr, prior_->keys,
                    values);
}

void Marginalizer::marginalize_oldest(const SlidingWindow& window, const FeatureManager& features,
                                      const Calibration& calib) {
  if (window.size() < 2) return;
  WindowBlocks blocks = WindowBlocks::from(window, features, calib);
  const FrameId oldest = window.at(0).id;
  const FrameId next = window.at(1).id;
  factors::MarginalizationInfo info;
  if (prior_) {
    add_prior(info, blocks);
  } else {
    double* pose = blocks.pose.at(oldest);
    info.add_residual(factors_.gauge(pose), nullptr, {WindowBlocks::pose_key(oldest)}, {pose});
    if (std::shared_ptr<ceres::CostFunction> ba_prior = factors_.acc_bias_prior()) {
      info.add_residual(ba_prior, nullptr, {WindowBlocks::speed_bias_key(oldest)},
                        {blocks.speed_bias.at(oldest)});
    }
  }
  if (window.at(1).preint) {
    info.add_residual(factors_.imu(*window.at(1).preint), nullptr,
                      {WindowBlocks::pose_key(oldest), WindowBlocks::speed_bias_key(oldest),
                       WindowBlocks::pose_key(next), WindowBlocks::speed_bias_key(next)},
                      {blocks.pose.at(oldest), blocks.speed_bias.at(oldest), blocks.pose.at(next),
                       blocks.speed_bias.at(next)});
  }
  const std::shared_ptr<ceres::LossFunction> loss = factors_.visual_loss();
  for (const auto& [id, track] : features.tracks()) {
    if (track.anchor() != oldest) continue;
    std::vector<VisualTerm> terms = factors_.visual(track, blocks);
    for (VisualTerm& term : terms) {
      info.add_residual(term.cost, loss, factors_.block_keys(term),
                        factors_.block_pointers(term, blocks));
    }
    if (!terms.empty()) info.drop({0, factors::BlockKind::kInverseDepth, id});
  }
  info.drop(WindowBlocks::pose_key(oldest));
  info.drop(WindowBlocks::speed_bias_key(oldest));
  prior_ = std::make_shared<const factors::MarginalizationPrior>(info.marginalize());
  if (prior_->empty()) prior_.reset();
}

void Marginalizer::drop_frame(FrameId id, const SlidingWindow& window,
                              const FeatureManager& features, const Calibration& calib) {
  if (!prior_) return;
  bool touches = false;
  for (const factors::BlockKey& key : prior_->keys) touches = touches || key.frame_id == id;
  if (!touches) return;
  WindowBlocks blocks = WindowBlocks::from(window, features, calib);
  factors::MarginalizationInfo info;
  add_prior(info, blocks);
  info.drop(WindowBlocks::pose_key(id));
  info.drop(WindowBlocks::speed_bias_key(id));
  prior_ = std::make_shared<const factors::MarginalizationPrior>(info.marginalize());
  if (prior_->empty()) prior_.reset();
}

void Marginalizer::shift_states(const std::map<FrameId, factors::StateShift>& shifts) {
  if (!prior_ || shifts.empty()) return;
  prior_ = std::make_shared<const factors::MarginalizationPrior>(
      factors::shift_state_linearization(*prior_, shifts));
}

}  // namespace vins::estimator
