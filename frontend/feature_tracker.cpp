#include "frontend/feature_tracker.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <opencv2/calib3d.hpp>

#include "factors/cpu_clock.h"

namespace vins::frontend {
namespace {

constexpr int kMinRansacPoints = 8;  // findFundamentalMat(FM_RANSAC) needs at least 8

bool finite(const cv::Point2f& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

using factors::thread_cpu_ms;

/// Adds the thread CPU time since the last call to a stage.
class StageClock {
 public:
  StageClock() : last_(thread_cpu_ms()) {}
  /// Adds the time since the previous lap (or construction) to *stage_ms.
  void lap(double* stage_ms) {
    const double now = thread_cpu_ms();
    *stage_ms += now - last_;
    last_ = now;
  }

 private:
  double last_;
};

/// options, or std::invalid_argument naming every invalid field (and a null camera), before
/// any member is built from them.
const TrackerOptions& checked(const TrackerOptions& options, const CameraModel* camera) {
  std::vector<std::string> errors = options.validate();
  if (camera == nullptr) errors.push_back("camera model is null");
  if (!errors.empty()) {
    std::ostringstream msg;
    msg << "invalid tracker options:";
    for (const std::string& e : errors) msg << ' ' << e << ';';
    throw std::invalid_argument(msg.str());
  }
  return options;
}

}  // namespace

FeatureTracker::FeatureTracker(const TrackerOptions& options,
                               std::shared_ptr<const CameraModel> camera, const cv::Mat& usable)
    : options_(checked(options, camera.get())),
      camera_(std::move(camera)),
      lk_(LkParameters{
          options_.window_px,
          options_.coarse_window_px > 0 ? options_.coarse_window_px : options_.window_px,
          options_.lk_max_iterations, options_.lk_epsilon_px}),
      detector_(options_.corner_block_px) {
  refine_params_.window_px = options_.refine_window_px;
  refine_params_.checkerboard = options_.refine_checkerboard;
  refine_params_.max_iterations = options_.refine_max_iterations;
  refine_params_.epsilon_px = options_.refine_epsilon_px;
  if (options_.equalize) {
    clahe_.emplace(options_.clahe_clip_limit, options_.clahe_tiles);
  }
  const CameraCalibration& calib = camera_->calibration();
  if (!usable.empty()) {
    if (usable.type() != CV_8UC1 || usable.cols != calib.width || usable.rows != calib.height) {
      std::ostringstream msg;
      msg << "feature tracker: the mask of usable pixels must be 8-bit single-channel and "
          << calib.width << "x" << calib.height << " px (got " << usable.channels()
          << " channel(s) of depth code " << usable.depth() << ", " << usable.cols << "x"
          << usable.rows << " px)";
      throw std::invalid_argument(msg.str());
    }
    usable_ = usable.clone();
  }
  if (calib.projection != ProjectionModel::kPinhole ||
      calib.distortion_model != DistortionModel::kRadialTangential) {
    seeing_ = cv::Mat(calib.height, calib.width, CV_8UC1, cv::Scalar(0));
    for (int v = 0; v < calib.height; ++v) {
      for (int u = 0; u < calib.width; ++u) {
        if (camera_->lift(Eigen::Vector2d(u, v)).allFinite()) seeing_.at<uchar>(v, u) = 255;
      }
    }
  }
}

bool FeatureTracker::usable_at(const cv::Point2f& uv) const {
  if (usable_.empty()) return true;
  const int u = static_cast<int>(std::lround(uv.x)), v = static_cast<int>(std::lround(uv.y));
  return u >= 0 && v >= 0 && u < usable_.cols && v < usable_.rows && usable_.at<uchar>(v, u) != 0;
}

void FeatureTracker::set_predictions(const std::map<std::uint64_t, Eigen::Vector2d>& predicted_uv) {
  predictions_ = predicted_uv;
}

bool FeatureTracker::decide_publish(std::int64_t t_ns) {
  if (options_.publish_rate_hz <= 0.0) return true;
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / options_.publish_rate_hz));
  if (!has_published_) {
    next_publish_ns_ = t_ns + period_ns;
    return true;
  }
  // Publish the image closest to the schedule: accept up to half a camera period early.
  const std::int64_t half_interval = (t_ns - prev_t_ns_) / 2;
  if (t_ns < next_publish_ns_ - half_interval) return false;
  next_publish_ns_ += period_ns;
  if (next_publish_ns_ <= t_ns) next_publish_ns_ = t_ns + period_ns;  // after a gap
  return true;
}

