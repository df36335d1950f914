#include "datasets/trajectory_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <sstream>

#include "datasets/input_error.h"

namespace vins::datasets {

namespace {

/// Quaternions whose norm is further than this from 1 are rejected instead of normalized.
constexpr double kQuaternionNormTolerance = 0.05;
/// A TUM time column above this magnitude is in nanoseconds (1e14 s is 3 million years).
constexpr double kNanosecondMagnitude = 1e14;
/// A TUM time column whose median step exceeds this is in nanoseconds (no one logs poses
/// 1000 s apart; 1000 ns apart neither).
constexpr double kNanosecondMedianStep = 1e3;

/// One non-blank, non-comment line split into fields.
struct DataLine {
  int line = 0;
  std::vector<std::string> fields;
};

/// A number as decimal digits: value = (negative ? -1 : 1) * digits * 10^exponent.
struct Decimal {
  bool negative = false;
  std::string digits;  // no leading zeros; empty means zero
  int exponent = 0;
};

std::string trim(const std::string& s) {
  std::size_t begin = 0;
  std::size_t end = s.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(s[begin]))) ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(s[end - 1]))) --end;
  return s.substr(begin, end - begin);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool is_non_finite_word(const std::string& token) {
  std::string t = lower(token);
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) t = t.substr(1);
  return t == "nan" || t == "inf" || t == "infinity" || t.rfind("nan(", 0) == 0;
}

/// Parses a plain decimal number ("-12.5e3", "1403715273262142976"); nullopt if it is not one.
std::optional<Decimal> parse_decimal(const std::string& token) {
  Decimal d;
  std::size_t i = 0;
  if (i < token.size() && (token[i] == '+' || token[i] == '-')) {
    d.negative = token[i] == '-';
    ++i;
  }
  bool any_digit = false;
  bool seen_point = false;
  int fraction_digits = 0;
  std::string digits;
  for (; i < token.size(); ++i) {
    const char c = token[i];
    if (std::isdigit(static_cast<unsigned char>(c))) {
      any_digit = true;
      digits.push_back(c);
      if (seen_point) ++fraction_digits;
    } else if (c == '.' && !seen_point) {
      seen_point = true;
    } else {
      break;
    }
  }
  if (!any_digit) return std::nullopt;
  long exponent = 0;
  if (i < token.size()) {
    if (token[i] != 'e' && token[i] != 'E') return std::nullopt;
    ++i;
    bool exp_negative = false;
    if (i < token.size() && (token[i] == '+' || token[i] == '-')) {
      exp_negative = token[i] == '-';
      ++i;
    }
    if (i >= token.size()) return std::nullopt;
    for (; i < token.size(); ++i) {
      if (!std::isdigit(static_cast<unsigned char>(token[i]))) return std::nullopt;
      exponent = exponent * 10 + (token[i] - '0');
      if (exponent > 1000) return std::nullopt;
    }
    if (exp_negative) exponent = -exponent;
  }
  const std::size_t first_nonzero = digits.find_first_not_of('0');
  d.digits = first_nonzero == std::string::npos ? "" : digits.substr(first_nonzero);
  d.exponent = static_cast<int>(exponent) - fraction_digits;
  return d;
}

/// value * 10^shift rounded to the nearest integer (half away from zero); nullopt on overflow.
std::optional<std::int64_t> decimal_to_int64(const Decimal& d, int shift) {
  if (d.digits.empty()) return std::int64_t{0};
  const int exponent = d.exponent + shift;
  std::string digits = d.digits;
  bool round_up = false;
  if (exponent < 0) {
    const std::size_t drop = static_cast<std::size_t>(-exponent);
    if (drop > digits.size()) {
      return std::int64_t{0};
    }
    round_up = digits[digits.size() - drop] >= '5';
    digits.resize(digits.size() - drop);
  } else {
    if (digits.size() + static_cast<std::size_t>(exponent) > 19) return std::nullopt;
    digits.append(static_cast<std::size_t>(exponent), '0');
  }
  if (digits.size() > 19) return std::nullopt;
  unsigned long long value = 0;
  for (const char c : digits) value = value * 10 + static_cast<unsigned long long>(c - '0');
  if (round_up) ++value;
  if (value > static_cast<unsigned long long>(std::numeric_limits<std::int64_t>::max())) {
    return std::nullopt;
  }
  const auto v = static_cast<std::int64_t>(value);
  return d.negative ? -v : v;
}

