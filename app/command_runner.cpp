#include "app/command_runner.h"

#include <exception>
#include <iostream>

#include "config/config_error.h"
#include "datasets/input_error.h"

namespace vins::app {

namespace {

/// One line: the error and where the options are described (not the whole usage text).
int usage_error(const std::string& command, const UsageError& e) {
  std::cerr << "vins " << command << ": " << e.what() << " (see 'vins " << command << " --help')\n";
  return kUsageExitCode;
}

}  // namespace

int run_guarded(const std::string& command, ArgParser& parser, const std::vector<std::string>& args,
                const std::function<int()>& body) {
  try {
    if (!parser.parse(args)) {
      std::cout << parser.usage();
      return 0;
    }
  } catch (const UsageError& e) {
    return usage_error(command, e);
  }
  try {
    return body();
  } catch (const UsageError& e) {
    return usage_error(command, e);
  } catch (const config::ConfigError& e) {
    std::cerr << "vins " << command << ": error: " << e.what() << '\n';
    return config::kConfigErrorExitCode;
  } catch (const datasets::InputError& e) {
    std::cerr << "vins " << command << ": error: " << e.what() << '\n';
    return e.exit_code();
  } catch (const std::exception& e) {
    std::cerr << "vins " << command << ": error: " << e.what() << '\n';
    return 1;
  }
}

}  // namespace vins::app
