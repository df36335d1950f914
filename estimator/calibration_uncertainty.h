// How well the window pins the calibration it estimates (issue 9): the Gauss-Newton marginal
// standard deviations of the extrinsic and the time offset.
//
// The window problem (WindowFactors::window_terms: the same IMU, visual, prior and extrinsic
// prior terms as the solve) is linearized at the current estimate, and every block except the
// extrinsic and the time offset is Schur-complemented out (WindowCovariance). The
// marginalization prior carries what the frames that left the window said, so the result is the
// information of everything seen since the initialization. The extrinsic is treated as unknown
// only while the solve frees it (otherwise it is conditioned on: its rows are left out of the
// inverse); td whenever it is estimated, also while it is held, so that the estimator can see
// when the data pins it (calibration.time_offset_release_sigma_s). Cost: about one window
// solve, so the estimator computes it every calibration.uncertainty_interval_s.
// The extrinsic's sigmas are per axis of its tangent [dt (body axes), dtheta (camera axes,
// right perturbation)].
#pragma once

#include <memory>
#include <optional>

#include "estimator/calibration.h"
#include "estimator/estimator_options.h"
#include "estimator/feature_manager.h"
#include "estimator/sliding_window.h"
#include "estimator/window_covariance.h"
#include "factors/imu_options.h"
#include "factors/marginalization.h"

namespace vins::estimator {

/// Computes CalibrationSigma for a window.
class CalibrationUncertainty {
 public:
  CalibrationUncertainty(const EstimatorOptions& options, const factors::ImuNoiseOptions& noise,
                         double focal_length_px);

  /// Sigmas of the extrinsic (when estimate_extrinsic) and of td (when the options estimate
  /// it). nullopt when the window has no visual term or the information of an estimated block
  /// is singular. Throws what the marginalization throws.
  std::optional<CalibrationSigma> compute(
      const SlidingWindow& window, const FeatureManager& features,
      const std::shared_ptr<const factors::MarginalizationPrior>& prior, const Calibration& calib,
      bool estimate_extrinsic) const;

 private:
  WindowCovariance covariance_;
};

}  // namespace vins::estimator
