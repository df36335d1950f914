#include "app/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "datasets/trajectory_io.h"
#include "factors/rotation.h"

namespace vins::app {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double seconds(std::int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }

/// v rounded to 2 significant digits.
double round_2_significant(double v) {
  const double magnitude = std::pow(10.0, std::floor(std::log10(v)) - 1.0);
  return std::round(v / magnitude) * magnitude;
}

std::string fmt(const char* format, double value) {
  if (!std::isfinite(value)) return "-";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

/// Explains why few poses matched: unit mix-up, disjoint time bases or too small max_dt.
std::string mismatch_hint(const std::vector<factors::NavState>& gt,
                          const std::vector<factors::NavState>& est, double max_dt_s) {
  const double g0 = seconds(gt.front().t_ns);
  const double g1 = seconds(gt.back().t_ns);
  const double e0 = seconds(est.front().t_ns);
  const double e1 = seconds(est.back().t_ns);
  const double gt_mid = 0.5 * (g0 + g1);
  const double est_mid = 0.5 * (e0 + e1);
  std::ostringstream hint;
  if (gt_mid > 0.0 && est_mid > 0.0) {
    const double decades = std::log10(gt_mid / est_mid);
    const double nearest = std::round(decades / 3.0) * 3.0;
    // A unit mix-up, when the estimate's times in the other unit fall in the ground truth's
    // span; otherwise only the time bases differ (the hint below).
    const double scale = std::pow(10.0, nearest);
    const bool units = std::abs(nearest) >= 3.0 && std::abs(decades - nearest) < 1.0 &&
                       e1 * scale >= g0 && e0 * scale <= g1;
    if (units) {
      if (nearest == 9.0) {
        hint << "estimate times look like seconds while ground truth is in nanoseconds";
      } else if (nearest == -9.0) {
        hint << "estimate times look like nanoseconds while ground truth is in seconds";
      } else {
        hint << "estimate and ground-truth times differ by a factor of about 1e"
             << static_cast<int>(std::abs(nearest)) << " (different time units?)";
      }
      hint << " (estimate " << fmt("%.6g", e0) << " .. " << fmt("%.6g", e1) << " s, ground truth "
           << fmt("%.6g", g0) << " .. " << fmt("%.6g", g1) << " s)";
      return hint.str();
    }
  }
  if (e1 < g0 || e0 > g1) {
    hint << "time bases differ by " << fmt("%.3f", e0 - g0) << " s (estimate starts at "
         << fmt("%.3f", e0) << " s, ground truth at " << fmt("%.3f", g0)
         << " s; the time spans do not overlap)";
    return hint.str();
  }
  std::vector<double> nearest_dt;
  for (const auto& s : est) {
    const auto it =
        std::lower_bound(gt.begin(), gt.end(), s.t_ns,
                         [](const factors::NavState& a, std::int64_t t) { return a.t_ns < t; });
    double best = std::numeric_limits<double>::infinity();
    if (it != gt.end()) best = std::abs(seconds(it->t_ns - s.t_ns));
    if (it != gt.begin()) best = std::min(best, std::abs(seconds(s.t_ns - (it - 1)->t_ns)));
    nearest_dt.push_back(best);
  }
  std::nth_element(nearest_dt.begin(), nearest_dt.begin() + nearest_dt.size() / 2,
                   nearest_dt.end());
  const double overlap = std::min(e1, g1) - std::max(e0, g0);
  hint << "the time spans overlap for " << fmt("%.3f", overlap)
       << " s but the nearest ground-truth pose is typically "
       << fmt("%.4f", nearest_dt[nearest_dt.size() / 2]) << " s away (median); raise max-dt (now "
       << fmt("%.4g", max_dt_s) << " s) or check the time offset between the files";
  return hint.str();
}

/// How far positions move for an alignment's rotation [m]: posyaw, the largest horizontal
/// distance from the first; se3 and sim3, the RMS distance from their principal line.
double alignment_extent(const std::vector<Eigen::Vector3d>& p, Alignment align) {
  if (align == Alignment::kPosYaw) {
    double extent = 0.0;
    for (const auto& x : p) extent = std::max(extent, (x - p.front()).head<2>().norm());
    return extent;
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& x : p) mean += x;
  mean /= static_cast<double>(p.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& x : p) scatter += (x - mean) * (x - mean).transpose();
  const Eigen::Vector3d eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter / static_cast<double>(p.size()))
          .eigenvalues();  // ascending
  return std::sqrt(std::max(0.0, eigenvalues(0) + eigenvalues(1)));
}

/// The estimate's poses within the ground truth's covered spans (widened by the tolerance).
std::size_t poses_within(const std::vector<CoveredSpan>& spans,
                         const std::vector<factors::NavState>& est, std::int64_t tolerance_ns) {
  std::size_t n = 0, s = 0;
  for (const factors::NavState& e : est) {
    while (s < spans.size() && spans[s].last_ns + tolerance_ns < e.t_ns) ++s;
    if (s < spans.size() && spans[s].first_ns - tolerance_ns <= e.t_ns) ++n;
  }
  return n;
}

/// The longest hole of the ground truth within the estimate's time span, as a hint; empty when
/// there is none.
std::string hole_hint(const std::vector<CoveredSpan>& spans,
                      const std::vector<factors::NavState>& est) {
  double longest = 0.0;
  std::string hint;
  for (std::size_t k = 1; k < spans.size(); ++k) {
    const std::int64_t from = spans[k - 1].last_ns, to = spans[k].first_ns;
    if (to < est.front().t_ns || from > est.back().t_ns) continue;
    if (seconds(to - from) > longest) {
      longest = seconds(to - from);
      hint = "the estimate's poses fall where the ground truth has none: it has a hole of " +
             fmt("%.3f", longest) + " s from " + fmt("%.3f", seconds(from)) + " to " +
             fmt("%.3f", seconds(to)) + " s";
    }
  }
  return hint;
}

void relative_pose(const Eigen::Vector3d& p_i, const Eigen::Quaterniond& q_i,
                   const Eigen::Vector3d& p_j, const Eigen::Quaterniond& q_j, Eigen::Vector3d& p,
                   Eigen::Quaterniond& q) {
  q = q_i.conjugate() * q_j;
  p = q_i.conjugate() * (p_j - p_i);
}

/// Relative pose error between matches i and j: translation [m] and rotation [deg].
void relative_error(const MatchedPose& a, const MatchedPose& b, double& trans_m, double& rot_deg) {
  Eigen::Vector3d p_gt, p_est;
  Eigen::Quaterniond q_gt, q_est;
  relative_pose(a.p_gt, a.q_gt, b.p_gt, b.q_gt, p_gt, q_gt);
  relative_pose(a.p_est, a.q_est, b.p_est, b.q_est, p_est, q_est);
  trans_m = (q_gt.conjugate() * (p_est - p_gt)).norm();
  rot_deg = factors::rotation_angle_deg(q_gt, q_est);
}

/// A path-length segment ends at the first matched pose at least its length further along the
/// ground truth (KITTI's devkit takes the first beyond it: they differ on exact ties only). One
/// that ends further past its length than this share of it, on a step between matched poses
/// longer in time than kGapSpacings median spacings, spans a gap in the estimate and is left
/// out (its error would be that of a longer segment). Time, not distance: a platform standing
/// still has short steps, not gaps.
constexpr double kMaxOvershootShare = 0.2;
constexpr double kGapSpacings = 3.0;

RpeEntry distance_rpe(const std::vector<MatchedPose>& m, const std::vector<double>& dist,
                      std::int64_t median_spacing_ns, double length) {
  RpeEntry entry;
  entry.kind = RpeEntry::Kind::kDistance;
  entry.delta = length;
  std::vector<double> trans, rot;
  for (std::size_t i = 0; i < m.size(); ++i) {
    const auto it = std::lower_bound(dist.begin() + static_cast<std::ptrdiff_t>(i), dist.end(),
                                     dist[i] + length);
    if (it == dist.end()) break;
    const std::size_t j = static_cast<std::size_t>(it - dist.begin());
    const auto last_step_ns = static_cast<double>(m[j].t_ns - m[j - 1].t_ns);
    if (dist[j] - dist[i] - length > kMaxOvershootShare * length &&
        last_step_ns > kGapSpacings * static_cast<double>(median_spacing_ns)) {
      ++entry.over_gaps;
      continue;
    }
    double t_err = 0.0;
    double r_err = 0.0;
    relative_error(m[i], m[j], t_err, r_err);
    trans.push_back(t_err);
    rot.push_back(r_err);
  }
  entry.trans_m = compute_stats(trans);
  entry.rot_deg = compute_stats(rot);
  entry.trans_pct = 100.0 * entry.trans_m.mean / length;  // NaN without a segment
  entry.rot_deg_per_m = entry.rot_deg.mean / length;
  return entry;
}

RpeEntry time_rpe(const std::vector<MatchedPose>& m, double delta_s, double max_dt_s) {
  RpeEntry entry;
  entry.kind = RpeEntry::Kind::kTime;
  entry.delta = delta_s;
  const auto delta_ns = static_cast<std::int64_t>(std::llround(delta_s * 1e9));
  const auto slack_ns =
      static_cast<std::int64_t>(std::llround(std::max(0.1 * delta_s, 2.0 * max_dt_s) * 1e9));
  std::vector<double> trans, rot;
  for (std::size_t i = 0; i < m.size(); ++i) {
    const auto it =
        std::lower_bound(m.begin() + static_cast<std::ptrdiff_t>(i), m.end(), m[i].t_ns + delta_ns,
                         [](const MatchedPose& a, std::int64_t t) { return a.t_ns < t; });
    if (it == m.end()) break;
    if (it->t_ns - m[i].t_ns - delta_ns > slack_ns) continue;
    double t_err = 0.0;
    double r_err = 0.0;
    relative_error(m[i], *it, t_err, r_err);
    trans.push_back(t_err);
    rot.push_back(r_err);
  }
  entry.trans_m = compute_stats(trans);
  entry.rot_deg = compute_stats(rot);
  entry.trans_pct = kNaN;
  entry.rot_deg_per_m = kNaN;
  return entry;
}

JsonValue stats_number(double v) { return std::isfinite(v) ? JsonValue(v) : JsonValue(); }

}  // namespace

