// Raw parameter blocks of one solve (or one marginalization): copied from the window, the
// feature manager and the calibration, and written back after the solve. They exist only
// for the duration of one Ceres problem; the NavStates stay the one state representation.
#pragma once

#include <array>
#include <cstdint>
#include <map>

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
  bool hold_extrinsic = false;  ///< the refined extrinsic converged: constant from now on
};

/// Parameter blocks keyed by frame id / feature id (std::map: addresses stay stable).
struct WindowBlocks {
  std::map<FrameId, std::array<double, 7>> pose;             ///< [p, q(x,y,z,w)] per frame
  std::map<FrameId, std::array<double, 9>> speed_bias;       ///< [v, ba, bg] per frame
  std::map<std::uint64_t, std::array<double, 1>> inv_depth;  ///< per triangulated track
  std::array<double, 7> extrinsic{};                         ///< T_b_c as [p, q(x,y,z,w)]
  std::array<double, 1> td{};                                ///< time offset [s]
  std::map<FrameId, double> td_cut_s;                        ///< per-frame cut offsets [s]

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
};

}  // namespace vins::estimator
