#include "app/json.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace vins::app {

JsonValue::JsonValue(bool value) : kind_(Kind::kBool), bool_(value) {}

JsonValue::JsonValue(double value) : kind_(Kind::kNumber), number_(value) {}

JsonValue::JsonValue(int value) : JsonValue(static_cast<long long>(value)) {}

JsonValue::JsonValue(long value) : JsonValue(static_cast<long long>(value)) {}

JsonValue::JsonValue(long long value)
    : kind_(Kind::kNumber),
      number_(static_cast<double>(value)),
      integer_(true),
      integer_value_(value) {}

JsonValue::JsonValue(unsigned long value) : JsonValue(static_cast<unsigned long long>(value)) {}

JsonValue::JsonValue(unsigned long long value)
    : JsonValue(static_cast<long long>(
          std::min<unsigned long long>(value, std::numeric_limits<long long>::max()))) {}

JsonValue::JsonValue(const char* value) : kind_(Kind::kString), text_(value) {}

JsonValue::JsonValue(std::string value) : kind_(Kind::kString), text_(std::move(value)) {}

JsonValue JsonValue::object() {
  JsonValue v;
  v.kind_ = Kind::kObject;
  return v;
}

JsonValue JsonValue::array() {
  JsonValue v;
  v.kind_ = Kind::kArray;
  return v;
}

JsonValue& JsonValue::set(const std::string& key, JsonValue value) {
  if (kind_ == Kind::kNull) kind_ = Kind::kObject;
  for (std::size_t i = 0; i < keys_.size(); ++i) {
    if (keys_[i] == key) {
      items_[i] = std::move(value);
      return *this;
    }
  }
  keys_.push_back(key);
  items_.push_back(std::move(value));
  return *this;
}

JsonValue& JsonValue::push(JsonValue value) {
  if (kind_ == Kind::kNull) kind_ = Kind::kArray;
  items_.push_back(std::move(value));
  return *this;
}

const JsonValue* JsonValue::find(const std::string& key) const {
  if (kind_ != Kind::kObject) return nullptr;
  for (std::size_t i = 0; i < keys_.size(); ++i) {
    if (keys_[i] == key) return &items_[i];
  }
  return nullptr;
}

const JsonValue& JsonValue::at(std::size_t i) const { return items_.at(i); }

std::size_t JsonValue::size() const { return items_.size(); }

double JsonValue::number() const {
  return kind_ == Kind::kNumber ? number_ : std::numeric_limits<double>::quiet_NaN();
}

std::string json_quote(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof(buffer), "\\u%04x", static_cast<unsigned>(c));
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  out += '"';
  return out;
}

std::string JsonValue::dump(int indent) const {
  std::string out;
  dump_to(out, indent, 0);
  return out;
}

void JsonValue::dump_to(std::string& out, int indent, int depth) const {
  const auto newline = [&](int level) {
    if (indent > 0) {
      out += '\n';
      out.append(static_cast<std::size_t>(indent * level), ' ');
    }
  };
  switch (kind_) {
    case Kind::kNull:
      out += "null";
      return;
    case Kind::kBool:
      out += bool_ ? "true" : "false";
      return;
    case Kind::kNumber: {
      if (integer_) {
        out += std::to_string(integer_value_);
      } else if (!std::isfinite(number_)) {
        out += "null";
      } else {
        char buffer[32];
        std::snprintf(buffer, sizeof(buffer), "%.10g", number_);
        out += buffer;
      }
      return;
    }
    case Kind::kString:
      out += json_quote(text_);
      return;
    case Kind::kArray:
    case Kind::kObject: {
      const bool is_object = kind_ == Kind::kObject;
      out += is_object ? '{' : '[';
      for (std::size_t i = 0; i < items_.size(); ++i) {
        if (i > 0) out += ',';
        newline(depth + 1);
        if (is_object) {
          out += json_quote(keys_[i]);
          out += indent > 0 ? ": " : ":";
        }
        items_[i].dump_to(out, indent, depth + 1);
      }
      if (!items_.empty()) newline(depth);
      out += is_object ? '}' : ']';
      return;
    }
  }
}

}  // namespace vins::app
