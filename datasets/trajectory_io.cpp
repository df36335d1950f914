#include "datasets/trajectory_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <sstream>

#include <Eigen/Cholesky>

#include "datasets/csv.h"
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

/// Whether a table has data rows; kNoData otherwise.
void expect_rows(const CsvTable& table) {
  if (table.rows.empty()) {
    throw InputError(InputErrorKind::kNoData, table.path, 0, "no trajectory rows");
  }
}

Decimal parse_time(const CsvTable& table, const CsvRow& row) {
  const std::string& token = row.fields[0];
  if (is_non_finite_word(token)) {
    throw InputError(InputErrorKind::kNonFinite, table.path, row.line,
                     table.column_name(0) + ": '" + token + "' is not finite");
  }
  const auto d = parse_decimal(token);
  if (!d) {
    throw InputError(InputErrorKind::kMalformedRow, table.path, row.line,
                     table.column_name(0) + ": '" + token + "' is not a number");
  }
  return *d;
}

Eigen::Quaterniond make_quaternion(double w, double x, double y, double z, const CsvTable& table,
                                   const CsvRow& row) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    std::ostringstream msg;
    msg << "quaternion norm " << norm << " is not 1 (wrong column order or not a rotation)";
    throw InputError(InputErrorKind::kMalformedRow, table.path, row.line, msg.str());
  }
  q.normalize();
  return q;
}

void check_increasing(const std::vector<factors::NavState>& states, const CsvTable& table) {
  for (std::size_t i = 1; i < states.size(); ++i) {
    if (states[i].t_ns <= states[i - 1].t_ns) {
      const bool duplicate = states[i].t_ns == states[i - 1].t_ns;
      throw InputError(InputErrorKind::kTimestampOrder, table.path, table.rows[i].line,
                       "timestamp " + table.rows[i].fields[0] +
                           (duplicate ? " duplicates" : " is before") + " the previous row's " +
                           table.rows[i - 1].fields[0]);
    }
  }
}

TrajectoryFile parse_tum(CsvTable table) {
  expect_rows(table);
  table.header = {"t", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};  // names for messages
  TrajectoryFile file;
  file.path = table.path;
  file.format = TrajectoryFormat::kTum;
  file.columns = 8;
  std::vector<Decimal> times;
  for (const CsvRow& row : table.rows) {
    if (row.fields.size() != 8) {
      throw InputError(InputErrorKind::kMalformedRow, table.path, row.line,
                       "expected 8 space-separated columns (t tx ty tz qx qy qz qw), got " +
                           std::to_string(row.fields.size()));
    }
    times.push_back(parse_time(table, row));
    double v[8];
    for (std::size_t c = 1; c < 8; ++c) v[c] = parse_pose_field(table, row, c);
    factors::NavState s;
    s.p_w_b = Eigen::Vector3d(v[1], v[2], v[3]);
    s.q_w_b = make_quaternion(v[7], v[4], v[5], v[6], table, row);
    file.states.push_back(s);
    file.lines.push_back(row.line);
  }
  // Time unit from magnitude and median step.
  std::vector<double> approx(times.size());
  double max_abs = 0.0;
  for (std::size_t i = 0; i < times.size(); ++i) {
    approx[i] = std::strtod(table.rows[i].fields[0].c_str(), nullptr);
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
      throw InputError(
          InputErrorKind::kMalformedRow, table.path, table.rows[i].line,
          "timestamp " + table.rows[i].fields[0] + " is out of range for " + to_string(file.unit));
    }
    file.states[i].t_ns = *t_ns;
  }
  check_increasing(file.states, table);
  return file;
}

