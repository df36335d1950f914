#include "estimator/window_blocks.h"

#include <cmath>

#include "factors/pose_manifold.h"

namespace vins::estimator {

WindowBlocks WindowBlocks::from(const SlidingWindow& window, const FeatureManager& features,
                                const Calibration& calib) {
  WindowBlocks b;
  std::vector<std::pair<std::uint64_t, double>> depths;
  for (const auto& [id, track] : features.tracks()) {
    if (track.status == TrackStatus::kTriangulated && window.index_of(track.anchor()) >= 0)
      depths.emplace_back(id, track.inv_depth);
  }
  const std::size_t frames = static_cast<std::size_t>(window.size());
  // Depths, (pose 7 + speed-bias 9) per frame, extrinsic 7, td 1; never resized again, so the
  // pointers stay valid.
  b.values_.resize(depths.size() + (7 + 9) * frames + 7 + 1);
  double* next = b.values_.data();
  for (const auto& [id, inv_depth] : depths) {
    *next = inv_depth;
    b.inv_depth.emplace(id, next++);
  }
  for (const WindowFrame& f : window.frames()) {
    factors::pose_to_array(f.state.p_w_b, f.state.q_w_b.normalized(), next);
    b.pose.emplace(f.id, next);
    next += 7;
    Eigen::Map<Eigen::Matrix<double, 9, 1>> m(next);
    m << f.state.v_w_b, f.state.ba, f.state.bg;
    b.speed_bias.emplace(f.id, next);
    next += 9;
  }
  factors::pose_to_array(calib.T_b_c.translation(), Eigen::Quaterniond(calib.T_b_c.linear()), next);
  b.extrinsic = next;
  next += 7;
  *next = calib.td_s;
  b.td = next;
  for (const auto& [id, cut_ns] : calib.td_cut_ns)
    b.td_cut_s[id] = static_cast<double>(cut_ns) * 1e-9;
  return b;
}

void WindowBlocks::write_back(SlidingWindow& window, FeatureManager& features, Calibration& calib,
                              bool extrinsic_estimated, bool td_estimated) const {
  for (int k = 0; k < window.size(); ++k) {
    WindowFrame& f = window.at(k);
    const double* pose_block = pose.at(f.id);
    f.state.p_w_b = factors::pose_position(pose_block);
    f.state.q_w_b = factors::pose_rotation(pose_block);
    const Eigen::Map<const Eigen::Matrix<double, 9, 1>> sb(speed_bias.at(f.id));
    f.state.v_w_b = sb.segment<3>(0);
    f.state.ba = sb.segment<3>(3);
    f.state.bg = sb.segment<3>(6);
  }
  for (const auto& [id, d] : inv_depth) features.set_inverse_depth(id, *d);
  if (extrinsic_estimated) {
    calib.T_b_c = Eigen::Isometry3d::Identity();
    calib.T_b_c.linear() = factors::pose_rotation(extrinsic).toRotationMatrix();
    calib.T_b_c.translation() = factors::pose_position(extrinsic);
  }
  if (td_estimated) calib.td_s = td[0];
}

double* WindowBlocks::block(const factors::BlockKey& key) {
  using factors::BlockKind;
  switch (key.kind) {
    case BlockKind::kPose: {
      auto it = pose.find(key.frame_id);
      return it == pose.end() ? nullptr : it->second;
    }
    case BlockKind::kSpeedBias: {
      auto it = speed_bias.find(key.frame_id);
      return it == speed_bias.end() ? nullptr : it->second;
    }
    case BlockKind::kInverseDepth: {
      auto it = inv_depth.find(key.index);
      return it == inv_depth.end() ? nullptr : it->second;
    }
    case BlockKind::kExtrinsic:
      return extrinsic;
    case BlockKind::kTimeOffset:
      return td;
  }
  return nullptr;
}

bool WindowBlocks::all_finite() const {
  for (double x : values_)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace vins::estimator