std::string to_string(Alignment align) {
  switch (align) {
    case Alignment::kSe3:
      return "se3";
    case Alignment::kSim3:
      return "sim3";
    case Alignment::kPosYaw:
      return "posyaw";
    case Alignment::kNone:
      return "none";
  }
  return "?";
}

Alignment parse_alignment(const std::string& text) {
  for (const Alignment a :
       {Alignment::kSe3, Alignment::kSim3, Alignment::kPosYaw, Alignment::kNone}) {
    if (text == to_string(a)) return a;
  }
  throw std::invalid_argument("unknown alignment '" + text +
                              "' (expected se3, sim3, posyaw or none)");
}

std::vector<std::string> EvalOptions::validate() const {
  std::vector<std::string> errors;
  if (!(max_dt_s > 0.0 && max_dt_s <= kMaxAssociationS)) {
    errors.push_back("max_dt_s must be > 0 s and at most 10 s");
  }
  for (const double l : rpe_lengths_m) {
    if (!(l >= kMinRpeLengthM && l <= kMaxRpeLengthM))
      errors.push_back("rpe lengths must be within 0.001 .. 1e8 m");
  }
  for (const double d : rpe_deltas_s) {
    if (!(d >= kMinRpeDeltaS && d <= kMaxRpeDeltaS))
      errors.push_back("rpe time deltas must be within 0.001 .. 1e6 s");
  }
  if (!(std::abs(t_offset_s) <= kMaxTimeOffsetS)) {
    errors.push_back("t_offset_s must be within +-4e9 s");
  }
  if (!(align_first_s >= 0.0) || !std::isfinite(align_first_s)) {
    errors.push_back("align_first_s must be >= 0 s");
  }
  if (min_matches < 3) errors.push_back("min_matches must be >= 3");
  if (!(min_match_fraction >= 0.0 && min_match_fraction <= 1.0)) {
    errors.push_back("min_match_fraction must be in [0, 1]");
  }
  return errors;
}

