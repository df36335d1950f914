// KLT tracker on the real EuRoC static clip and on synthetic corruptions of its frames.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"

namespace vins::frontend {
namespace {

const std::string kCam0Dir =
    std::string(VINS_SHARED_DATA_DIR) + "/euroc_v101_static_clip/mav0/cam0";

struct Image {
  std::int64_t t_ns;
  cv::Mat gray;
};

/// The 95 frames of the static clip, read from cam0/data.csv (loaded once).
const std::vector<Image>& static_clip() {
  static const std::vector<Image> images = [] {
    std::vector<Image> out;
    std::ifstream csv(kCam0Dir + "/data.csv");
    if (!csv) throw std::runtime_error("cannot open " + kCam0Dir + "/data.csv");
    std::string line;
    while (std::getline(csv, line)) {
      if (line.empty() || line[0] == '#') continue;
      const std::size_t comma = line.find(',');
      std::string name = line.substr(comma + 1);
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      Image im{std::stoll(line.substr(0, comma)),
               cv::imread(kCam0Dir + "/data/" + name, cv::IMREAD_GRAYSCALE)};
      if (im.gray.empty()) throw std::runtime_error("cannot read " + name);
      out.push_back(std::move(im));
    }
    return out;
  }();
  return images;
}

std::shared_ptr<const CameraModel> euroc_camera() { return make_camera(CameraCalibration{}); }

const FeatureObservation* find(const FrameFeatures& f, std::uint64_t id) {
  for (const FeatureObservation& o : f.features) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

/// The tracker's output over the whole static clip with default options (computed once).
const std::vector<FrameFeatures>& static_clip_tracks() {
  static const std::vector<FrameFeatures> frames = [] {
    FeatureTracker tracker(TrackerOptions{}, euroc_camera());
    std::vector<FrameFeatures> out;
    for (const Image& im : static_clip()) out.push_back(tracker.track(im.t_ns, im.gray));
    return out;
  }();
  return frames;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1))];
}

TEST(FeatureTracker, StaticClipTracksPersistWithoutDrift) {
  const std::vector<Image>& clip = static_clip();
  ASSERT_EQ(clip.size(), 95u);
  const std::vector<FrameFeatures>& frames = static_clip_tracks();
  const FrameFeatures& first = frames.front();
  const FrameFeatures& last = frames.back();
  ASSERT_EQ(first.features.size(), 150u);

  // The scene is static but the camera settles by about (0.4, 1.7) px over the clip (phase
  // correlation of frame 0 vs 94), so drift is measured against a direct frame 0 -> 94 LK.
  std::vector<cv::Point2f> p0, p1;
  std::vector<std::uint64_t> ids;
  for (const FeatureObservation& f0 : first.features) {
    const FeatureObservation* f = find(last, f0.id);
    if (f == nullptr) continue;
    EXPECT_EQ(f->track_length, 95);
    ids.push_back(f0.id);
    p0.emplace_back(static_cast<float>(f0.uv.x()), static_cast<float>(f0.uv.y()));
  }
  EXPECT_GE(ids.size(), 120u) << "of 150 features born in frame 0";
  p1 = p0;
  std::vector<uchar> status;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(
      clip.front().gray, clip.back().gray, p0, p1, status, err, cv::Size(21, 21), 3,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-3),
      cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<double> drift, displacement;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const Eigen::Vector2d uv94 = find(last, ids[k])->uv;
    displacement.push_back((uv94 - Eigen::Vector2d(p0[k].x, p0[k].y)).norm());
    if (status[k]) drift.push_back((uv94 - Eigen::Vector2d(p1[k].x, p1[k].y)).norm());
  }
  EXPECT_LT(percentile(drift, 0.5), 0.15);
  EXPECT_LT(percentile(drift, 0.9), 0.4);
  // The true motion is under 2 px: the chained tracks must not exceed it by more than 1 px.
  EXPECT_LT(percentile(displacement, 0.9), 2.5);
}

