#include "datasets/sim_trajectory.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Sparse>

#include "datasets/input_error.h"
#include "datasets/sim_random.h"
#include "datasets/trajectory_io.h"

namespace vins::datasets {

namespace {

constexpr double kTwoPi = 6.283185307179586;

/// Blend time of static_start from rest into motion [s].
constexpr double kStaticBlendS = 1.5;

/// Values of the degree-p uniform B-spline basis functions active on a segment at local s in
/// [0, 1]: out[r] multiplies control (segment + r), r = 0..p.
void uniform_basis(int p, double s, double* out) {
  out[0] = 1.0;
  for (int j = 1; j <= p; ++j) {
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      const double temp = out[r] / j;
      out[r] = saved + (r + 1 - s) * temp;
      saved = (s + j - r - 1) * temp;
    }
    out[j] = saved;
  }
}

std::shared_ptr<const ScalarCurve> sines(double offset, std::vector<SinusoidCurve::Term> terms) {
  return std::make_shared<SinusoidCurve>(offset, std::move(terms));
}

/// ZYX Euler rotation Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d euler_zyx(double yaw, double pitch, double roll) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

/// Sum of `count` sinusoids with log-uniform frequencies in [f_lo, f_hi] and random phases,
/// scaled to the standard deviation `sigma`.
std::shared_ptr<const ScalarCurve> random_sines(SimRandom& rng, double offset, double sigma,
                                                double f_lo, double f_hi, int count) {
  std::vector<SinusoidCurve::Term> terms;
  double power = 0.0;
  for (int k = 0; k < count; ++k) {
    SinusoidCurve::Term term;
    term.freq_hz = f_lo * std::pow(f_hi / f_lo, rng.uniform());
    term.phase = rng.uniform(0.0, kTwoPi);
    term.amplitude = rng.uniform(0.5, 1.0);
    power += 0.5 * term.amplitude * term.amplitude;
    terms.push_back(term);
  }
  const double scale = sigma / std::sqrt(power);
  for (auto& term : terms) term.amplitude *= scale;
  return sines(offset, std::move(terms));
}

struct CurveSet {
  std::vector<std::shared_ptr<const ScalarCurve>> position;
  std::vector<std::shared_ptr<const ScalarCurve>> euler;
};

CurveSet figure8_curves() {
  const double f0 = 1.0 / 12.0;
  CurveSet c;
  c.position = {sines(0.0, {{1.8, f0, 0.0}}), sines(0.0, {{0.9, 2 * f0, 0.0}}),
                sines(1.5, {{0.25, f0, 0.5}, {0.08, 3 * f0, 1.0}})};
  c.euler = {sines(0.0, {{0.5, f0, 0.3}, {0.15, 2 * f0, 1.1}}), sines(0.0, {{0.12, 2 * f0, 1.0}}),
             sines(0.0, {{0.15, 1.5 * f0, 0.2}})};
  return c;
}

}  // namespace

Eigen::Vector3d specific_force(const BodyKinematics& k, double g_norm) {
  return k.q_w_b.conjugate() * (k.a_w_b + Eigen::Vector3d(0.0, 0.0, g_norm));
}

SinusoidCurve::SinusoidCurve(double offset, std::vector<Term> terms)
    : offset_(offset), terms_(std::move(terms)) {}

ScalarJet SinusoidCurve::eval(double t) const {
  ScalarJet j;
  j.value = offset_;
  for (const Term& term : terms_) {
    const double w = kTwoPi * term.freq_hz;
    const double s = std::sin(w * t + term.phase);
    const double c = std::cos(w * t + term.phase);
    j.value += term.amplitude * s;
    j.d1 += term.amplitude * w * c;
    j.d2 -= term.amplitude * w * w * s;
  }
  return j;
}

StaticStartCurve::StaticStartCurve(std::shared_ptr<const ScalarCurve> inner, double t_still,
                                   double t_blend)
    : inner_(std::move(inner)), t_still_(t_still), t_blend_(t_blend) {
  if (!(t_blend_ > 0.0)) throw std::invalid_argument("StaticStartCurve: t_blend must be > 0");
  f0_ = inner_->eval(0.0).value;
}