namespace {

/// Mean of a non-empty point list.
Eigen::Vector3d centroid(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : points) sum += p;
  return sum / static_cast<double>(points.size());
}

}  // namespace

Similarity3 umeyama_alignment(const std::vector<Eigen::Vector3d>& src,
                              const std::vector<Eigen::Vector3d>& dst, bool with_scale) {
  if (src.size() != dst.size() || src.size() < 3) {
    throw std::invalid_argument("umeyama_alignment needs >= 3 point pairs");
  }
  const double n = static_cast<double>(src.size());
  const Eigen::Vector3d mu_src = centroid(src);
  const Eigen::Vector3d mu_dst = centroid(dst);
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  double var_src = 0.0;
  for (std::size_t i = 0; i < src.size(); ++i) {
    const Eigen::Vector3d a = src[i] - mu_src;
    sigma += (dst[i] - mu_dst) * a.transpose();
    var_src += a.squaredNorm();
  }
  sigma /= n;
  var_src /= n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) d.z() = -1.0;
  Similarity3 T;
  T.R = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  if (with_scale) {
    if (!(var_src > 0.0)) {
      throw std::invalid_argument("umeyama_alignment: all estimate positions coincide");
    }
    T.scale = svd.singularValues().dot(d) / var_src;
  }
  T.t = mu_dst - T.scale * (T.R * mu_src);
  return T;
}

