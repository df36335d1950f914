// Feature tracks of the sliding window: observations per frame, anchor, inverse depth, status.
//
// A track is one frontend feature id. Its depth is parameterized by the inverse depth along
// the anchor observation's normalized ray: p_c_anchor = xy_h / inv_depth, xy_h = (x, y, 1).
// The anchor is the oldest frame of the window that observes the track; when that frame
// leaves the window, the track is re-anchored to its next observation (depth transformed
// with the camera poses when it is known).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "estimator/estimator_options.h"
#include "frontend/frame_features.h"

namespace vins::estimator {

/// Identifier of a frame in the estimator (sequential, never reused).
using FrameId = std::int64_t;

/// Camera poses T_w_c per frame id, used for triangulation and re-anchoring.
using CameraPoses = std::map<FrameId, Eigen::Isometry3d>;

/// One observation of a track in one frame.
struct TrackObservation {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  ///< undistorted normalized plane (z = 1)
  /// d(xy)/dt [1/s] for the time-offset terms: set by predict_velocities, zero until then (the
  /// frontend's differenced velocity is not taken: it carries the tracks' noise).
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();
  /// Taken this long after its frame's time (rolling-shutter row delay) [s].
  double capture_delay_s = 0.0;
  /// How far the point moved on the normalized plane between the frame time and this
  /// observation's capture (rolling shutter; set by predict_velocities from the states): the
  /// observation at the frame time is xy - shift.
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();
  /// The observation moved to its frame's time (xy for a global shutter).
  Eigen::Vector2d at_frame() const { return xy - shift; }
};

/// Whether a track has a usable depth.
enum class TrackStatus { kUninitialized, kTriangulated };

/// One feature track inside the window.
struct Track {
  std::uint64_t id = 0;                              ///< frontend feature id
  std::map<FrameId, TrackObservation> observations;  ///< by frame id (ordered = time order)
  double inv_depth = 0.0;                            ///< inverse depth in the anchor frame [1/m]
  TrackStatus status = TrackStatus::kUninitialized;
  int frames_seen = 0;          ///< frames that observed it, those already gone included
  std::int64_t first_t_ns = 0;  ///< image stamp of its first observation [ns]
  std::int64_t last_t_ns = 0;   ///< image stamp of its newest observation [ns]

  /// Anchor frame: the oldest observing frame.
  FrameId anchor() const { return observations.begin()->first; }
};

/// The point of a triangulated track, as a map point (`landmarks.csv`).
struct Landmark {
  std::uint64_t id = 0;                         ///< frontend feature id
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< world point [m]
  int frames = 0;                               ///< frames that observed it
  std::int64_t first_t_ns = 0;                  ///< image stamp of its first observation [ns]
  std::int64_t last_t_ns = 0;                   ///< image stamp of its last observation [ns]
};

/// Motion of the camera at a frame's time, in that camera's axes.
struct CameraRates {
  Eigen::Vector3d angular = Eigen::Vector3d::Zero();  ///< angular velocity [rad/s]
  Eigen::Vector3d linear = Eigen::Vector3d::Zero();   ///< velocity of the camera centre [m/s]
  /// Their rates of change (for the rolling-shutter shift: a row is up to a readout later)
  /// [rad/s^2], [m/s^2].
  Eigen::Vector3d angular_acceleration = Eigen::Vector3d::Zero();
  Eigen::Vector3d linear_acceleration = Eigen::Vector3d::Zero();
};

/// Parallax statistics between two frames over their common tracks.
struct ParallaxStats {
  int common = 0;              ///< tracks seen in both frames
  double mean_parallax = 0.0;  ///< mean rotation-compensated parallax [normalized units or rad]
};

/// Owner of all feature tracks in the window.
class FeatureManager {
 public:
  /// Adds every observation of a frame; returns the number of features already tracked before.
  int add_frame(FrameId frame, const frontend::FrameFeatures& features);