ScalarJet StaticStartCurve::eval(double t) const {
  const double x = (t - t_still_) / t_blend_;
  if (x <= 0.0) return ScalarJet{f0_, 0.0, 0.0};
  const ScalarJet g = inner_->eval(t - t_still_);
  double w = 1.0;
  double w1 = 0.0;
  double w2 = 0.0;
  if (x < 1.0) {
    const double x2 = x * x;
    w = x2 * x * (10.0 - 15.0 * x + 6.0 * x2);
    w1 = 30.0 * x2 * (1.0 - x) * (1.0 - x) / t_blend_;
    w2 = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (t_blend_ * t_blend_);
  }
  const double dg = g.value - f0_;
  return ScalarJet{f0_ + w * dg, w1 * dg + w * g.d1, w2 * dg + 2.0 * w1 * g.d1 + w * g.d2};
}

BSplineCurve::BSplineCurve(int degree, double t0, double knot_spacing, std::vector<double> controls)
    : degree_(degree), t0_(t0), h_(knot_spacing), c_(std::move(controls)) {
  if (degree_ < 3 || degree_ > 7 || !(h_ > 0.0) ||
      c_.size() < static_cast<std::size_t>(degree_ + 1)) {
    throw std::invalid_argument("BSplineCurve: need degree in [3, 7], spacing > 0, n > degree");
  }
  for (std::size_t i = 0; i + 1 < c_.size(); ++i) d1_.push_back(c_[i + 1] - c_[i]);
  for (std::size_t i = 0; i + 1 < d1_.size(); ++i) d2_.push_back(d1_[i + 1] - d1_[i]);
}

ScalarJet BSplineCurve::eval(double t) const {
  const int segments = static_cast<int>(c_.size()) - degree_;
  const double u = (t - t0_) / h_;
  int j = static_cast<int>(std::floor(u));
  j = std::clamp(j, 0, segments - 1);
  const double s = u - j;
  double b[8];
  ScalarJet out;
  uniform_basis(degree_, s, b);
  for (int r = 0; r <= degree_; ++r) out.value += b[r] * c_[j + r];
  uniform_basis(degree_ - 1, s, b);
  for (int r = 0; r < degree_; ++r) out.d1 += b[r] * d1_[j + r];
  uniform_basis(degree_ - 2, s, b);
  for (int r = 0; r < degree_ - 1; ++r) out.d2 += b[r] * d2_[j + r];
  out.d1 /= h_;
  out.d2 /= h_ * h_;
  return out;
}

std::vector<BSplineCurve> BSplineCurve::fit(int degree, const std::vector<double>& times,
                                            const std::vector<std::vector<double>>& values,
                                            double knot_spacing, double cutoff_hz) {
  if (times.size() < static_cast<std::size_t>(degree + 2)) {
    throw std::invalid_argument("spline fit: too few samples");
  }
  const double t0 = times.front();
  const double span = times.back() - t0;
  if (!(span > 0.0)) throw std::invalid_argument("spline fit: samples span no time");
  const int segments = std::max(1, static_cast<int>(std::ceil(span / knot_spacing - 1e-9)));
  const int n = segments + degree;
  const double w = span / static_cast<double>(times.size());  // data term ~ integral over time

  std::vector<Eigen::Triplet<double>> triplets;
  std::vector<Eigen::VectorXd> rhs(values.size(), Eigen::VectorXd::Zero(n));
  double b[8];
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double u = (times[i] - t0) / knot_spacing;
    const int j = std::clamp(static_cast<int>(std::floor(u)), 0, segments - 1);
    uniform_basis(degree, u - j, b);
    for (int r = 0; r <= degree; ++r) {
      for (int c = 0; c <= degree; ++c) triplets.emplace_back(j + r, j + c, w * b[r] * b[c]);
      for (std::size_t ch = 0; ch < values.size(); ++ch) rhs[ch][j + r] += w * b[r] * values[ch][i];
    }
  }
  if (cutoff_hz > 0.0) {
    // lambda * integral f'''^2 dt ~= lambda h^-5 sum (third differences of the controls)^2.
    const double lambda = std::pow(kTwoPi * cutoff_hz, -6.0) * std::pow(knot_spacing, -5.0);
    const double d[4] = {-1.0, 3.0, -3.0, 1.0};
    for (int m = 0; m + 3 < n; ++m) {
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) triplets.emplace_back(m + r, m + c, lambda * d[r] * d[c]);
      }
    }
  }
  // A tiny ridge keeps controls without data (gaps, ends) determined.
  for (int i = 0; i < n; ++i) triplets.emplace_back(i, i, 1e-12);
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(A);
  if (solver.info() != Eigen::Success) throw std::invalid_argument("spline fit: singular system");
  std::vector<BSplineCurve> curves;
  for (std::size_t ch = 0; ch < values.size(); ++ch) {
    const Eigen::VectorXd c = solver.solve(rhs[ch]);
    curves.emplace_back(degree, t0, knot_spacing, std::vector<double>(c.data(), c.data() + n));
  }
  return curves;
}

