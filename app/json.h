// A tiny JSON value and writer (no parser): enough for --json outputs and summary.json.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace vins::app {

/// A JSON value: null, bool, number, string, array or object (keys keep insertion order).
class JsonValue {
 public:
  /// Kind of value held.
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject };

  /// null.
  JsonValue() = default;
  /// Boolean.
  JsonValue(bool value);  // NOLINT(google-explicit-constructor)
  /// Number; NaN and Inf are written as null.
  JsonValue(double value);  // NOLINT(google-explicit-constructor)
  /// Integer number.
  JsonValue(int value);  // NOLINT(google-explicit-constructor)
  /// Integer number.
  JsonValue(long value);  // NOLINT(google-explicit-constructor)
  /// Integer number.
  JsonValue(long long value);  // NOLINT(google-explicit-constructor)
  /// Integer number.
  JsonValue(unsigned long value);  // NOLINT(google-explicit-constructor)
  /// Integer number.
  JsonValue(unsigned long long value);  // NOLINT(google-explicit-constructor)
  /// String (escaped on output).
  JsonValue(const char* value);  // NOLINT(google-explicit-constructor)
  /// String (escaped on output).
  JsonValue(std::string value);  // NOLINT(google-explicit-constructor)

  /// An empty object.
  static JsonValue object();
  /// An empty array.
  static JsonValue array();

  /// Kind of this value.
  Kind kind() const { return kind_; }
  /// Sets `key` of an object (replacing an existing one); turns null into an object.
  JsonValue& set(const std::string& key, JsonValue value);
  /// Appends to an array; turns null into an array.
  JsonValue& push(JsonValue value);
  /// Member of an object, nullptr if absent or not an object.
  const JsonValue* find(const std::string& key) const;
  /// Item `i` of an array or the value of the i-th member of an object; throws
  /// std::out_of_range past the end or on a scalar.
  const JsonValue& at(std::size_t i) const;
  /// Number of array items or object members.
  std::size_t size() const;
  /// Numeric value (NaN if not a number).
  double number() const;
  /// Value of a bool (false if not a bool).
  bool boolean() const { return kind_ == Kind::kBool && bool_; }
  /// Text of a string value (empty if not a string).
  const std::string& text() const { return text_; }

  /// Serializes; indent > 0 pretty-prints with that many spaces, 0 writes one line.
  std::string dump(int indent = 2) const;

 private:
  void dump_to(std::string& out, int indent, int depth) const;

  Kind kind_ = Kind::kNull;
  bool bool_ = false;
  double number_ = 0.0;
  bool integer_ = false;
  long long integer_value_ = 0;
  std::string text_;
  std::vector<std::string> keys_;
  std::vector<JsonValue> items_;
};

/// `text` as a quoted, escaped JSON string.
std::string json_quote(const std::string& text);

}  // namespace vins::app
