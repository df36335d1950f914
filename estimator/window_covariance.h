// Marginal covariances of blocks of the window problem: the Gauss-Newton information of the
// whole window (WindowFactors::window_terms: the IMU, visual, prior and extrinsic-prior terms of
// the solve) linearized at the current estimate, every other estimated block Schur-complemented
// out (factors::MarginalizationInfo), the blocks the solve holds constant conditioned on. The
// marginalization prior carries what the frames that left the window said. Cost: about one
// window solve.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "estimator/calibration.h"
#include "estimator/estimator_options.h"
#include "estimator/feature_manager.h"
#include "estimator/sliding_window.h"
#include "estimator/window_factors.h"
#include "factors/imu_options.h"
#include "factors/marginalization.h"

namespace vins::estimator {

/// Computes marginal covariances of window blocks.
class WindowCovariance {
 public:
  WindowCovariance(const EstimatorOptions& options, const factors::ImuNoiseOptions& noise,
                   double focal_length_px);

  /// The covariance of the blocks `wanted`, in tangent coordinates (poses [dp, dtheta] with the
  /// PoseManifold's right rotation increment), blocks in the order of `wanted`. The extrinsic
  /// is estimated when estimate_extrinsic (else conditioned on), td when the options estimate
  /// it. nullopt when the window has no visual term, a wanted block is not in the problem or
  /// its information is singular. Throws what the marginalization throws.
  std::optional<Eigen::MatrixXd> compute(
      const SlidingWindow& window, const FeatureManager& features,
      const std::shared_ptr<const factors::MarginalizationPrior>& prior, const Calibration& calib,
      bool estimate_extrinsic, const std::vector<factors::BlockKey>& wanted) const;

  /// True when the options estimate the time offset.
  bool estimates_time_offset() const { return factors_.uses_time_offset(); }

 private:
  WindowFactors factors_;
};

}  // namespace vins::estimator