TrajectoryFile parse_euroc(CsvTable table) {
  expect_rows(table);
  if (table.header.size() < 8) {
    table.header = {"timestamp", "p_x", "p_y",  "p_z",  "q_w",  "q_x",  "q_y",  "q_z", "v_x",
                    "v_y",       "v_z", "bg_x", "bg_y", "bg_z", "ba_x", "ba_y", "ba_z"};
  }
  TrajectoryFile file;
  file.path = table.path;
  file.format = TrajectoryFormat::kEurocCsv;
  file.unit = TimeUnit::kNanoseconds;
  const std::size_t expected = table.rows.front().fields.size();
  for (const CsvRow& row : table.rows) {
    if (row.fields.size() < 8) {
      throw InputError(InputErrorKind::kMalformedRow, table.path, row.line,
                       "expected at least 8 comma-separated columns (t[ns], p xyz, q wxyz), "
                       "got " +
                           std::to_string(row.fields.size()));
    }
    if (row.fields.size() != expected) {
      throw InputError(InputErrorKind::kMalformedRow, table.path, row.line,
                       "expected " + std::to_string(expected) +
                           " columns like the first row, got " + std::to_string(row.fields.size()));
    }
    const Decimal t = parse_time(table, row);
    if (!is_integral(t)) {
      throw InputError(InputErrorKind::kMalformedRow, table.path, row.line,
                       "timestamp '" + row.fields[0] + "' is not integer nanoseconds");
    }
    const auto t_ns = decimal_to_int64(t, 0);
    if (!t_ns) {
      throw InputError(InputErrorKind::kMalformedRow, table.path, row.line,
                       "timestamp " + row.fields[0] + " is out of range");
    }
    const std::size_t used = expected >= 17 ? 17 : (expected >= 11 ? 11 : 8);
    double v[17] = {};
    for (std::size_t c = 1; c < used; ++c) v[c] = parse_pose_field(table, row, c);
    factors::NavState s;
    s.t_ns = *t_ns;
    s.p_w_b = Eigen::Vector3d(v[1], v[2], v[3]);
    s.q_w_b = make_quaternion(v[4], v[5], v[6], v[7], table, row);
    s.v_w_b = Eigen::Vector3d(v[8], v[9], v[10]);
    s.bg = Eigen::Vector3d(v[11], v[12], v[13]);
    s.ba = Eigen::Vector3d(v[14], v[15], v[16]);
    file.states.push_back(s);
    file.lines.push_back(row.line);
  }
  file.columns = static_cast<int>(expected);
  file.has_velocity = expected >= 11;
  file.has_biases = expected >= 17;
  check_increasing(file.states, table);
  return file;
}

std::string format_fixed(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.9f", value);
  return buffer;
}

/// Throws InputError kMissingPath when the stream's last write failed (disk full, ...).
void check_written(const std::ofstream& out, const std::string& path) {
  if (!out) throw InputError(InputErrorKind::kMissingPath, path, 0, "write failed");
}

std::ofstream open_for_writing(const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    throw InputError(InputErrorKind::kMissingPath, path, 0, "cannot create trajectory file");
  }
  return out;
}

}  // namespace

std::int64_t median_spacing_ns(const std::vector<factors::NavState>& poses) {
  if (poses.size() < 2) return 0;
  std::vector<std::int64_t> steps;
  steps.reserve(poses.size() - 1);
  for (std::size_t i = 1; i < poses.size(); ++i) steps.push_back(poses[i].t_ns - poses[i - 1].t_ns);
  std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2),
                   steps.end());
  return steps[steps.size() / 2];
}

std::int64_t hole_threshold_ns(std::int64_t median_spacing_ns) {
  constexpr std::int64_t kHoleSpacings = 10;
  constexpr std::int64_t kMinHoleNs = 500000000;  // 0.5 s
  return std::max(kHoleSpacings * median_spacing_ns, kMinHoleNs);
}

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
  check_written(out_, path_);
}

void TumWriter::write(std::int64_t t_ns, const Eigen::Vector3d& p_w_b,
                      const Eigen::Quaterniond& q_w_b) {
  const Eigen::Quaterniond q = q_w_b.normalized();
  out_ << format_ns_as_seconds(t_ns) << ' ' << format_fixed(p_w_b.x()) << ' '
       << format_fixed(p_w_b.y()) << ' ' << format_fixed(p_w_b.z()) << ' ' << format_fixed(q.x())
       << ' ' << format_fixed(q.y()) << ' ' << format_fixed(q.z()) << ' ' << format_fixed(q.w())
       << '\n'
       << std::flush;
  check_written(out_, path_);
}

void TumWriter::write(const factors::NavState& state) {
  write(state.t_ns, state.p_w_b, state.q_w_b);
}

