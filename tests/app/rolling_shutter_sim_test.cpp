// The estimator's rolling-shutter model against the simulator's rows: an observation moved back
// from its row's capture by FeatureManager's shift (rates and their rates of change from the
// true kinematics, to second order in the row delay) lands where the global-shutter projection
// at the frame time is, on fast_rotation (up to 2.7 rad/s) with a 30 ms readout.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "datasets/simulator.h"
#include "estimator/feature_manager.h"

namespace vins {
namespace {

TEST(RollingShutterSim, ShiftMovesEachObservationToTheFrameTime) {
  datasets::SimOptions options;
  options.trajectory = "fast_rotation";
  options.duration_s = 2.0;
  options.seed = 2;
  options.rolling_shutter_readout_s = 0.03;
  const datasets::Simulator sim(options);
  const Eigen::Isometry3d T_b_c = sim.T_w_b(0).inverse() * sim.T_w_c(0);
  std::vector<double> before, after;
  for (std::size_t k : {10u, 20u, 30u}) {
    const std::int64_t t = sim.frames()[k].capture_ns;
    const Eigen::Isometry3d T_w_c = sim.T_w_c(t);
    const datasets::BodyKinematics kin = sim.kinematics(t);
    const Eigen::Matrix3d R_c_b = T_b_c.linear().transpose();
    const Eigen::Vector3d w_b = kin.omega_b;
    const Eigen::Vector3d v_b = kin.q_w_b.conjugate() * kin.v_w_b;
    const Eigen::Vector3d t_bc = T_b_c.translation();
    const Eigen::Vector3d a_b =
        kin.q_w_b.conjugate() * kin.a_w_b + kin.alpha_b.cross(t_bc) + w_b.cross(w_b.cross(t_bc));
    const estimator::CameraRates rate{R_c_b * w_b, R_c_b * (v_b + w_b.cross(t_bc)),
                                      R_c_b * kin.alpha_b, R_c_b * a_b};
    estimator::FeatureManager fm;
    frontend::FrameFeatures frame;
    frame.t_ns = t;
    std::vector<Eigen::Vector2d> global;
    for (int v = 20; v < 480; v += 40) {
      for (int u = 20; u < 752; u += 60) {
        const auto p = sim.landmark_at_pixel(k, Eigen::Vector2d(u, v));
        if (!p) continue;
        const auto uv = sim.project_visible(k, *p);
        if (!uv) continue;
        frontend::FeatureObservation o;
        o.id = frame.features.size();
        o.uv = *uv;
        o.xy = sim.camera().lift(*uv);
        o.capture_delay_s = options.rolling_shutter_readout_s * uv->y() / sim.renderer().height();
        frame.features.push_back(o);
        const Eigen::Vector3d p_c = T_w_c.inverse() * *p;
        global.push_back(p_c.head<2>() / p_c.z());
      }
    }
    fm.add_frame(0, frame);
    ASSERT_FALSE(frame.features.empty());
    const estimator::CameraPoses poses{{0, T_w_c}};
    const std::map<estimator::FrameId, estimator::CameraRates> rates{{0, rate}};
    std::vector<Eigen::Vector3d> points;
    for (const auto& o : frame.features) points.push_back(*sim.landmark_at_pixel(k, o.uv));
    for (int it = 0; it < 4; ++it) {
      for (std::size_t i = 0; i < points.size(); ++i) fm.set_world_point(i, points[i], poses, 0.1);
      fm.predict_velocities(poses, rates);
    }
    for (const auto& [id, track] : fm.tracks()) {
      const estimator::TrackObservation& o = track.observations.at(0);
      before.push_back(458.0 * (o.xy - global[id]).norm());
      after.push_back(458.0 * (o.at_frame() - global[id]).norm());
    }
    std::printf("frame %zu: %zu observations, |w| %.2f rad/s\n", k, frame.features.size(),
                w_b.norm());
  }
  std::sort(before.begin(), before.end());
  std::sort(after.begin(), after.end());
  std::printf("row delay alone: median %.2f px, max %.2f; moved back: median %.3f px, max %.3f\n",
              before[before.size() / 2], before.back(), after[after.size() / 2], after.back());
  // 14.94 / 99.17 px before, 0.006 / 0.091 px after (first order in the delay: 0.35 / 4.0 px).
  EXPECT_GT(before[before.size() / 2], 10.0);
  EXPECT_LT(after[after.size() / 2], 0.02);
  EXPECT_LT(after.back(), 0.2);
}

}  // namespace
}  // namespace vins
