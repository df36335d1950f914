#include "estimator/feature_velocity.h"

namespace vins::estimator {

namespace {

double seconds(std::int64_t from_ns, std::int64_t to_ns) {
  return static_cast<double>(to_ns - from_ns) * 1e-9;
}

}  // namespace

const Eigen::Vector2d* FeatureVelocities::find(const std::optional<Positions>& frame,
                                               std::uint64_t id) {
  if (!frame) return nullptr;
  const auto it = frame->xy.find(id);
  return it == frame->xy.end() ? nullptr : &it->second;
}

FeatureVelocityUpdate FeatureVelocities::add(const frontend::FrameFeatures& frame) {
  if (previous_ && frame.t_ns <= previous_->t_ns) clear();
  FeatureVelocityUpdate out;
  Positions now{frame.t_ns, {}};
  for (const frontend::FeatureObservation& o : frame.features) now.xy[o.id] = o.xy;

  for (const auto& [id, xy] : now.xy) {
    const Eigen::Vector2d* prev = find(previous_, id);
    const Eigen::Vector2d* before = find(before_, id);
    if (prev == nullptr) {
      out.current[id] = Eigen::Vector2d::Zero();
    } else if (before != nullptr) {
      out.current[id] = (*prev - *before) / seconds(before_->t_ns, previous_->t_ns);
    } else {
      out.current[id] = (xy - *prev) / seconds(previous_->t_ns, now.t_ns);
    }
  }

  if (previous_) {
    out.previous_t_ns = previous_->t_ns;
    for (const auto& [id, xy_prev] : previous_->xy) {
      const auto next = now.xy.find(id);
      if (next == now.xy.end()) continue;  // track lost: its provisional velocity stays
      const Eigen::Vector2d* before = find(before_, id);
      out.previous[id] =
          before != nullptr
              ? Eigen::Vector2d((next->second - *before) / seconds(before_->t_ns, now.t_ns))
              : Eigen::Vector2d((next->second - xy_prev) / seconds(previous_->t_ns, now.t_ns));
    }
  }
  before_ = std::move(previous_);
  previous_ = std::move(now);
  return out;
}

void FeatureVelocities::clear() {
  previous_.reset();
  before_.reset();
}

}  // namespace vins::estimator
