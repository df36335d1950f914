// datasets::SimExactTracks: a tracker's tracks with their observations replaced by the exact
// projections of the landmarks under their first pixels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <vector>

#include "datasets/sim_exact_tracks.h"
#include "datasets/simulator.h"
#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"

namespace vins::datasets {
namespace {

struct Tracked {
  std::unique_ptr<Simulator> sim;
  std::vector<frontend::FrameFeatures> frames;  ///< the KLT tracker's output, per image
};

/// figure8, 2 s, tracked once with the default tracker.
const Tracked& tracked() {
  static const Tracked t = [] {
    Tracked out;
    SimOptions o;
    o.trajectory = "figure8";
    o.duration_s = 2.0;
    o.seed = 3;
    out.sim = std::make_unique<Simulator>(o);
    frontend::FeatureTracker tracker(frontend::TrackerOptions{},
                                     frontend::make_camera(out.sim->options().camera));
    for (std::size_t i = 0; i < out.sim->frames().size(); ++i)
      out.frames.push_back(tracker.track(out.sim->frames()[i].stamp_ns, out.sim->render_frame(i)));
    return out;
  }();
  return t;
}

TEST(SimExactTracks, ObservationsAreTheLandmarksExactProjections) {
  const Tracked& t = tracked();
  const Simulator& sim = *t.sim;
  const auto camera = frontend::make_camera(sim.options().camera);
  SimExactTracks exact(sim);
  std::map<std::uint64_t, Eigen::Vector3d> landmark;  // under each track's first pixel
  std::vector<double> errors;
  std::size_t kept = 0, total = 0;
  for (std::size_t i = 0; i < t.frames.size(); ++i) {
    const frontend::FrameFeatures& f = t.frames[i];
    for (const frontend::FeatureObservation& o : f.features) {
      if (landmark.count(o.id)) continue;
      if (const auto p = sim.landmark_at_pixel(i, o.uv)) landmark[o.id] = *p;
    }
    const frontend::FrameFeatures out = exact.replace(f);
    EXPECT_EQ(out.t_ns, f.t_ns);
    std::map<std::uint64_t, frontend::FeatureObservation> by_id;
    for (const frontend::FeatureObservation& o : f.features) by_id[o.id] = o;
    for (const frontend::FeatureObservation& o : out.features) {
      ASSERT_TRUE(by_id.count(o.id)) << o.id;
      const frontend::FeatureObservation& in = by_id.at(o.id);
      EXPECT_EQ(o.track_length, in.track_length);
      ASSERT_TRUE(landmark.count(o.id));
      const auto uv = sim.project_visible(i, landmark.at(o.id));
      ASSERT_TRUE(uv.has_value());
      EXPECT_LT((o.uv - *uv).norm(), 1e-9);
      EXPECT_LT((o.xy - camera->lift(o.uv)).norm(), 1e-12);
      EXPECT_LE((o.uv - in.uv).norm(), 3.0);
      errors.push_back((o.uv - in.uv).norm());
    }
    kept += out.features.size();
    total += f.features.size();
  }
  // Nearly every tracked observation has an exact one, and the KLT positions are close to them.
  EXPECT_GT(static_cast<double>(kept), 0.95 * static_cast<double>(total));
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.1);
}

TEST(SimExactTracks, ATrackFarFromItsLandmarkEndsForGood) {
  const Tracked& t = tracked();
  const auto has = [](const frontend::FrameFeatures& f, std::uint64_t id) {
    return std::any_of(f.features.begin(), f.features.end(),
                       [id](const frontend::FeatureObservation& o) { return o.id == id; });
  };
  // A track seen in the first three images, its landmark taken in the first.
  std::size_t k = 0;
  while (k < t.frames[1].features.size() && !(has(t.frames[0], t.frames[1].features[k].id) &&
                                              has(t.frames[2], t.frames[1].features[k].id)))
    ++k;
  ASSERT_LT(k, t.frames[1].features.size());
  const std::uint64_t id = t.frames[1].features[k].id;
  SimExactTracks exact(*t.sim);
  ASSERT_TRUE(has(exact.replace(t.frames[0]), id));
  frontend::FrameFeatures second = t.frames[1];
  second.features[k].uv += Eigen::Vector2d(4.0, 0.0);  // more than 3 px off
  EXPECT_FALSE(has(exact.replace(second), id));
  EXPECT_FALSE(has(exact.replace(t.frames[2]), id));  // not re-admitted when back on track
}

TEST(SimExactTracks, NoiseIsWhiteGaussianOfTheGivenSigmaAndRepeatable) {
  const Tracked& t = tracked();
  const auto camera = frontend::make_camera(t.sim->options().camera);
  SimExactTracks exact(*t.sim), noisy(*t.sim, 3.0, 0.3), again(*t.sim, 3.0, 0.3);
  double sum_u = 0.0, sum_v = 0.0, sum_uu = 0.0, sum_vv = 0.0, sum_uv = 0.0;
  std::size_t n = 0;
  for (const frontend::FrameFeatures& f : t.frames) {
    const frontend::FrameFeatures a = exact.replace(f);
    const frontend::FrameFeatures b = noisy.replace(f);
    const frontend::FrameFeatures c = again.replace(f);
    ASSERT_EQ(a.features.size(), b.features.size());
    ASSERT_EQ(b.features.size(), c.features.size());
    for (std::size_t k = 0; k < a.features.size(); ++k) {
      ASSERT_EQ(a.features[k].id, b.features[k].id);
      EXPECT_EQ(b.features[k].uv, c.features[k].uv);  // same seed, same noise
      EXPECT_LT((b.features[k].xy - camera->lift(b.features[k].uv)).norm(), 1e-12);
      const Eigen::Vector2d d = b.features[k].uv - a.features[k].uv;
      sum_u += d.x();
      sum_v += d.y();
      sum_uu += d.x() * d.x();
      sum_vv += d.y() * d.y();
      sum_uv += d.x() * d.y();
      ++n;
    }
  }
  ASSERT_GT(n, 5000u);
  const double m = static_cast<double>(n);
  // Mean within 4 standard errors of 0, sigma within 5 % of 0.3 px, axes uncorrelated.
  EXPECT_LT(std::abs(sum_u / m), 4.0 * 0.3 / std::sqrt(m));
  EXPECT_LT(std::abs(sum_v / m), 4.0 * 0.3 / std::sqrt(m));
  EXPECT_NEAR(std::sqrt(sum_uu / m), 0.3, 0.015);
  EXPECT_NEAR(std::sqrt(sum_vv / m), 0.3, 0.015);
  EXPECT_LT(std::abs(sum_uv / m) / 0.09, 0.05);
  try {
    SimExactTracks bad(*t.sim, 3.0, -0.1);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "SimExactTracks: pixel_noise_px must be finite and >= 0");
  }
}

TEST(SimExactTracks, AnUnknownStampIsRefused) {
  SimExactTracks exact(*tracked().sim);
  frontend::FrameFeatures f;
  f.t_ns = 123;
  try {
    exact.replace(f);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "SimExactTracks: no simulated frame has the stamp 123");
  }
}

}  // namespace
}  // namespace vins::datasets