/// True if the decimal has no fractional part.
bool is_integral(const Decimal& d) {
  if (d.exponent >= 0 || d.digits.empty()) return true;
  const std::size_t drop = static_cast<std::size_t>(-d.exponent);
  if (drop > d.digits.size()) return false;
  return d.digits.find_first_not_of('0', d.digits.size() - drop) == std::string::npos;
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(trim(field));
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

std::vector<std::string> split_whitespace(const std::string& line) {
  std::vector<std::string> fields;
  std::istringstream in(line);
  std::string field;
  while (in >> field) fields.push_back(field);
  return fields;
}

bool looks_numeric(const std::string& token) {
  return parse_decimal(token).has_value() || is_non_finite_word(token);
}

/// Reads the lines of `path` that carry data: strips CR, skips blank lines, '#' comments and a
/// first line whose first field is not a number (a header without '#').
std::vector<std::pair<int, std::string>> read_data_lines(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot open trajectory file");
  }
  std::vector<std::pair<int, std::string>> lines;
  std::string text;
  int number = 0;
  bool first_content = true;
  while (std::getline(in, text)) {
    ++number;
    if (number == 1 && text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // UTF-8 BOM
    while (!text.empty() && (text.back() == '\r' || text.back() == '\n')) text.pop_back();
    const std::string t = trim(text);
    if (t.empty() || t[0] == '#') continue;
    if (first_content) {
      first_content = false;
      const std::size_t end = t.find_first_of(", \t");
      if (!looks_numeric(t.substr(0, end))) continue;  // header line without '#'
    }
    lines.emplace_back(number, t);
  }
  if (lines.empty()) {
    throw InputError(InputErrorKind::kNoData, path, 0, "no trajectory rows");
  }
  return lines;
}

/// Parses a finite double field; errors name the column.
double parse_value(const std::string& token, const char* column, const std::string& path,
                   int line) {
  if (is_non_finite_word(token)) {
    throw InputError(InputErrorKind::kNonFinite, path, line,
                     std::string("column ") + column + " is not finite ('" + token + "')");
  }
  if (!parse_decimal(token)) {
    throw InputError(InputErrorKind::kMalformedRow, path, line,
                     std::string("column ") + column + " is not a number ('" + token + "')");
  }
  const double value = std::strtod(token.c_str(), nullptr);
  if (!std::isfinite(value)) {
    throw InputError(InputErrorKind::kNonFinite, path, line,
                     std::string("column ") + column + " is not finite ('" + token + "')");
  }
  return value;
}

Decimal parse_time(const std::string& token, const std::string& path, int line) {
  if (is_non_finite_word(token)) {
    throw InputError(InputErrorKind::kNonFinite, path, line,
                     "timestamp is not finite ('" + token + "')");
  }
  const auto d = parse_decimal(token);
  if (!d) {
    throw InputError(InputErrorKind::kMalformedRow, path, line,
                     "timestamp is not a number ('" + token + "')");
  }
  return *d;
}

Eigen::Quaterniond make_quaternion(double w, double x, double y, double z, const std::string& path,
                                   int line) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    std::ostringstream msg;
    msg << "quaternion norm " << norm << " is not 1 (wrong column order or not a rotation)";
    throw InputError(InputErrorKind::kMalformedRow, path, line, msg.str());
  }
  q.normalize();
  return q;
}

void check_increasing(const std::vector<factors::NavState>& states,
                      const std::vector<std::string>& time_tokens,
                      const std::vector<int>& line_numbers, const std::string& path) {
  for (std::size_t i = 1; i < states.size(); ++i) {
    if (states[i].t_ns <= states[i - 1].t_ns) {
      const bool duplicate = states[i].t_ns == states[i - 1].t_ns;
      throw InputError(InputErrorKind::kTimestampOrder, path, line_numbers[i],
                       "timestamp " + time_tokens[i] + (duplicate ? " duplicates" : " is before") +
                           " the previous row's " + time_tokens[i - 1]);
    }
  }
}

