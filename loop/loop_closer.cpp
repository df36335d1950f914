#include "loop/loop_closer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include <opencv2/calib3d.hpp>

#include "factors/rotation.h"
#include "frontend/cv_pose.h"

namespace vins::loop {
namespace {

/// Points and corners this close to the camera plane (normalized-plane z) are not used: their
/// normalized coordinates blow up (a fisheye's rim).
constexpr double kMinRayZ = 0.1;
/// ORB's patch: descriptors are computed upright (angle 0), as BRIEF's, on both sides of a
/// match, so a revisit's image must not be rolled much against the first visit's; a VIO's
/// roll and pitch come from gravity, so revisits at the same height and heading are not.
constexpr float kPatchSize = 31.0f;
/// Points projected into a candidate to tell how much of the query it sees.
constexpr std::size_t kOverlapSamples = 32;
/// Two gravity-aligned frames differ by a yaw and a translation: a loop to another segment
/// that tilts one frame against the other by more than this is a wrong match [deg] (the VIO's
/// roll and pitch are within a fraction of a degree).
constexpr double kMaxMergeTiltDeg = 3.0;
/// Loops to another segment agree on where it lies when they put the newer keyframe within
/// these of each other [m], [deg].
constexpr double kMergeAgreementM = 0.1;
constexpr double kMergeAgreementDeg = 2.0;
/// The vocabulary is trained when the graph first has two components (with at least
/// vocabulary_keyframes keyframes with descriptors) and again each time that count doubles, up
/// to this many (its words then cover the places seen since), on at most kTrainingDescriptors
/// of their descriptors spread evenly over the run (a training takes about 40-90 ms).
constexpr int kLastTrainingKeyframes = 6400;
constexpr int kTrainingDescriptors = 20000;
/// Merge hypotheses kept while they wait for agreeing loops (the oldest go first).
constexpr std::size_t kMaxHypotheses = 20;

/// The keyframes of the n smallest (key, keyframe) pairs, smallest first.
std::vector<int> smallest_first(std::vector<std::pair<double, int>> ranked, int n) {
  std::sort(ranked.begin(), ranked.end());
  std::vector<int> out;
  for (const auto& r : ranked) {
    if (static_cast<int>(out.size()) == n) break;
    out.push_back(r.second);
  }
  return out;
}

Eigen::Vector3d optical_axis(const Eigen::Isometry3d& T_w_b, const Eigen::Isometry3d& T_b_c) {
  return T_w_b.rotation() * T_b_c.rotation() * Eigen::Vector3d::UnitZ();
}

}  // namespace

LoopCloser::LoopCloser(const LoopOptions& options,
                       std::shared_ptr<const frontend::CameraModel> camera)
    : options_(options), camera_(std::move(camera)), graph_(options.graph) {
  if (const std::vector<std::string> e = options_.validate(); !e.empty())
    throw std::invalid_argument("loop." + e.front());
  if (!camera_) throw std::invalid_argument("LoopCloser: no camera");
  // One pyramid level: corners and descriptors at the image's own scale (revisits at about the
  // same distance), Harris-ranked FAST corners.
  orb_ = cv::ORB::create(options_.orb_features, 1.2f, 1, static_cast<int>(kPatchSize), 0, 2,
                         cv::ORB::HARRIS_SCORE, static_cast<int>(kPatchSize), 20);
}

void LoopCloser::add_image(std::int64_t image_t_ns, const cv::Mat& gray,
                           const frontend::FrameFeatures& features) {
  Image& image = images_[image_t_ns];
  image.gray = gray.clone();
  image.uv.clear();
  for (const frontend::FeatureObservation& f : features.features) image.uv[f.id] = f.uv;
  while (images_.size() > kMaxImages) images_.erase(images_.begin());
}

void LoopCloser::forget_image(std::int64_t image_t_ns) { images_.erase(image_t_ns); }

void LoopCloser::describe_corners(const Image& image, Keyframe* kf) const {
  // Its tracked points (sub-pixel, where a revisit's tracker finds the same corners) and the
  // strongest ORB corners, all described upright.
  std::vector<cv::KeyPoint> corners;
  for (const auto& [id, uv] : image.uv)
    corners.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()), kPatchSize, 0.0f);
  std::vector<cv::KeyPoint> detected;
  orb_->detect(image.gray, detected);
  for (cv::KeyPoint& k : detected) {
    k.angle = 0.0f;
    corners.push_back(k);
  }
  cv::Mat descriptors;
  orb_->compute(image.gray, corners, descriptors);
  kf->xy.clear();
  cv::Mat kept;
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const Eigen::Vector3d ray =
        camera_->lift_bearing(Eigen::Vector2d(corners[i].pt.x, corners[i].pt.y));
    if (!ray.allFinite() || ray.z() < kMinRayZ * ray.norm()) continue;
    kf->xy.emplace_back(ray.x() / ray.z(), ray.y() / ray.z());
    kept.push_back(descriptors.row(static_cast<int>(i)));
  }
  kf->descriptors = kept;
}

