// Trajectory evaluation: association by timestamp, alignment (SE3, Sim3, 4-DoF, none),
// ATE, RPE over path-length segments and time deltas, drift. Used by `vins eval` and at the
// end of `vins run`.
//
// Conventions: both trajectories are body (IMU) poses in their own world frame, t_ns in
// nanoseconds. The alignment maps the ESTIMATE world into the GROUND-TRUTH world:
// p_gt ~= s * R * p_est + t (s = 1 except for Sim3).
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "app/json.h"
#include "datasets/trajectory_io.h"
#include "factors/nav_state.h"

namespace vins::app {

/// How the estimate is aligned to the ground truth before the errors are computed.
enum class Alignment {
  kSe3,     ///< rotation + translation (Umeyama without scale)
  kSim3,    ///< rotation + translation + scale (Umeyama)
  kPosYaw,  ///< 4-DoF: translation + rotation about gravity (z); the right one for VIO
  kNone,    ///< compare as is
};

/// "se3", "sim3", "posyaw", "none".
std::string to_string(Alignment align);
/// Parses one of "se3|sim3|posyaw|none"; throws std::invalid_argument otherwise.
Alignment parse_alignment(const std::string& text);

/// Settings of evaluate().
/// Largest |EvalOptions::t_offset_s| [s]: shifted stamps stay within int64 nanoseconds.
constexpr double kMaxTimeOffsetS = 4e9;
/// The least motion of the poses an align_first_s alignment is fitted to [m]: the largest
/// horizontal displacement for posyaw, the RMS distance from their principal line for se3 and
/// sim3 (a static start leaves the rotation to the noise).
constexpr double kMinAlignExtentM = 0.05;

/// Bounds of the evaluation's lengths and times: beyond them a value is a typo, and the
/// nanosecond arithmetic would round to 0 or overflow (an RPE delta of 1e-10 s paired each pose
/// with itself).
inline constexpr double kMaxAssociationS = 10.0;  ///< max_dt_s at most [s]
inline constexpr double kMinRpeLengthM = 1e-3;    ///< RPE segment lengths from [m]
inline constexpr double kMaxRpeLengthM = 1e8;     ///< to [m]
inline constexpr double kMinRpeDeltaS = 1e-3;     ///< RPE time deltas from [s]
inline constexpr double kMaxRpeDeltaS = 1e6;      ///< to [s]

struct EvalOptions {
  Alignment align = Alignment::kPosYaw;  ///< alignment applied before ATE/RPE
  /// Association tolerance [s]: an estimate pose is matched to the nearest ground-truth pose
  /// if their times differ by at most this. 10 ms: well below the 50 ms camera period and
  /// above the 2.5 ms half period of 200 Hz ground truth.
  double max_dt_s = 0.01;
  /// Added to every estimate stamp before the association [s]: estimate stamp + t_offset_s is
  /// ground-truth time (a ground truth recorded on another clock, or with a known lag).
  double t_offset_s = 0.0;
  /// > 0: align on the matched poses of the first align_first_s seconds only [s] (the errors
  /// are still over every matched pose: they then grow with the drift from the start); 0: on
  /// all of them. Those poses must move kMinAlignExtentM; ignored with Alignment::kNone.
  double align_first_s = 0.0;
  /// RPE segment lengths [m] along the ground-truth path; empty: 10,20,30,40,50 % of the
  /// matched ground-truth path length (rounded to 2 significant digits).
  std::vector<double> rpe_lengths_m;
  std::vector<double> rpe_deltas_s = {1.0};  ///< RPE time deltas [s]
  std::size_t min_matches = 10;              ///< refuse with fewer matched poses
  /// Refuse when matched < this fraction of min(#estimate, #ground truth) poses.
  double min_match_fraction = 0.1;

