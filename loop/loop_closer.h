// Loop closure: keyframes the sliding window is done with are kept with their image's
// descriptors; each new one is matched against the old keyframes near it (a geometric search
// around its corrected position, then ORB descriptors and PnP RANSAC on its triangulated
// points), and an accepted match becomes a loop edge of the 4-DOF pose graph. The graph's
// correction at its newest keyframe moves every newer odometry pose (trajectory_loop.tum).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "frontend/camera_model.h"
#include "frontend/frame_features.h"
#include "loop/loop_options.h"
#include "loop/pose_graph.h"

namespace vins::loop {

/// A triangulated point of a keyframe: its frontend feature id and world point.
struct LoopPoint {
  std::uint64_t id = 0;
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
};

/// An accepted loop.
struct LoopEvent {
  std::int64_t t_ns = 0;      ///< stamp of the newer keyframe (as its pose row)
  std::int64_t old_t_ns = 0;  ///< stamp of the old keyframe
  int matches = 0;            ///< descriptor matches given to PnP
  int inliers = 0;            ///< PnP RANSAC inliers
  /// How far the loop moved the newer keyframe against the correction before it [m], [deg].
  double correction_m = 0.0;
  double correction_deg = 0.0;
  /// The measured pose of the newer keyframe's body in the old one's.
  Eigen::Isometry3d T_old_new = Eigen::Isometry3d::Identity();
};

/// A keyframe's corrected pose (after the latest optimization).
struct CorrectedKeyframe {
  std::int64_t t_ns = 0;
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
};

class LoopCloser {
 public:
  /// Throws std::invalid_argument for invalid options.
  LoopCloser(const LoopOptions& options, std::shared_ptr<const frontend::CameraModel> camera);

  /// The image of a tracked frame and its tracks: kept until the frame's pose is final (at most
  /// kMaxImages images; the oldest go first).
  void add_image(std::int64_t image_t_ns, const cv::Mat& gray,
                 const frontend::FrameFeatures& features);

  /// A frame's pose is final without it being a keyframe: its image is not needed.
  void forget_image(std::int64_t image_t_ns);

  /// A keyframe the window is done with: its image stamp, row stamp, odometry pose (body in
  /// world), its points and the camera extrinsic. It becomes a node of the graph; a loop to an
  /// old keyframe is searched for it, and when accepted the graph is optimized. Returns the
  /// loop, if one was accepted.
  std::optional<LoopEvent> add_keyframe(std::int64_t image_t_ns, std::int64_t t_ns,
                                        const Eigen::Isometry3d& T_w_b,
                                        const std::vector<LoopPoint>& points,
                                        const Eigen::Isometry3d& T_b_c);

  /// An odometry pose newer than the newest keyframe, corrected by the graph (unchanged, bit
  /// for bit, while corrects() is false).
  Eigen::Isometry3d correct(const Eigen::Isometry3d& T_w_b) const;

  /// The graph holds a loop: correct() moves poses.
  bool corrects() const { return graph_.num_loops() > 0; }

  /// The odometry carried the pose across a gap (a reset whose poses continue the old ones):
  /// the next keyframe is tied to the one before by the graph's gap sigmas only.
  void bridge() { bridge_next_ = true; }

  /// The odometry's frame changed (a reset whose poses do not continue the old ones): the
  /// keyframes so far are no longer comparable with the next ones and are forgotten (their
  /// corrected poses stay in corrected_keyframes()).
  void new_segment();

  const std::vector<LoopEvent>& loops() const { return loops_; }
  int keyframes() const { return keyframes_; }
  int candidates_matched() const { return candidates_matched_; }

  /// Every keyframe's corrected pose, in time order (earlier segments as they ended).
  std::vector<CorrectedKeyframe> corrected_keyframes() const;

  static constexpr std::size_t kMaxImages = 200;

 private:
  struct Image {
    cv::Mat gray;
    std::map<std::uint64_t, Eigen::Vector2d> uv;  ///< tracked pixels by feature id
  };
  struct Keyframe {
    std::int64_t t_ns = 0;
    int node = 0;  ///< index in graph_
    Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
    cv::Mat descriptors;              ///< one row per corner (empty: no image was kept)
    std::vector<Eigen::Vector2d> xy;  ///< the corners on the normalized plane
  };
  struct Match {
    int keyframe = -1;
    int matches = 0;
    int inliers = 0;
    Eigen::Isometry3d T_old_new = Eigen::Isometry3d::Identity();
  };

  /// The old keyframes to match the query's points p_c (its camera) against (indices into
  /// keyframes_in_segment_), best first.
  std::vector<int> candidates(const Keyframe& query, const std::vector<Eigen::Vector3d>& p_c) const;
  /// Descriptor matches and PnP of the query's points against a candidate's corners.
  std::optional<Match> match(const Keyframe& query, const std::vector<Eigen::Vector3d>& p_c,
                             const cv::Mat& query_descriptors, int candidate) const;
  /// (point, corner) pairs: each query point p_c (new camera) projected by T_cold_cnew into the
  /// old keyframe, matched to the corner of least Hamming distance within radius (normalized
  /// units), with the ratio test when asked; one point per corner.
  std::vector<std::pair<int, int>> guided_matches(const std::vector<Eigen::Vector3d>& p_c,
                                                  const cv::Mat& query_descriptors,
                                                  const Keyframe& old,
                                                  const Eigen::Isometry3d& T_cold_cnew,
                                                  double radius, bool ratio) const;
  /// Corners and descriptors of a keyframe's image (for its role as a candidate).
  void describe_corners(const Image& image, Keyframe* kf) const;

  LoopOptions options_;
  std::shared_ptr<const frontend::CameraModel> camera_;
  cv::Ptr<cv::ORB> orb_;
  std::map<std::int64_t, Image> images_;
  PoseGraph graph_;
  std::vector<Keyframe> keyframes_in_segment_;
  std::vector<CorrectedKeyframe> earlier_segments_;
  std::vector<LoopEvent> loops_;
  int keyframes_ = 0;
  int candidates_matched_ = 0;
  bool bridge_next_ = false;
};

}  // namespace vins::loop