EulerTrajectory::EulerTrajectory(std::string name,
                                 std::vector<std::shared_ptr<const ScalarCurve>> position,
                                 std::vector<std::shared_ptr<const ScalarCurve>> euler,
                                 const Eigen::Matrix3d& C, double max_duration_s,
                                 std::int64_t natural_start_ns)
    : name_(std::move(name)),
      position_(std::move(position)),
      euler_(std::move(euler)),
      C_(C),
      max_duration_s_(max_duration_s),
      natural_start_ns_(natural_start_ns) {
  if (position_.size() != 3 || euler_.size() != 3) {
    throw std::invalid_argument("EulerTrajectory needs 3 position and 3 Euler curves");
  }
}

BodyKinematics EulerTrajectory::at(double t_s) const {
  BodyKinematics k;
  k.t_s = t_s;
  for (int i = 0; i < 3; ++i) {
    const ScalarJet j = position_[i]->eval(t_s);
    k.p_w_b[i] = j.value;
    k.v_w_b[i] = j.d1;
    k.a_w_b[i] = j.d2;
  }
  const ScalarJet yaw = euler_[0]->eval(t_s);
  const ScalarJet pitch = euler_[1]->eval(t_s);
  const ScalarJet roll = euler_[2]->eval(t_s);
  const double sp = std::sin(pitch.value), cp = std::cos(pitch.value);
  const double sr = std::sin(roll.value), cr = std::cos(roll.value);
  const double y1 = yaw.d1, p1 = pitch.d1, r1 = roll.d1;
  const double y2 = yaw.d2, p2 = pitch.d2, r2 = roll.d2;
  // Body rates of E = Rz(yaw) Ry(pitch) Rx(roll) and their time derivative.
  const Eigen::Vector3d omega_e(r1 - y1 * sp, p1 * cr + y1 * cp * sr, -p1 * sr + y1 * cp * cr);
  const Eigen::Vector3d alpha_e(
      r2 - y2 * sp - y1 * p1 * cp,
      p2 * cr - p1 * r1 * sr + y2 * sr * cp + y1 * r1 * cr * cp - y1 * p1 * sr * sp,
      -p2 * sr - p1 * r1 * cr + y2 * cr * cp - y1 * r1 * sr * cp - y1 * p1 * cr * sp);
  const Eigen::Matrix3d R = euler_zyx(yaw.value, pitch.value, roll.value) * C_;
  k.q_w_b = Eigen::Quaterniond(R).normalized();
  k.omega_b = C_.transpose() * omega_e;
  k.alpha_b = C_.transpose() * alpha_e;
  return k;
}

Eigen::Matrix3d level_camera_mount(const Eigen::Matrix4d& T_b_c) {
  Eigen::Matrix3d R_w_c;
  R_w_c.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);  // image right = world -y
  R_w_c.col(1) = Eigen::Vector3d(0.0, 0.0, -1.0);  // image down = world -z
  R_w_c.col(2) = Eigen::Vector3d(1.0, 0.0, 0.0);   // optical axis = world +x
  const Eigen::Matrix3d R_b_c = T_b_c.topLeftCorner<3, 3>();
  Eigen::Matrix3d C = R_w_c * R_b_c.transpose();
  // Re-orthonormalize (T_BS is given to ~1e-9).
  const Eigen::Quaterniond q(C);
  return q.normalized().toRotationMatrix();
}

