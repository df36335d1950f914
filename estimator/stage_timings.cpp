#include "estimator/stage_timings.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace vins::estimator {

TimingStats summarize(std::vector<double> samples_ms) {
  TimingStats s;
  if (samples_ms.empty()) return s;
  std::sort(samples_ms.begin(), samples_ms.end());
  const std::size_t n = samples_ms.size();
  s.count = static_cast<int>(n);
  s.mean = std::accumulate(samples_ms.begin(), samples_ms.end(), 0.0) / static_cast<double>(n);
  s.p50 = samples_ms[(n - 1) / 2];
  const std::size_t rank99 = static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(n)));
  s.p99 = samples_ms[std::max<std::size_t>(rank99, 1) - 1];
  s.max = samples_ms.back();
  return s;
}

const std::vector<double>& StageTimings::samples(const std::string& stage) const {
  static const std::vector<double> kEmpty;
  auto it = samples_.find(stage);
  return it == samples_.end() ? kEmpty : it->second;
}

}  // namespace vins::estimator
