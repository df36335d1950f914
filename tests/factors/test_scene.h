// A small visual-inertial scene from the analytic trajectory: frames, IMU preintegrations between
// consecutive frames (1 kHz, noise-free), a forward-looking camera and inverse-depth features.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include "factors/imu_factor.h"
#include "factors/imu_preintegration.h"
#include "factors/pose_manifold.h"
#include "factors/projection_factor.h"
#include "factors/rotation.h"
#include "tests/factors/test_trajectory.h"

namespace vins::factors::testing {

/// One frame's true state and its parameter blocks.
struct SceneFrame {
  NavState truth;  ///< true state
  double pose[7];  ///< [p, q] block
  double sb[9];    ///< [v, ba, bg] block
};

/// One feature anchored in frame `anchor`.
struct SceneFeature {
  std::uint64_t id = 0;                              ///< feature id
  int anchor = 0;                                    ///< anchor frame index
  Eigen::Vector2d xy_anchor;                         ///< normalized coordinates in the anchor
  std::vector<std::pair<int, Eigen::Vector2d>> obs;  ///< (frame index, xy) in other frames
  double inverse_depth_truth = 0.0;                  ///< true inverse depth [1/m]
  double inverse_depth = 0.0;                        ///< parameter block
};

/// The whole scene.
struct Scene {
  std::vector<SceneFrame> frames;                             ///< frames in time order
  std::vector<std::shared_ptr<const ImuPreintegration>> imu;  ///< imu[k]: frame k -> k+1
  double extrinsic[7];                                        ///< T_b_c block
  std::vector<SceneFeature> features;                         ///< features
  Eigen::Vector3d G = Eigen::Vector3d(0.0, 0.0, 9.81);        ///< gravity vector
  Eigen::Matrix2d sqrt_info = (460.0 / 1.5) * Eigen::Matrix2d::Identity();  ///< projection weight
};

/// Builds a scene with num_frames frames 300 ms apart and features anchored in the first two.
inline Scene make_scene(int num_frames, int features_per_anchor, std::uint32_t seed) {
  constexpr std::int64_t kMs = 1000000;
  Scene scene;
  const Eigen::Vector3d ba(0.04, -0.02, 0.06);
  const Eigen::Vector3d bg(0.002, -0.003, 0.001);
  const AnalyticTrajectory traj(9.81, ba, bg);
  const auto samples = traj.samples(0, (400 + 300 * num_frames) * kMs, kMs);
  for (int k = 0; k < num_frames; ++k) {
    SceneFrame f;
    f.truth = traj.state((200 + 300 * k) * kMs);
    pose_to_array(f.truth.p_w_b, f.truth.q_w_b, f.pose);
    speed_bias_to_array(f.truth, f.sb);
    scene.frames.push_back(f);
  }
  for (int k = 0; k + 1 < num_frames; ++k) {
    scene.imu.push_back(std::make_shared<const ImuPreintegration>(ImuPreintegration::from_samples(
        samples, scene.frames[k].truth.t_ns, scene.frames[k + 1].truth.t_ns, ImuNoiseOptions{}, ba,
        bg)));
  }
  // Camera looking along body x (camera z), image x to body -y, image y to body -z.
  Eigen::Matrix3d R_bc;
  R_bc << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const Eigen::Quaterniond q_bc =
      Eigen::Quaterniond(R_bc) * exp_quat(Eigen::Vector3d(0.02, -0.03, 0.01));
  const Eigen::Vector3d t_bc(0.05, 0.02, -0.01);
  pose_to_array(t_bc, q_bc, scene.extrinsic);

  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  std::uniform_real_distribution<double> depth(4.0, 10.0);
  std::uint64_t next_id = 1;
  for (int anchor = 0; anchor < std::min(2, num_frames - 1); ++anchor) {
    const NavState& a = scene.frames[anchor].truth;
    int made = 0;
    while (made < features_per_anchor) {
      const Eigen::Vector3d P_c = depth(rng) * Eigen::Vector3d(u(rng), u(rng), 1.0);
      const Eigen::Vector3d P_w = a.q_w_b * (q_bc * P_c + t_bc) + a.p_w_b;
      SceneFeature feat;
      feat.id = next_id++;
      feat.anchor = anchor;
      feat.xy_anchor = P_c.head<2>() / P_c.z();
      feat.inverse_depth_truth = 1.0 / P_c.z();
      feat.inverse_depth = feat.inverse_depth_truth;
      for (int k = anchor + 1; k < num_frames; ++k) {
        const NavState& s = scene.frames[k].truth;
        const Eigen::Vector3d P_ck =
            q_bc.conjugate() * (s.q_w_b.conjugate() * (P_w - s.p_w_b) - t_bc);
        if (P_ck.z() > 0.5 && std::abs(P_ck.x()) < P_ck.z() && std::abs(P_ck.y()) < P_ck.z()) {
          feat.obs.emplace_back(k, P_ck.head<2>() / P_ck.z());
        }
      }
      if (!feat.obs.empty()) {
        scene.features.push_back(feat);
        ++made;
      }
    }
  }
  return scene;
}

}  // namespace vins::factors::testing