std::unique_ptr<SimTrajectory> make_builtin_trajectory(const std::string& name,
                                                       const SimOptions& options) {
  const Eigen::Matrix3d C = level_camera_mount(options.T_b_c);
  const double inf = std::numeric_limits<double>::infinity();
  CurveSet c;
  if (name == "figure8") {
    c = figure8_curves();
  } else if (name == "fast_rotation") {
    c.position = {sines(0.0, {{0.6, 0.15, 0.0}}), sines(0.0, {{0.4, 0.23, 1.0}}),
                  sines(1.5, {{0.15, 0.31, 0.0}})};
    c.euler = {sines(0.0, {{1.2, 0.4, 0.0}}), sines(0.0, {{0.35, 0.55, 0.4}}),
               sines(0.0, {{0.35, 0.47, 1.3}})};
  } else if (name == "slow_hover") {
    c.position = {sines(0.0, {{0.02, 0.1, 0.0}}), sines(0.0, {{0.015, 0.13, 1.0}}),
                  sines(1.5, {{0.01, 0.17, 0.3}})};
    c.euler = {sines(0.0, {{0.02, 0.09, 0.0}}), sines(0.0, {{0.01, 0.11, 0.5}}),
               sines(0.0, {{0.01, 0.07, 1.0}})};
  } else if (name == "static_start") {
    const CurveSet inner = figure8_curves();
    for (const auto& curve : inner.position) {
      c.position.push_back(
          std::make_shared<StaticStartCurve>(curve, options.static_duration_s, kStaticBlendS));
    }
    for (const auto& curve : inner.euler) {
      c.euler.push_back(
          std::make_shared<StaticStartCurve>(curve, options.static_duration_s, kStaticBlendS));
    }
  } else if (name == "random_long") {
    SimRandom rng(options.seed, kStreamTrajectory);
    c.position = {random_sines(rng, 0.0, 1.2, 0.02, 0.15, 6),
                  random_sines(rng, 0.0, 1.2, 0.02, 0.15, 6),
                  random_sines(rng, 1.5, 0.25, 0.03, 0.2, 5)};
    c.euler = {random_sines(rng, 0.0, 1.0, 0.01, 0.08, 5),
               random_sines(rng, 0.0, 0.08, 0.05, 0.3, 4),
               random_sines(rng, 0.0, 0.08, 0.05, 0.3, 4)};
  } else {
    throw std::invalid_argument("unknown built-in trajectory '" + name + "'");
  }
  return std::make_unique<EulerTrajectory>(name, c.position, c.euler, C, inf, kBuiltinStartNs);
}