TrajectoryFile parse_tum(const std::string& path,
                         const std::vector<std::pair<int, std::string>>& lines) {
  static const char* kColumns[] = {"t", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
  TrajectoryFile file;
  file.path = path;
  file.format = TrajectoryFormat::kTum;
  file.columns = 8;
  std::vector<Decimal> times;
  std::vector<std::string> tokens;
  std::vector<int> numbers;
  for (const auto& [number, text] : lines) {
    const auto fields = split_whitespace(text);
    if (fields.size() != 8) {
      throw InputError(InputErrorKind::kMalformedRow, path, number,
                       "expected 8 space-separated columns (t tx ty tz qx qy qz qw), got " +
                           std::to_string(fields.size()));
    }
    times.push_back(parse_time(fields[0], path, number));
    double v[8];
    for (int c = 1; c < 8; ++c) v[c] = parse_value(fields[c], kColumns[c], path, number);
    factors::NavState s;
    s.p_w_b = Eigen::Vector3d(v[1], v[2], v[3]);
    s.q_w_b = make_quaternion(v[7], v[4], v[5], v[6], path, number);
    file.states.push_back(s);
    tokens.push_back(fields[0]);
    numbers.push_back(number);
  }
  // Time unit from magnitude and median step.
  std::vector<double> approx(times.size());
  double max_abs = 0.0;
  for (std::size_t i = 0; i < times.size(); ++i) {
    approx[i] = std::strtod(tokens[i].c_str(), nullptr);
    max_abs = std::max(max_abs, std::abs(approx[i]));
  }
  std::vector<double> steps;
  for (std::size_t i = 1; i < approx.size(); ++i) steps.push_back(approx[i] - approx[i - 1]);
  double median_step = 0.0;
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    median_step = steps[steps.size() / 2];
  }
  file.unit = (max_abs > kNanosecondMagnitude || median_step > kNanosecondMedianStep)
                  ? TimeUnit::kNanoseconds
                  : TimeUnit::kSeconds;
  const int shift = file.unit == TimeUnit::kSeconds ? 9 : 0;
  for (std::size_t i = 0; i < times.size(); ++i) {
    const auto t_ns = decimal_to_int64(times[i], shift);
    if (!t_ns) {
      throw InputError(InputErrorKind::kMalformedRow, path, numbers[i],
                       "timestamp " + tokens[i] + " is out of range for " + to_string(file.unit));
    }
    file.states[i].t_ns = *t_ns;
  }
  check_increasing(file.states, tokens, numbers, path);
  return file;
}

TrajectoryFile parse_euroc(const std::string& path,
                           const std::vector<std::pair<int, std::string>>& lines) {
  static const char* kColumns[] = {"timestamp", "p_x",  "p_y",  "p_z",  "q_w", "q_x",
                                   "q_y",       "q_z",  "v_x",  "v_y",  "v_z", "bg_x",
                                   "bg_y",      "bg_z", "ba_x", "ba_y", "ba_z"};
  TrajectoryFile file;
  file.path = path;
  file.format = TrajectoryFormat::kEurocCsv;
  file.unit = TimeUnit::kNanoseconds;
  std::vector<std::string> tokens;
  std::vector<int> numbers;
  std::size_t expected = 0;
  for (const auto& [number, text] : lines) {
    const auto fields = split_csv(text);
    if (expected == 0) {
      if (fields.size() < 8) {
        throw InputError(InputErrorKind::kMalformedRow, path, number,
                         "expected at least 8 comma-separated columns (t[ns], p xyz, q wxyz), "
                         "got " +
                             std::to_string(fields.size()));
      }
      expected = fields.size();
    } else if (fields.size() != expected) {
      throw InputError(InputErrorKind::kMalformedRow, path, number,
                       "expected " + std::to_string(expected) +
                           " columns like the first row, got " + std::to_string(fields.size()));
    }
    const Decimal t = parse_time(fields[0], path, number);
    if (!is_integral(t)) {
      throw InputError(InputErrorKind::kMalformedRow, path, number,
                       "timestamp '" + fields[0] + "' is not integer nanoseconds");
    }
    const auto t_ns = decimal_to_int64(t, 0);
    if (!t_ns) {
      throw InputError(InputErrorKind::kMalformedRow, path, number,
                       "timestamp " + fields[0] + " is out of range");
    }
    const std::size_t used = expected >= 17 ? 17 : (expected >= 11 ? 11 : 8);
    double v[17] = {};
    for (std::size_t c = 1; c < used; ++c) {
      v[c] = parse_value(fields[c], kColumns[c], path, number);
    }
    factors::NavState s;
    s.t_ns = *t_ns;
    s.p_w_b = Eigen::Vector3d(v[1], v[2], v[3]);
    s.q_w_b = make_quaternion(v[4], v[5], v[6], v[7], path, number);
    s.v_w_b = Eigen::Vector3d(v[8], v[9], v[10]);
    s.bg = Eigen::Vector3d(v[11], v[12], v[13]);
    s.ba = Eigen::Vector3d(v[14], v[15], v[16]);
    file.states.push_back(s);
    tokens.push_back(fields[0]);
    numbers.push_back(number);
  }
  file.columns = static_cast<int>(expected);
  file.has_velocity = expected >= 11;
  file.has_biases = expected >= 17;
  check_increasing(file.states, tokens, numbers, path);
  return file;
}

std::string format_fixed(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.9f", value);
  return buffer;
}

std::ofstream open_for_writing(const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot create trajectory file");
  }
  return out;
}

}  // namespace

