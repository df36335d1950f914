// Per-stage wall-time samples of the estimator, with summary statistics.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace vins::estimator {

/// mean / p50 / p99 / max of a list of samples [ms].
struct TimingStats {
  int count = 0;      ///< number of samples
  double mean = 0.0;  ///< mean [ms]
  double p50 = 0.0;   ///< median [ms]
  double p99 = 0.0;   ///< 99th percentile (nearest rank) [ms]
  double max = 0.0;   ///< maximum [ms]
};

/// Summary of samples (all zeros when empty).
TimingStats summarize(std::vector<double> samples_ms);

/// Timing samples [ms] per stage: "preintegration", "init", "solve", "marginalization".
class StageTimings {
 public:
  /// Records one sample of a stage [ms].
  void add(const std::string& stage, double ms) { samples_[stage].push_back(ms); }
  /// Samples of a stage (empty if never recorded).
  const std::vector<double>& samples(const std::string& stage) const;
  /// Summary of a stage.
  TimingStats stats(const std::string& stage) const { return summarize(samples(stage)); }
  /// Every stage with its samples.
  const std::map<std::string, std::vector<double>>& all() const { return samples_; }

 private:
  std::map<std::string, std::vector<double>> samples_;
};

}  // namespace vins::estimator
