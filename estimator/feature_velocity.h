// Image velocities of the features for the time-offset projection terms (issue 9).
//
// A term shifts an observation by v (td - td_cut), so v must be the feature's image velocity at
// that observation, and its error must not share the observation's own noise (errors in
// variables: the frontend's backward difference (xy_k - xy_k-1) / dt carries the noise of xy_k
// and biases td towards +dt/2 for slow features). Velocities here come in two steps:
// - when frame k arrives its observations get the previous frame's backward difference
//   (xy_k-1 - xy_k-2) / dt (independent of xy_k, but 1.5 frames late: a window solve then takes
//   td only part of the way to its optimum; an extrapolation from three frames fixes that but
//   uncovers a td bias of the KLT tracks on figure8, initial/CALIBRATION.md, eleventh session);
//   a track seen only once before gets the backward difference (xy_k - xy_k-1) / dt, and a new
//   track none (it is in no term yet);
// - when frame k+1 arrives the observations of frame k are final: the central difference
//   (xy_k+1 - xy_k-1) / (t_k+1 - t_k-1), unlagged and independent of xy_k, or for a track's
//   first observation the forward difference (xy_k+1 - xy_k) / dt.
// Without the second step a track's first observation, usually its anchor, kept velocity 0:
// it could not follow a time shift that the other observations follow, and that pulled td
// towards td_cut (figure8: td stayed within 1 ms of its start, started at 0 or at the truth).
#pragma once

#include <cstdint>
#include <map>
#include <optional>

#include <Eigen/Core>

#include "frontend/frame_features.h"

namespace vins::estimator {

/// Velocities of one frame's observations [1/s, normalized plane], by feature id.
using FeatureVelocityMap = std::map<std::uint64_t, Eigen::Vector2d>;

/// What FeatureVelocities::add gives for a new frame.
struct FeatureVelocityUpdate {
  FeatureVelocityMap current;                 ///< the new frame's observations (provisional)
  std::optional<std::int64_t> previous_t_ns;  ///< image time of the previous frame, if any
  FeatureVelocityMap previous;                ///< final velocities of the previous frame's tracks
};

/// Remembers the last two frames' feature positions.
class FeatureVelocities {
 public:
  /// Velocities for frame (times must increase; otherwise the history is restarted).
  FeatureVelocityUpdate add(const frontend::FrameFeatures& frame);
  /// Forgets the history.
  void clear();

 private:
  struct Positions {
    std::int64_t t_ns = 0;
    std::map<std::uint64_t, Eigen::Vector2d> xy;
  };
  static const Eigen::Vector2d* find(const std::optional<Positions>& frame, std::uint64_t id);

  std::optional<Positions> previous_;  ///< frame k-1
  std::optional<Positions> before_;    ///< frame k-2
};

}  // namespace vins::estimator