std::string format_ns_as_seconds(std::int64_t t_ns) {
  const bool negative = t_ns < 0;
  const unsigned long long magnitude = negative ? 0ULL - static_cast<unsigned long long>(t_ns)
                                                : static_cast<unsigned long long>(t_ns);
  char buffer[48];
  std::snprintf(buffer, sizeof(buffer), "%s%llu.%09llu", negative ? "-" : "",
                magnitude / 1000000000ULL, magnitude % 1000000000ULL);
  return buffer;
}

TumWriter::TumWriter(const std::string& path) : path_(path), out_(open_for_writing(path)) {
  out_ << "# timestamp[s] tx ty tz qx qy qz qw (body pose in world)\n" << std::flush;
}

void TumWriter::write(std::int64_t t_ns, const Eigen::Vector3d& p_w_b,
                      const Eigen::Quaterniond& q_w_b) {
  const Eigen::Quaterniond q = q_w_b.normalized();
  out_ << format_ns_as_seconds(t_ns) << ' ' << format_fixed(p_w_b.x()) << ' '
       << format_fixed(p_w_b.y()) << ' ' << format_fixed(p_w_b.z()) << ' ' << format_fixed(q.x())
       << ' ' << format_fixed(q.y()) << ' ' << format_fixed(q.z()) << ' ' << format_fixed(q.w())
       << '\n'
       << std::flush;
}

void TumWriter::write(const factors::NavState& state) {
  write(state.t_ns, state.p_w_b, state.q_w_b);
}

EurocStateWriter::EurocStateWriter(const std::string& path)
    : path_(path), out_(open_for_writing(path)) {
  out_ << "#timestamp [ns], p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
          "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
          "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
          "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n"
       << std::flush;
}

void EurocStateWriter::write(const factors::NavState& state) {
  const Eigen::Quaterniond q = state.q_w_b.normalized();
  const double values[] = {state.p_w_b.x(), state.p_w_b.y(), state.p_w_b.z(), q.w(),
                           q.x(),           q.y(),           q.z(),           state.v_w_b.x(),
                           state.v_w_b.y(), state.v_w_b.z(), state.bg.x(),    state.bg.y(),
                           state.bg.z(),    state.ba.x(),    state.ba.y(),    state.ba.z()};
  out_ << state.t_ns;
  for (const double v : values) out_ << ',' << format_fixed(v);
  out_ << '\n' << std::flush;
}

std::string to_string(TimeUnit unit) {
  return unit == TimeUnit::kSeconds ? "seconds" : "nanoseconds";
}

std::string to_string(TrajectoryFormat format) {
  return format == TrajectoryFormat::kTum ? "TUM" : "EuRoC csv";
}

std::string TrajectoryFile::describe() const {
  std::ostringstream out;
  out << to_string(format) << ", " << columns << " columns, time in " << to_string(unit) << ", "
      << states.size() << " poses";
  if (!states.empty()) {
    out << ", " << format_ns_as_seconds(states.front().t_ns) << " s to "
        << format_ns_as_seconds(states.back().t_ns) << " s";
  }
  return out.str();
}

TrajectoryFile read_tum(const std::string& path) { return parse_tum(path, read_data_lines(path)); }

TrajectoryFile read_euroc_state_csv_file(const std::string& path) {
  return parse_euroc(path, read_data_lines(path));
}

std::vector<factors::NavState> read_euroc_state_csv(const std::string& path) {
  return read_euroc_state_csv_file(path).states;
}

TrajectoryFile read_trajectory(const std::string& path) {
  const auto lines = read_data_lines(path);
  const auto& [number, text] = lines.front();
  if (text.find(',') != std::string::npos) {
    const auto fields = split_csv(text);
    const auto t = parse_decimal(fields[0]);
    if (fields.size() >= 8 && t && is_integral(*t)) {
      return parse_euroc(path, lines);
    }
    throw InputError(InputErrorKind::kMalformedRow, path, number,
                     "cannot detect the trajectory format: comma separated but not EuRoC csv "
                     "(needs >= 8 columns and integer nanoseconds first, got " +
                         std::to_string(fields.size()) + " columns, first '" + fields[0] +
                         "'); TUM files are space separated");
  }
  const auto fields = split_whitespace(text);
  if (fields.size() == 8) {
    return parse_tum(path, lines);
  }
  throw InputError(InputErrorKind::kMalformedRow, path, number,
                   "cannot detect the trajectory format: expected TUM (8 space-separated "
                   "columns t tx ty tz qx qy qz qw) or EuRoC csv (comma separated), got " +
                       std::to_string(fields.size()) + " space-separated columns");
}

}  // namespace vins::datasets
