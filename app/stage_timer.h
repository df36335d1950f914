// RAII wall-clock measurement of one stage sample, recorded into estimator::StageTimings
// (the one owner of timing statistics).
#pragma once

#include <chrono>
#include <string>

#include "estimator/stage_timings.h"

namespace vins::app {

/// Adds the lifetime of this object [ms] as one sample of `stage`.
class ScopedStageTime {
 public:
  ScopedStageTime(estimator::StageTimings& timings, std::string stage)
      : timings_(timings), stage_(std::move(stage)), start_(std::chrono::steady_clock::now()) {}
  ~ScopedStageTime() {
    const auto end = std::chrono::steady_clock::now();
    timings_.add(stage_, std::chrono::duration<double, std::milli>(end - start_).count());
  }
  ScopedStageTime(const ScopedStageTime&) = delete;
  ScopedStageTime& operator=(const ScopedStageTime&) = delete;

 private:
  estimator::StageTimings& timings_;
  std::string stage_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace vins::app
