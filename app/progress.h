// One-line progress display for long runs (only on a terminal).
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

namespace vins::app {

/// Rewrites one status line on stderr at most every 200 ms; silent when disabled.
class ProgressLine {
 public:
  /// Enabled only if `enabled` and stderr is a terminal.
  ProgressLine(bool enabled, std::size_t total);
  /// Reports `done` of total items, with a short status text.
  void update(std::size_t done, const std::string& status);
  /// Clears the line (call before printing the summary).
  void finish();

 private:
  bool enabled_;
  std::size_t total_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_;
  bool drawn_ = false;
};

}  // namespace vins::app