Similarity3 pos_yaw_alignment(const std::vector<Eigen::Vector3d>& src,
                              const std::vector<Eigen::Vector3d>& dst) {
  if (src.size() != dst.size() || src.size() < 2) {
    throw std::invalid_argument("pos_yaw_alignment needs >= 2 point pairs");
  }
  const Eigen::Vector3d mu_src = centroid(src);
  const Eigen::Vector3d mu_dst = centroid(dst);
  // Maximize sum d . Rz(yaw) s over yaw: cos * sum(sx dx + sy dy) + sin * sum(sx dy - sy dx).
  double a = 0.0;
  double b = 0.0;
  for (std::size_t i = 0; i < src.size(); ++i) {
    const Eigen::Vector3d s = src[i] - mu_src;
    const Eigen::Vector3d d = dst[i] - mu_dst;
    a += s.x() * d.x() + s.y() * d.y();
    b += s.x() * d.y() - s.y() * d.x();
  }
  Similarity3 T;
  T.R = Eigen::AngleAxisd(std::atan2(b, a), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.t = mu_dst - T.R * mu_src;
  return T;
}

Similarity3 align_points(const std::vector<Eigen::Vector3d>& src,
                         const std::vector<Eigen::Vector3d>& dst, Alignment align) {
  switch (align) {
    case Alignment::kSe3:
      return umeyama_alignment(src, dst, false);
    case Alignment::kSim3:
      return umeyama_alignment(src, dst, true);
    case Alignment::kPosYaw:
      return pos_yaw_alignment(src, dst);
    case Alignment::kNone:
      break;
  }
  return Similarity3{};
}

std::vector<CoveredSpan> covered_spans(const std::vector<factors::NavState>& poses) {
  std::vector<CoveredSpan> spans;
  if (poses.empty()) return spans;
  const std::int64_t hole_ns = datasets::hole_threshold_ns(datasets::median_spacing_ns(poses));
  spans.push_back(CoveredSpan{poses.front().t_ns, poses.front().t_ns});
  for (std::size_t i = 1; i < poses.size(); ++i) {
    if (poses[i].t_ns - poses[i - 1].t_ns > hole_ns) {
      spans.push_back(CoveredSpan{poses[i].t_ns, poses[i].t_ns});
    } else {
      spans.back().last_ns = poses[i].t_ns;
    }
  }
  return spans;
}

Association associate(const std::vector<factors::NavState>& gt,
                      const std::vector<factors::NavState>& est, double max_dt_s) {
  Association result;
  // Beyond 9e9 s (about 285 years) every pair of stamps is within reach anyway.
  const std::int64_t max_dt_ns = max_dt_s >= 9e9
                                     ? std::numeric_limits<std::int64_t>::max()
                                     : static_cast<std::int64_t>(std::llround(max_dt_s * 1e9));
  std::vector<std::int64_t> dts;
  for (std::size_t k = 0; k < est.size(); ++k) {
    const std::int64_t t = est[k].t_ns;
    const auto it =
        std::lower_bound(gt.begin(), gt.end(), t,
                         [](const factors::NavState& a, std::int64_t v) { return a.t_ns < v; });
    std::size_t best = gt.size();
    std::int64_t best_dt = std::numeric_limits<std::int64_t>::max();
    if (it != gt.end()) {
      best = static_cast<std::size_t>(it - gt.begin());
      best_dt = it->t_ns - t;
    }
    if (it != gt.begin() && t - (it - 1)->t_ns < best_dt) {
      best = static_cast<std::size_t>(it - gt.begin()) - 1;
      best_dt = t - (it - 1)->t_ns;
    }
    if (best == gt.size() || best_dt > max_dt_ns) continue;
    if (!result.gt_index.empty() && result.gt_index.back() == best) {
      if (best_dt < dts.back()) {
        result.est_index.back() = k;
        dts.back() = best_dt;
      }
      continue;
    }
    result.gt_index.push_back(best);
    result.est_index.push_back(k);
    dts.push_back(best_dt);
  }
  for (const auto dt : dts) result.max_abs_dt_s = std::max(result.max_abs_dt_s, seconds(dt));
  return result;
}

ErrorStats compute_stats(std::vector<double> values) {
  ErrorStats s;
  s.count = values.size();
  if (values.empty()) {
    s.rmse = s.mean = s.median = s.std_dev = s.min = s.max = kNaN;
    return s;
  }
  const double n = static_cast<double>(values.size());
  double sum = 0.0;
  double sum_sq = 0.0;
  for (const double v : values) {
    sum += v;
    sum_sq += v * v;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0.0;
  for (const double v : values) var += (v - s.mean) * (v - s.mean);
  s.std_dev = std::sqrt(var / n);
  std::sort(values.begin(), values.end());
  s.min = values.front();
  s.max = values.back();
  const std::size_t mid = values.size() / 2;
  s.median = values.size() % 2 == 1 ? values[mid] : 0.5 * (values[mid - 1] + values[mid]);
  return s;
}

EvalResult evaluate(const std::vector<factors::NavState>& gt,
                    const std::vector<factors::NavState>& est_stamped, const EvalOptions& options) {
  const auto errors = options.validate();
  if (!errors.empty()) throw std::invalid_argument("evaluation options: " + errors.front());
  if (gt.empty())
    throw EvalError("the ground truth has no poses", EvalError::Subject::kGroundTruth);
  if (est_stamped.empty())
    throw EvalError("the estimate has no poses", EvalError::Subject::kEstimate);
  std::vector<factors::NavState> shifted;
  if (options.t_offset_s != 0.0) {
    const auto offset_ns = static_cast<std::int64_t>(std::llround(options.t_offset_s * 1e9));
    shifted = est_stamped;
    for (factors::NavState& s : shifted) s.t_ns += offset_ns;
  }
  const std::vector<factors::NavState>& est = shifted.empty() ? est_stamped : shifted;

  EvalResult r;
  r.align = options.align;
  r.max_dt_s = options.max_dt_s;
  r.t_offset_s = options.t_offset_s;
  r.align_first_s = options.align_first_s;
  r.gt_poses = gt.size();
  r.est_poses = est.size();
  const Association assoc = associate(gt, est, options.max_dt_s);
  r.matched = assoc.gt_index.size();
  r.max_abs_dt_s = assoc.max_abs_dt_s;
  // The fraction is of the estimate's poses where the ground truth has poses: a motion capture
  // with holes (TUM VI's) matches only those.
  const std::vector<CoveredSpan> spans = covered_spans(gt);
  const std::size_t comparable = poses_within(
      spans, est, static_cast<std::int64_t>(std::llround(std::min(options.max_dt_s, 9e9) * 1e9)));
  const std::size_t smaller = std::min(gt.size(), comparable);
  const auto needed = std::max<std::size_t>(
      options.min_matches, static_cast<std::size_t>(std::ceil(options.min_match_fraction *
                                                              static_cast<double>(smaller))));
  for (const auto& [subject, n] :
       {std::pair<EvalError::Subject, std::size_t>{EvalError::Subject::kEstimate, est.size()},
        {EvalError::Subject::kGroundTruth, gt.size()}}) {
    if (n < options.min_matches) {
      throw EvalError(std::string("the ") +
                          (subject == EvalError::Subject::kEstimate ? "estimate" : "ground truth") +
                          " has " + std::to_string(n) + " pose(s); at least " +
                          std::to_string(options.min_matches) +
                          " are needed to compare trajectories",
                      subject);
    }
  }
  if (r.matched < needed) {
    std::ostringstream msg;
    msg << "only " << r.matched << " of " << est.size()
        << " estimate poses match a ground-truth pose within " << options.max_dt_s << " s";
    if (options.t_offset_s != 0.0)
      msg << " after adding " << options.t_offset_s << " s to their stamps";
    const std::string hole = comparable * 10 < est.size() ? hole_hint(spans, est) : std::string();
    msg << " (need " << needed
        << "): " << (hole.empty() ? mismatch_hint(gt, est, options.max_dt_s) : hole);
    throw EvalError(msg.str());
  }

  r.gt_span_s = seconds(gt.back().t_ns - gt.front().t_ns);
  r.matched_span_s = seconds(gt[assoc.gt_index.back()].t_ns - gt[assoc.gt_index.front()].t_ns);
  // Over the ground truth's covered stretches: a hole is neither matched nor missed (without
  // one, matched_span_s / gt_span_s).
  const auto span_of = [&spans](std::int64_t t_ns) {
    return static_cast<std::size_t>(
        std::upper_bound(spans.begin(), spans.end(), t_ns,
                         [](std::int64_t t, const CoveredSpan& s) { return t < s.first_ns; }) -
        spans.begin() - 1);
  };
  std::vector<std::size_t> match_span(r.matched);
  for (std::size_t k = 0; k < r.matched; ++k) match_span[k] = span_of(gt[assoc.gt_index[k]].t_ns);
  std::int64_t covered_ns = 0, matched_covered_ns = 0;
  for (const CoveredSpan& s : spans) covered_ns += s.last_ns - s.first_ns;
  for (std::size_t k = 1; k < r.matched; ++k) {
    if (match_span[k] == match_span[k - 1])
      matched_covered_ns += gt[assoc.gt_index[k]].t_ns - gt[assoc.gt_index[k - 1]].t_ns;
  }
  r.coverage = covered_ns > 0 ? seconds(matched_covered_ns) / seconds(covered_ns) : 1.0;

  std::vector<Eigen::Vector3d> src, dst;
  for (std::size_t k = 0; k < r.matched; ++k) {
    src.push_back(est[assoc.est_index[k]].p_w_b);
    dst.push_back(gt[assoc.gt_index[k]].p_w_b);
  }
  double spread = 0.0;
  for (const auto& p : src) spread = std::max(spread, (p - src.front()).norm());
  r.aligned_on = options.align == Alignment::kNone ? 0 : r.matched;
  if (options.align_first_s > 0.0 && options.align != Alignment::kNone) {
    const std::int64_t start_ns = gt[assoc.gt_index.front()].t_ns;
    const double span_ns = options.align_first_s * 1e9;
    // A span past every stamp takes every pose (and keeps the sum in range).
    const std::int64_t end_ns =
        span_ns >= static_cast<double>(std::numeric_limits<std::int64_t>::max() - start_ns)
            ? std::numeric_limits<std::int64_t>::max()
            : start_ns + static_cast<std::int64_t>(std::llround(span_ns));
    r.aligned_on = 0;
    while (r.aligned_on < r.matched && gt[assoc.gt_index[r.aligned_on]].t_ns <= end_ns)
      ++r.aligned_on;
    const std::size_t needed_to_align = options.align == Alignment::kPosYaw ? 2 : 3;
    if (r.aligned_on < needed_to_align) {
      std::ostringstream msg;
      msg << "only " << r.aligned_on << " matched pose(s) in the first " << options.align_first_s
          << " s to align on (" << to_string(options.align) << " needs " << needed_to_align
          << "): lengthen --align-first";
      throw EvalError(msg.str());
    }
    // Positions that barely move leave the alignment's rotation to their noise: the yaw needs
    // a horizontal displacement, a 3D rotation positions off one line (a static start).
    const std::vector<Eigen::Vector3d> first(
        src.begin(), src.begin() + static_cast<std::ptrdiff_t>(r.aligned_on));
    const double extent = alignment_extent(first, options.align);
    if (extent < kMinAlignExtentM) {
      std::ostringstream msg;
      msg << "the " << r.aligned_on << " poses of the first " << options.align_first_s
          << " s barely move (" << fmt("%.3f", extent)
          << (options.align == Alignment::kPosYaw
                  ? " m horizontally; posyaw needs "
                  : " m off their main line; " + to_string(options.align) + " needs ")
          << kMinAlignExtentM << " m to fit its rotation): lengthen --align-first";
      throw EvalError(msg.str(), EvalError::Subject::kEstimate);
    }
  }
  const std::vector<Eigen::Vector3d> src_align(
      src.begin(), src.begin() + static_cast<std::ptrdiff_t>(r.aligned_on));
  const std::vector<Eigen::Vector3d> dst_align(
      dst.begin(), dst.begin() + static_cast<std::ptrdiff_t>(r.aligned_on));
  double align_spread = 0.0;
  for (const auto& p : src_align) align_spread = std::max(align_spread, (p - src.front()).norm());
  if (options.align == Alignment::kSim3 && !(align_spread > 0.0)) {
    throw EvalError(
        "sim3 alignment needs a moving estimate (all matched estimate positions "
        "coincide); use se3, posyaw or none",
        EvalError::Subject::kEstimate);
  }
  r.transform = align_points(src_align, dst_align, options.align);
  r.sim3_scale = spread > 0.0 ? umeyama_alignment(src, dst, true).scale : kNaN;

  const Eigen::Quaterniond q_align(r.transform.R);
  std::vector<double> pos_err, rot_err;
  for (std::size_t k = 0; k < r.matched; ++k) {
    const auto& g = gt[assoc.gt_index[k]];
    const auto& e = est[assoc.est_index[k]];
    MatchedPose m;
    m.t_ns = g.t_ns;
    m.p_gt = g.p_w_b;
    m.q_gt = g.q_w_b.normalized();
    m.p_est = r.transform.apply(e.p_w_b);
    m.q_est = (q_align * e.q_w_b).normalized();
    m.pos_err_m = (m.p_gt - m.p_est).norm();
    m.rot_err_deg = factors::rotation_angle_deg(m.q_gt, m.q_est);
    m.est_index = assoc.est_index[k];
    pos_err.push_back(m.pos_err_m);
    rot_err.push_back(m.rot_err_deg);
    r.matches.push_back(m);
  }
  r.ate_m = compute_stats(pos_err);
  r.rot_deg = compute_stats(rot_err);

  std::vector<double> dist(r.matched, 0.0);
  for (std::size_t k = 1; k < r.matched; ++k) {
    dist[k] = dist[k - 1] + (r.matches[k].p_gt - r.matches[k - 1].p_gt).norm();
  }
  // The path length leaves out the chord across a hole of the ground truth (dist keeps it: the
  // RPE's gap test needs the jump).
  r.path_length_m = dist.back();
  for (std::size_t k = 1; k < r.matched; ++k) {
    if (match_span[k] != match_span[k - 1]) r.path_length_m -= dist[k] - dist[k - 1];
  }
  std::vector<std::int64_t> spacing;
  for (std::size_t k = 1; k < r.matched; ++k) {
    spacing.push_back(r.matches[k].t_ns - r.matches[k - 1].t_ns);
  }
  std::nth_element(spacing.begin(),
                   spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2),
                   spacing.end());
  const std::int64_t median_spacing_ns = spacing.empty() ? 0 : spacing[spacing.size() / 2];

  std::vector<double> lengths = options.rpe_lengths_m;
  if (lengths.empty() && r.path_length_m > 0.0) {
    for (int pct = 10; pct <= 50; pct += 10) {
      const double l = round_2_significant(r.path_length_m * pct / 100.0);
      if (l > 0.0 && (lengths.empty() || l > lengths.back())) lengths.push_back(l);
    }
  }
  double drift_sum = 0.0;
  std::size_t drift_count = 0;
  for (const double l : lengths) {
    r.rpe.push_back(distance_rpe(r.matches, dist, median_spacing_ns, l));
    const RpeEntry& e = r.rpe.back();
    if (e.trans_m.count > 0) {
      drift_sum += e.trans_pct * static_cast<double>(e.trans_m.count);
      drift_count += e.trans_m.count;
    }
  }
  r.drift_pct = drift_count > 0 ? drift_sum / static_cast<double>(drift_count) : kNaN;
  for (const double d : options.rpe_deltas_s) {
    r.rpe.push_back(time_rpe(r.matches, d, options.max_dt_s));
  }
  return r;
}

std::string format_summary_line(const EvalResult& r) {
  std::ostringstream out;
  out << "ATE " << fmt("%.4f", r.ate_m.rmse) << " m rmse, rotation " << fmt("%.3f", r.rot_deg.rmse)
      << " deg rmse (" << to_string(r.align) << ", " << r.matched << " poses, "
      << fmt("%.1f", 100.0 * r.coverage) << " % coverage), drift "
      << (std::isfinite(r.drift_pct) ? fmt("%.2f", r.drift_pct) + " %" : std::string("-"))
      << ", Sim3 scale " << fmt("%.4f", r.sim3_scale);
  return out.str();
}

std::string format_comparison(const std::vector<EvalResult>& results,
                              const std::vector<std::string>& labels) {
  if (results.empty() || labels.size() != results.size()) {
    throw std::invalid_argument("format_comparison: one label per result");
  }
  const EvalResult& first = results.front();
  const auto segment_lengths = [](const EvalResult& r) {
    std::string list;
    for (const RpeEntry& e : r.rpe) {
      if (e.kind == RpeEntry::Kind::kDistance)
        list += (list.empty() ? "" : ", ") + fmt("%.4g", e.delta);
    }
    return list;
  };
  const std::string lengths = segment_lengths(first);
  bool shared = true;
  for (const EvalResult& r : results) shared = shared && segment_lengths(r) == lengths;
  std::string deltas;
  for (const RpeEntry& e : first.rpe) {
    if (e.kind == RpeEntry::Kind::kTime)
      deltas += (deltas.empty() ? "" : ", ") + fmt("%.4g", e.delta);
  }
  std::ostringstream out;
  out << "comparison   " << to_string(first.align) << " alignment; drift over "
      << (!shared           ? std::string("each estimate's own segments")
          : lengths.empty() ? std::string("no segment")
                            : "the segments of " + lengths + " m")
      << "; RPE over " << (deltas.empty() ? std::string("-") : deltas + " s") << "\n";
  // The time RPEs' columns, each as wide as its heading.
  std::vector<std::string> rpe_headings;
  for (const RpeEntry& e : first.rpe) {
    if (e.kind == RpeEntry::Kind::kTime)
      rpe_headings.push_back("RPE " + fmt("%.4g", e.delta) + " s [m]");
  }
  out << "  #  poses  coverage  ATE rmse [m]  ATE max [m]  rot rmse [deg]  drift [%]";
  for (const std::string& h : rpe_headings) out << "  " << h;
  out << "  Sim3 scale  estimate\n";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const EvalResult& r = results[i];
    out << fmt("%3.0f", static_cast<double>(i + 1))
        << fmt("  %5.0f", static_cast<double>(r.matched)) << fmt("   %5.1f %%", 100.0 * r.coverage)
        << fmt("  %12.4f", r.ate_m.rmse) << fmt("  %11.4f", r.ate_m.max)
        << fmt("  %14.3f", r.rot_deg.rmse)
        << (std::isfinite(r.drift_pct) ? fmt("  %9.3f", r.drift_pct) : std::string("          -"));
    std::size_t column = 0;
    for (const RpeEntry& e : r.rpe) {
      if (e.kind != RpeEntry::Kind::kTime || column >= rpe_headings.size()) continue;
      const std::string value = e.trans_m.count > 0 ? fmt("%.4f", e.trans_m.mean) : "-";
      const std::size_t width = rpe_headings[column++].size();
      out << "  " << std::string(width > value.size() ? width - value.size() : 0, ' ') << value;
    }
    out << fmt("  %10.5f", r.sim3_scale) << "  " << labels[i] << "\n";
  }
  return out.str();
}

