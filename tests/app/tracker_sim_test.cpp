// The KLT tracker on a rendered `vins sim` sequence, checked against the simulator's truth:
// runs of 20 consecutive observations triangulated with the TRUE camera poses reproject
// within 1 px (issue 5: >= 98 %; default options give 98.7 % here), and ids stay on their
// landmark.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "datasets/simulator.h"
#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"

namespace vins {
namespace {

struct Obs {
  std::size_t frame;
  Eigen::Vector2d uv;
  Eigen::Vector2d xy;
};

/// Point minimizing the reprojection error of obs (linear start, then Gauss-Newton).
Eigen::Vector3d triangulate(const std::vector<Obs>& obs,
                            const std::vector<Eigen::Isometry3d>& T_w_c,
                            const frontend::CameraModel& cam) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Obs& o : obs) {
    const Eigen::Isometry3d& T = T_w_c[o.frame];
    const Eigen::Vector3d d = (T.linear() * Eigen::Vector3d(o.xy.x(), o.xy.y(), 1.0)).normalized();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    b += P * T.translation();
  }
  Eigen::Vector3d X = A.ldlt().solve(b);
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (const Obs& o : obs) {
      const Eigen::Isometry3d T_c_w = T_w_c[o.frame].inverse();
      const Eigen::Vector3d p_c = T_c_w * X;
      if (p_c.z() <= 1e-6) continue;
      Eigen::Matrix<double, 2, 3> J;
      const Eigen::Vector2d r = cam.project(p_c, &J) - o.uv;
      const Eigen::Matrix<double, 2, 3> Jx = J * T_c_w.linear();
      H += Jx.transpose() * Jx;
      g += Jx.transpose() * r;
    }
    const Eigen::Vector3d dx = -H.ldlt().solve(g);
    X += dx;
    if (dx.norm() < 1e-10 * std::max(1.0, X.norm())) break;
  }
  return X;
}

TEST(TrackerOnSimulation, RunsOfTwentyTriangulateWithTruePoses) {
  datasets::SimOptions options;
  options.trajectory = "figure8";
  options.duration_s = 4.0;
  options.seed = 5;
  const datasets::Simulator sim(options);
  const std::shared_ptr<const frontend::CameraModel> cam = frontend::make_camera(options.camera);
  frontend::FeatureTracker tracker(frontend::TrackerOptions{}, cam);

  const std::size_t n = sim.frames().size();
  ASSERT_GE(n, 60u);
  std::vector<Eigen::Isometry3d> T_w_c(n);
  std::map<std::uint64_t, std::vector<Obs>> tracks;
  for (std::size_t i = 0; i < n; ++i) {
    T_w_c[i] = sim.T_w_c(sim.frames()[i].capture_ns);
    const frontend::FrameFeatures f = tracker.track(sim.frames()[i].stamp_ns, sim.render_frame(i));
    EXPECT_GE(f.features.size(), 100u) << "frame " << i;
    for (const frontend::FeatureObservation& o : f.features) {
      std::vector<Obs>& t = tracks[o.id];
      if (!t.empty()) {
        EXPECT_EQ(t.back().frame + 1, i) << "id " << o.id << " skipped a frame";
      }
      t.push_back(Obs{i, o.uv, o.xy});
    }
  }

  const int run_length = 20;
  int runs = 0, observations = 0, under_1px = 0, runs_checked = 0, runs_jumped = 0;
  for (const auto& [id, t] : tracks) {
    for (std::size_t s = 0; s + run_length <= t.size(); s += run_length) {
      const std::vector<Obs> run(t.begin() + static_cast<std::ptrdiff_t>(s),
                                 t.begin() + static_cast<std::ptrdiff_t>(s + run_length));
      ++runs;
      const Eigen::Vector3d X = triangulate(run, T_w_c, *cam);
      for (const Obs& o : run) {
        const Eigen::Vector3d p_c = T_w_c[o.frame].inverse() * X;
        ++observations;
        if (p_c.z() > 0.0 && (cam->project(p_c) - o.uv).norm() < 1.0) ++under_1px;
      }
      // Id jumps: step by step, the track moves like the landmark under its first pixel
      // (steps where that landmark is hidden are not checked). A corner formed by two surfaces
      // at different depths (a T-junction) slides and is counted here too.
      const std::optional<Eigen::Vector3d> landmark =
          sim.landmark_at_pixel(run.front().frame, run.front().uv);
      if (!landmark) continue;
      bool jumped = false;
      int checked = 0;
      for (std::size_t k = 1; k < run.size(); ++k) {
        const auto a = sim.project_visible(run[k - 1].frame, *landmark);
        const auto b = sim.project_visible(run[k].frame, *landmark);
        if (!a || !b) continue;
        ++checked;
        jumped = jumped || ((run[k].uv - run[k - 1].uv) - (*b - *a)).norm() > 2.0;
      }
      if (checked == 0) continue;
      ++runs_checked;
      if (jumped) ++runs_jumped;
    }
  }
  std::printf("runs %d, under 1 px %d of %d (%.2f %%), id jumps %d of %d\n", runs, under_1px,
              observations, 100.0 * under_1px / std::max(1, observations), runs_jumped,
              runs_checked);
  ASSERT_GE(runs, 300);
  EXPECT_GE(under_1px, 0.98 * observations) << under_1px << " of " << observations;
  ASSERT_GE(runs_checked, 0.9 * runs);
  EXPECT_LE(runs_jumped, 0.01 * runs_checked) << runs_jumped << " of " << runs_checked;
}

}  // namespace
}  // namespace vins