  /// Error strings for invalid values (empty if valid).
  std::vector<std::string> validate() const;
};

/// Similarity transform x -> scale * R * x + t.
struct Similarity3 {
  double scale = 1.0;                               ///< scale factor [-]
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< rotation
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      ///< translation [m]
  /// Applies the transform to a point.
  Eigen::Vector3d apply(const Eigen::Vector3d& x) const { return scale * (R * x) + t; }
};

/// Umeyama least squares fit dst ~= s R src + t (s = 1 unless with_scale). Needs >= 3 points.
Similarity3 umeyama_alignment(const std::vector<Eigen::Vector3d>& src,
                              const std::vector<Eigen::Vector3d>& dst, bool with_scale);
/// 4-DoF least squares fit dst ~= Rz(yaw) src + t (closed form). Needs >= 2 points.
Similarity3 pos_yaw_alignment(const std::vector<Eigen::Vector3d>& src,
                              const std::vector<Eigen::Vector3d>& dst);
/// Fit of the given kind (kNone: identity).
Similarity3 align_points(const std::vector<Eigen::Vector3d>& src,
                         const std::vector<Eigen::Vector3d>& dst, Alignment align);

/// A stretch of a trajectory without a hole [ns].
struct CoveredSpan {
  std::int64_t first_ns = 0;
  std::int64_t last_ns = 0;
};

/// The stretches of time-ordered poses between their holes (spacings over
/// datasets::hole_threshold_ns: a motion capture that sees the body at the start and the end
/// only, as TUM VI's in its corridors). Empty for no poses.
std::vector<CoveredSpan> covered_spans(const std::vector<factors::NavState>& poses);

/// Matched index pairs, sorted by time; each index appears at most once.
struct Association {
  std::vector<std::size_t> gt_index;   ///< index into the ground truth
  std::vector<std::size_t> est_index;  ///< index into the estimate
  double max_abs_dt_s = 0.0;           ///< largest |t_est - t_gt| among the pairs [s]
};

/// Matches every estimate pose to the nearest ground-truth pose within max_dt_s (one-to-one:
/// when two estimates pick the same ground truth, the closer one wins). Inputs sorted by time.
Association associate(const std::vector<factors::NavState>& gt,
                      const std::vector<factors::NavState>& est, double max_dt_s);

/// Summary statistics of a list of non-negative errors (NaN fields if empty).
struct ErrorStats {
  std::size_t count = 0;  ///< number of values
  double rmse = 0.0;      ///< root mean square
  double mean = 0.0;      ///< mean
  double median = 0.0;    ///< median
  double std_dev = 0.0;   ///< standard deviation around the mean
  double min = 0.0;       ///< smallest
  double max = 0.0;       ///< largest
};

/// Statistics of `values`.
ErrorStats compute_stats(std::vector<double> values);

/// Relative pose error for one segment length or time delta.
struct RpeEntry {
  enum class Kind { kDistance, kTime };
  Kind kind = Kind::kDistance;  ///< segments by path length or by time
  double delta = 0.0;           ///< segment length [m] or time delta [s]
  ErrorStats trans_m;           ///< translation error of the relative pose [m]
  ErrorStats rot_deg;           ///< rotation error of the relative pose [deg]
  double trans_pct = 0.0;       ///< mean translation error / segment length [%] (NaN if none)
  double rot_deg_per_m = 0.0;   ///< mean rotation error / segment length [deg/m]
  /// Path-length segments left out because they span a gap in the estimate: the first matched
  /// pose at least the length further along the ground truth is over 20 % of the length past
  /// it, and comes over 3 median pose spacings after the pose before it.
  std::size_t over_gaps = 0;
};

/// One matched pose after alignment (the plot and per-pose outputs).
struct MatchedPose {
  std::int64_t t_ns = 0;                                      ///< ground-truth time [ns]
  Eigen::Vector3d p_gt = Eigen::Vector3d::Zero();             ///< ground-truth position [m]
  Eigen::Quaterniond q_gt = Eigen::Quaterniond::Identity();   ///< ground-truth rotation
  Eigen::Vector3d p_est = Eigen::Vector3d::Zero();            ///< aligned estimate position [m]
  Eigen::Quaterniond q_est = Eigen::Quaterniond::Identity();  ///< aligned estimate rotation
  double pos_err_m = 0.0;                                     ///< |p_gt - p_est| [m]
  double rot_err_deg = 0.0;                                   ///< angle of q_gt^-1 q_est [deg]
  std::size_t est_index = 0;  ///< index of the estimate pose in the estimate given to evaluate()
};

/// Everything evaluate() computes.
struct EvalResult {
  Alignment align = Alignment::kPosYaw;  ///< alignment that was applied
  double max_dt_s = 0.0;                 ///< association tolerance used [s]
  double t_offset_s = 0.0;               ///< added to the estimate's stamps [s]
  double align_first_s = 0.0;            ///< aligned on the first seconds only (0: on all) [s]
  std::size_t aligned_on = 0;            ///< matched pairs the alignment was fitted to (0: none)
  std::size_t gt_poses = 0;              ///< poses in the ground truth
  std::size_t est_poses = 0;             ///< poses in the estimate
  std::size_t matched = 0;               ///< associated pairs
  double max_abs_dt_s = 0.0;             ///< largest time difference of a pair [s]
  double gt_span_s = 0.0;                ///< ground-truth time span [s]
  double matched_span_s = 0.0;           ///< time span of the matched poses [s]
  /// Matched time over the ground truth's covered stretches (covered_spans) [0..1]; without a
  /// hole, matched_span_s / gt_span_s.
  double coverage = 0.0;
  Similarity3 transform;    ///< applied alignment: p_gt ~= transform(p_est)
  double sim3_scale = 1.0;  ///< Sim3 scale, always computed
  ErrorStats ate_m;         ///< absolute position error [m]
  ErrorStats rot_deg;       ///< absolute rotation error [deg]
  /// Ground-truth path length over the matched poses, the chord across a hole left out [m].
  double path_length_m = 0.0;
  /// Drift [% of distance travelled]: KITTI's average translational error, the translation
  /// error / length averaged over the segments of all path-length RPE entries together; NaN if
  /// the path is too short for any segment.
  double drift_pct = 0.0;
  std::vector<RpeEntry> rpe;         ///< path-length entries first, then time deltas
  std::vector<MatchedPose> matches;  ///< matched poses, time order
};

/// The trajectories cannot be compared (too few matches, with a hint in what(); or a Sim3
/// alignment of an estimate that does not move).
class EvalError : public std::runtime_error {
 public:
  /// The trajectory the error is about (kBoth: how they relate, e.g. too few matches).
  enum class Subject { kGroundTruth, kEstimate, kBoth };
  explicit EvalError(const std::string& what, Subject subject = Subject::kBoth)
      : std::runtime_error(what), subject_(subject) {}
  Subject subject() const { return subject_; }