std::vector<int> LoopCloser::candidates(const Keyframe& query,
                                        const std::vector<Eigen::Vector3d>& p_c) const {
  const Eigen::Isometry3d C_q = graph_.corrected(query.node);
  const Eigen::Vector3d axis_q = optical_axis(C_q, query.T_b_c);
  const double cos_max = std::cos(options_.max_view_angle_deg * factors::kDegToRad);
  const auto gap_ns = static_cast<std::int64_t>(std::llround(options_.min_gap_s * 1e9));
  // The nearest first among those that see at least half of the query's points (under the
  // graph's poses): nearby keyframes looking elsewhere share no corners, and the farther apart
  // two keyframes are, the more their loop errs (figure8: 0.2-0.5 cm at under 0.1 m, 0.6-1.5
  // cm at 0.2-0.8 m, 6 cm at 1.8 m).
  std::vector<std::pair<double, int>> ranked;  // (distance, keyframe)
  for (std::size_t k = 0; k < keyframes_.size(); ++k) {
    const Keyframe& kf = keyframes_[k];
    if ((!kf.loaded && kf.t_ns > query.t_ns - gap_ns) || kf.descriptors.empty()) continue;
    if (!graph_.connected(kf.node, query.node)) continue;
    const Eigen::Isometry3d C_k = graph_.corrected(kf.node);
    const double d = (C_k.translation() - C_q.translation()).norm();
    if (d > options_.search_radius_m) continue;
    if (optical_axis(C_k, kf.T_b_c).dot(axis_q) < cos_max) continue;
    // The share in view from at most kOverlapSamples of the points, evenly spread: a room
    // revisited for an hour holds thousands of keyframes within the radius.
    const Eigen::Isometry3d T_ck_cq = (C_k * kf.T_b_c).inverse() * C_q * query.T_b_c;
    const std::size_t step = (p_c.size() + kOverlapSamples - 1) / kOverlapSamples;
    int sampled = 0, in_view = 0;
    for (std::size_t i = 0; i < p_c.size(); i += step) {
      ++sampled;
      const Eigen::Vector3d p_k = T_ck_cq * p_c[i];
      if (p_k.z() < kMinRayZ * p_k.norm()) continue;
      if (camera_->in_image(camera_->project(p_k))) ++in_view;
    }
    if (2 * in_view < sampled ||
        static_cast<double>(in_view) / sampled * static_cast<double>(p_c.size()) <
            options_.min_inliers)
      continue;
    ranked.emplace_back(d, static_cast<int>(k));
  }
  return smallest_first(std::move(ranked), options_.max_candidates);
}

std::vector<std::pair<int, int>> LoopCloser::guided_matches(const std::vector<Eigen::Vector3d>& p_c,
                                                            const cv::Mat& query_descriptors,
                                                            const Keyframe& old,
                                                            const Eigen::Isometry3d* T_cold_cnew,
                                                            double radius, bool ratio) const {
  // The best query point per old corner: a corner matched twice keeps its closer match.
  std::map<int, std::pair<int, int>> by_corner;  // corner -> (distance, point)
  const double r2 = radius * radius;
  for (std::size_t i = 0; i < p_c.size(); ++i) {
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();
    if (T_cold_cnew) {
      const Eigen::Vector3d p = *T_cold_cnew * p_c[i];
      if (p.z() < kMinRayZ * p.norm()) continue;
      xy = p.head<2>() / p.z();
    }
    const unsigned char* q = query_descriptors.ptr<unsigned char>(static_cast<int>(i));
    int best = -1, best_d = 257, second_d = 257;
    for (std::size_t c = 0; c < old.xy.size(); ++c) {
      if (T_cold_cnew && (old.xy[c] - xy).squaredNorm() > r2) continue;
      const int d = hamming256(q, old.descriptors.ptr<unsigned char>(static_cast<int>(c)));
      if (d < best_d) {
        second_d = best_d;
        best_d = d;
        best = static_cast<int>(c);
      } else if (d < second_d) {
        second_d = d;
      }
    }
    if (best < 0 || best_d > options_.max_hamming) continue;
    if (ratio && second_d <= 256 && best_d >= options_.ratio_test * second_d) continue;
    const auto it = by_corner.find(best);
    if (it == by_corner.end() || best_d < it->second.first)
      by_corner[best] = {best_d, static_cast<int>(i)};
  }
  std::vector<std::pair<int, int>> out;  // (point, corner)
  for (const auto& [corner, m] : by_corner) out.emplace_back(m.second, corner);
  return out;
}

