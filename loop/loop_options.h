// Options of loop closure (`loop.*` in a config): when an old keyframe is a candidate, how its
// match is accepted, and the pose graph's weights.
#pragma once

#include <string>
#include <vector>

#include "loop/pose_graph.h"

namespace vins::loop {

struct LoopOptions {
  bool enable = false;  ///< loop.enable: detect loops, write trajectory_loop.tum
  /// A keyframe is a candidate for a newer one only this much older [s]: the window's own
  /// keyframes and the ones just before are already tied to it by the odometry.
  double min_gap_s = 20.0;
  /// Candidates lie within this distance of the newer keyframe's corrected position [m]: the
  /// drift the search allows (a geometric search, as the odometry's drift is small).
  double search_radius_m = 3.0;
  /// ... and look the same way: optical axes within this angle [deg].
  double max_view_angle_deg = 45.0;
  int max_candidates = 3;  ///< the nearest this many candidates are matched
  int orb_features = 500;  ///< corners with a descriptor kept per keyframe
  /// A point's match is sought among the old keyframe's corners within this distance of where
  /// the graph's poses project it [px] (the drift the search allows, seen in the image).
  double match_radius_px = 40.0;
  int max_hamming = 50;  ///< a descriptor match differs in at most this many of 256 bits
  /// Best match's distance below this times the second best's within the radius.
  double ratio_test = 0.8;
  int min_inliers = 25;              ///< PnP RANSAC inliers to accept a loop
  double ransac_threshold_px = 3.0;  ///< PnP RANSAC reprojection threshold [px]
  /// After an accepted loop, the keyframes of this much more data are not searched [s]: one
  /// loop per revisit second is enough to pull the graph, and each loop costs a graph solve.
  double min_interval_s = 1.0;
  /// Place recognition by appearance, for keyframes the graph's poses cannot place (those of
  /// an older segment, after a reset the odometry did not bridge, or of a loaded map): a bag of
  /// words, trained once there are two components and at least this many keyframes with
  /// descriptors (0: no appearance search).
  int vocabulary_keyframes = 50;
  /// An old keyframe is an appearance candidate when its score against the new one is at
  /// least this share of the new one's score against the keyframe before it.
  double min_appearance_score = 0.3;
  /// Loops that must agree on where an older segment lies before the two are joined.
  int merge_loops = 2;
  PoseGraphOptions graph;

  /// "key must ..." per invalid value (keys relative to `loop.`).
  std::vector<std::string> validate() const;
};

}  // namespace vins::loop
