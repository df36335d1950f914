// Owner of the marginalization prior: builds it when the window slides (both policies).
//
// Oldest frame leaves (second-newest was a keyframe): the IMU term between the two oldest
// frames, every visual term of the tracks anchored in the oldest frame, the previous prior
// (or, before any prior exists, the gauge term) are linearized at the current values and the
// oldest frame's pose and speed-bias plus those tracks' inverse depths are Schur-complemented
// into a new prior on the blocks they touch.
// Second-newest frame dropped (not a keyframe): its visual terms are discarded and its IMU
// interval is merged into the newest; if the prior touches its blocks, they are marginalized
// out of the prior alone.
// The prior is keyed by (frame id, block kind), so sliding needs no re-indexing.
#pragma once

#include <map>
#include <memory>

#include "estimator/estimator_options.h"
#include "estimator/feature_manager.h"
#include "estimator/sliding_window.h"
#include "estimator/window_blocks.h"
#include "estimator/window_factors.h"
#include "factors/imu_options.h"
#include "factors/marginalization.h"

namespace vins::estimator {

/// Holds the current prior and updates it when the window slides.
class Marginalizer {
 public:
  Marginalizer(const EstimatorOptions& options, const factors::ImuNoiseOptions& noise,
               double focal_length_px);

  /// Marginalizes the window's oldest frame (call before removing it from the window).
  void marginalize_oldest(const SlidingWindow& window, const FeatureManager& features,
                          const Calibration& calib);

  /// Removes the blocks of frame `id` from the prior (call before dropping it from the window).
  void drop_frame(FrameId id, const SlidingWindow& window, const FeatureManager& features,
                  const Calibration& calib);

  /// The current prior (nullptr before the first marginalization or after clear()).
  std::shared_ptr<const factors::MarginalizationPrior> prior() const { return prior_; }

  /// Moves the prior's linearization points of the listed frames' states the way a time-offset
  /// re-cut moved the states, so that the prior still speaks of the same states, now at the
  /// frames' new times. No-op for blocks the prior does not hold.
  void shift_states(const std::map<FrameId, factors::StateShift>& shifts);

  /// Forgets the prior.
  void clear() { prior_.reset(); }

 private:
  void add_prior(factors::MarginalizationInfo& info, WindowBlocks& blocks) const;

  WindowFactors factors_;
  std::shared_ptr<const factors::MarginalizationPrior> prior_;
};

}  // namespace vins::estimator