std::optional<LoopCloser::Match> LoopCloser::match(const Keyframe& query,
                                                   const std::vector<Eigen::Vector3d>& p_c,
                                                   const cv::Mat& query_descriptors, int candidate,
                                                   bool guided) const {
  const Keyframe& old = keyframes_[static_cast<std::size_t>(candidate)];
  const double f = camera_->focal_length();
  // Where the graph has the two cameras now: the prior of the search (none for another
  // component, whose frame is not the query's).
  const Eigen::Isometry3d T_cold_cnew_prior = (graph_.corrected(old.node) * old.T_b_c).inverse() *
                                              graph_.corrected(query.node) * query.T_b_c;
  const std::vector<std::pair<int, int>> first =
      guided_matches(p_c, query_descriptors, old, guided ? &T_cold_cnew_prior : nullptr,
                     options_.match_radius_px / f, true);
  if (static_cast<int>(first.size()) < options_.min_inliers) return std::nullopt;

  const auto solve = [&](const std::vector<std::pair<int, int>>& pairs, bool ransac,
                         Eigen::Isometry3d* T, int* inliers) {
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (const auto& [point, corner] : pairs) {
      const Eigen::Vector3d& p = p_c[static_cast<std::size_t>(point)];
      object.emplace_back(p.x(), p.y(), p.z());
      const Eigen::Vector2d& xy = old.xy[static_cast<std::size_t>(corner)];
      image.emplace_back(xy.x(), xy.y());
    }
    const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
    const double threshold = options_.ransac_threshold_px / f;
    cv::Mat rvec, tvec;
    std::vector<int> in;
    if (ransac) {
      if (!cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, 200, threshold,
                              0.99, in, cv::SOLVEPNP_EPNP))
        return false;
    } else {
      // Start at the RANSAC pose; keep the pairs it reprojects within the threshold.
      frontend::rvec_tvec_from_pose(T->linear(), T->translation(), &rvec, &tvec);
      for (std::size_t i = 0; i < object.size(); ++i) {
        const Eigen::Vector3d p = *T * Eigen::Vector3d(object[i].x, object[i].y, object[i].z);
        if (p.z() <= 0.0) continue;
        if ((p.head<2>() / p.z() - Eigen::Vector2d(image[i].x, image[i].y)).norm() < threshold)
          in.push_back(static_cast<int>(i));
      }
    }
    if (static_cast<int>(in.size()) < options_.min_inliers) {
      return false;
    }
    std::vector<cv::Point3d> object_in;
    std::vector<cv::Point2d> image_in;
    for (const int i : in) {
      object_in.push_back(object[static_cast<std::size_t>(i)]);
      image_in.push_back(image[static_cast<std::size_t>(i)]);
    }
    cv::solvePnPRefineLM(object_in, image_in, K, cv::noArray(), rvec, tvec);
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    if (!frontend::pose_from_rvec_tvec(rvec, tvec, &R, &t)) return false;
    T->linear() = R;
    T->translation() = t;
    *inliers = static_cast<int>(in.size());
    return true;
  };
  Eigen::Isometry3d T_cold_cnew = Eigen::Isometry3d::Identity();
  int inliers = 0;
  if (!solve(first, true, &T_cold_cnew, &inliers)) return std::nullopt;
  // Matched again around the PnP pose's projections: the corners the prior's radius confused.
  const std::vector<std::pair<int, int>> second = guided_matches(
      p_c, query_descriptors, old, &T_cold_cnew, 2.0 * options_.ransac_threshold_px / f, false);
  if (!solve(second, false, &T_cold_cnew, &inliers)) return std::nullopt;
  Match out;
  out.keyframe = candidate;
  out.matches = static_cast<int>(second.size());
  out.inliers = inliers;
  out.T_old_new = old.T_b_c * T_cold_cnew * query.T_b_c.inverse();
  return out;
}

