// The subcommands of `vins`. Each takes its arguments (after the subcommand name) and
// returns the process exit code: 0 success, 2 usage error, 3 config error (also a VINS config
// that import-config cannot convert), 4 nothing to write for `vins run --write-calibration`,
// 10+ bad input (datasets::InputErrorKind), 1 any other failure.
#pragma once

#include <string>
#include <vector>

namespace vins::app {

/// `vins run --write-calibration FILE` on a run that estimated a calibration but never
/// initialized, or whose estimated time offset ended at its bound: every other output is
/// written, FILE is not.
constexpr int kNothingCalibratedExitCode = 4;

int run_command(const std::vector<std::string>& args);
int eval_command(const std::vector<std::string>& args);
int sim_command(const std::vector<std::string>& args);
int init_bench_command(const std::vector<std::string>& args);
int track_bench_command(const std::vector<std::string>& args);
int bench_command(const std::vector<std::string>& args);
int import_config_command(const std::vector<std::string>& args);
int bag_command(const std::vector<std::string>& args);
int info_command(const std::vector<std::string>& args);

}  // namespace vins::app
