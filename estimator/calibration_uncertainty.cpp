#include "estimator/calibration_uncertainty.h"

#include <cmath>
#include <vector>

namespace vins::estimator {

CalibrationUncertainty::CalibrationUncertainty(const EstimatorOptions& options,
                                               const factors::ImuNoiseOptions& noise,
                                               double focal_length_px)
    : covariance_(options, noise, focal_length_px) {}

std::optional<CalibrationSigma> CalibrationUncertainty::compute(
    const SlidingWindow& window, const FeatureManager& features,
    const std::shared_ptr<const factors::MarginalizationPrior>& prior, const Calibration& calib,
    bool estimate_extrinsic) const {
  using factors::BlockKind;
  const bool estimate_td = covariance_.estimates_time_offset();
  if (!estimate_extrinsic && !estimate_td) return CalibrationSigma{};
  std::vector<factors::BlockKey> wanted;  // in the kept system's order: extrinsic, then td
  if (estimate_extrinsic) wanted.push_back({0, BlockKind::kExtrinsic, 0});
  if (estimate_td) wanted.push_back({0, BlockKind::kTimeOffset, 0});
  const std::optional<Eigen::MatrixXd> covariance =
      covariance_.compute(window, features, prior, calib, estimate_extrinsic, wanted);
  if (!covariance) return std::nullopt;
  const Eigen::VectorXd sigma = covariance->diagonal().cwiseSqrt();

  CalibrationSigma out;
  if (estimate_extrinsic) {
    out.translation_m = sigma.segment<3>(0);
    out.rotation_rad = sigma.segment<3>(3);
  }
  if (estimate_td) out.time_offset_s = sigma(estimate_extrinsic ? 6 : 0);
  return out;
}

}  // namespace vins::estimator
