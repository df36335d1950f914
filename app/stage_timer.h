// Wall-clock samples of one processing stage, summarized as mean / p50 / p99 / max.
#pragma once

#include <chrono>
#include <string>
#include <vector>

namespace vins::app {

/// Summary of a stage's samples [ms].
struct TimingSummary {
  std::size_t count = 0;  ///< number of samples
  double mean = 0.0;      ///< mean [ms]
  double p50 = 0.0;       ///< median [ms]
  double p99 = 0.0;       ///< 99th percentile (nearest rank) [ms]
  double max = 0.0;       ///< largest [ms]
};

/// Summary of samples in milliseconds (all zero if empty).
TimingSummary summarize_ms(std::vector<double> samples_ms);

/// Measures scopes: `auto t = timer.scope();` adds one sample when t is destroyed.
class StageTimer {
 public:
  /// RAII measurement of one sample.
  class Scope {
   public:
    explicit Scope(StageTimer& timer) : timer_(timer), start_(std::chrono::steady_clock::now()) {}
    ~Scope() {
      const auto end = std::chrono::steady_clock::now();
      timer_.add(std::chrono::duration<double, std::milli>(end - start_).count());
    }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    StageTimer& timer_;
    std::chrono::steady_clock::time_point start_;
  };

  Scope scope() { return Scope(*this); }
  void add(double ms) { samples_ms_.push_back(ms); }
  const std::vector<double>& samples_ms() const { return samples_ms_; }
  TimingSummary summary() const { return summarize_ms(samples_ms_); }

 private:
  std::vector<double> samples_ms_;
};

}  // namespace vins::app