std::unique_ptr<SimTrajectory> fit_recorded_trajectory(const std::string& name,
                                                       const std::vector<factors::NavState>& poses,
                                                       double start_offset_s, double knot_spacing_s,
                                                       double cutoff_hz) {
  if (poses.size() < 10) throw std::invalid_argument("a recorded trajectory needs >= 10 poses");
  const std::int64_t t0_ns = poses.front().t_ns;
  const Eigen::Matrix3d R_ref = poses.front().q_w_b.normalized().toRotationMatrix();
  std::vector<double> times;
  std::vector<std::vector<double>> values(6);
  double max_pitch = 0.0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    times.push_back(static_cast<double>(poses[i].t_ns - t0_ns) / 1e9);
    for (int a = 0; a < 3; ++a) values[a].push_back(poses[i].p_w_b[a]);
    const Eigen::Matrix3d E = poses[i].q_w_b.normalized().toRotationMatrix() * R_ref.transpose();
    double yaw = std::atan2(E(1, 0), E(0, 0));
    const double pitch = std::asin(std::clamp(-E(2, 0), -1.0, 1.0));
    double roll = std::atan2(E(2, 1), E(2, 2));
    if (i > 0) {  // unwrap
      yaw += kTwoPi * std::round((values[3].back() - yaw) / kTwoPi);
      roll += kTwoPi * std::round((values[5].back() - roll) / kTwoPi);
    }
    max_pitch = std::max(max_pitch, std::abs(pitch));
    values[3].push_back(yaw);
    values[4].push_back(pitch);
    values[5].push_back(roll);
  }
  if (max_pitch > 1.3) {
    throw std::invalid_argument(
        "the recorded attitude tilts by more than 75 deg from its first pose (Euler-angle spline "
        "would be singular)");
  }
  const double span = times.back();
  if (!(start_offset_s < span - 1.0)) {
    std::ostringstream msg;
    msg << "the recorded trajectory lasts " << span << " s; a start offset of " << start_offset_s
        << " s leaves less than 1 s";
    throw std::invalid_argument(msg.str());
  }
  std::vector<BSplineCurve> fitted = BSplineCurve::fit(5, times, values, knot_spacing_s, cutoff_hz);
  // Shift time so that t = 0 is start_offset_s into the recording.
  std::vector<std::shared_ptr<const ScalarCurve>> curves;
  struct Shifted final : ScalarCurve {
    Shifted(BSplineCurve c, double dt) : curve(std::move(c)), offset(dt) {}
    ScalarJet eval(double t) const override { return curve.eval(t + offset); }
    BSplineCurve curve;
    double offset;
  };
  for (auto& f : fitted) curves.push_back(std::make_shared<Shifted>(std::move(f), start_offset_s));
  const std::int64_t start_ns =
      t0_ns + static_cast<std::int64_t>(std::llround(start_offset_s * 1e9));
  return std::make_unique<EulerTrajectory>(
      name, std::vector<std::shared_ptr<const ScalarCurve>>(curves.begin(), curves.begin() + 3),
      std::vector<std::shared_ptr<const ScalarCurve>>(curves.begin() + 3, curves.end()), R_ref,
      span - start_offset_s, start_ns);
}

namespace {

// A recorded trajectory to fly: holes (datasets::hole_threshold_ns) and jumps the fit would
// fill with made-up motion.
constexpr double kMaxRecordedSpeedMS = 300.0;  ///< between two poses: faster is an outlier

/// Throws InputError kMalformedRow naming the line of the first pose after a gap or a jump.
void check_recorded_motion(const TrajectoryFile& file) {
  const std::vector<factors::NavState>& poses = file.states;
  if (poses.size() < 3) return;  // fit_recorded_trajectory names too short a file
  const std::int64_t median_ns = median_spacing_ns(poses);
  const double median_s = static_cast<double>(median_ns) * 1e-9;
  const std::int64_t hole_ns = hole_threshold_ns(median_ns);
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const std::int64_t step_ns = poses[i].t_ns - poses[i - 1].t_ns;
    const double dt_s = static_cast<double>(step_ns) * 1e-9;
    const double jump_m = (poses[i].p_w_b - poses[i - 1].p_w_b).norm();
    const bool gap = step_ns > hole_ns;
    if (!gap && !(jump_m / dt_s > kMaxRecordedSpeedMS)) continue;
    std::ostringstream text;
    if (gap) {
      text << "a gap of " << dt_s << " s before this pose (the median spacing is " << median_s
           << " s): the simulator would invent the motion in it";
    } else {
      text << "the position jumps " << jump_m << " m in " << dt_s << " s (" << jump_m / dt_s
           << " m/s, at most " << kMaxRecordedSpeedMS
           << "): an outlier the fit would turn into motion";
    }
    throw InputError(InputErrorKind::kMalformedRow, file.path, file.lines[i], text.str());
  }
}

}  // namespace

std::unique_ptr<SimTrajectory> make_trajectory(const SimOptions& options) {
  if (options.trajectory_file.empty()) return make_builtin_trajectory(options.trajectory, options);
  const TrajectoryFile file = read_trajectory(options.trajectory_file);
  check_recorded_motion(file);
  try {
    return fit_recorded_trajectory("file:" + options.trajectory_file, file.states,
                                   options.trajectory_file_start_s, options.file_knot_spacing_s,
                                   options.file_cutoff_hz);
  } catch (const std::invalid_argument& e) {
    throw InputError(InputErrorKind::kNoData, options.trajectory_file, 0, e.what());
  }
}

}  // namespace vins::datasets
