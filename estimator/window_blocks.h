// Raw parameter blocks of one solve (or one marginalization): copied from the window, the
// feature manager and the calibration, and written back after the solve. They exist only
// for the duration of one Ceres problem; the NavStates stay the one state representation.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Geometry>

#include "estimator/feature_manager.h"
#include "estimator/sliding_window.h"
#include "factors/marginalization.h"

namespace vins::estimator {

/// Calibration values estimated alongside the window.
struct Calibration {
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();  ///< camera pose in body
  double td_s = 0.0;  ///< time offset: image stamp + td = IMU time [s]
  Eigen::Isometry3d T_b_c_prior = Eigen::Isometry3d::Identity();  ///< centre of the refine prior
  /// Time offset at which each frame's IMU intervals were cut (frame time = stamp + cut) [ns];
  /// frames not listed were cut at the configured calibration.time_offset_s.
  std::map<FrameId, std::int64_t> td_cut_ns;
  bool hold_extrinsic = false;    ///< the refined extrinsic converged: constant from now on
  bool hold_time_offset = false;  ///< td constant in the solves (not yet observable enough)
  /// The extrinsic may be free (refine / calibrate, not converged): from the first keyframe after
  /// the (re)initialization on, or already in the first window when that window pins it
  /// (calibration.extrinsic_first_window_ratio).
  bool extrinsic_released = false;
};

/// Parameter blocks keyed by frame id / feature id. All values live in one array, in the order
/// the solver eliminates them: inverse depths (track id order), then pose and speed-bias per
/// frame (window order), the extrinsic and the time offset. Ceres orders the blocks of each
/// elimination group by address, so this layout makes that order the same in every run.
/// Movable (the pointers stay valid), not copyable.
struct WindowBlocks {
  std::map<FrameId, double*> pose;             ///< [p, q(x,y,z,w)] per frame (7 values)
  std::map<FrameId, double*> speed_bias;       ///< [v, ba, bg] per frame (9 values)
  std::map<std::uint64_t, double*> inv_depth;  ///< per triangulated track (1 value)
  double* extrinsic = nullptr;                 ///< T_b_c as [p, q(x,y,z,w)] (7 values)
  double* td = nullptr;                        ///< time offset [s] (1 value)
  std::map<FrameId, double> td_cut_s;          ///< per-frame cut offsets [s]

  WindowBlocks() = default;
  WindowBlocks(WindowBlocks&&) = default;
  WindowBlocks& operator=(WindowBlocks&&) = default;
  WindowBlocks(const WindowBlocks&) = delete;
  WindowBlocks& operator=(const WindowBlocks&) = delete;

  /// Copies every frame, every triangulated track and the calibration.
  static WindowBlocks from(const SlidingWindow& window, const FeatureManager& features,
                           const Calibration& calib);

  /// Writes states and inverse depths back, and the extrinsic / time offset when asked (a fixed
  /// calibration is never round-tripped through the blocks).
  void write_back(SlidingWindow& window, FeatureManager& features, Calibration& calib,
                  bool extrinsic_estimated, bool td_estimated) const;

  /// The block named by a marginalization key (nullptr if absent).
  double* block(const factors::BlockKey& key);

  /// Marginalization keys of a frame's pose and speed-bias blocks.
  static factors::BlockKey pose_key(FrameId id) { return {id, factors::BlockKind::kPose, 0}; }
  /// Speed-bias key of a frame.
  static factors::BlockKey speed_bias_key(FrameId id) {
    return {id, factors::BlockKind::kSpeedBias, 0};
  }

  /// True if every block value is finite.
  bool all_finite() const;

 private:
  std::vector<double> values_;  // every block, in the order above
};

}  // namespace vins::estimator