  /// Sets the velocity of every observation of a triangulated track, in the frames listed in
  /// both maps, to the image velocity that the track's point has under the camera's rates (at
  /// the point's projection into that camera). Velocities differenced from the tracks would
  /// carry the tracks' noise, and that biases td (initial/CALIBRATION.md).
  void predict_velocities(const CameraPoses& T_w_c, const std::map<FrameId, CameraRates>& rates);

  /// Rotation-compensated parallax between frames a and b; R_ca_cb rotates b's rays into a.
  /// On the normalized plane (a pinhole's pixels), or with `angular` as the angle between the
  /// rays [rad] (a fisheye's pixels, which follow the angle).
  ParallaxStats parallax(FrameId a, FrameId b, const Eigen::Matrix3d& R_ca_cb,
                         bool angular = false) const;

  /// Removes a frame's observations; re-anchors tracks whose anchor it was (poses may miss it:
  /// then re-anchored tracks lose their depth). Tracks left without observations are erased;
  /// those with a depth are appended to `retired` (when given) with their world point.
  void remove_frame(FrameId frame, const CameraPoses& T_w_c,
                    std::vector<Landmark>* retired = nullptr);

  /// The landmark of a triangulated track whose anchor pose is in T_w_c, else nullopt.
  std::optional<Landmark> landmark(const Track& track, const CameraPoses& T_w_c) const;

  /// Triangulates every uninitialized track with enough observations in the given frames.
  /// Returns the number of newly triangulated tracks.
  int triangulate(const CameraPoses& T_w_c, const TriangulationOptions& options);

  /// Sets a track's depth from a world point (ignored if the point is behind the anchor).
  bool set_world_point(std::uint64_t id, const Eigen::Vector3d& p_w, const CameraPoses& T_w_c,
                       double min_depth_m);

  /// World point of a triangulated track (anchor pose must be in T_w_c).
  Eigen::Vector3d world_point(const Track& track, const CameraPoses& T_w_c) const;

  /// Erases triangulated tracks whose mean reprojection error exceeds max_error (normalized
  /// units, or rad with `angular`) or whose depth became non-positive; returns the erased ids.
  std::vector<std::uint64_t> remove_outliers(const CameraPoses& T_w_c, double max_error,
                                             double min_depth_m, bool angular = false);

  /// Mean reprojection error of a triangulated track over its observations [normalized units;
  /// with `angular`, each error through angular_metric at its observation, rad].
  double reprojection_error(const Track& track, const CameraPoses& T_w_c,
                            bool angular = false) const;

  /// Sets the inverse depth of a track (used to write back the solver result).
  void set_inverse_depth(std::uint64_t id, double inv_depth);

  /// Marks a track's depth unknown again.
  void reset_depth(std::uint64_t id);

  /// Erases every track.
  void clear() { tracks_.clear(); }

  /// All tracks by id.
  const std::map<std::uint64_t, Track>& tracks() const { return tracks_; }

  /// Number of triangulated tracks.
  int num_triangulated() const;

  /// Number of tracks observed in the given frame.
  int num_observed_in(FrameId frame) const;

  /// Number of triangulated tracks observed in the given frame.
  int num_triangulated_in(FrameId frame) const;

 private:
  /// A track's landmark with its world point p_w.
  static Landmark landmark_at(const Track& track, const Eigen::Vector3d& p_w);

  std::map<std::uint64_t, Track> tracks_;
};

/// The derivative of a ray's angle off the axis, as a vector in the image's radial and
/// tangential directions, with respect to its normalized-plane point xy: 1 / (1 + rho^2)
/// radially and atan(rho) / rho tangentially (rho = |xy|). Times the focal length it turns a
/// small normalized-plane error into the pixels of an ideal equidistant fisheye (r = f theta),
/// as the focal length alone does for a pinhole; the identity on the axis.
Eigen::Matrix2d angular_metric(const Eigen::Vector2d& xy);

/// Triangulates a point from normalized observations and camera poses T_w_c (DLT via SVD).
/// Returns false if fewer than two views are given.
bool triangulate_point(const std::vector<Eigen::Vector2d>& xy,
                       const std::vector<Eigen::Isometry3d>& T_w_c, Eigen::Vector3d* p_w);

}  // namespace vins::estimator
