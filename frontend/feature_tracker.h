// KLT feature tracker: one call per image, returns the features of that image.
//
// Per image: optional CLAHE -> pyramidal Lucas-Kanade from the previous image (PyramidalLk,
// seeded by predictions if set; coarse levels with coarse_window_px, the base level with
// window_px, the pyramid of the previous image reused) -> drop points outside the image border,
// in pixels the caller's mask excludes, or failing the forward-backward check -> fundamental-matrix
// RANSAC on undistorted points (threshold in pixels of a pinhole with the camera's focal length) ->
// keep tracks at least min_distance_px apart, longest first
// -> top up to max_features with Shi-Tomasi corners -> undistort, velocities. With
// affine_refinement, every position that passed the checks is then refined against its track's
// reference patch (AffineReference, on the raw image), which does not drift; a refinement that
// fails or moves the point more than refine_max_correction_px ends the track (with
// refine_drop_failed; else it re-anchors the reference at the LK position). A track without a
// usable reference (near the border, flat) takes one at its LK position when it can. The
// refinement runs before the RANSAC, new tracks take their reference at detection.
//
// Publish rate: with publish_rate_hz > 0 every image is still tracked (KLT needs small
// motion), but only images at about that rate are marked published (last_published()); only
// those should go to the estimator. Velocities are taken between published images, and
// track_length counts every tracked image. Deterministic: same images -> same output.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "frontend/affine_refiner.h"
#include "frontend/camera_model.h"
#include "frontend/clahe.h"
#include "frontend/corner_detector.h"
#include "frontend/frame_features.h"
#include "frontend/pyramidal_lk.h"
#include "frontend/tracker_options.h"

namespace vins::frontend {

/// Per-image counts of what the tracker did (for diagnostics and benchmarks).
struct TrackerStats {
  int previous = 0;        ///< features of the previous image
  int lost_flow = 0;       ///< LK did not converge
  int lost_border = 0;     ///< tracked outside the image border
  int lost_mask = 0;       ///< tracked into pixels the tracker mask excludes
  int lost_fb = 0;         ///< failed the forward-backward check
  int lost_ransac = 0;     ///< fundamental-matrix outliers
  int lost_crowded = 0;    ///< closer than min_distance_px to a longer track
  int refined = 0;         ///< positions refined against the track's reference
  int reanchored = 0;      ///< references (re)taken or tried at the LK position: none yet, none
                           ///< possible, or a failed refinement without refine_drop_failed
  int lost_refine = 0;     ///< refinement against the reference failed (refine_drop_failed)
  int detected = 0;        ///< new Shi-Tomasi corners
  int total = 0;           ///< features of this image
  bool published = false;  ///< whether this image is published
  /// Thread CPU time of the stages of this call [ms].
  struct {
    double equalize = 0.0;  ///< CLAHE
    double pyramid = 0.0;   ///< image pyramid
    double flow = 0.0;      ///< forward LK (and the retry of failed predictions)
    double check = 0.0;     ///< border and forward-backward checks
    double refine = 0.0;    ///< affine refinement against the references (and new references)
    double ransac = 0.0;    ///< undistortion + fundamental-matrix RANSAC
    double detect = 0.0;    ///< min-distance mask + Shi-Tomasi top-up
    double output = 0.0;    ///< lift, velocities, FrameFeatures
  } ms;
};

/// Tracks Shi-Tomasi corners from image to image with pyramidal LK.
class FeatureTracker {
 public:
  /// usable: empty, or an 8-bit single-channel image of the camera's size that is non-zero
  /// where features may be (a fisheye rim or the vehicle's own parts in view are 0): no corner
  /// is detected where it is 0, and a track moving there ends. Throws std::invalid_argument if
  /// options are invalid, camera is null or usable has the wrong type or size.
  FeatureTracker(const TrackerOptions& options, std::shared_ptr<const CameraModel> camera,
                 const cv::Mat& usable = cv::Mat());

  /// Tracks into the 8-bit single-channel image gray taken at t_ns; returns its features
  /// sorted by id. Throws std::invalid_argument on a wrong size/type or non-increasing time.
  FrameFeatures track(std::int64_t t_ns, const cv::Mat& gray);

  /// Predicted pixel positions in the NEXT image (by feature id), used as LK seeds once.
  void set_predictions(const std::map<std::uint64_t, Eigen::Vector2d>& predicted_uv);

  /// Whether the image of the last track() call is published (always true at rate 0).
  bool last_published() const { return stats_.published; }

  /// Counts of the last track() call.
  const TrackerStats& last_stats() const { return stats_; }

  /// The options in use.
  const TrackerOptions& options() const { return options_; }

 private:
  struct Track {
    std::uint64_t id;
    cv::Point2f uv;
    int length;
    Eigen::Vector2d xy;  // camera_->lift(uv), computed once per position
    std::shared_ptr<const AffineReference> reference;    // null: none yet (or none possible)
    Eigen::Matrix2d warp = Eigen::Matrix2d::Identity();  // reference -> this image
  };

  /// A reference for a track at uv of the raw image (null if the patch cannot be used).
  std::shared_ptr<const AffineReference> make_reference(const cv::Mat& gray,
                                                        const cv::Point2f& uv) const;

  void detect_new(const cv::Mat& img);
  /// Whether the pixel nearest uv is usable: always without a mask, else inside the image and
  /// non-zero in usable_.
  bool usable_at(const cv::Point2f& uv) const;
  bool decide_publish(std::int64_t t_ns);

  TrackerOptions options_;
  std::shared_ptr<const CameraModel> camera_;
  std::optional<Clahe> clahe_;
  PyramidalLk lk_;
  LkPyramid prev_pyramid_;  // of the previous image
  LkPyramid pyramid_;       // of this image (buffers reused from two images ago)
  AffineRefinerParams refine_params_;
  std::vector<Track> tracks_;
  std::map<std::uint64_t, Eigen::Vector2d> predictions_;
  std::map<std::uint64_t, Eigen::Vector2d> prev_published_xy_;
  std::int64_t prev_t_ns_ = 0;
  std::int64_t prev_published_t_ns_ = 0;
  std::int64_t next_publish_ns_ = 0;
  bool has_prev_ = false;
  bool has_published_ = false;
  std::uint64_t next_id_ = 1;
  TrackerStats stats_;
  cv::Mat equalized_;
  cv::Mat mask_;
  /// Pixels whose lift to the normalized plane is finite (fisheye / omni cameras; empty for
  /// a pinhole radial-tangential camera, which lifts everywhere).
  cv::Mat seeing_;
  /// The caller's mask of usable pixels (empty: all).
  cv::Mat usable_;
  CornerDetector detector_;
  std::vector<cv::Point2f> corners_;
};

}  // namespace vins::frontend
