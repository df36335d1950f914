#include "datasets/input_error.h"

namespace vins::datasets {

namespace {
std::string format_location(const std::string& file, int line, const std::string& message) {
  if (line > 0) {
    return file + ":" + std::to_string(line) + ": " + message;
  }
  return file + ": " + message;
}
}  // namespace

InputError::InputError(InputErrorKind kind, const std::string& file, int line,
                       const std::string& message)
    : std::runtime_error(format_location(file, line, message)), kind_(kind) {}

}  // namespace vins::datasets
