// Pieces both benchmark suites of `vins bench` use (bench_command.cpp: issues 3 and 8;
// calibration_bench.cpp: issue 9): target checks, number formatting, evaluation rows, clocks.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "app/evaluation.h"
#include "app/json.h"
#include "datasets/simulator.h"
#include "factors/nav_state.h"

namespace vins::app {

/// A named check against a target of the issues.
struct Check {
  std::string name;
  double value;
  std::string op;  ///< "<", "<=", ">=", "=="
  double threshold;
};

/// True when the check's value is finite and meets its threshold.
bool passes(const Check& c);

/// The checks as a JSON array of {target, value, op, threshold, met}.
JsonValue checks_json(const std::vector<Check>& checks);

/// `v` with `precision` decimals, "-" when not finite.
std::string fmt(double v, int precision);

/// Number of an object member (NaN if absent or not a number).
double num(const JsonValue& o, const char* key);

/// ATE/rotation/drift of `est` against `gt` with `align`, or {"error": ...} when it cannot be
/// evaluated.
JsonValue eval_json(const std::vector<factors::NavState>& gt,
                    const std::vector<factors::NavState>& est, Alignment align);

/// Seconds after the first camera frame at which the simulated body starts moving.
double motion_start_s(const datasets::Simulator& sim);

/// Wall and CPU clocks started together.
class Stopwatch {
 public:
  Stopwatch();
  /// Elapsed wall time [s].
  double wall() const;
  /// Elapsed CPU time of this thread [s].
  double thread_cpu() const;
  /// Elapsed CPU time of the whole process [s].
  double process_cpu() const;

 private:
  std::chrono::steady_clock::time_point wall0_;
  double thread0_;   ///< [ms]
  double process0_;  ///< [ms]
};

}  // namespace vins::app