std::vector<int> LoopCloser::appearance_candidates(const Keyframe& query) const {
  if (query.bow_entry < 0 || keyframes_.size() < 2) return {};
  const BowVector& q = bow_.entry(query.bow_entry);
  // DBoW2's normalization: against the score of the keyframe just before, which saw nearly
  // the same place (a texture-poor image scores low against everything).
  const Keyframe& previous = keyframes_[keyframes_.size() - 2];
  if (previous.bow_entry < 0 || !graph_.connected(previous.node, query.node)) return {};
  const double reference = Vocabulary::score(q, bow_.entry(previous.bow_entry));
  if (reference <= 0.0) return {};
  // No time gap here: the odometry does not tie another component's keyframes to the query.
  std::vector<std::pair<double, int>> ranked;  // (-score, keyframe)
  for (const auto& [entry, score] : bow_.scores(q)) {
    const int k = bow_keyframe_[static_cast<std::size_t>(entry)];
    const Keyframe& kf = keyframes_[static_cast<std::size_t>(k)];
    if (graph_.connected(kf.node, query.node)) continue;
    if (score < options_.min_appearance_score * reference) continue;
    ranked.emplace_back(-score, k);
  }
  return smallest_first(std::move(ranked), options_.max_candidates);
}

void LoopCloser::update_appearance() {
  if (options_.vocabulary_keyframes == 0 || described_ < options_.vocabulary_keyframes) return;
  // Only another component's keyframes are searched by appearance: a run in one piece
  // trains nothing and pays nothing.
  if (graph_.components() < 2) return;
  if (!vocabulary_ || (described_ >= next_training_ && described_ <= kLastTrainingKeyframes)) {
    // Trained on every step-th descriptor of every keyframe so far, then every keyframe's
    // vector in the new words.
    int total = 0;
    for (const Keyframe& kf : keyframes_) total += kf.descriptors.rows;
    const int step = (total + kTrainingDescriptors - 1) / kTrainingDescriptors;
    std::vector<cv::Mat> training;
    for (const Keyframe& kf : keyframes_) {
      if (kf.descriptors.empty()) continue;
      cv::Mat rows;
      for (int r = 0; r < kf.descriptors.rows; r += step) rows.push_back(kf.descriptors.row(r));
      training.push_back(rows);
    }
    vocabulary_ = Vocabulary::train(training, VocabularyOptions{});
    next_training_ = 2 * described_;
    bow_ = BowDatabase();
    bow_keyframe_.clear();
    for (Keyframe& kf : keyframes_) kf.bow_entry = -1;
    indexed_ = 0;
  }
  for (; indexed_ < keyframes_.size(); ++indexed_) {
    Keyframe& kf = keyframes_[indexed_];
    if (kf.descriptors.empty()) continue;
    kf.bow_entry = bow_.add(vocabulary_->transform(kf.descriptors));
    bow_keyframe_.push_back(static_cast<int>(indexed_));
  }
}

