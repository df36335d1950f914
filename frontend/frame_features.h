// What the frontend hands to the estimator for one image: plain data, no OpenCV types.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace vins::frontend {

/// One tracked feature in one image.
struct FeatureObservation {
  std::uint64_t id = 0;                                ///< unique for the whole run
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();        ///< distorted pixel position [px]
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();        ///< undistorted normalized plane (z = 1)
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  ///< d(xy)/dt on the normalized plane [1/s]
  int track_length = 1;                                ///< images this id has been seen in
  /// Capture time after the image's time (a rolling shutter's row delay; 0 for a global shutter,
  /// filled by the caller from calibration.rolling_shutter_readout_s) [s].
  double capture_delay_s = 0.0;
};

/// All features of one image.
struct FrameFeatures {
  std::int64_t t_ns = 0;  ///< image timestamp [ns]
  std::vector<FeatureObservation> features;
};

}  // namespace vins::frontend
