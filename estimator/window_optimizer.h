// One nonlinear least-squares solve of the window (Ceres).
//
// Blocks: per frame a pose [p, q] (PoseManifold, right perturbation) and a speed-bias [v, ba,
// bg]; per triangulated track its inverse depth in the anchor frame; the extrinsic T_b_c
// (constant unless calibration.extrinsic != fixed) and the time offset (constant unless
// calibration.time_offset == estimate). Residuals: ImuFactor between consecutive frames,
// projection factors (robust loss) from each track's anchor to its other observations, and
// the marginalization prior.
// Gauge (4 DoF: position and yaw are unobservable): while a prior exists it carries the gauge
// (the first prior is built from a window that contained the gauge term); before any prior
// exists, a gauge term pins the oldest frame's position and yaw to their current values.
#pragma once

#include <memory>
#include <optional>

#include "estimator/estimator_options.h"
#include "estimator/feature_manager.h"
#include "estimator/sliding_window.h"
#include "estimator/window_blocks.h"
#include "estimator/window_factors.h"
#include "factors/imu_options.h"
#include "factors/marginalization.h"

namespace vins::estimator {

/// Outcome of one solve.
struct SolveReport {
  bool ok = false;            ///< solution usable and finite (written back only if ok)
  int iterations = 0;         ///< Ceres iterations
  double initial_cost = 0.0;  ///< cost before [-]
  double final_cost = 0.0;    ///< cost after [-]
  double time_ms = 0.0;       ///< wall time [ms]
  bool used_prior = false;    ///< the marginalization prior was part of the problem
};

/// True when a solve frees the extrinsic: it is estimated (refine or calibrate), it has not
/// converged, and it has been released (Calibration::extrinsic_released: the initialization's
/// window alone is usually too short to constrain it, so it is solved once with the start value
/// unless it pins it; every marginalization prior comes later).
bool extrinsic_free(const CalibrationOptions& options, const Calibration& calib);

/// Builds and solves the window problem; results go back into the window, the tracks and the
/// calibration. Stateless between calls.
class WindowOptimizer {
 public:
  WindowOptimizer(const EstimatorOptions& options, const factors::ImuNoiseOptions& noise,
                  double focal_length_px);

  /// Solves with the optional prior (nullptr: none, the gauge term is used instead).
  SolveReport solve(SlidingWindow& window, FeatureManager& features,
                    std::shared_ptr<const factors::MarginalizationPrior> prior,
                    Calibration& calib) const;

 private:
  EstimatorOptions options_;
  WindowFactors factors_;
};

}  // namespace vins::estimator