std::string format_report(const EvalResult& r) {
  std::ostringstream out;
  const double yaw_deg = factors::yaw_of(r.transform.R) * factors::kRadToDeg;
  const double angle = Eigen::AngleAxisd(r.transform.R).angle() * factors::kRadToDeg;
  out << "association  " << r.matched << " of " << r.est_poses << " estimate poses matched to "
      << r.gt_poses << " ground-truth poses within " << fmt("%.4g", r.max_dt_s)
      << " s (largest |dt| " << fmt("%.4f", r.max_abs_dt_s) << " s"
      << (r.t_offset_s != 0.0
              ? std::string(", estimate stamps ") + (r.t_offset_s > 0.0 ? "+ " : "- ") +
                    fmt("%.6g", std::abs(r.t_offset_s)) + " s"
              : "")
      << ")\n";
  out << "coverage     " << fmt("%.1f", 100.0 * r.coverage) << " % of the ground-truth span ("
      << fmt("%.2f", r.matched_span_s) << " of " << fmt("%.2f", r.gt_span_s) << " s), path "
      << fmt("%.2f", r.path_length_m) << " m\n";
  out << "alignment    " << to_string(r.align);
  switch (r.align) {
    case Alignment::kSe3:
      out << " (rotation " << fmt("%.3f", angle) << " deg";
      break;
    case Alignment::kSim3:
      out << " (rotation " << fmt("%.3f", angle) << " deg, scale "
          << fmt("%.5f", r.transform.scale);
      break;
    case Alignment::kPosYaw:
      out << " (yaw " << fmt("%.3f", yaw_deg) << " deg";
      break;
    case Alignment::kNone:
      out << " (identity";
      break;
  }
  out << ", t = [" << fmt("%.3f", r.transform.t.x()) << ", " << fmt("%.3f", r.transform.t.y())
      << ", " << fmt("%.3f", r.transform.t.z()) << "] m";
  if (r.align_first_s > 0.0 && r.align != Alignment::kNone) {
    out << ", fitted to the " << r.aligned_on << " poses of the first "
        << fmt("%.4g", r.align_first_s) << " s";
  }
  out << "); Sim3 scale " << fmt("%.5f", r.sim3_scale) << "\n\n";

  char line[256];
  std::snprintf(line, sizeof(line), "%-22s %10s %10s %10s %10s %10s\n", "ATE", "rmse", "mean",
                "median", "std", "max");
  out << line;
  const auto stats_row = [&](const char* name, const ErrorStats& s, const char* f) {
    std::snprintf(line, sizeof(line), "%-22s %10s %10s %10s %10s %10s\n", name,
                  fmt(f, s.rmse).c_str(), fmt(f, s.mean).c_str(), fmt(f, s.median).c_str(),
                  fmt(f, s.std_dev).c_str(), fmt(f, s.max).c_str());
    out << line;
  };
  stats_row("  position [m]", r.ate_m, "%.4f");
  stats_row("  rotation [deg]", r.rot_deg, "%.3f");

  bool header_distance = false;
  bool header_time = false;
  for (const auto& e : r.rpe) {
    if (e.kind == RpeEntry::Kind::kDistance) {
      if (!header_distance) {
        std::snprintf(line, sizeof(line), "\n%-22s %10s %10s %10s %10s %10s\n",
                      "RPE over length [m]", "pairs", "trans [m]", "trans [%]", "rot [deg]",
                      "rot [deg/m]");
        out << line;
        header_distance = true;
      }
      std::snprintf(line, sizeof(line), "  %-20s %10zu %10s %10s %10s %10s\n",
                    fmt("%.3g", e.delta).c_str(), e.trans_m.count,
                    fmt("%.4f", e.trans_m.mean).c_str(), fmt("%.3f", e.trans_pct).c_str(),
                    fmt("%.3f", e.rot_deg.mean).c_str(), fmt("%.4f", e.rot_deg_per_m).c_str());
    } else {
      if (!header_time) {
        std::snprintf(line, sizeof(line), "\n%-22s %10s %10s %10s %10s %10s\n", "RPE over time [s]",
                      "pairs", "trans [m]", "rmse [m]", "rot [deg]", "rmse [deg]");
        out << line;
        header_time = true;
      }
      std::snprintf(line, sizeof(line), "  %-20s %10zu %10s %10s %10s %10s\n",
                    fmt("%.3g", e.delta).c_str(), e.trans_m.count,
                    fmt("%.4f", e.trans_m.mean).c_str(), fmt("%.4f", e.trans_m.rmse).c_str(),
                    fmt("%.3f", e.rot_deg.mean).c_str(), fmt("%.3f", e.rot_deg.rmse).c_str());
    }
    out << line;
  }
  out << "  (trans/rot: mean over all segments starting at every matched pose; [%] and [deg/m]: "
         "over the length)\n";
  std::size_t over_gaps = 0;
  for (const auto& e : r.rpe) over_gaps += e.over_gaps;
  if (over_gaps > 0) {
    out << "  (" << over_gaps
        << " segment(s) left out: they span a gap in the estimate, ending over "
        << fmt("%.0f", 100.0 * kMaxOvershootShare) << " % of their length past it after over "
        << fmt("%.0f", kGapSpacings) << " median pose spacings without a pose)\n";
  }
  out << "\ndrift        "
      << (std::isfinite(r.drift_pct) ? fmt("%.3f", r.drift_pct) + " % of distance travelled"
          : over_gaps > 0            ? std::string("- (every RPE segment spans a gap)")
                                     : std::string("- (path too short for RPE segments)"))
      << " (KITTI's average: translation error / length over the segments of all lengths)\n";
  return out.str();
}

