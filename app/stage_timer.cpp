#include "app/stage_timer.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace vins::app {

TimingSummary summarize_ms(std::vector<double> samples_ms) {
  TimingSummary s;
  s.count = samples_ms.size();
  if (samples_ms.empty()) return s;
  std::sort(samples_ms.begin(), samples_ms.end());
  const auto rank = [&samples_ms](double q) {
    const std::size_t n = samples_ms.size();
    const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(n)));
    return samples_ms[std::min(n - 1, k == 0 ? 0 : k - 1)];
  };
  s.mean = std::accumulate(samples_ms.begin(), samples_ms.end(), 0.0) /
           static_cast<double>(samples_ms.size());
  s.p50 = rank(0.5);
  s.p99 = rank(0.99);
  s.max = samples_ms.back();
  return s;
}

}  // namespace vins::app
