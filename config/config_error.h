// Configuration errors: what() is one line naming the file and the full key path.
#pragma once

#include <stdexcept>
#include <string>

namespace vins::config {

/// Exit code of the `vins` command for a configuration error.
constexpr int kConfigErrorExitCode = 3;

class ConfigError : public std::runtime_error {
 public:
  /// "FILE: KEY: message" (key may be empty for file-level errors).
  ConfigError(const std::string& file, const std::string& key, const std::string& message)
      : std::runtime_error(file + ": " + (key.empty() ? "" : key + ": ") + message) {}
};

}  // namespace vins::config