JsonValue to_json(const EvalResult& r) {
  JsonValue j = JsonValue::object();
  j.set("align", to_string(r.align));
  j.set("max_dt_s", r.max_dt_s);
  j.set("t_offset_s", r.t_offset_s);
  j.set("align_first_s", r.align_first_s > 0.0 ? JsonValue(r.align_first_s) : JsonValue());
  j.set("aligned_on", r.aligned_on);
  j.set("gt_poses", r.gt_poses);
  j.set("est_poses", r.est_poses);
  j.set("matched", r.matched);
  j.set("max_assoc_dt_s", r.max_abs_dt_s);
  j.set("coverage", r.coverage);
  j.set("gt_span_s", r.gt_span_s);
  j.set("matched_span_s", r.matched_span_s);
  j.set("path_length_m", r.path_length_m);
  j.set("ate_rmse_m", stats_number(r.ate_m.rmse));
  j.set("ate_mean_m", stats_number(r.ate_m.mean));
  j.set("ate_median_m", stats_number(r.ate_m.median));
  j.set("ate_std_m", stats_number(r.ate_m.std_dev));
  j.set("ate_max_m", stats_number(r.ate_m.max));
  j.set("rot_rmse_deg", stats_number(r.rot_deg.rmse));
  j.set("rot_mean_deg", stats_number(r.rot_deg.mean));
  j.set("rot_median_deg", stats_number(r.rot_deg.median));
  j.set("rot_max_deg", stats_number(r.rot_deg.max));
  j.set("scale", stats_number(r.sim3_scale));
  j.set("drift_pct", stats_number(r.drift_pct));
  JsonValue transform = JsonValue::object();
  transform.set("scale", r.transform.scale);
  transform.set("yaw_deg", factors::yaw_of(r.transform.R) * factors::kRadToDeg);
  transform.set("rotation_deg", Eigen::AngleAxisd(r.transform.R).angle() * factors::kRadToDeg);
  JsonValue t = JsonValue::array();
  for (int i = 0; i < 3; ++i) t.push(r.transform.t[i]);
  transform.set("t_m", t);
  JsonValue rot = JsonValue::array();
  for (int i = 0; i < 3; ++i) {
    JsonValue row = JsonValue::array();
    for (int c = 0; c < 3; ++c) row.push(r.transform.R(i, c));
    rot.push(row);
  }
  transform.set("R", rot);
  j.set("transform", transform);
  JsonValue rpe = JsonValue::array();
  for (const auto& e : r.rpe) {
    JsonValue item = JsonValue::object();
    const bool distance = e.kind == RpeEntry::Kind::kDistance;
    item.set("kind", distance ? "distance" : "time");
    item.set(distance ? "delta_m" : "delta_s", e.delta);
    item.set("pairs", e.trans_m.count);
    if (distance) item.set("left_out_over_gaps", e.over_gaps);
    item.set("trans_rmse_m", stats_number(e.trans_m.rmse));
    item.set("trans_mean_m", stats_number(e.trans_m.mean));
    item.set("trans_median_m", stats_number(e.trans_m.median));
    item.set("trans_max_m", stats_number(e.trans_m.max));
    item.set("rot_rmse_deg", stats_number(e.rot_deg.rmse));
    item.set("rot_mean_deg", stats_number(e.rot_deg.mean));
    if (distance) {
      item.set("trans_pct", stats_number(e.trans_pct));
      item.set("rot_deg_per_m", stats_number(e.rot_deg_per_m));
    }
    rpe.push(item);
  }
  j.set("rpe", rpe);
  return j;
}

