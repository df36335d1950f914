// Trajectory files: writers (flushed per row) and readers for TUM text and EuRoC csv.
//
// TUM:       `t tx ty tz qx qy qz qw`, space separated, t in seconds (the writer prints the
//            int64 nanoseconds exactly as seconds.nnnnnnnnn; the reader also accepts files whose
//            first column is in nanoseconds and detects it). Lines starting with '#' are comments.
// EuRoC csv: the layout of `state_groundtruth_estimate0/data.csv`:
//            `t[ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z, v_x, v_y, v_z, bg_x, bg_y, bg_z,
//            ba_x, ba_y, ba_z` (note: quaternion w FIRST, gyro bias before accel bias). Our own
//            trajectory.csv uses exactly this layout. The reader accepts 8 (pose only), 11 (+v)
//            or 17 (+biases) or more columns, consistent over the file.
// Every reader error is a datasets::InputError "FILE:LINE: message".
#pragma once

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/nav_state.h"

namespace vins::datasets {

/// Writes a TUM trajectory (`t tx ty tz qx qy qz qw`, t in seconds with ns precision).
class TumWriter {
 public:
  /// Creates/truncates `path` and writes a '#' header line; throws InputError kMissingPath.
  explicit TumWriter(const std::string& path);
  /// Appends one pose (body in world) and flushes the row; throws InputError kMissingPath
  /// ("write failed") when the row could not be written.
  void write(std::int64_t t_ns, const Eigen::Vector3d& p_w_b, const Eigen::Quaterniond& q_w_b);
  /// Appends the pose of a NavState and flushes the row.
  void write(const factors::NavState& state);

 private:
  std::string path_;
  std::ofstream out_;
};

/// Writes the EuRoC state_groundtruth_estimate0 csv layout (ns, p, q wxyz, v, bg, ba).
class EurocStateWriter {
 public:
  /// Creates/truncates `path` and writes the '#timestamp [ns], ...' header; throws
  /// InputError kMissingPath.
  explicit EurocStateWriter(const std::string& path);
  /// Appends one state and flushes the row; throws InputError kMissingPath ("write failed").
  void write(const factors::NavState& state);

 private:
  std::string path_;
  std::ofstream out_;
};

/// Unit of the timestamps found in a file.
enum class TimeUnit { kSeconds, kNanoseconds };

/// Layout of a trajectory file.
enum class TrajectoryFormat { kTum, kEurocCsv };

/// "seconds" / "nanoseconds".
std::string to_string(TimeUnit unit);
/// "TUM" / "EuRoC csv".
std::string to_string(TrajectoryFormat format);

/// The content of a trajectory file and what was detected about it.
struct TrajectoryFile {
  std::string path;                                  ///< file that was read
  TrajectoryFormat format = TrajectoryFormat::kTum;  ///< detected or requested layout
  TimeUnit unit = TimeUnit::kSeconds;                ///< unit of the time column in the file
  int columns = 8;                                   ///< columns per data row
  bool has_velocity = false;                         ///< velocities were in the file
  bool has_biases = false;                           ///< IMU biases were in the file
  std::vector<factors::NavState> states;             ///< strictly increasing t_ns [ns]
  std::vector<int> lines;                            ///< file line of each state
  /// One-line description, e.g. "TUM, 8 columns, time in seconds, 2895 poses".
  std::string describe() const;
};

/// Reads a TUM file; the time unit is detected (ns if |t| > 1e14 or the median step > 1000).
/// Velocity and biases of the returned states are zero.
TrajectoryFile read_tum(const std::string& path);

/// Reads an EuRoC state csv (official state_groundtruth_estimate0 or our trajectory.csv).
/// Tolerates CRLF, blank lines, a header with or without '#'.
std::vector<factors::NavState> read_euroc_state_csv(const std::string& path);

/// Same as read_euroc_state_csv, with the detection details.
TrajectoryFile read_euroc_state_csv_file(const std::string& path);

/// Detects the format (comma separated, >= 8 columns, integer first column: EuRoC csv;
/// whitespace separated, 8 columns: TUM) and reads the file.
TrajectoryFile read_trajectory(const std::string& path);

/// The covariance of one estimated pose (`vins run`'s pose_covariance.csv): tangent
/// [dp (world) [m], dtheta (body, right increment) [rad]].
struct PoseCovariance {
  std::int64_t t_ns = 0;  ///< the pose's stamp (as in its trajectory file) [ns]
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
};

/// Columns of pose_covariance.csv: t_ns, then the 21 upper-triangle entries row by row.
inline constexpr std::size_t kPoseCovarianceColumns = 22;

/// Writes pose_covariance.csv: a '#' header naming the columns, then one row per pose, flushed.
class PoseCovarianceWriter {
 public:
  /// Creates/truncates `path`; throws InputError kMissingPath.
  explicit PoseCovarianceWriter(const std::string& path);
  /// Appends one row (10 significant digits); throws InputError kMissingPath ("write failed").
  void write(std::int64_t t_ns, const Eigen::Matrix<double, 6, 6>& covariance);

 private:
  std::string path_;
  std::ofstream out_;
};

/// Reads pose_covariance.csv. InputError (file:line) on a wrong column count, a field that is
/// not a finite number, stamps that do not strictly increase, or a position or rotation block
/// that is not positive definite; kNoData without rows.
std::vector<PoseCovariance> read_pose_covariance(const std::string& path);

/// Median spacing of time-ordered poses [ns]; 0 below two poses.
std::int64_t median_spacing_ns(const std::vector<factors::NavState>& poses);

/// Spacings of a recorded trajectory over this are holes [ns]: 10 median spacings and at least
/// 0.5 s (a motion capture that lost the body, a recording paused). The simulator refuses to
/// fly across one; evaluation compares only where there is no hole.
std::int64_t hole_threshold_ns(std::int64_t median_spacing_ns);

/// Formats nanoseconds as exact decimal seconds, e.g. 1403715273262142976 ->
/// "1403715273.262142976".
std::string format_ns_as_seconds(std::int64_t t_ns);

}  // namespace vins::datasets