 private:
  Subject subject_;
};

/// Associates, aligns and computes all metrics. Throws EvalError when fewer than
/// options.min_matches poses (or fewer than min_match_fraction) match, with a hint such as
/// "estimate times look like seconds while ground truth is in nanoseconds" or "time bases
/// differ by N s"; std::invalid_argument for invalid options.
EvalResult evaluate(const std::vector<factors::NavState>& gt,
                    const std::vector<factors::NavState>& est, const EvalOptions& options);

/// Consistency of an estimate's pose covariances with its errors: the normalized estimation
/// error squared (NEES) of position and rotation over the matched poses that have a covariance
/// (by the estimate's stamp). The position error is the aligned one, its covariance turned and
/// scaled by the alignment; the rotation error is the body-frame dtheta with
/// R_gt = R_est Exp(dtheta), against the covariance's rotation block. A consistent estimator
/// has a mean of 3 and 95 % of the poses below the chi-square 95 % bound of 3 dof (7.815); a
/// smaller mean means covariances larger than the errors, a larger one overconfidence.
struct NeesResult {
  std::size_t poses = 0;            ///< matched poses with a covariance
  double position_mean = 0.0;       ///< mean position NEES
  double rotation_mean = 0.0;       ///< mean rotation NEES
  double position_within_95 = 0.0;  ///< fraction of poses with position NEES < 7.815
  double rotation_within_95 = 0.0;  ///< the same for rotation
  double position_sigma_m = 0.0;    ///< RMS over the poses of sqrt(trace of the position block)
  double rotation_sigma_deg = 0.0;  ///< the same for the rotation block [deg]
};

/// The chi-square 95 % bound of 3 degrees of freedom.
inline constexpr double kChiSquare3Dof95 = 7.815;

/// NEES of `result` (computed from `est`) with the covariances of est's poses. Throws EvalError
/// (Subject::kEstimate) when no matched pose has a covariance.
NeesResult nees(const EvalResult& result, const std::vector<factors::NavState>& est,
                const std::vector<datasets::PoseCovariance>& covariances);

/// {poses, position_mean, rotation_mean, position_within_95, rotation_within_95,
/// position_sigma_m, rotation_sigma_deg}.
JsonValue to_json(const NeesResult& nees);
/// The NeesResult of to_json's object (a member missing or not a number reads as NaN, poses 0).
NeesResult nees_from_json(const JsonValue& j);

/// One line: "NEES position 1.47, rotation 3.07 (3 when consistent; 96 % / 94 % of 574 poses
/// within the 95 % bound), sigma 0.61 cm / 0.09 deg".
std::string format_nees_line(const NeesResult& nees);

/// Human-readable multi-line table of a result.
std::string format_report(const EvalResult& result);
/// One line: "ATE 0.052 m rmse (posyaw, 1423 poses, 98.1 % coverage), drift 0.84 %".
std::string format_summary_line(const EvalResult& result);
/// The result as JSON: align, matched, coverage, ate_*_m, rot_rmse_deg, scale, drift_pct,
/// rpe (array), transform, ...
JsonValue to_json(const EvalResult& result);

/// Several estimates of one ground truth side by side, one row each (labels[i] names
/// results[i], last on its row): poses, coverage, ATE rmse and max, rotation rmse, drift, the
/// time RPEs' mean translation and the Sim3 scale, under a line with the alignment and the RPE
/// segments (or "each estimate's own segments" when their lengths differ). vins eval gives the
/// later results the first one's RPE lengths.
std::string format_comparison(const std::vector<EvalResult>& results,
                              const std::vector<std::string>& labels);

}  // namespace vins::app
