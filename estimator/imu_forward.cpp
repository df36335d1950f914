#include "estimator/imu_forward.h"

#include <stdexcept>
#include <string>
#include <vector>

namespace vins::estimator {

ImuForward::ImuForward(const factors::ImuNoiseOptions& noise, double g_norm)
    : noise_(noise), G_(0.0, 0.0, g_norm) {
  const std::vector<std::string> errors = noise.validate();
  if (!errors.empty()) throw std::invalid_argument("ImuForward: " + errors.front());
}

void ImuForward::set_estimate(const factors::NavState& state) {
  estimate_ = state;
  since_estimate_.reset();  // integrated at the next add(), from the samples held after it
  trim_to_estimate();
}

void ImuForward::trim_to_estimate() {
  // Keep the last sample at or before the estimate: the interpolation needs it.
  while (recent_.size() >= 2 && recent_[1].t_ns <= estimate_->t_ns) recent_.pop_front();
}

void ImuForward::clear_estimate() {
  estimate_.reset();
  since_estimate_.reset();
}

void ImuForward::start_from_estimate() {
  const std::int64_t t = estimate_->t_ns;
  trim_to_estimate();
  if (recent_.empty() || recent_.back().t_ns < t) return;  // starts with the next sample
  std::size_t k = 0;
  factors::ImuSample first = recent_.front();
  if (first.t_ns < t) {
    first = factors::interpolate_sample(recent_[0], recent_[1], t);
    k = 1;
  } else if (first.t_ns > t) {
    first.t_ns = t;  // no sample before the estimate: hold the first one back to it
  } else {
    k = 1;
  }
  since_estimate_.emplace(noise_, estimate_->ba, estimate_->bg, first);
  for (; k < recent_.size(); ++k) since_estimate_->add(recent_[k]);
}

std::optional<factors::NavState> ImuForward::state_at(std::int64_t t_ns) const {
  if (!estimate_ || recent_.empty() || t_ns < estimate_->t_ns || t_ns > recent_.back().t_ns ||
      recent_.front().t_ns > estimate_->t_ns) {
    return std::nullopt;
  }
  if (t_ns == estimate_->t_ns) return estimate_;
  const std::vector<factors::ImuSample> samples(recent_.begin(), recent_.end());
  factors::NavState s = factors::ImuPreintegration::from_samples(
                            samples, estimate_->t_ns, t_ns, noise_, estimate_->ba, estimate_->bg)
                            .predict(*estimate_, G_);
  s.t_ns = t_ns;
  return s;
}

void ImuForward::hold(const factors::ImuSample& sample) {
  if (!recent_.empty() && sample.t_ns <= recent_.back().t_ns) {
    throw std::invalid_argument("ImuForward: sample times must strictly increase");
  }
  recent_.push_back(sample);
  if (!estimate_) {
    while (recent_.size() > 2) recent_.pop_front();
  }
}

std::optional<factors::NavState> ImuForward::add(const factors::ImuSample& sample) {
  hold(sample);
  if (!estimate_ || sample.t_ns < estimate_->t_ns) return std::nullopt;
  if (!since_estimate_) {
    start_from_estimate();
  } else {
    since_estimate_->add(sample);
  }
  if (sample.t_ns == estimate_->t_ns) return *estimate_;
  return since_estimate_->predict(*estimate_, G_);
}

}  // namespace vins::estimator
