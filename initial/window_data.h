// Internal working form of an InitWindow shared by the solvers: IMU intervals as plain
// numbers (so the solvers do not depend on the preintegration class), feature tracks with
// unit bearings rotated into the body frame, keyframe times relative to the first.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/imu_preintegration.h"
#include "initial/init_window.h"

namespace vins::initial {

/// One IMU interval (keyframe k -> k+1), preintegrated at some bias, with bias Jacobians.
struct ImuInterval {
  double dt = 0.0;                                            ///< duration [s]
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();            ///< position delta in body k
  Eigen::Vector3d beta = Eigen::Vector3d::Zero();             ///< velocity delta in body k
  Eigen::Quaterniond gamma = Eigen::Quaterniond::Identity();  ///< rotation body k+1 -> body k
  Eigen::Matrix3d dalpha_dbg = Eigen::Matrix3d::Zero();       ///< d alpha / d bg
  Eigen::Matrix3d dbeta_dbg = Eigen::Matrix3d::Zero();        ///< d beta / d bg
  Eigen::Matrix3d dalpha_dba = Eigen::Matrix3d::Zero();       ///< d alpha / d ba
  Eigen::Matrix3d dbeta_dba = Eigen::Matrix3d::Zero();        ///< d beta / d ba
  Eigen::Matrix3d dgamma_dbg = Eigen::Matrix3d::Zero();  ///< d gamma / d bg (right perturbation)
};

/// Copies the numbers of one preintegration.
ImuInterval make_interval(const factors::ImuPreintegration& p);

/// Intervals of a window, preintegrations re-propagated with gyro bias bg (ba = 0).
std::vector<ImuInterval> make_intervals(const InitWindow& window, const Eigen::Vector3d& bg);

/// One observation of a track: keyframe index and unit bearing in that keyframe's body axes.
struct TrackObs {
  int frame = 0;                                        ///< keyframe index
  Eigen::Vector3d bearing_b = Eigen::Vector3d::Zero();  ///< R_b_c * normalize(x, y, 1)
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();         ///< normalized image coordinates
};

/// Observations of one feature id in time order (at most one per keyframe).
using Track = std::vector<TrackObs>;

/// Tracks of the window keyed by feature id.
std::map<std::uint64_t, Track> make_tracks(const InitWindow& window);

/// Keyframe times relative to the first keyframe [s].
std::vector<double> relative_times(const InitWindow& window);

/// Body rotations R_0k (body k -> body 0) chained from the intervals' gamma.
std::vector<Eigen::Matrix3d> chain_rotations(const std::vector<ImuInterval>& intervals);

/// Linear multi-view triangulation of rays (centres c, unit directions r); false if degenerate
/// (fewer than 2 rays, parallel rays or a point behind any ray origin).
bool triangulate_rays(const std::vector<Eigen::Vector3d>& centres,
                      const std::vector<Eigen::Vector3d>& directions, Eigen::Vector3d* point);

}  // namespace vins::initial
