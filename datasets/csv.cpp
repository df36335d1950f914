#include "datasets/csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

#include "datasets/input_error.h"

namespace vins::datasets {

namespace {

bool is_blank_char(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

std::string trim(const std::string& s) {
  std::size_t b = 0;
  std::size_t e = s.size();
  while (b < e && is_blank_char(s[b])) ++b;
  while (e > b && is_blank_char(s[e - 1])) --e;
  return s.substr(b, e - b);
}

std::vector<std::string> split(const std::string& line, CsvDelimiter delimiter) {
  std::vector<std::string> fields;
  if (delimiter == CsvDelimiter::kComma) {
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      if (comma == std::string::npos) {
        fields.push_back(trim(line.substr(start)));
        break;
      }
      fields.push_back(trim(line.substr(start, comma - start)));
      start = comma + 1;
    }
  } else {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && is_blank_char(line[i])) ++i;
      const std::size_t b = i;
      while (i < line.size() && !is_blank_char(line[i])) ++i;
      if (i > b) fields.push_back(line.substr(b, i - b));
    }
  }
  return fields;
}

std::string lower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

enum class ParseStatus { kOk, kNotNumber, kOverflow };

ParseStatus parse_decimal(const std::string& text, double* value) {
  if (text.empty()) return ParseStatus::kNotNumber;
  if (is_non_finite_word(text)) {
    *value = std::numeric_limits<double>::quiet_NaN();
    return ParseStatus::kOk;
  }
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (*begin == '+') ++begin;
  if (begin == end || *begin == '+') return ParseStatus::kNotNumber;
  const auto result = std::from_chars(begin, end, *value, std::chars_format::general);
  if (result.ptr != end) return ParseStatus::kNotNumber;
  if (result.ec == std::errc::result_out_of_range) {
    // Overflow is reported as such; underflow (a denormal or tiny value) is a valid ~0.
    const double magnitude = std::strtod(std::string(begin, end).c_str(), nullptr);
    if (std::isfinite(magnitude)) {
      *value = magnitude;
      return ParseStatus::kOk;
    }
    return ParseStatus::kOverflow;
  }
  if (result.ec != std::errc()) return ParseStatus::kNotNumber;
  return ParseStatus::kOk;
}

[[noreturn]] void fail(InputErrorKind kind, const CsvTable& table, const CsvRow& row,
                       const std::string& message) {
  throw InputError(kind, table.path, row.line, message);
}

}  // namespace

std::string CsvTable::column_name(std::size_t col) const {
  std::string name = "column " + std::to_string(col + 1);
  if (col < header.size() && !header[col].empty()) name += " (" + header[col] + ")";
  return name;
}

void require_regular_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw InputError(InputErrorKind::kMissingPath, path, 0, "file does not exist");
  }
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(InputErrorKind::kMissingPath, path, 0, "not a regular file");
  }
}

CsvTable read_table(const std::string& path, CsvDelimiter delimiter) {
  require_regular_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot open file for reading");
  }
  CsvTable table;
  table.path = path;
  bool seen_plain_header = false;
  std::string raw;
  std::string line;
  int line_number = 0;
  // Lines end in LF, CRLF or a lone CR (old Mac files): a CR inside an LF line splits it.
  std::vector<std::string> pending;
  const auto next_line = [&]() {
    if (pending.empty()) {
      if (!std::getline(in, raw)) return false;
      if (!raw.empty() && raw.back() == '\r') raw.pop_back();
      if (raw.find('\r') == std::string::npos) {
        line = std::move(raw);
        return true;
      }
      std::size_t start = 0;
      for (std::size_t cr = raw.find('\r'); cr != std::string::npos; cr = raw.find('\r', start)) {
        pending.push_back(raw.substr(start, cr - start));
        start = cr + 1;
      }
      pending.push_back(raw.substr(start));
      std::reverse(pending.begin(), pending.end());
    }
    line = std::move(pending.back());
    pending.pop_back();
    return true;
  };
  while (next_line()) {
    ++line_number;
    if (line_number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    const std::string content = trim(line);
    if (content.empty()) continue;
    if (content[0] == '#') {
      if (table.rows.empty() && table.header.empty()) {
        table.header = split(trim(content.substr(1)), delimiter);
        table.header_line = line_number;
      }
      continue;
    }
    std::vector<std::string> fields = split(content, delimiter);
    if (table.rows.empty() && !seen_plain_header) {
      bool any_number = false;
      for (const std::string& f : fields) any_number = any_number || is_number(f);
      if (!any_number) {
        table.header = std::move(fields);
        table.header_line = line_number;
        seen_plain_header = true;
        continue;
      }
    }
    table.rows.push_back(CsvRow{line_number, std::move(fields)});
  }
  if (in.bad()) {
    throw InputError(InputErrorKind::kMissingPath, path, line_number, "read error");
  }
  return table;
}

