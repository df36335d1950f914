// Options of the KLT feature tracker.
#pragma once

#include <string>
#include <vector>

namespace vins::frontend {

struct TrackerOptions {
  int max_features = 150;            ///< features kept per image
  double min_distance_px = 30.0;     ///< minimum distance between features [px]
  double ransac_threshold_px = 1.0;  ///< fundamental-matrix RANSAC threshold [px]
  bool equalize = true;              ///< CLAHE before tracking
  double publish_rate_hz = 0.0;      ///< output rate [Hz]; 0 = every image
  int pyramid_levels = 3;  ///< LK pyramid levels above the base image (fewer where a level would be
                           ///< no larger than window_px)
  int window_px = 15;      ///< LK window side on the full-resolution level [px]
  int coarse_window_px = 11;  ///< LK window side on the coarser pyramid levels [px]; 0 = window_px
  double forward_backward_px = 0.5;  ///< forward-backward check threshold [px]; 0 = off
  double corner_quality = 0.01;      ///< Shi-Tomasi quality level (fraction of the best)
  double border_px = 1.0;         ///< features closer than this to the image edge are dropped [px]
  double clahe_clip_limit = 3.0;  ///< CLAHE contrast limit (OpenCV clipLimit) [-]
  int clahe_tiles = 8;            ///< CLAHE grid: tiles per image side [-]
  int lk_max_iterations = 30;     ///< LK iterations per pyramid level [-]
  double lk_epsilon_px = 0.03;    ///< LK convergence: stop when the update is below this [px]
  double ransac_confidence = 0.99;  ///< fundamental-matrix RANSAC confidence [-]
  int corner_block_px = 3;          ///< Shi-Tomasi averaging block side [px]
  /// Refine every LK position against the track's reference appearance with an affine warp
  /// (frontend/affine_refiner.h): the frame-to-frame drift does not add up along the track.
  bool affine_refinement = true;
  int refine_window_px = 21;         ///< reference patch side [px] (odd, >= 5)
  bool refine_checkerboard = false;  ///< refine on every other pixel of the patch (half the cost)
  int refine_max_iterations = 10;    ///< Gauss-Newton steps per refinement [-]
  double refine_epsilon_px = 0.01;   ///< refinement convergence: a step shorter than this [px]
  /// A refinement moving the LK position further than this re-anchors the reference at the
  /// LK position instead [px].
  double refine_max_correction_px = 1.0;
  /// A track whose refinement fails (or corrects too much) is ended instead of re-anchored; a
  /// track without a usable reference is still re-anchored.
  bool refine_drop_failed = true;
  /// Seed each search at the track rotated by the gyro since the previous image (what `vins
  /// run` hands to set_predictions); the tracker itself only sees the predictions.
  bool gyro_prediction = true;

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const;
};

}  // namespace vins::frontend