NeesResult nees(const EvalResult& result, const std::vector<factors::NavState>& est,
                const std::vector<datasets::PoseCovariance>& covariances) {
  std::map<std::int64_t, const Eigen::Matrix<double, 6, 6>*> by_stamp;
  for (const datasets::PoseCovariance& c : covariances) by_stamp[c.t_ns] = &c.covariance;
  const Eigen::Matrix3d A = result.transform.scale * result.transform.R;  // p_gt ~ A p_est + t
  NeesResult out;
  double position_var = 0.0, rotation_var = 0.0;
  std::size_t position_in = 0, rotation_in = 0;
  for (const MatchedPose& m : result.matches) {
    const auto it = by_stamp.find(est.at(m.est_index).t_ns);
    if (it == by_stamp.end()) continue;
    const Eigen::Matrix<double, 6, 6>& c = *it->second;
    const Eigen::Matrix3d cp = A * c.topLeftCorner<3, 3>() * A.transpose();
    const Eigen::Matrix3d cr = c.bottomRightCorner<3, 3>();
    const Eigen::Vector3d ep = m.p_est - m.p_gt;
    const Eigen::Vector3d er = factors::log_so3((m.q_est.conjugate() * m.q_gt).toRotationMatrix());
    const double np = ep.dot(cp.ldlt().solve(ep));
    const double nr = er.dot(cr.ldlt().solve(er));
    out.position_mean += np;
    out.rotation_mean += nr;
    position_in += np < kChiSquare3Dof95 ? 1 : 0;
    rotation_in += nr < kChiSquare3Dof95 ? 1 : 0;
    position_var += cp.trace();
    rotation_var += cr.trace();
    ++out.poses;
  }
  if (out.poses == 0) {
    throw EvalError("no matched pose of the estimate has a covariance (their stamps differ)",
                    EvalError::Subject::kEstimate);
  }
  const double n = static_cast<double>(out.poses);
  out.position_mean /= n;
  out.rotation_mean /= n;
  out.position_within_95 = static_cast<double>(position_in) / n;
  out.rotation_within_95 = static_cast<double>(rotation_in) / n;
  out.position_sigma_m = std::sqrt(position_var / n);
  out.rotation_sigma_deg = std::sqrt(rotation_var / n) * 180.0 / M_PI;
  return out;
}