void expect_columns(const CsvTable& table, const CsvRow& row, std::size_t n) {
  if (row.fields.size() != n) {
    fail(InputErrorKind::kMalformedRow, table, row,
         "expected " + std::to_string(n) + " columns, found " + std::to_string(row.fields.size()));
  }
}

std::int64_t parse_int64(const CsvTable& table, const CsvRow& row, std::size_t col) {
  if (col >= row.fields.size()) {
    fail(InputErrorKind::kMalformedRow, table, row, "missing " + table.column_name(col));
  }
  const std::string& text = row.fields[col];
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (begin != end && *begin == '+') ++begin;
  std::int64_t value = 0;
  const auto result = std::from_chars(begin, end, value);
  if (text.empty() || result.ptr != end ||
      (result.ec != std::errc() && result.ec != std::errc::result_out_of_range)) {
    fail(InputErrorKind::kMalformedRow, table, row,
         table.column_name(col) + ": '" + text + "' is not an integer");
  }
  if (result.ec == std::errc::result_out_of_range) {
    fail(InputErrorKind::kMalformedRow, table, row,
         table.column_name(col) + ": '" + text + "' is out of the 64-bit integer range");
  }
  return value;
}

double parse_double(const CsvTable& table, const CsvRow& row, std::size_t col) {
  if (col >= row.fields.size()) {
    fail(InputErrorKind::kMalformedRow, table, row, "missing " + table.column_name(col));
  }
  const std::string& text = row.fields[col];
  double value = 0.0;
  switch (parse_decimal(text, &value)) {
    case ParseStatus::kNotNumber:
      fail(InputErrorKind::kMalformedRow, table, row,
           table.column_name(col) + ": '" + text + "' is not a number");
    case ParseStatus::kOverflow:
      fail(InputErrorKind::kNonFinite, table, row,
           table.column_name(col) + ": '" + text + "' overflows a double");
    case ParseStatus::kOk:
      break;
  }
  if (!std::isfinite(value)) {
    fail(InputErrorKind::kNonFinite, table, row,
         table.column_name(col) + ": '" + text + "' is not finite");
  }
  return value;
}

double parse_bounded(const CsvTable& table, const CsvRow& row, std::size_t col, double limit,
                     const std::string& unit, const std::string& what) {
  const double value = parse_double(table, row, col);
  if (std::abs(value) > limit) {
    std::ostringstream text;
    text << table.column_name(col) << ": " << row.fields[col] << " is beyond " << what
         << " (at most " << limit << " " << unit << ")";
    fail(InputErrorKind::kNonFinite, table, row, text.str());
  }
  return value;
}

double parse_pose_field(const CsvTable& table, const CsvRow& row, std::size_t col) {
  if (col >= 1 && col <= 3)
    return parse_bounded(table, row, col, kMaxPositionM, "m", "any trajectory's extent");
  if (col >= 8 && col <= 10)
    return parse_bounded(table, row, col, kMaxSpeedMS, "m/s", "any vehicle's speed");
  if (col >= 11 && col <= 13)
    return parse_bounded(table, row, col, kMaxGyroBiasRadS, "rad/s", "any gyroscope's bias");
  if (col >= 14 && col <= 16) {
    return parse_bounded(table, row, col, kMaxAccelBiasMS2, "m/s^2", "any accelerometer's bias");
  }
  return parse_double(table, row, col);
}

bool is_number(const std::string& text) {
  double value = 0.0;
  return parse_decimal(text, &value) != ParseStatus::kNotNumber;
}

bool is_non_finite_word(const std::string& text) {
  std::string s = lower(text);
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) s.erase(0, 1);
  return s == "nan" || s == "inf" || s == "infinity" || s.rfind("nan(", 0) == 0;
}

}  // namespace vins::datasets
