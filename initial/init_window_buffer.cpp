#include "initial/init_window_buffer.h"

#include <stdexcept>
#include <utility>

namespace vins::initial {

InitWindowBuffer::InitWindowBuffer(int keyframes, int max_stride)
    : keyframes_(keyframes), max_stride_(max_stride) {
  if (keyframes < 3) throw std::invalid_argument("InitWindowBuffer: keyframes must be >= 3");
  if (max_stride < 1) throw std::invalid_argument("InitWindowBuffer: max_stride must be >= 1");
}

void InitWindowBuffer::push(InitKeyframe keyframe, std::int64_t t_imu_ns,
                            std::optional<factors::ImuPreintegration> preint_from_previous) {
  if (entries_.empty()) {
    if (preint_from_previous)
      throw std::invalid_argument("InitWindowBuffer::push: first keyframe has no predecessor");
  } else {
    if (!preint_from_previous)
      throw std::invalid_argument("InitWindowBuffer::push: missing IMU from the previous keyframe");
    if (preint_from_previous->t0_ns() != entries_.back().t_imu_ns ||
        preint_from_previous->t1_ns() != t_imu_ns)
      throw std::invalid_argument(
          "InitWindowBuffer::push: IMU interval does not join the previous keyframe");
  }
  entries_.push_back(Entry{std::move(keyframe), t_imu_ns, std::move(preint_from_previous)});
  const std::size_t capacity = static_cast<std::size_t>((keyframes_ - 1) * max_stride_ + 1);
  while (entries_.size() > capacity) {
    entries_.pop_front();
    entries_.front().preint_from_previous.reset();
  }
}

int InitWindowBuffer::first_index(int stride) const {
  if (stride < 1 || stride > max_stride_) return -1;
  const int first = size() - 1 - (keyframes_ - 1) * stride;
  return first >= 0 ? first : -1;
}

bool InitWindowBuffer::has_window(int stride) const { return first_index(stride) >= 0; }

std::optional<InitWindow> InitWindowBuffer::window(int stride, const Eigen::Isometry3d& T_b_c,
                                                   double g_norm) const {
  const int first = first_index(stride);
  if (first < 0) return std::nullopt;
  InitWindow w;
  w.T_b_c = T_b_c;
  w.g_norm = g_norm;
  for (int k = first; k < size(); k += stride) {
    w.keyframes.push_back(entries_[static_cast<std::size_t>(k)].keyframe);
    if (k == first) continue;
    factors::ImuPreintegration preint =
        *entries_[static_cast<std::size_t>(k - stride + 1)].preint_from_previous;
    for (int j = k - stride + 2; j <= k; ++j)
      preint.append(*entries_[static_cast<std::size_t>(j)].preint_from_previous);
    w.preint.push_back(std::move(preint));
  }
  return w;
}

std::vector<std::int64_t> InitWindowBuffer::imu_times(int stride) const {
  std::vector<std::int64_t> times;
  const int first = first_index(stride);
  if (first < 0) return times;
  for (int k = first; k < size(); k += stride)
    times.push_back(entries_[static_cast<std::size_t>(k)].t_imu_ns);
  return times;
}

std::optional<std::int64_t> InitWindowBuffer::newest_imu_ns() const {
  if (entries_.empty()) return std::nullopt;
  return entries_.back().t_imu_ns;
}

std::optional<std::int64_t> InitWindowBuffer::oldest_imu_ns() const {
  if (entries_.empty()) return std::nullopt;
  return entries_.front().t_imu_ns;
}

const factors::ImuPreintegration* InitWindowBuffer::newest_preint() const {
  if (entries_.size() < 2) return nullptr;
  return &*entries_.back().preint_from_previous;
}

}  // namespace vins::initial