TEST(FeatureTracker, StaticClipInventsNoMotion) {
  // The drone sits on the floor; over frames 0-5 the image is still to < 0.02 px (phase
  // correlation), later the camera vibrates by ~0.1 px per frame. Flow = velocity * dt [px].
  const std::vector<Image>& clip = static_clip();
  const std::vector<FrameFeatures>& frames = static_clip_tracks();
  const double f_px = euroc_camera()->focal_length();
  std::vector<double> still_flow, residual;
  for (std::size_t k = 1; k < frames.size(); ++k) {
    EXPECT_GE(frames[k].features.size(), 140u) << "frame " << k;
    const double dt = 1e-9 * static_cast<double>(frames[k].t_ns - frames[k - 1].t_ns);
    std::vector<double> fx, fy;
    for (const FeatureObservation& f : frames[k].features) {
      if (f.track_length == 1) {
        EXPECT_EQ(f.velocity, Eigen::Vector2d::Zero());
        continue;
      }
      fx.push_back(f.velocity.x() * dt * f_px);
      fy.push_back(f.velocity.y() * dt * f_px);
    }
    const Eigen::Vector2d median(percentile(fx, 0.5), percentile(fy, 0.5));
    for (std::size_t i = 0; i < fx.size(); ++i) {
      residual.push_back((Eigen::Vector2d(fx[i], fy[i]) - median).norm());
    }
    if (k <= 5) {
      cv::Mat a, b;  // phase correlation on a DFT-friendly central crop
      const cv::Rect crop(120, 48, 512, 384);
      clip[k - 1].gray(crop).convertTo(a, CV_64F);
      clip[k].gray(crop).convertTo(b, CV_64F);
      const cv::Point2d shift = cv::phaseCorrelate(a, b);
      ASSERT_LT(std::hypot(shift.x, shift.y), 0.02) << "frame " << k << " is not still";
      for (std::size_t i = 0; i < fx.size(); ++i) still_flow.push_back(std::hypot(fx[i], fy[i]));
      EXPECT_LT(median.norm(), 0.03) << "frame " << k;
    }
  }
  // Still frames: per-feature flow is sensor noise only. Measured p50 / p90: 0.035 / 0.099 px
  // with the frame-to-frame LK alone, 0.037 / 0.104 px with the affine refinement (each image
  // matched against one noisy reference patch instead of the previous image).
  EXPECT_LT(percentile(still_flow, 0.5), 0.05);
  EXPECT_LT(percentile(still_flow, 0.9), 0.115);
  // Whole clip: features move together (vibration is nearly a global shift).
  EXPECT_LT(percentile(residual, 0.5), 0.1);
  EXPECT_LT(percentile(residual, 0.9), 0.3);
}

TEST(FeatureTracker, IdsAreUniqueAndNeverReused) {
  const std::vector<FrameFeatures>& frames = static_clip_tracks();
  std::map<std::uint64_t, std::size_t> last_seen;  // id -> frame index
  std::map<std::uint64_t, int> length;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    std::uint64_t prev_id = 0;
    for (const FeatureObservation& f : frames[k].features) {
      EXPECT_GT(f.id, prev_id) << "ids sorted and unique within a frame";
      prev_id = f.id;
      const auto it = last_seen.find(f.id);
      if (it != last_seen.end()) {
        EXPECT_EQ(it->second + 1, k) << "id " << f.id << " came back after being lost";
        EXPECT_EQ(f.track_length, length[f.id] + 1);
      } else {
        EXPECT_EQ(f.track_length, 1);
      }
      last_seen[f.id] = k;
      length[f.id] = f.track_length;
      EXPECT_TRUE(f.uv.x() >= 1.0 && f.uv.y() >= 1.0 && f.uv.x() <= 750.0 && f.uv.y() <= 478.0);
    }
  }
}

TEST(FeatureTracker, UndistortedCoordinatesMatchTheCamera) {
  const auto cam = euroc_camera();
  for (const FeatureObservation& f : static_clip_tracks()[10].features) {
    EXPECT_EQ(f.xy, cam->lift(f.uv));
  }
}

TEST(FeatureTracker, MinimumDistanceAndMaxFeatures) {
  TrackerOptions o;
  o.max_features = 60;
  o.min_distance_px = 45.0;
  FeatureTracker tracker(o, euroc_camera());
  for (int k = 0; k < 5; ++k) {
    const FrameFeatures f = tracker.track(static_clip()[k].t_ns, static_clip()[k].gray);
    EXPECT_LE(f.features.size(), 60u);
    EXPECT_GE(f.features.size(), 40u);
    for (std::size_t i = 0; i < f.features.size(); ++i) {
      for (std::size_t j = i + 1; j < f.features.size(); ++j) {
        EXPECT_GE((f.features[i].uv - f.features[j].uv).norm(), 44.0);
      }
    }
  }
}

