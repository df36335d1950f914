// A small, strict reader of line-based text tables (EuRoC csv, TUM text) with file:line errors.
//
// Tolerated real-world mess: CRLF line endings, a UTF-8 byte-order mark, blank or
// whitespace-only lines (anywhere, e.g. trailing), comment lines starting with '#'
// (EuRoC's header is one), a header line without '#' (first non-comment line whose first
// field is not a number), spaces around fields. Everything else is an InputError whose
// what() is "FILE:LINE: message".
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace vins::datasets {

/// How the fields of a line are separated.
enum class CsvDelimiter {
  kComma,       ///< ',' (EuRoC csv); fields are trimmed of spaces and tabs
  kWhitespace,  ///< runs of spaces or tabs (TUM text)
};

/// One data line of a table.
struct CsvRow {
  int line = 0;                     ///< 1-based line number in the file
  std::vector<std::string> fields;  ///< trimmed fields, in order
};

/// A whole table: its header (if any) and its data rows.
struct CsvTable {
  std::string path;                 ///< the file it was read from (used in every error)
  std::vector<std::string> header;  ///< column names of the header line, empty if none
  int header_line = 0;              ///< line of the header, 0 if none
  std::vector<CsvRow> rows;         ///< data rows in file order

  /// Name of column `col` for messages: "column N (header name)" or "column N" (1-based).
  std::string column_name(std::size_t col) const;
};

/// Throws InputError kMissingPath ("file does not exist" or "not a regular file", at line 0)
/// unless `path` names an existing regular file. Shared by every file reader of datasets/.
void require_regular_file(const std::string& path);

/// Reads `path`. Throws InputError kMissingPath if it is not a readable regular file.
/// An empty table (no data rows) is returned as such; callers decide if that is kNoData.
CsvTable read_table(const std::string& path, CsvDelimiter delimiter = CsvDelimiter::kComma);

/// Throws InputError kMalformedRow ("expected N columns, found M") unless row has n fields.
void expect_columns(const CsvTable& table, const CsvRow& row, std::size_t n);

/// Strict integer parse of a whole field. kMalformedRow if not an integer or out of range.
std::int64_t parse_int64(const CsvTable& table, const CsvRow& row, std::size_t col);

/// Strict decimal parse of a whole field. kMalformedRow if not a number, kNonFinite for
/// NaN, Inf or a value that overflows a double.
double parse_double(const CsvTable& table, const CsvRow& row, std::size_t col);

/// parse_double, and kNonFinite unless |value| <= limit: "<column>: <text> is beyond <what>
/// (at most <limit> <unit>)". For values no sensor or trajectory has: a corrupted field.
double parse_bounded(const CsvTable& table, const CsvRow& row, std::size_t col, double limit,
                     const std::string& unit, const std::string& what);

/// Limits of parse_bounded for trajectories: positions within 1e8 m of the origin (UTM and
/// ECEF coordinates included), speeds below 1e4 m/s.
inline constexpr double kMaxPositionM = 1e8;
inline constexpr double kMaxSpeedMS = 1e4;
/// And IMU biases below 10 rad/s (573 deg/s) and 100 m/s^2 (10 g).
inline constexpr double kMaxGyroBiasRadS = 10.0;
inline constexpr double kMaxAccelBiasMS2 = 100.0;

/// Column `col` (>= 1) of a pose row whose columns 1-3 are a position, 8-10 a velocity, 11-13 a
/// gyroscope bias and 14-16 an accelerometer bias (the EuRoC state layout; TUM rows share the
/// position columns): parse_bounded by kMaxPositionM, kMaxSpeedMS, kMaxGyroBiasRadS and
/// kMaxAccelBiasMS2 there, parse_double elsewhere.
double parse_pose_field(const CsvTable& table, const CsvRow& row, std::size_t col);

/// True when `text` is entirely a decimal number (as parse_double accepts, NaN/Inf included).
bool is_number(const std::string& text);

/// True when `text` is a NaN/Inf spelling that strtod accepts ("nan", "inf", "infinity",
/// "nan(...)", any ASCII case, optional sign).
bool is_non_finite_word(const std::string& text);

}  // namespace vins::datasets