std::vector<LoopEvent> LoopCloser::propose_merge(const Match& m, LoopEvent event) {
  const Keyframe& query = keyframes_.back();
  const Keyframe& old = keyframes_[static_cast<std::size_t>(m.keyframe)];
  const Eigen::Isometry3d C_q = graph_.corrected(query.node);
  // Where a loop puts the new component's frame in the old one's, under the graph's current
  // poses (a join elsewhere may have moved either since an earlier loop was found).
  const auto offset = [&](int old_node, int new_node, const Eigen::Isometry3d& T_old_new) {
    return Eigen::Isometry3d(graph_.corrected(old_node) * T_old_new *
                             graph_.corrected(new_node).inverse());
  };
  const Eigen::Isometry3d T_wold_wnew = offset(old.node, query.node, m.T_old_new);
  // Both frames are gravity-aligned: their offset must be a yaw.
  const double tilt_deg =
      std::acos(std::clamp(T_wold_wnew.linear()(2, 2), -1.0, 1.0)) * factors::kRadToDeg;
  if (tilt_deg > kMaxMergeTiltDeg) return {};

  MergeHypothesis h;
  h.old_node = old.node;
  h.new_node = query.node;
  h.T_old_new = m.T_old_new;
  h.event = event;
  // The earlier hypotheses between the same two components that place this keyframe where
  // this loop does.
  std::vector<std::size_t> agreeing;
  for (std::size_t k = 0; k < hypotheses_.size(); ++k) {
    const MergeHypothesis& other = hypotheses_[k];
    if (!graph_.connected(other.old_node, old.node) ||
        !graph_.connected(other.new_node, query.node))
      continue;
    const Eigen::Isometry3d a = offset(other.old_node, other.new_node, other.T_old_new) * C_q;
    const Eigen::Isometry3d b = T_wold_wnew * C_q;
    if ((a.translation() - b.translation()).norm() > kMergeAgreementM ||
        factors::rotation_angle_deg(a.rotation(), b.rotation()) > kMergeAgreementDeg)
      continue;
    agreeing.push_back(k);
  }
  if (static_cast<int>(agreeing.size()) + 1 < options_.merge_loops) {
    hypotheses_.push_back(h);
    if (hypotheses_.size() > kMaxHypotheses) hypotheses_.erase(hypotheses_.begin());
    return {};
  }
  std::vector<LoopEvent> added;
  for (const std::size_t k : agreeing) {
    graph_.add_loop(hypotheses_[k].old_node, hypotheses_[k].new_node, hypotheses_[k].T_old_new);
    added.push_back(hypotheses_[k].event);
  }
  graph_.add_loop(h.old_node, h.new_node, h.T_old_new);
  added.push_back(h.event);
  // The hypotheses between the two components now joined are spent.
  hypotheses_.erase(std::remove_if(hypotheses_.begin(), hypotheses_.end(),
                                   [&](const MergeHypothesis& other) {
                                     return graph_.connected(other.old_node, other.new_node);
                                   }),
                    hypotheses_.end());
  return added;
}

std::vector<LoopEvent> LoopCloser::add_keyframe(std::int64_t image_t_ns, std::int64_t t_ns,
                                                const Eigen::Isometry3d& T_w_b,
                                                const std::vector<LoopPoint>& points,
                                                const Eigen::Isometry3d& T_b_c) {
  Keyframe kf;
  kf.t_ns = t_ns;
  const NodeLink link = segment_next_  ? NodeLink::kNewSegment
                        : bridge_next_ ? NodeLink::kGap
                                       : NodeLink::kOdometry;
  kf.node = graph_.add_node(T_w_b, link);
  bridge_next_ = false;
  segment_next_ = false;
  kf.T_b_c = T_b_c;
  keyframes_.push_back(std::move(kf));
  Keyframe& query = keyframes_.back();

  std::optional<Match> best, best_other;
  const auto image = images_.find(image_t_ns);
  if (image != images_.end()) {
    // The query: the keyframe's triangulated points in its camera, described at their pixels.
    const Eigen::Isometry3d T_c_w = (T_w_b * T_b_c).inverse();
    std::vector<cv::KeyPoint> keypoints;
    std::vector<Eigen::Vector3d> p_c_all;
    for (const LoopPoint& p : points) {
      const auto uv = image->second.uv.find(p.id);
      if (uv == image->second.uv.end()) continue;
      const Eigen::Vector3d p_c = T_c_w * p.p_w;
      if (!p_c.allFinite() || p_c.z() < kMinRayZ * p_c.norm()) continue;
      cv::KeyPoint k(static_cast<float>(uv->second.x()), static_cast<float>(uv->second.y()),
                     kPatchSize, 0.0f);
      k.class_id = static_cast<int>(p_c_all.size());
      keypoints.push_back(k);
      p_c_all.push_back(p_c);
    }
    cv::Mat query_descriptors;
    if (!keypoints.empty()) orb_->compute(image->second.gray, keypoints, query_descriptors);
    // compute() drops points too near the border: class_id says which point each row is.
    std::vector<Eigen::Vector3d> p_c;
    for (const cv::KeyPoint& k : keypoints)
      p_c.push_back(p_c_all[static_cast<std::size_t>(k.class_id)]);
    describe_corners(image->second, &query);
    if (!query.descriptors.empty()) ++described_;
    update_appearance();
    images_.erase(images_.begin(), std::next(image));

    const bool resting = !loops_.empty() && static_cast<double>(t_ns - loops_.back().t_ns) * 1e-9 <
                                                options_.min_interval_s;
    if (!resting && static_cast<int>(p_c.size()) >= options_.min_inliers) {
      for (const int c : candidates(query, p_c)) {
        ++candidates_matched_;
        const std::optional<Match> m = match(query, p_c, query_descriptors, c, true);
        if (m && (!best || m->inliers > best->inliers)) best = m;
      }
      for (const int c : appearance_candidates(query)) {
        ++candidates_matched_;
        const std::optional<Match> m = match(query, p_c, query_descriptors, c, false);
        if (m && (!best_other || m->inliers > best_other->inliers)) best_other = m;
      }
    }
  }
  if (!best && !best_other) return {};

  const auto event_of = [&](const Match& m) {
    const Keyframe& old = keyframes_[static_cast<std::size_t>(m.keyframe)];
    // How far the loop would move the keyframe from where the graph has it now.
    const Eigen::Isometry3d C_q = graph_.corrected(query.node);
    const Eigen::Isometry3d C_loop = graph_.corrected(old.node) * m.T_old_new;
    LoopEvent event;
    event.t_ns = query.t_ns;
    event.old_t_ns = old.t_ns;
    event.matches = m.matches;
    event.inliers = m.inliers;
    event.correction_m = (C_loop.translation() - C_q.translation()).norm();
    event.correction_deg = factors::rotation_angle_deg(C_loop.rotation(), C_q.rotation());
    event.T_old_new = m.T_old_new;
    event.joins_segments = !graph_.connected(old.node, query.node);
    event.old_from_map = old.loaded;
    return event;
  };
  std::vector<LoopEvent> added;
  if (best) {
    const LoopEvent event = event_of(*best);
    // A match that would move the keyframe beyond the search region is a wrong place.
    if (event.correction_m <= options_.search_radius_m &&
        event.correction_deg <= options_.max_view_angle_deg) {
      graph_.add_loop(keyframes_[static_cast<std::size_t>(best->keyframe)].node, query.node,
                      best->T_old_new);
      added.push_back(event);
    }
  }
  if (best_other) {
    const std::vector<LoopEvent> merged = propose_merge(*best_other, event_of(*best_other));
    added.insert(added.end(), merged.begin(), merged.end());
  }
  if (added.empty()) return {};
  graph_.optimize();
  loops_.insert(loops_.end(), added.begin(), added.end());
  return added;
}

