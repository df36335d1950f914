// Options of the camera-IMU extrinsic rotation calibration (initial/extrinsic_rotation.h).
#pragma once

#include <string>
#include <vector>

namespace vins::initial {

/// Hand-eye rotation calibrator settings (see initial/CALIBRATION.md).
struct ExtrinsicRotationOptions {
  int min_pairs = 20;                  ///< informative pairs needed before convergence [-]
  int max_pairs = 500;                 ///< oldest pairs are dropped beyond this many [-]
  double min_rotation_deg = 1.0;       ///< pairs whose gyro rotation is smaller are ignored [deg]
  double huber_threshold_deg = 1.0;    ///< angular residual where Huber down-weighting starts [deg]
  double outlier_threshold_deg = 5.0;  ///< larger angular residual: pair is an outlier [deg]
  double min_condition = 0.25;  ///< 2nd-smallest singular value of the weighted system needed [-]
  int max_iterations = 10;      ///< reweighting iterations per solve [-]
  bool estimate_gyro_bias = true;  ///< also fit a constant gyro bias (pairs with a bias Jacobian)
  double max_gyro_bias = 0.5;      ///< larger fitted |bg| is rejected (kept at zero) [rad/s]

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const;
};

/// Settings of relative_rotation_from_points (essential matrix on normalized coordinates).
struct RelativeRotationOptions {
  double ransac_threshold = 1.0 / 460.0;  ///< RANSAC epipolar threshold (~1 px at f 460) [norm.]
  double confidence = 0.999;              ///< RANSAC confidence [-]
  int min_points = 10;                    ///< fewer correspondences: no estimate [-]
  double min_inlier_ratio = 0.5;          ///< fewer RANSAC + cheirality inliers: degenerate [-]
  bool refine = true;  ///< refine R, t on the inliers (Sampson error) after RANSAC

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const;
};

}  // namespace vins::initial
