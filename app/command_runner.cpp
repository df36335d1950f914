#include "app/command_runner.h"

#include <exception>
#include <iostream>

#include "config/config_error.h"
#include "datasets/input_error.h"

namespace vins::app {

int run_guarded(const std::string& command, ArgParser& parser, const std::vector<std::string>& args,
                const std::function<int()>& body) {
  try {
    if (!parser.parse(args)) {
      std::cout << parser.usage();
      return 0;
    }
  } catch (const UsageError& e) {
    std::cerr << "vins " << command << ": " << e.what() << "\n\n" << parser.usage();
    return kUsageExitCode;
  }
  try {
    return body();
  } catch (const UsageError& e) {
    std::cerr << "vins " << command << ": " << e.what() << "\n\n" << parser.usage();
    return kUsageExitCode;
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
