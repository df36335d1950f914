// Shared error handling of the subcommands: one-line messages and documented exit codes.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "app/args.h"

namespace vins::app {

/// Exit code for a bad command line.
constexpr int kUsageExitCode = 2;

/// Parses `args` with `parser`, then calls `body`. Prints usage on --help (exit 0) or a
/// UsageError (exit 2); prints "vins CMD: error: <what>" for ConfigError (exit 3),
/// datasets::InputError (its kind's code) and other exceptions (exit 1).
int run_guarded(const std::string& command, ArgParser& parser, const std::vector<std::string>& args,
                const std::function<int()>& body);

}  // namespace vins::app