FrameFeatures FeatureTracker::track(std::int64_t t_ns, const cv::Mat& gray) {
  const CameraCalibration& calib = camera_->calibration();
  if (gray.empty()) throw std::invalid_argument("feature tracker: empty image");
  if (gray.type() != CV_8UC1) {
    std::ostringstream msg;
    msg << "feature tracker: image must be 8-bit single-channel (got " << gray.channels()
        << " channel(s) of depth code " << gray.depth() << ")";
    throw std::invalid_argument(msg.str());
  }
  if (gray.cols != calib.width || gray.rows != calib.height) {
    std::ostringstream msg;
    msg << "feature tracker: image is " << gray.cols << "x" << gray.rows
        << " px but the camera calibration is " << calib.width << "x" << calib.height << " px";
    throw std::invalid_argument(msg.str());
  }
  if (has_prev_ && t_ns <= prev_t_ns_) {
    std::ostringstream msg;
    msg << "feature tracker: image time " << t_ns << " ns is not after the previous image ("
        << prev_t_ns_ << " ns)";
    throw std::invalid_argument(msg.str());
  }

  stats_ = TrackerStats{};
  stats_.previous = static_cast<int>(tracks_.size());
  StageClock clock;
  const cv::Mat* img = &gray;
  if (clahe_) {
    clahe_->apply(gray, &equalized_);
    img = &equalized_;
  }
  clock.lap(&stats_.ms.equalize);
  // Built into the buffers of the pyramid before last (same size: no allocation).
  pyramid_.build(*img, options_.pyramid_levels, lk_.border_px(), options_.window_px);
  clock.lap(&stats_.ms.pyramid);

  if (has_prev_ && !tracks_.empty()) {
    const std::size_t n = tracks_.size();
    std::vector<cv::Point2f> prev_pts(n), cur_pts(n);
    std::vector<bool> predicted(n, false);
    for (std::size_t i = 0; i < n; ++i) {
      prev_pts[i] = tracks_[i].uv;
      cur_pts[i] = tracks_[i].uv;
      const auto it = predictions_.find(tracks_[i].id);
      if (it != predictions_.end() && it->second.allFinite()) {
        cur_pts[i] =
            cv::Point2f(static_cast<float>(it->second.x()), static_cast<float>(it->second.y()));
        predicted[i] = true;
      }
    }
    std::vector<std::uint8_t> status;
    lk_.track(prev_pyramid_, pyramid_, options_.pyramid_levels, prev_pts, &cur_pts, &status);
    // A predicted seed that failed gets a second chance from its previous position.
    std::vector<std::size_t> retry;
    for (std::size_t i = 0; i < n; ++i) {
      if (predicted[i] && !status[i]) retry.push_back(i);
    }
    if (!retry.empty()) {
      std::vector<cv::Point2f> p0, p1;
      for (std::size_t i : retry) p0.push_back(prev_pts[i]);
      p1 = p0;
      std::vector<std::uint8_t> s;
      lk_.track(prev_pyramid_, pyramid_, options_.pyramid_levels, p0, &p1, &s);
      for (std::size_t k = 0; k < retry.size(); ++k) {
        cur_pts[retry[k]] = p1[k];
        status[retry[k]] = s[k];
      }
    }

    clock.lap(&stats_.ms.flow);
    std::vector<bool> keep(n, false);
    for (std::size_t i = 0; i < n; ++i) {
      if (!status[i] || !finite(cur_pts[i])) {
        ++stats_.lost_flow;
      } else if (!camera_->in_image(Eigen::Vector2d(cur_pts[i].x, cur_pts[i].y),
                                    options_.border_px)) {
        ++stats_.lost_border;
      } else if (!usable_at(cur_pts[i])) {
        ++stats_.lost_mask;
      } else {
        keep[i] = true;
      }
    }

    if (options_.forward_backward_px > 0.0) {
      std::vector<std::size_t> idx;
      std::vector<cv::Point2f> fwd, back;
      for (std::size_t i = 0; i < n; ++i) {
        if (!keep[i]) continue;
        idx.push_back(i);
        fwd.push_back(cur_pts[i]);
        back.push_back(prev_pts[i]);
      }
      if (!idx.empty()) {
        std::vector<std::uint8_t> s;
        // Seeded at the previous positions (the answer if the forward match is right), so
        // the base level alone exposes a wrong match.
        lk_.track(pyramid_, prev_pyramid_, std::min(1, options_.pyramid_levels), fwd, &back, &s);
        const double thr2 = options_.forward_backward_px * options_.forward_backward_px;
        for (std::size_t k = 0; k < idx.size(); ++k) {
          const cv::Point2f d = back[k] - prev_pts[idx[k]];
          if (!s[k] || !finite(back[k]) || d.x * d.x + d.y * d.y > thr2) {
            keep[idx[k]] = false;
            ++stats_.lost_fb;
          }
        }
      }
    }

    clock.lap(&stats_.ms.check);
    if (options_.affine_refinement) {
      for (std::size_t i = 0; i < n; ++i) {
        if (!keep[i]) continue;
        Track& t = tracks_[i];
        const Eigen::Vector2d guess(cur_pts[i].x, cur_pts[i].y);
        Eigen::Matrix2d warp = t.warp;
        Eigen::Vector2d uv = guess;
        if (t.reference && t.reference->track(gray, refine_params_, &warp, &uv) &&
            (uv - guess).norm() <= options_.refine_max_correction_px &&
            camera_->in_image(uv, options_.border_px)) {
          cur_pts[i] = cv::Point2f(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
          t.warp = warp;
          ++stats_.refined;
        } else if (t.reference && options_.refine_drop_failed) {
          keep[i] = false;  // no longer the patch it started as: slid, occluded or lost
          ++stats_.lost_refine;
        } else {
          t.reference = make_reference(gray, cur_pts[i]);
          t.warp = Eigen::Matrix2d::Identity();
          ++stats_.reanchored;
        }
        if (keep[i] && !usable_at(cur_pts[i])) {
          keep[i] = false;  // refined onto pixels the mask excludes
          ++stats_.lost_mask;
        }
      }
    }
    clock.lap(&stats_.ms.refine);
    // Fundamental-matrix RANSAC on the undistorted pinhole pixels of the survivors (what
    // CameraModel::undistort_pixel gives, from the lifted positions: each is lifted once).
    std::vector<std::size_t> idx;
    std::vector<cv::Point2f> un_prev, un_cur;
    std::vector<Eigen::Vector2d> cur_xy(n);
    const Eigen::Vector4d& in = calib.intrinsics;
    const double scale = calib.image_scale();
    const auto pinhole = [&in, scale](const Eigen::Vector2d& xy) {
      return Eigen::Vector2d(scale * in[0] * xy.x() + in[2], scale * in[1] * xy.y() + in[3]);
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (!keep[i]) continue;
      cur_xy[i] = camera_->lift(Eigen::Vector2d(cur_pts[i].x, cur_pts[i].y));
      const Eigen::Vector2d a = pinhole(tracks_[i].xy);
      const Eigen::Vector2d b = pinhole(cur_xy[i]);
      if (!a.allFinite() || !b.allFinite()) {
        keep[i] = false;
        ++stats_.lost_border;
        continue;
      }
      idx.push_back(i);
      un_prev.emplace_back(static_cast<float>(a.x()), static_cast<float>(a.y()));
      un_cur.emplace_back(static_cast<float>(b.x()), static_cast<float>(b.y()));
    }
    if (static_cast<int>(idx.size()) >= kMinRansacPoints) {
      std::vector<uchar> inlier;
      const cv::Mat F =
          cv::findFundamentalMat(un_prev, un_cur, cv::FM_RANSAC, options_.ransac_threshold_px,
                                 options_.ransac_confidence, inlier);
      if (!F.empty() && inlier.size() == idx.size()) {
        for (std::size_t k = 0; k < idx.size(); ++k) {
          if (!inlier[k]) {
            keep[idx[k]] = false;
            ++stats_.lost_ransac;
          }
        }
      }
    }

    clock.lap(&stats_.ms.ransac);
    std::vector<Track> survivors;
    survivors.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (keep[i]) {
        survivors.push_back(Track{tracks_[i].id, cur_pts[i], tracks_[i].length + 1, cur_xy[i],
                                  tracks_[i].reference, tracks_[i].warp});
      }
    }
    tracks_ = std::move(survivors);
  } else {
    tracks_.clear();
  }
  predictions_.clear();

  clock.lap(&stats_.ms.check);
  detect_new(*img);
  std::swap(prev_pyramid_, pyramid_);
  clock.lap(&stats_.ms.detect);
  if (options_.affine_refinement) {
    for (Track& t : tracks_) {
      if (t.length == 1) t.reference = make_reference(gray, t.uv);
    }
  }
  clock.lap(&stats_.ms.refine);

  FrameFeatures out;
  out.t_ns = t_ns;
  out.features.reserve(tracks_.size());
  const bool publish = decide_publish(t_ns);
  const double dt = has_published_ ? 1e-9 * static_cast<double>(t_ns - prev_published_t_ns_) : 0.0;
  for (const Track& t : tracks_) {
    FeatureObservation f;
    f.id = t.id;
    f.uv = Eigen::Vector2d(t.uv.x, t.uv.y);
    f.xy = t.xy;
    f.track_length = t.length;
    const auto it = prev_published_xy_.find(t.id);
    if (dt > 0.0 && it != prev_published_xy_.end()) f.velocity = (f.xy - it->second) / dt;
    out.features.push_back(f);
  }
  if (publish) {
    prev_published_xy_.clear();
    for (const FeatureObservation& f : out.features) prev_published_xy_.emplace(f.id, f.xy);
    prev_published_t_ns_ = t_ns;
    has_published_ = true;
  }
  clock.lap(&stats_.ms.output);
  stats_.published = publish;
  stats_.total = static_cast<int>(out.features.size());
  prev_t_ns_ = t_ns;
  has_prev_ = true;
  return out;
}

