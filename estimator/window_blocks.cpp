#include "estimator/window_blocks.h"

#include <cmath>

#include "factors/pose_manifold.h"

namespace vins::estimator {

WindowBlocks WindowBlocks::from(const SlidingWindow& window, const FeatureManager& features,
                                const Calibration& calib) {
  WindowBlocks b;
  for (const WindowFrame& f : window.frames()) {
    factors::pose_to_array(f.state.p_w_b, f.state.q_w_b.normalized(), b.pose[f.id].data());
    std::array<double, 9>& sb = b.speed_bias[f.id];
    Eigen::Map<Eigen::Matrix<double, 9, 1>> m(sb.data());
    m << f.state.v_w_b, f.state.ba, f.state.bg;
  }
  for (const auto& [id, track] : features.tracks()) {
    if (track.status == TrackStatus::kTriangulated && window.index_of(track.anchor()) >= 0)
      b.inv_depth[id] = {track.inv_depth};
  }
  factors::pose_to_array(calib.T_b_c.translation(), Eigen::Quaterniond(calib.T_b_c.linear()),
                         b.extrinsic.data());
  b.td[0] = calib.td_s;
  for (const auto& [id, cut_ns] : calib.td_cut_ns)
    b.td_cut_s[id] = static_cast<double>(cut_ns) * 1e-9;
  return b;
}

void WindowBlocks::write_back(SlidingWindow& window, FeatureManager& features, Calibration& calib,
                              bool extrinsic_estimated, bool td_estimated) const {
  for (int k = 0; k < window.size(); ++k) {
    WindowFrame& f = window.at(k);
    const double* pose_block = pose.at(f.id).data();
    f.state.p_w_b = factors::pose_position(pose_block);
    f.state.q_w_b = factors::pose_rotation(pose_block);
    const Eigen::Map<const Eigen::Matrix<double, 9, 1>> sb(speed_bias.at(f.id).data());
    f.state.v_w_b = sb.segment<3>(0);
    f.state.ba = sb.segment<3>(3);
    f.state.bg = sb.segment<3>(6);
  }
  for (const auto& [id, d] : inv_depth) features.set_inverse_depth(id, d[0]);
  if (extrinsic_estimated) {
    calib.T_b_c = Eigen::Isometry3d::Identity();
    calib.T_b_c.linear() = factors::pose_rotation(extrinsic.data()).toRotationMatrix();
    calib.T_b_c.translation() = factors::pose_position(extrinsic.data());
  }
  if (td_estimated) calib.td_s = td[0];
}

double* WindowBlocks::block(const factors::BlockKey& key) {
  using factors::BlockKind;
  switch (key.kind) {
    case BlockKind::kPose: {
      auto it = pose.find(key.frame_id);
      return it == pose.end() ? nullptr : it->second.data();
    }
    case BlockKind::kSpeedBias: {
      auto it = speed_bias.find(key.frame_id);
      return it == speed_bias.end() ? nullptr : it->second.data();
    }
    case BlockKind::kInverseDepth: {
      auto it = inv_depth.find(key.index);
      return it == inv_depth.end() ? nullptr : it->second.data();
    }
    case BlockKind::kExtrinsic:
      return extrinsic.data();
    case BlockKind::kTimeOffset:
      return td.data();
  }
  return nullptr;
}

bool WindowBlocks::all_finite() const {
  auto finite = [](const auto& a) {
    for (double x : a)
      if (!std::isfinite(x)) return false;
    return true;
  };
  for (const auto& [id, a] : pose)
    if (!finite(a)) return false;
  for (const auto& [id, a] : speed_bias)
    if (!finite(a)) return false;
  for (const auto& [id, a] : inv_depth)
    if (!finite(a)) return false;
  return finite(extrinsic) && finite(td);
}

}  // namespace vins::estimator