TEST(FeatureTracker, Deterministic) {
  FeatureTracker a(TrackerOptions{}, euroc_camera());
  FeatureTracker b(TrackerOptions{}, euroc_camera());
  for (int k = 0; k < 12; ++k) {
    const FrameFeatures fa = a.track(static_clip()[k].t_ns, static_clip()[k].gray);
    const FrameFeatures fb = b.track(static_clip()[k].t_ns, static_clip()[k].gray);
    ASSERT_EQ(fa.features.size(), fb.features.size());
    for (std::size_t i = 0; i < fa.features.size(); ++i) {
      EXPECT_EQ(fa.features[i].id, fb.features[i].id);
      EXPECT_EQ(fa.features[i].uv, fb.features[i].uv);
      EXPECT_EQ(fa.features[i].velocity, fb.features[i].velocity);
    }
  }
}

TEST(FeatureTracker, BlackAndTexturelessFramesGiveNoFeatures) {
  FeatureTracker tracker(TrackerOptions{}, euroc_camera());
  const std::vector<Image>& clip = static_clip();
  const FrameFeatures f0 = tracker.track(clip[0].t_ns, clip[0].gray);
  ASSERT_EQ(f0.features.size(), 150u);
  const cv::Mat black = cv::Mat::zeros(480, 752, CV_8UC1);
  const cv::Mat gray(480, 752, CV_8UC1, cv::Scalar(128));
  EXPECT_TRUE(tracker.track(clip[1].t_ns, black).features.empty());
  EXPECT_TRUE(tracker.track(clip[2].t_ns, black).features.empty());
  EXPECT_TRUE(tracker.track(clip[3].t_ns, gray).features.empty());
  // Back to real images: fresh tracks with fresh ids.
  const FrameFeatures f4 = tracker.track(clip[4].t_ns, clip[4].gray);
  ASSERT_EQ(f4.features.size(), 150u);
  EXPECT_GT(f4.features.front().id, f0.features.back().id);
  for (const FeatureObservation& f : f4.features) EXPECT_EQ(f.track_length, 1);

  FeatureTracker fresh(TrackerOptions{}, euroc_camera());
  EXPECT_TRUE(fresh.track(1, gray).features.empty());
  EXPECT_TRUE(fresh.track(2, black).features.empty());
}

TEST(FeatureTracker, WrongImagesAreClearErrors) {
  FeatureTracker tracker(TrackerOptions{}, euroc_camera());
  try {
    tracker.track(1, cv::Mat::zeros(480, 640, CV_8UC1));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("640x480"), std::string::npos) << msg;
    EXPECT_NE(msg.find("752x480"), std::string::npos) << msg;
  }
  EXPECT_THROW(tracker.track(1, cv::Mat::zeros(480, 752, CV_8UC3)), std::invalid_argument);
  EXPECT_THROW(tracker.track(1, cv::Mat()), std::invalid_argument);
  tracker.track(100, static_clip()[0].gray);
  EXPECT_THROW(tracker.track(100, static_clip()[1].gray), std::invalid_argument);
  EXPECT_EQ(tracker.track(101, static_clip()[1].gray).features.size(), 150u);

  TrackerOptions bad;
  bad.window_px = 20;
  try {
    FeatureTracker t(bad, euroc_camera());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "invalid tracker options: window_px must be odd and in [5, 61] px;");
  }
  bad = TrackerOptions{};
  bad.refine_window_px = 20;
  bad.refine_max_iterations = 0;
  bad.refine_epsilon_px = 0.0;
  bad.refine_max_correction_px = 11.0;
  try {
    FeatureTracker t(bad, euroc_camera());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "invalid tracker options: refine_window_px must be odd and in [5, 63] px; "
                 "refine_max_iterations must be in [1, 100]; refine_epsilon_px must be in (0, 1] "
                 "px; refine_max_correction_px must be in (0, 10] px;");
  }
  bad = TrackerOptions{};
  bad.coarse_window_px = 12;  // even
  EXPECT_EQ(bad.validate().size(), 1u);
  bad.coarse_window_px = 23;  // larger than window_px
  EXPECT_EQ(bad.validate().size(), 1u);
  bad.coarse_window_px = 0;  // same as window_px
  EXPECT_TRUE(bad.validate().empty());
  EXPECT_THROW(FeatureTracker(TrackerOptions{}, nullptr), std::invalid_argument);
}

/// Pinhole camera without distortion: an integer image shift is then an exact epipolar motion.
std::shared_ptr<const CameraModel> pinhole_camera() {
  CameraCalibration c;
  c.distortion.setZero();
  return make_camera(c);
}