Eigen::Isometry3d LoopCloser::correct(const Eigen::Isometry3d& T_w_b) const {
  if (!corrects()) return T_w_b;
  return graph_.drift(graph_.size() - 1) * T_w_b;
}

std::vector<CorrectedKeyframe> LoopCloser::corrected_keyframes() const {
  std::vector<CorrectedKeyframe> out;
  out.reserve(keyframes_.size());
  for (const Keyframe& kf : keyframes_)
    if (!kf.loaded) out.push_back({kf.t_ns, graph_.corrected(kf.node)});
  return out;
}

void LoopCloser::load_map(const std::vector<MapKeyframe>& map) {
  if (!keyframes_.empty()) throw std::logic_error("LoopCloser::load_map: after the first keyframe");
  for (const MapKeyframe& m : map) {
    Keyframe kf;
    kf.t_ns = m.t_ns;
    kf.node = graph_.add_node(m.T_w_b);
    graph_.hold(kf.node);
    kf.T_b_c = m.T_b_c;
    kf.descriptors = m.descriptors.clone();
    kf.xy = m.xy;
    kf.loaded = true;
    if (!kf.descriptors.empty()) ++described_;
    keyframes_.push_back(std::move(kf));
    ++loaded_;
  }
  segment_next_ = !map.empty();
}

std::vector<MapKeyframe> LoopCloser::map() const {
  std::map<int, int> size;  // component -> keyframes with descriptors
  for (const Keyframe& kf : keyframes_)
    if (!kf.descriptors.empty()) ++size[graph_.component_of(kf.node)];
  int largest = -1, most = 0;
  for (const auto& [component, n] : size) {
    if (n > most) {
      most = n;
      largest = component;
    }
  }
  // A loaded map stays the map: the run's keyframes are added once they are in its frame.
  if (loaded_ > 0) largest = graph_.component_of(keyframes_.front().node);
  std::vector<MapKeyframe> out;
  for (const Keyframe& kf : keyframes_) {
    if (kf.descriptors.empty() || graph_.component_of(kf.node) != largest) continue;
    MapKeyframe m;
    m.t_ns = kf.t_ns;
    m.T_w_b = graph_.corrected(kf.node);
    m.T_b_c = kf.T_b_c;
    m.descriptors = kf.descriptors;
    m.xy = kf.xy;
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace vins::loop