PoseCovarianceWriter::PoseCovarianceWriter(const std::string& path)
    : path_(path), out_(open_for_writing(path)) {
  out_ << "# t_ns (the stamp of the pose in trajectory.tum), covariance of [px py pz (world) [m], "
          "rx ry rz (body, right increment) [rad]]: upper triangle row by row (c_px_px, c_px_py, "
          "..., c_rz_rz)\n"
       << std::flush;
  out_.precision(10);
  check_written(out_, path_);
}

void PoseCovarianceWriter::write(std::int64_t t_ns, const Eigen::Matrix<double, 6, 6>& c) {
  out_ << t_ns;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) out_ << ',' << c(i, j);
  out_ << '\n' << std::flush;
  check_written(out_, path_);
}

EurocStateWriter::EurocStateWriter(const std::string& path)
    : path_(path), out_(open_for_writing(path)) {
  out_ << "#timestamp [ns], p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
          "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
          "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
          "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n"
       << std::flush;
  check_written(out_, path_);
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
  check_written(out_, path_);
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

TrajectoryFile read_tum(const std::string& path) {
  return parse_tum(read_table(path, CsvDelimiter::kWhitespace));
}

std::vector<PoseCovariance> read_pose_covariance(const std::string& path) {
  const CsvTable table = read_table(path, CsvDelimiter::kComma);
  if (table.rows.empty())
    throw InputError(InputErrorKind::kNoData, table.path, 0, "no covariance rows");
  std::vector<PoseCovariance> out;
  for (const CsvRow& row : table.rows) {
    expect_columns(table, row, kPoseCovarianceColumns);
    PoseCovariance p;
    p.t_ns = parse_int64(table, row, 0);
    std::size_t col = 1;
    for (int i = 0; i < 6; ++i) {
      for (int j = i; j < 6; ++j) {
        p.covariance(i, j) = parse_double(table, row, col++);
        p.covariance(j, i) = p.covariance(i, j);
      }
    }
    if (!out.empty() && p.t_ns <= out.back().t_ns) {
      throw InputError(InputErrorKind::kTimestampOrder, table.path, row.line,
                       "timestamp " + row.fields[0] +
                           (p.t_ns == out.back().t_ns ? " duplicates" : " is before") +
                           " the previous row's");
    }
    for (int block = 0; block < 2; ++block) {
      const Eigen::Matrix3d c = p.covariance.block<3, 3>(3 * block, 3 * block);
      if (Eigen::LLT<Eigen::Matrix3d>(c).info() != Eigen::Success) {
        throw InputError(InputErrorKind::kMalformedRow, table.path, row.line,
                         std::string("the ") + (block == 0 ? "position" : "rotation") +
                             " covariance is not positive definite");
      }
    }
    out.push_back(p);
  }
  return out;
}

TrajectoryFile read_euroc_state_csv_file(const std::string& path) {
  return parse_euroc(read_table(path, CsvDelimiter::kComma));
}

std::vector<factors::NavState> read_euroc_state_csv(const std::string& path) {
  return read_euroc_state_csv_file(path).states;
}

TrajectoryFile read_trajectory(const std::string& path) {
  const CsvTable csv = read_table(path, CsvDelimiter::kComma);
  if (!csv.rows.empty() && csv.rows.front().fields.size() > 1) {
    const CsvRow& row = csv.rows.front();
    const auto t = parse_decimal(row.fields[0]);
    if (row.fields.size() >= 8 && t && is_integral(*t)) {
      return parse_euroc(csv);
    }
    throw InputError(InputErrorKind::kMalformedRow, path, row.line,
                     "cannot detect the trajectory format: comma separated but not EuRoC csv "
                     "(needs >= 8 columns and integer nanoseconds first, got " +
                         std::to_string(row.fields.size()) + " columns, first '" + row.fields[0] +
                         "'); TUM files are space separated");
  }
  const CsvTable tum = read_table(path, CsvDelimiter::kWhitespace);
  expect_rows(tum);
  const CsvRow& row = tum.rows.front();
  if (row.fields.size() == 8) {
    return parse_tum(tum);
  }
  throw InputError(InputErrorKind::kMalformedRow, path, row.line,
                   "cannot detect the trajectory format: expected TUM (8 space-separated "
                   "columns t tx ty tz qx qy qz qw) or EuRoC csv (comma separated), got " +
                       std::to_string(row.fields.size()) + " space-separated columns");
}

}  // namespace vins::datasets