std::shared_ptr<const AffineReference> FeatureTracker::make_reference(const cv::Mat& gray,
                                                                      const cv::Point2f& uv) const {
  auto reference = std::make_shared<AffineReference>();
  if (!reference->build(gray, Eigen::Vector2d(uv.x, uv.y), refine_params_)) {
    return nullptr;
  }
  return reference;
}

void FeatureTracker::detect_new(const cv::Mat& img) {
  // Allowed region: inside the border and the usable pixels; each kept track blocks a disc of
  // min_distance_px.
  mask_.create(img.size(), CV_8UC1);
  mask_.setTo(0);
  const int b = static_cast<int>(std::ceil(options_.border_px));
  if (img.cols > 2 * b && img.rows > 2 * b) {
    mask_(cv::Rect(b, b, img.cols - 2 * b, img.rows - 2 * b)).setTo(255);
  }
  // Fisheye and omni cameras: no corners where the lift to the normalized plane fails (rays
  // 90 deg or more off the axis, outside an omni image circle).
  if (!seeing_.empty()) mask_ &= seeing_;
  if (!usable_.empty()) mask_ &= usable_;
  std::vector<std::size_t> order(tracks_.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [this](std::size_t a, std::size_t c) {
    return tracks_[a].length > tracks_[c].length;  // ties keep id order (older first)
  });
  const int radius = std::max(1, static_cast<int>(std::lround(options_.min_distance_px)));
  std::vector<bool> keep(tracks_.size(), false);
  int kept_count = 0;
  for (std::size_t i : order) {
    const cv::Point p(static_cast<int>(std::lround(tracks_[i].uv.x)),
                      static_cast<int>(std::lround(tracks_[i].uv.y)));
    const bool inside = p.x >= 0 && p.y >= 0 && p.x < img.cols && p.y < img.rows;
    if (!inside || mask_.at<uchar>(p) == 0 || kept_count >= options_.max_features) {
      ++stats_.lost_crowded;
      continue;
    }
    keep[i] = true;
    ++kept_count;
    cv::circle(mask_, p, radius, cv::Scalar(0), cv::FILLED);
  }
  std::vector<Track> kept;
  kept.reserve(options_.max_features);
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (keep[i]) kept.push_back(tracks_[i]);
  }
  tracks_ = std::move(kept);

  const int wanted = options_.max_features - static_cast<int>(tracks_.size());
  if (wanted <= 0) return;
  detector_.detect(img, mask_, wanted, options_.corner_quality, options_.min_distance_px,
                   &corners_);
  for (const cv::Point2f& c : corners_) {
    tracks_.push_back(Track{next_id_++, c, 1, camera_->lift(Eigen::Vector2d(c.x, c.y)), nullptr,
                            Eigen::Matrix2d::Identity()});
  }
  stats_.detected = static_cast<int>(corners_.size());
}

}  // namespace vins::frontend
