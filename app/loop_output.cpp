#include "app/loop_output.h"

#include "estimator/sliding_window.h"

namespace vins::app {

LoopOutput::LoopOutput(const loop::LoopOptions& options,
                       std::shared_ptr<const frontend::CameraModel> camera,
                       const std::filesystem::path& out_dir,
                       const std::vector<loop::MapKeyframe>& map, std::string save_map)
    : closer_(options, std::move(camera)),
      keyframes_path_(out_dir / "keyframes_loop.tum"),
      save_map_(std::move(save_map)),
      tum_((out_dir / "trajectory_loop.tum").string()) {
  if (!map.empty()) closer_.load_map(map);
}

void LoopOutput::add_image(std::int64_t image_t_ns, const cv::Mat& gray,
                           const frontend::FrameFeatures& features) {
  closer_.add_image(image_t_ns, gray, features);
}

void LoopOutput::add_final_poses(const std::vector<estimator::FinalPose>& poses,
                                 const Eigen::Isometry3d& T_b_c) {
  for (const estimator::FinalPose& p : poses) {
    if (!p.keyframe) {
      closer_.forget_image(p.image_t_ns);
      continue;
    }
    const Eigen::Isometry3d T_w_b = estimator::body_pose(p.state);
    std::vector<loop::LoopPoint> points;
    points.reserve(p.points.size());
    for (const estimator::KeyframePoint& k : p.points) points.push_back({k.id, k.p});
    closer_.add_keyframe(p.image_t_ns, p.state.t_ns, T_w_b, points, T_b_c);
  }
}

void LoopOutput::write_pose(const factors::NavState& state) {
  factors::NavState out = state;
  // Passed through untouched while the newest keyframe's component (a reset the IMU did not
  // bridge starts one) has no loop.
  if (closer_.corrects()) {
    const Eigen::Isometry3d C = closer_.correct(estimator::body_pose(state));
    out.p_w_b = C.translation();
    out.q_w_b = Eigen::Quaterniond(C.rotation()).normalized();
  }
  tum_.write(out);
  poses_.push_back(out);
}

std::vector<factors::NavState> LoopOutput::keyframe_poses() const {
  std::vector<factors::NavState> out;
  for (const loop::CorrectedKeyframe& k : closer_.corrected_keyframes()) {
    factors::NavState s;
    s.t_ns = k.t_ns;
    s.p_w_b = k.T_w_b.translation();
    s.q_w_b = Eigen::Quaterniond(k.T_w_b.rotation()).normalized();
    if (!out.empty() && s.t_ns <= out.back().t_ns) s.t_ns = out.back().t_ns + 1;
    out.push_back(s);
  }
  return out;
}

void LoopOutput::finish() {
  datasets::TumWriter keyframes(keyframes_path_.string());
  for (const factors::NavState& s : keyframe_poses()) keyframes.write(s);
  if (save_map_.empty()) return;
  const std::vector<loop::MapKeyframe> map = closer_.map();
  loop::write_map(save_map_, map);
  map_keyframes_saved_ = static_cast<int>(map.size());
}

JsonValue LoopOutput::json() const {
  JsonValue out = JsonValue::object();
  out.set("keyframes", static_cast<unsigned long long>(closer_.keyframes()));
  out.set("candidates_matched", static_cast<unsigned long long>(closer_.candidates_matched()));
  out.set("loops_accepted", static_cast<unsigned long long>(closer_.loops().size()));
  out.set("vocabulary_words", static_cast<unsigned long long>(closer_.vocabulary_words()));
  out.set("map_keyframes_loaded", static_cast<unsigned long long>(closer_.map_keyframes()));
  if (map_keyframes_saved_ >= 0)
    out.set("map_keyframes_saved", static_cast<unsigned long long>(map_keyframes_saved_));
  std::size_t joining = 0;
  for (const loop::LoopEvent& e : closer_.loops()) joining += e.joins_segments ? 1 : 0;
  out.set("loops_joining_segments", static_cast<unsigned long long>(joining));
  JsonValue loops = JsonValue::array();
  for (const loop::LoopEvent& e : closer_.loops()) {
    JsonValue l = JsonValue::object();
    l.set("t_ns", static_cast<long long>(e.t_ns));
    l.set("old_t_ns", static_cast<long long>(e.old_t_ns));
    l.set("matches", static_cast<unsigned long long>(e.matches));
    l.set("inliers", static_cast<unsigned long long>(e.inliers));
    l.set("correction_m", e.correction_m);
    l.set("correction_deg", e.correction_deg);
    l.set("joins_segments", e.joins_segments);
    l.set("old_from_map", e.old_from_map);
    // [x, y, z, qx, qy, qz, qw], TUM's order.
    const Eigen::Quaterniond q(e.T_old_new.rotation());
    JsonValue pose = JsonValue::array();
    for (const double v : {e.T_old_new.translation().x(), e.T_old_new.translation().y(),
                           e.T_old_new.translation().z(), q.x(), q.y(), q.z(), q.w()})
      pose.push(v);
    l.set("T_old_new", pose);
    loops.push(l);
  }
  out.set("loops", loops);
  return out;
}

}  // namespace vins::app