JsonValue to_json(const NeesResult& r) {
  JsonValue j = JsonValue::object();
  j.set("poses", static_cast<unsigned long long>(r.poses));
  j.set("position_mean", r.position_mean);
  j.set("rotation_mean", r.rotation_mean);
  j.set("position_within_95", r.position_within_95);
  j.set("rotation_within_95", r.rotation_within_95);
  j.set("position_sigma_m", r.position_sigma_m);
  j.set("rotation_sigma_deg", r.rotation_sigma_deg);
  return j;
}

NeesResult nees_from_json(const JsonValue& j) {
  const auto number = [&j](const char* key) {
    const JsonValue* v = j.find(key);
    return v != nullptr && v->kind() == JsonValue::Kind::kNumber ? v->number() : std::nan("");
  };
  NeesResult r;
  const double poses = number("poses");
  r.poses = std::isfinite(poses) && poses > 0.0 ? static_cast<std::size_t>(poses) : 0;
  r.position_mean = number("position_mean");
  r.rotation_mean = number("rotation_mean");
  r.position_within_95 = number("position_within_95");
  r.rotation_within_95 = number("rotation_within_95");
  r.position_sigma_m = number("position_sigma_m");
  r.rotation_sigma_deg = number("rotation_sigma_deg");
  return r;
}

std::string format_nees_line(const NeesResult& r) {
  std::ostringstream out;
  out << "NEES position " << fmt("%.2f", r.position_mean) << ", rotation "
      << fmt("%.2f", r.rotation_mean) << " (3 when consistent; "
      << fmt("%.0f", 100.0 * r.position_within_95) << " % / "
      << fmt("%.0f", 100.0 * r.rotation_within_95) << " % of " << r.poses
      << " poses within the 95 % bound), sigma " << fmt("%.2f", 100.0 * r.position_sigma_m)
      << " cm / " << fmt("%.3f", r.rotation_sigma_deg) << " deg";
  return out.str();
}

}  // namespace vins::app
