#include "datasets/input_error.h"

namespace vins::datasets {

std::string printable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 0xf];
    } else {
      out += c;
    }
  }
  return out;
}

namespace {

std::string format_location(const std::string& file, int line, const std::string& message) {
  if (line > 0) {
    return printable(file + ":" + std::to_string(line) + ": " + message);
  }
  return printable(file + ": " + message);
}

}  // namespace

InputError::InputError(InputErrorKind kind, const std::string& file, int line,
                       const std::string& message)
    : std::runtime_error(format_location(file, line, message)), kind_(kind) {}

}  // namespace vins::datasets
