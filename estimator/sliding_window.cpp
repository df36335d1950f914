#include "estimator/sliding_window.h"

#include <stdexcept>

namespace vins::estimator {

Eigen::Isometry3d body_pose(const factors::NavState& state) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = state.q_w_b.normalized().toRotationMatrix();
  T.translation() = state.p_w_b;
  return T;
}

void SlidingWindow::push(FrameId id, const factors::NavState& state,
                         std::optional<factors::ImuPreintegration> preint) {
  WindowFrame frame;
  frame.id = id;
  frame.state = state;
  if (!frames_.empty()) frame.preint = std::move(preint);
  frames_.push_back(std::move(frame));
}

FrameId SlidingWindow::remove_oldest() {
  if (frames_.empty()) throw std::logic_error("SlidingWindow::remove_oldest on an empty window");
  const FrameId id = frames_.front().id;
  frames_.pop_front();
  if (!frames_.empty()) frames_.front().preint.reset();
  return id;
}

FrameId SlidingWindow::drop_second_newest() {
  if (frames_.size() < 3)
    throw std::logic_error("SlidingWindow::drop_second_newest needs 3 frames");
  WindowFrame& second = frames_[frames_.size() - 2];
  WindowFrame& newest = frames_.back();
  const FrameId id = second.id;
  if (second.preint && newest.preint) {
    factors::ImuPreintegration merged = *second.preint;
    merged.append(*newest.preint);
    newest.preint = std::move(merged);
  } else {
    newest.preint.reset();
  }
  frames_.erase(frames_.end() - 2);
  return id;
}

int SlidingWindow::index_of(FrameId id) const {
  for (std::size_t k = 0; k < frames_.size(); ++k) {
    if (frames_[k].id == id) return static_cast<int>(k);
  }
  return -1;
}

CameraPoses SlidingWindow::camera_poses(const Eigen::Isometry3d& T_b_c) const {
  CameraPoses poses;
  for (const WindowFrame& f : frames_) poses[f.id] = body_pose(f.state) * T_b_c;
  return poses;
}

int SlidingWindow::repropagate_drifted(double max_dba, double max_dbg) {
  int count = 0;
  for (std::size_t k = 1; k < frames_.size(); ++k) {
    std::optional<factors::ImuPreintegration>& preint = frames_[k].preint;
    const factors::NavState& start = frames_[k - 1].state;
    if (!preint) continue;
    if ((preint->ba_lin() - start.ba).norm() > max_dba ||
        (preint->bg_lin() - start.bg).norm() > max_dbg) {
      preint->repropagate(start.ba, start.bg);
      ++count;
    }
  }
  return count;
}

}  // namespace vins::estimator
