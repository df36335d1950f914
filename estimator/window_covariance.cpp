#include "estimator/window_covariance.h"

#include <algorithm>

#include <Eigen/Cholesky>

#include "estimator/window_blocks.h"

namespace vins::estimator {

WindowCovariance::WindowCovariance(const EstimatorOptions& options,
                                   const factors::ImuNoiseOptions& noise, double focal_length_px)
    : factors_(options, noise, focal_length_px) {}

std::optional<Eigen::MatrixXd> WindowCovariance::compute(
    const SlidingWindow& window, const FeatureManager& features,
    const std::shared_ptr<const factors::MarginalizationPrior>& prior, const Calibration& calib,
    bool estimate_extrinsic, const std::vector<factors::BlockKey>& wanted) const {
  using factors::BlockKind;
  WindowBlocks blocks = WindowBlocks::from(window, features, calib);
  const WindowTerms terms =
      factors_.window_terms(window, features, blocks, prior, calib, estimate_extrinsic);
  if (terms.visual_terms == 0) return std::nullopt;
  const auto is_wanted = [&wanted](const factors::BlockKey& key) {
    return std::find(wanted.begin(), wanted.end(), key) != wanted.end();
  };
  // Blocks the solve holds constant stay in the kept system and are left out of its inverse.
  const auto conditioned = [&](const factors::BlockKey& key) {
    return (key.kind == BlockKind::kExtrinsic && !estimate_extrinsic) ||
           (key.kind == BlockKind::kTimeOffset && !factors_.uses_time_offset());
  };
  factors::MarginalizationInfo info;
  for (const WindowTerm& term : terms.terms) {
    info.add_residual(term.cost, term.loss, term.keys, term.values);
    for (const factors::BlockKey& key : term.keys) {
      if (!is_wanted(key) && !conditioned(key)) info.drop(key);
    }
  }
  const factors::MarginalizationPrior kept = info.marginalize();
  const Eigen::MatrixXd& H = kept.information;  // always set by marginalize()

  // Tangent offsets of the wanted blocks in H, in the order of `wanted`.
  std::vector<int> index;
  for (const factors::BlockKey& key : wanted) {
    int offset = 0;
    bool found = false;
    for (std::size_t k = 0; k < kept.keys.size(); ++k) {
      if (kept.keys[k] == key) {
        for (int i = 0; i < kept.tangent_sizes[k]; ++i) index.push_back(offset + i);
        found = true;
        break;
      }
      offset += kept.tangent_sizes[k];
    }
    if (!found) return std::nullopt;
  }
  const int n = static_cast<int>(index.size());
  Eigen::MatrixXd Hs(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) Hs(i, j) = H(index[i], index[j]);
  const Eigen::LLT<Eigen::MatrixXd> llt(Hs);
  if (llt.info() != Eigen::Success) return std::nullopt;
  const Eigen::MatrixXd covariance = llt.solve(Eigen::MatrixXd::Identity(n, n));
  if (!covariance.allFinite() || (covariance.diagonal().array() <= 0.0).any()) return std::nullopt;
  return covariance;
}

}  // namespace vins::estimator