/// Image a shifted right by dx px (integer, exact; the uncovered strip replicates column 0).
cv::Mat shift_right(const cv::Mat& a, int dx) {
  cv::Mat b;
  cv::copyMakeBorder(a, b, 0, 0, dx, 0, cv::BORDER_REPLICATE);
  return b(cv::Rect(0, 0, a.cols, a.rows)).clone();
}

TEST(FeatureTracker, CorruptedPatchesAreRejected) {
  TrackerOptions o;
  o.equalize = false;  // keep pixel values comparable between the two images
  FeatureTracker tracker(o, pinhole_camera());
  const cv::Mat a = static_clip()[0].gray;
  const FrameFeatures fa = tracker.track(1000, a);
  ASSERT_GE(fa.features.size(), 70u);  // the raw (not equalized) image is dark

  // b = a seen after a sideways camera translation over a curved (non-planar) scene: pixels
  // move right by d(x, y) px, so the epipolar lines are horizontal and F is well defined.
  // Around some features a's content is also moved 5 px down: off their epipolar lines.
  auto disparity = [&](double x, double y) {
    const double sx = (x - 376.0) / 376.0, sy = (y - 240.0) / 240.0;
    return 2.0 + 3.0 * sx * sx + 3.0 * sy * sy;
  };
  const int dy = 5, half = 30;
  std::vector<Eigen::Vector2d> centers;  // in b
  for (const FeatureObservation& f : fa.features) {
    if (centers.size() >= 8) break;
    const Eigen::Vector2d c = f.uv + Eigen::Vector2d(disparity(f.uv.x(), f.uv.y()), 0.0);
    if (c.x() < half + 20 || c.y() < half + 20 || c.x() > a.cols - half - 20 ||
        c.y() > a.rows - half - 20) {
      continue;
    }
    bool far = true;
    for (const Eigen::Vector2d& o2 : centers) {
      far = far && (o2 - c).cwiseAbs().maxCoeff() > 2 * half + 40;
    }
    if (far) centers.push_back(c);
  }
  ASSERT_GE(centers.size(), 6u);
  cv::Mat map_x(a.size(), CV_32FC1), map_y(a.size(), CV_32FC1);
  for (int y = 0; y < a.rows; ++y) {
    for (int x = 0; x < a.cols; ++x) {
      bool corrupt = false;
      for (const Eigen::Vector2d& c : centers) {
        corrupt = corrupt || (std::abs(x - c.x()) <= half && std::abs(y - c.y()) <= half);
      }
      map_x.at<float>(y, x) = static_cast<float>(x - disparity(x, y));
      map_y.at<float>(y, x) = static_cast<float>(corrupt ? y - dy : y);
    }
  }
  cv::Mat b;
  cv::remap(a, b, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);

  const FrameFeatures fb = tracker.track(2000, b);
  int inside = 0, inside_rejected = 0, outside = 0, outside_kept = 0;
  for (const FeatureObservation& f : fa.features) {
    const Eigen::Vector2d moved = f.uv + Eigen::Vector2d(disparity(f.uv.x(), f.uv.y()), 0.0);
    double box = 1e9;  // Chebyshev distance to the nearest corrupted patch centre
    for (const Eigen::Vector2d& c : centers) {
      box = std::min(box, (moved - c).cwiseAbs().maxCoeff());
    }
    const FeatureObservation* g = find(fb, f.id);
    if (box < half - 12) {
      ++inside;
      if (g == nullptr) ++inside_rejected;
    } else if (box > half + 12 && moved.x() < a.cols - 15) {
      ++outside;
      if (g != nullptr && std::abs(g->uv.y() - f.uv.y()) < 0.2 &&
          std::abs(g->uv.x() - moved.x()) < 0.5) {
        ++outside_kept;
      }
    }
  }
  EXPECT_GE(inside, static_cast<int>(centers.size()));
  EXPECT_EQ(inside_rejected, inside);
  EXPECT_GE(outside_kept, 0.9 * outside) << "of " << outside;
  EXPECT_GE(tracker.last_stats().lost_ransac, static_cast<int>(centers.size()));
}

