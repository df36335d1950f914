#include "estimator/final_poses.h"

#include <algorithm>

namespace vins::estimator {

void FinalPoses::published(FrameId id, std::int64_t image_t_ns, std::int64_t stamp_ns,
                           const factors::NavState& state) {
  waiting_[id] = Waiting{image_t_ns, stamp_ns, state};
}

void FinalPoses::dropped(FrameId id, const factors::NavState& state, FrameId anchor,
                         const factors::NavState& anchor_state) {
  const auto it = waiting_.find(id);
  if (it == waiting_.end()) return;
  // Anchors are keyframes (every window frame but the newest is one), so a dropped frame has
  // no dependents of its own.
  dependents_[anchor].push_back(
      Dependent{id, it->second.image_t_ns, it->second.stamp_ns, state, anchor_state});
  waiting_.erase(it);
}

FinalPose FinalPoses::carry(const Dependent& d, const factors::NavState& anchor_final) {
  // The anchor's correction as a rigid motion of the world: dT = T_final * T_drop^-1.
  const Eigen::Quaterniond dq = (anchor_final.q_w_b * d.anchor.q_w_b.conjugate()).normalized();
  FinalPose out{d.image_t_ns, d.state, false, {}};
  out.state.q_w_b = (dq * d.state.q_w_b).normalized();
  out.state.p_w_b = anchor_final.p_w_b + dq * (d.state.p_w_b - d.anchor.p_w_b);
  out.state.v_w_b = anchor_final.v_w_b + dq * (d.state.v_w_b - d.anchor.v_w_b);
  out.state.ba = d.state.ba + (anchor_final.ba - d.anchor.ba);
  out.state.bg = d.state.bg + (anchor_final.bg - d.anchor.bg);
  return out;
}

void FinalPoses::append_final(FrameId id, const factors::NavState& state,
                              std::vector<FinalPose>* out) const {
  if (const auto w = waiting_.find(id); w != waiting_.end())
    out->push_back(FinalPose{w->second.image_t_ns, state, false, {}});
  if (const auto d = dependents_.find(id); d != dependents_.end()) {
    for (const Dependent& dep : d->second) out->push_back(carry(dep, state));
  }
}

std::vector<FinalPose> FinalPoses::finalize(FrameId id, const factors::NavState& state) {
  std::vector<FinalPose> out;
  append_final(id, state, &out);
  if (waiting_.count(id) != 0) out.front().keyframe = true;
  waiting_.erase(id);
  dependents_.erase(id);
  return out;
}

std::vector<FinalPose> FinalPoses::discard() {
  std::vector<FinalPose> out;
  for (const auto& [id, w] : waiting_) {
    out.push_back(FinalPose{w.image_t_ns, w.published, false, {}});
    out.back().state.t_ns = w.stamp_ns;
  }
  for (const auto& [anchor, deps] : dependents_) {
    for (const Dependent& d : deps) {
      // Its published state was taken when it was the newest frame; the drop's is one solve
      // newer and in the same world frame.
      out.push_back(FinalPose{d.image_t_ns, d.state, false, {}});
      out.back().state.t_ns = d.stamp_ns;
    }
  }
  std::sort(out.begin(), out.end(),
            [](const FinalPose& a, const FinalPose& b) { return a.image_t_ns < b.image_t_ns; });
  waiting_.clear();
  dependents_.clear();
  return out;
}

std::vector<FinalPose> FinalPoses::peek(
    const std::map<FrameId, factors::NavState>& window_states) const {
  std::vector<FinalPose> out;
  for (const auto& [id, state] : window_states) append_final(id, state, &out);
  return out;
}

}  // namespace vins::estimator
