// The residual terms of the window, built the same way for the solve and the marginalization.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <Eigen/Geometry>

#include "estimator/estimator_options.h"
#include "estimator/feature_manager.h"
#include "estimator/sliding_window.h"
#include "estimator/window_blocks.h"
#include "factors/imu_options.h"
#include "factors/imu_preintegration.h"
#include "factors/marginalization.h"

namespace vins::estimator {

/// One visual term: track observed in its anchor frame and in another frame.
struct VisualTerm {
  std::uint64_t track_id = 0;                 ///< feature id
  FrameId anchor = 0;                         ///< anchor frame (pose_i)
  FrameId frame = 0;                          ///< other observing frame (pose_j)
  std::shared_ptr<ceres::CostFunction> cost;  ///< parameter blocks: see block_pointers()
};

/// One residual block of the window problem with the keys and value pointers of its blocks.
struct WindowTerm {
  std::shared_ptr<ceres::CostFunction> cost;
  std::shared_ptr<ceres::LossFunction> loss;  ///< nullptr: none
  std::vector<factors::BlockKey> keys;        ///< marginalization keys, in the cost's order
  std::vector<double*> values;                ///< the blocks' values, in the cost's order
};

/// Every residual block of one window problem.
struct WindowTerms {
  std::vector<WindowTerm> terms;  ///< in the order they enter the solver
  bool used_prior = false;        ///< the marginalization prior is one of them
  int visual_terms = 0;           ///< projection terms among them
};

/// Builds the residual terms from options (pixel noise, robust loss, time-offset mode).
class WindowFactors {
 public:
  WindowFactors(const EstimatorOptions& options, const factors::ImuNoiseOptions& noise,
                double focal_length_px);

  /// IMU term between consecutive frames (blocks: pose_i, speed_bias_i, pose_j, speed_bias_j).
  std::shared_ptr<ceres::CostFunction> imu(const factors::ImuPreintegration& preint) const;

  /// Visual terms of one track over the frames present in blocks (blocks: pose_i, pose_j,
  /// extrinsic, inverse depth, and the time offset when has_time_offset_block()). Each
  /// observation is moved along its feature velocity from its capture (frame time + its
  /// rolling-shutter delay) to the frame time.
  std::vector<VisualTerm> visual(const Track& track, const WindowBlocks& blocks) const;

  /// Parameter block pointers of a visual term, in the cost function's order.
  std::vector<double*> block_pointers(const VisualTerm& term, WindowBlocks& blocks) const;

  /// Marginalization keys of a visual term, in the cost function's order.
  std::vector<factors::BlockKey> block_keys(const VisualTerm& term) const;

  /// The robust loss of visual terms (nullptr for "none").
  std::shared_ptr<ceres::LossFunction> visual_loss() const;

  /// Gauge term on a pose block: position and the rotation about gravity pinned to their current
  /// values (residual = weight * [p - p0, z of 2 vec(q q0^-1)], tilt left free); used while no
  /// prior exists.
  std::shared_ptr<ceres::CostFunction> gauge(const double* pose_block) const;

  /// Prior on the extrinsic block around T_b_c_ref with the sigmas of
  /// calibration.extrinsic_prior_*; nullptr when the extrinsic is fixed or both sigmas are 0.
  /// A unary term on a block that is never marginalized: added to every solve, never to the
  /// marginalization, so it counts once.
  std::shared_ptr<ceres::CostFunction> extrinsic_prior(const Eigen::Isometry3d& T_b_c_ref) const;

  /// Zero-mean prior on the accelerometer bias of a speed-bias block (residual = ba / sigma,
  /// sigma = solver.init_acc_bias_sigma); nullptr when that option is 0. Added with the gauge
  /// term, so it enters the first prior and constrains the weakly observable ba of the first
  /// windows (the initializer holds ba at 0).
  std::shared_ptr<ceres::CostFunction> acc_bias_prior() const;

  /// The whole window problem, in this order: the extrinsic prior around calib.T_b_c_prior (only
  /// when estimate_extrinsic), the IMU terms, the visual terms (track id order), then the
  /// marginalization prior when every block it names is in the problem, else the gauge term and
  /// the accelerometer-bias prior on the oldest frame. The solve and the calibration uncertainty
  /// both use it, so they see the same problem.
  WindowTerms window_terms(const SlidingWindow& window, const FeatureManager& features,
                           WindowBlocks& blocks,
                           const std::shared_ptr<const factors::MarginalizationPrior>& prior,
                           const Calibration& calib, bool estimate_extrinsic) const;

  /// True when the time offset is estimated (calibration.time_offset: estimate).
  bool uses_time_offset() const { return estimate_td_; }
  /// True when visual terms carry the time-offset block: td estimated, or a rolling shutter
  /// (the block is then constant unless td is estimated).
  bool has_time_offset_block() const { return td_block_; }

 private:
  EstimatorOptions options_;
  Eigen::Vector3d G_;
  double focal_length_px_;
  double td0_s_;
  bool estimate_td_;
  bool td_block_;
};

}  // namespace vins::estimator
