// RAII wall-clock measurement of one stage sample, recorded into estimator::StageTimings
// (the one owner of timing statistics).
#pragma once

#include <chrono>
#include <string>
#include <utility>

#include "app/json.h"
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

/// {count, mean, p50, p99, max} [ms] as a JSON object (summary.json, benchmarks).
inline JsonValue timing_json(const estimator::TimingStats& t) {
  JsonValue o = JsonValue::object();
  o.set("count", t.count);
  o.set("mean", t.mean);
  o.set("p50", t.p50);
  o.set("p99", t.p99);
  o.set("max", t.max);
  return o;
}

}  // namespace vins::app
