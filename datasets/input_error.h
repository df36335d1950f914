// Typed errors for bad input data; app/ maps each kind to its exit code.
#pragma once

#include <stdexcept>
#include <string>

namespace vins::datasets {

/// Category of a bad-input error. The numeric value is the process exit code.
enum class InputErrorKind {
  kMissingPath = 10,      ///< folder or file does not exist
  kMalformedRow = 11,     ///< wrong column count, not a number, bad header
  kNonFinite = 12,        ///< NaN or Inf in a value, or an IMU value beyond any sensor's range
  kTimestampOrder = 13,   ///< timestamps not strictly increasing (or duplicated)
  kImageUnreadable = 14,  ///< listed image missing or cannot be decoded
  kImageSize = 15,        ///< image size differs from the calibration
  kCalibration = 16,      ///< sensor.yaml missing keys or invalid values
  kNoData = 17,           ///< a file has no data rows / sequences do not overlap
  kImuGap = 18,           ///< an IMU gap longer than the configured limit
};

/// Bad input: what() is one line "FILE:LINE: message" (or "FILE: message"); control bytes in
/// it (from a damaged field) are shown as \xNN.
class InputError : public std::runtime_error {
 public:
  InputError(InputErrorKind kind, const std::string& file, int line, const std::string& message);
  InputErrorKind kind() const { return kind_; }
  int exit_code() const { return static_cast<int>(kind_); }

 private:
  InputErrorKind kind_;
};

/// text with its control bytes (a NUL or a line break inside a field, ...) as \xNN and every
/// other byte as it is: one printable line however the input is damaged (and a valid escape
/// inside a YAML double-quoted string).
std::string printable(const std::string& text);

}  // namespace vins::datasets