TEST(FeatureTracker, PredictionsSeedLargeMotion) {
  TrackerOptions o;
  o.pyramid_levels = 0;  // a 21 px window alone cannot follow a 25 px jump
  o.equalize = false;
  const cv::Mat a = static_clip()[0].gray;
  const cv::Mat b = shift_right(a, 25);
  auto count_exact = [&](bool predict) {
    FeatureTracker tracker(o, pinhole_camera());
    const FrameFeatures fa = tracker.track(1, a);
    if (predict) {
      std::map<std::uint64_t, Eigen::Vector2d> pred;
      for (const FeatureObservation& f : fa.features)
        pred[f.id] = f.uv + Eigen::Vector2d(24.0, 0.6);
      tracker.set_predictions(pred);
    }
    const FrameFeatures fb = tracker.track(2, b);
    int exact = 0, wrong = 0;
    for (const FeatureObservation& f : fa.features) {
      const FeatureObservation* g = find(fb, f.id);
      if (g == nullptr) continue;
      ((g->uv - f.uv - Eigen::Vector2d(25.0, 0.0)).norm() < 0.05 ? exact : wrong)++;
    }
    return std::make_tuple(exact, wrong, static_cast<int>(fa.features.size()));
  };
  const auto [without_exact, without_wrong, n] = count_exact(false);
  const auto [with_exact, with_wrong, n2] = count_exact(true);
  ASSERT_GE(n, 70);
  EXPECT_EQ(n, n2);
  EXPECT_LT(without_exact, 0.2 * n) << "without predictions, of " << n;
  EXPECT_GT(with_exact, 0.9 * n) << "with predictions, of " << n;
  EXPECT_EQ(with_wrong, 0);
}

TEST(FeatureTracker, PublishRateHalvesTheOutput) {
  TrackerOptions o;
  o.publish_rate_hz = 10.0;  // camera at 20 Hz
  FeatureTracker tracker(o, euroc_camera());
  const std::vector<Image>& clip = static_clip();
  int published = 0;
  std::int64_t last_t = 0;
  for (std::size_t k = 0; k < 40; ++k) {
    const FrameFeatures f = tracker.track(clip[k].t_ns, clip[k].gray);
    EXPECT_EQ(tracker.last_published(), k % 2 == 0) << "frame " << k;
    if (!tracker.last_published()) continue;
    ++published;
    if (last_t != 0) {
      EXPECT_NEAR(1e-9 * static_cast<double>(f.t_ns - last_t), 0.1, 1e-3);
    }
    last_t = f.t_ns;
    // Tracking still runs on every image: lengths count all of them.
    if (k == 38) {
      EXPECT_GE(f.features.front().track_length, 39);
    }
  }
  EXPECT_EQ(published, 20);
}

TEST(FeatureTracker, TheMaskKeepsFeaturesOffItsPixels) {
  // The right part of the image (u >= 500) is excluded; the scene moves right by 6 px per
  // image, so tracks cross into it and must end there, and none starts there.
  constexpr int kEdge = 500;
  cv::Mat usable(480, 752, CV_8UC1, cv::Scalar(255));
  usable.colRange(kEdge, 752).setTo(0);
  TrackerOptions o;
  o.equalize = false;
  FeatureTracker tracker(o, pinhole_camera(), usable);
  FeatureTracker unmasked(o, pinhole_camera());
  const cv::Mat a = static_clip()[0].gray;
  int lost_mask = 0, unmasked_right = 0;
  for (int k = 0; k < 8; ++k) {
    const cv::Mat image = shift_right(a, 6 * k);
    const FrameFeatures f = tracker.track(1 + k, image);
    ASSERT_GE(f.features.size(), 30u) << "image " << k;
    for (const FeatureObservation& obs : f.features) {
      EXPECT_LT(std::lround(obs.uv.x()), kEdge) << "feature " << obs.id << " in image " << k;
    }
    lost_mask += tracker.last_stats().lost_mask;
    for (const FeatureObservation& obs : unmasked.track(1 + k, image).features) {
      if (std::lround(obs.uv.x()) >= kEdge) ++unmasked_right;
    }
    EXPECT_EQ(unmasked.last_stats().lost_mask, 0);
  }
  // Features crossing the edge at 6 px per image: several per image after the first.
  EXPECT_GE(lost_mask, 7);
  EXPECT_GT(unmasked_right, 150);  // without the mask the right third holds features

  try {
    FeatureTracker t(o, pinhole_camera(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(255)));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "feature tracker: the mask of usable pixels must be 8-bit single-channel and "
                 "752x480 px (got 1 channel(s) of depth code 0, 640x480 px)");
  }
  EXPECT_THROW(FeatureTracker(o, pinhole_camera(), cv::Mat(480, 752, CV_8UC3)),
               std::invalid_argument);
}

}  // namespace
}  // namespace vins::frontend
