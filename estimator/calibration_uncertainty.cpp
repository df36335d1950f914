#include "estimator/calibration_uncertainty.h"

#include <cmath>
#include <vector>

#include <Eigen/Cholesky>

namespace vins::estimator {

CalibrationUncertainty::CalibrationUncertainty(const EstimatorOptions& options,
                                               const factors::ImuNoiseOptions& noise,
                                               double focal_length_px)
    : factors_(options, noise, focal_length_px) {}

std::optional<CalibrationSigma> CalibrationUncertainty::compute(
    const SlidingWindow& window, const FeatureManager& features,
    const std::shared_ptr<const factors::MarginalizationPrior>& prior, const Calibration& calib,
    bool estimate_extrinsic) const {
  using factors::BlockKind;
  const bool estimate_td = factors_.uses_time_offset();
  if (!estimate_extrinsic && !estimate_td) return CalibrationSigma{};
  WindowBlocks blocks = WindowBlocks::from(window, features, calib);
  const WindowTerms terms =
      factors_.window_terms(window, features, blocks, prior, calib, estimate_extrinsic);
  if (terms.visual_terms == 0) return std::nullopt;
  factors::MarginalizationInfo info;
  for (const WindowTerm& term : terms.terms) {
    info.add_residual(term.cost, term.loss, term.keys, term.values);
    for (const factors::BlockKey& key : term.keys) {
      if (key.kind != BlockKind::kExtrinsic && key.kind != BlockKind::kTimeOffset) info.drop(key);
    }
  }
  const factors::MarginalizationPrior kept = info.marginalize();
  const Eigen::MatrixXd& H = kept.information;  // always set by marginalize()

  // Tangent offsets of the estimated blocks in H; a block held constant is conditioned on.
  std::vector<int> index;
  int extrinsic_at = -1;
  int td_at = -1;
  int offset = 0;
  for (std::size_t k = 0; k < kept.keys.size(); ++k) {
    const BlockKind kind = kept.keys[k].kind;
    const int size = kept.tangent_sizes[k];
    const bool estimated = (kind == BlockKind::kExtrinsic && estimate_extrinsic) ||
                           (kind == BlockKind::kTimeOffset && estimate_td);
    if (estimated) {
      (kind == BlockKind::kExtrinsic ? extrinsic_at : td_at) = static_cast<int>(index.size());
      for (int i = 0; i < size; ++i) index.push_back(offset + i);
    }
    offset += size;
  }
  if ((estimate_extrinsic && extrinsic_at < 0) || (estimate_td && td_at < 0)) return std::nullopt;
  const int n = static_cast<int>(index.size());
  Eigen::MatrixXd Hs(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) Hs(i, j) = H(index[i], index[j]);
  const Eigen::LLT<Eigen::MatrixXd> llt(Hs);
  if (llt.info() != Eigen::Success) return std::nullopt;
  const Eigen::VectorXd variance = llt.solve(Eigen::MatrixXd::Identity(n, n)).diagonal();
  if (!variance.allFinite() || (variance.array() <= 0.0).any()) return std::nullopt;
  const Eigen::VectorXd sigma = variance.cwiseSqrt();

  CalibrationSigma out;
  if (extrinsic_at >= 0) {
    out.translation_m = sigma.segment<3>(extrinsic_at);
    out.rotation_rad = sigma.segment<3>(extrinsic_at + 3);
  }
  if (td_at >= 0) out.time_offset_s = sigma(td_at);
  return out;
}

}  // namespace vins::estimator
