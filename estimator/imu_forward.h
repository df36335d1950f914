// The newest estimate carried forward by the IMU samples that arrive after it: the low-latency
// pose at IMU rate that a controller reads between camera frames (VINS-Mono's imu_propagate).
// Each sample gives one state, propagated from the newest estimate known when the sample
// arrived; a new estimate takes over from the next sample on, re-integrating the samples that
// had already arrived after its time.
#pragma once

#include <deque>
#include <optional>

#include <Eigen/Core>

#include "factors/imu_options.h"
#include "factors/imu_preintegration.h"
#include "factors/imu_types.h"
#include "factors/nav_state.h"

namespace vins::estimator {

class ImuForward {
 public:
  /// Gravity G = (0, 0, g_norm); throws std::invalid_argument if noise is invalid.
  ImuForward(const factors::ImuNoiseOptions& noise, double g_norm);

  /// Takes `state` (its time, pose, velocity and biases) as the newest estimate. The samples
  /// received after state.t_ns are integrated from it at the next add(); none is returned
  /// again.
  void set_estimate(const factors::NavState& state);

  /// Receives the next sample (times strictly increasing; throws std::invalid_argument
  /// otherwise). Returns the state at its time when there is an estimate at or before it.
  std::optional<factors::NavState> add(const factors::ImuSample& sample);

  /// Receives the next sample without integrating it (times strictly increasing; throws
  /// std::invalid_argument otherwise): for state_at() alone, as the estimator's reset bridge
  /// uses it.
  void hold(const factors::ImuSample& sample);

  /// The estimate carried to t_ns (between it and the newest sample, interpolated there);
  /// nullopt without an estimate or outside that span.
  std::optional<factors::NavState> state_at(std::int64_t t_ns) const;

  /// Forgets the estimate (after a reset of the estimator): add() returns nothing until the
  /// next set_estimate().
  void clear_estimate();

 private:
  void start_from_estimate();
  void trim_to_estimate();

  factors::ImuNoiseOptions noise_;
  Eigen::Vector3d G_;
  std::deque<factors::ImuSample> recent_;  ///< samples from the last one at or before the estimate
  std::optional<factors::NavState> estimate_;
  std::optional<factors::ImuPreintegration> since_estimate_;
};

}  // namespace vins::estimator
