// Loop closure: keyframes the sliding window is done with are kept with their image's
// descriptors; each new one is matched against the old keyframes near it (a geometric search
// around its corrected position, then ORB descriptors and PnP RANSAC on its triangulated
// points), and an accepted match becomes a loop edge of the 4-DOF pose graph. The keyframes of
// an older segment (before a reset the odometry did not bridge) are found by appearance (a bag
// of words) and matched without a pose prior; loops that agree on where that segment lies join
// the two. The graph's correction at its newest keyframe moves every newer odometry pose
// (trajectory_loop.tum).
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
#include "loop/loop_map.h"
#include "loop/loop_options.h"
#include "loop/pose_graph.h"
#include "loop/vocabulary.h"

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
  /// Found by appearance in another component; the loop joined the two (correction_* is then
  /// how far apart the two components' frames put the newer keyframe).
  bool joins_segments = false;
  /// The old keyframe is a loaded map's (old_t_ns is then that run's stamp).
  bool old_from_map = false;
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
  /// loops accepted: at most one within the keyframe's component, and the loops that join it to
  /// another (those agreeing earlier ones first, then its own).
  std::vector<LoopEvent> add_keyframe(std::int64_t image_t_ns, std::int64_t t_ns,
                                      const Eigen::Isometry3d& T_w_b,
                                      const std::vector<LoopPoint>& points,
                                      const Eigen::Isometry3d& T_b_c);

  /// An odometry pose newer than the newest keyframe, corrected by the graph (unchanged, bit
  /// for bit, while corrects() is false).
  Eigen::Isometry3d correct(const Eigen::Isometry3d& T_w_b) const;

  /// The newest keyframe's part of the graph holds a loop: correct() moves poses.
  bool corrects() const { return graph_.size() > 0 && graph_.has_loop(graph_.size() - 1); }

  /// Starts from a saved map (before the first keyframe; throws std::logic_error after): its
  /// keyframes become a segment of the graph held where the map has them, candidates by
  /// appearance until loops join this run's keyframes to them, in the map's frame from then on.
  void load_map(const std::vector<MapKeyframe>& map);

  /// The map to save, the keyframes with descriptors and their corrected poses: with a loaded
  /// map, its component (the map itself when the run never joined it: the run's keyframes are
  /// in another frame); otherwise the graph's largest component.
  std::vector<MapKeyframe> map() const;

  /// Keyframes loaded from a map.
  int map_keyframes() const { return loaded_; }

  /// The odometry carried the pose across a gap (a reset whose poses continue the old ones):
  /// the next keyframe is tied to the one before by the graph's gap sigmas only.
  void bridge() { bridge_next_ = true; }

  /// The odometry's frame changed (a reset whose poses do not continue the old ones): the next
  /// keyframe starts a new segment of the graph, whose poses are not comparable with the older
  /// ones until loops found by appearance join them.
  void new_segment() {
    segment_next_ = true;
    bridge_next_ = false;
  }

  /// The loops in the order they were accepted (a joining loop's event can be older than the
  /// one before it: it waited for an agreeing one).
  const std::vector<LoopEvent>& loops() const { return loops_; }
  /// This run's keyframes (not the map's).
  int keyframes() const { return static_cast<int>(keyframes_.size()) - loaded_; }
  int candidates_matched() const { return candidates_matched_; }
  /// Words of the bag-of-words vocabulary (0 until it is trained).
  int vocabulary_words() const { return vocabulary_ ? vocabulary_->words() : 0; }

  /// This run's keyframes' corrected poses, in time order (segments not joined to the first one
  /// in their own frames; in a loaded map's frame once joined to it).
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
    int bow_entry = -1;               ///< its entry in bow_ (-1: none)
    bool loaded = false;              ///< from a map (its stamp is another run's)
  };
  struct Match {
    int keyframe = -1;
    int matches = 0;
    int inliers = 0;
    Eigen::Isometry3d T_old_new = Eigen::Isometry3d::Identity();
  };

  /// A loop found by appearance, waiting for merge_loops - 1 more that agree with it.
  struct MergeHypothesis {
    int old_node = 0, new_node = 0;
    Eigen::Isometry3d T_old_new = Eigen::Isometry3d::Identity();
    LoopEvent event;
  };

  /// The old keyframes of the query's component to match the query's points p_c (its camera)
  /// against (indices into keyframes_), best first.
  std::vector<int> candidates(const Keyframe& query, const std::vector<Eigen::Vector3d>& p_c) const;
  /// The keyframes of other components whose appearance is like the query's, best first.
  std::vector<int> appearance_candidates(const Keyframe& query) const;
  /// Descriptor matches and PnP of the query's points against a candidate's corners: guided by
  /// the graph's poses, or among all corners (a candidate of another component).
  std::optional<Match> match(const Keyframe& query, const std::vector<Eigen::Vector3d>& p_c,
                             const cv::Mat& query_descriptors, int candidate, bool guided) const;
  /// (point, corner) pairs: each query point p_c (new camera) projected by T_cold_cnew into the
  /// old keyframe, matched to the corner of least Hamming distance within radius (normalized
  /// units), or among all corners without T_cold_cnew; with the ratio test when asked; one
  /// point per corner.
  std::vector<std::pair<int, int>> guided_matches(const std::vector<Eigen::Vector3d>& p_c,
                                                  const cv::Mat& query_descriptors,
                                                  const Keyframe& old,
                                                  const Eigen::Isometry3d* T_cold_cnew,
                                                  double radius, bool ratio) const;
  /// Corners and descriptors of a keyframe's image (for its role as a candidate).
  void describe_corners(const Image& image, Keyframe* kf) const;
  /// While the graph has more than one component: trains the vocabulary (the first time, and
  /// each time the keyframes with descriptors have doubled since) and gives every keyframe not
  /// yet indexed its bag-of-words entry.
  void update_appearance();
  /// A loop to another component: kept as a hypothesis, or (with merge_loops - 1 agreeing ones
  /// before it) added to the graph, joining the two. Returns the loops added.
  std::vector<LoopEvent> propose_merge(const Match& m, LoopEvent event);

  LoopOptions options_;
  std::shared_ptr<const frontend::CameraModel> camera_;
  cv::Ptr<cv::ORB> orb_;
  std::map<std::int64_t, Image> images_;
  PoseGraph graph_;
  std::vector<Keyframe> keyframes_;
  std::optional<Vocabulary> vocabulary_;
  BowDatabase bow_;
  std::vector<int> bow_keyframe_;  ///< per bow_ entry: its keyframe
  std::vector<MergeHypothesis> hypotheses_;
  std::vector<LoopEvent> loops_;
  int described_ = 0;        ///< keyframes with descriptors
  int next_training_ = 0;    ///< described_ at which the vocabulary is trained again
  std::size_t indexed_ = 0;  ///< keyframes_ before this have their bag-of-words entry (if any)
  int loaded_ = 0;           ///< keyframes from a map (the first ones)
  int candidates_matched_ = 0;
  bool bridge_next_ = false;
  bool segment_next_ = false;
};

}  // namespace vins::loop
