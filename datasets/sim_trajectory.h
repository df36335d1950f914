// Continuous-time body trajectories of the simulator, with ANALYTIC derivatives: position,
// velocity, acceleration, orientation, body angular velocity and angular acceleration at any t.
//
// Every trajectory is R_w_b(t) = E(yaw, pitch, roll)(t) * C, p_w_b(t), with six scalar curves
// (position x, y, z; ZYX Euler angles of E) that know their first and second derivatives, and a
// constant rotation C. Built-ins use sums of sinusoids; a recorded trajectory is fitted with a
// smoothing quintic B-spline. The ideal IMU is omega_b and R^T (a + G), G = (0, 0, g).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "datasets/sim_options.h"
#include "factors/nav_state.h"

namespace vins::datasets {

/// Kinematics of the body (IMU) frame at one instant, all from analytic derivatives.
struct BodyKinematics {
  double t_s = 0.0;                                           ///< time since the start [s]
  Eigen::Vector3d p_w_b = Eigen::Vector3d::Zero();            ///< position in world [m]
  Eigen::Vector3d v_w_b = Eigen::Vector3d::Zero();            ///< velocity in world [m/s]
  Eigen::Vector3d a_w_b = Eigen::Vector3d::Zero();            ///< acceleration in world [m/s^2]
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();  ///< rotation body -> world
  Eigen::Vector3d omega_b = Eigen::Vector3d::Zero();          ///< angular velocity in body [rad/s]
  Eigen::Vector3d alpha_b = Eigen::Vector3d::Zero();  ///< angular acceleration in body [rad/s^2]
};

/// Ideal accelerometer reading R_w_b^T (a + G), G = (0, 0, g_norm) [m/s^2].
Eigen::Vector3d specific_force(const BodyKinematics& k, double g_norm);

/// Value and first two time derivatives of a scalar curve.
struct ScalarJet {
  double value = 0.0;  ///< f(t)
  double d1 = 0.0;     ///< df/dt
  double d2 = 0.0;     ///< d2f/dt2
};

/// A smooth scalar function of time [s] with analytic derivatives.
class ScalarCurve {
 public:
  virtual ~ScalarCurve() = default;
  /// f, f', f'' at t [s].
  virtual ScalarJet eval(double t) const = 0;
};

/// offset + sum_k amplitude_k sin(2 pi freq_k t + phase_k).
class SinusoidCurve final : public ScalarCurve {
 public:
  /// One term of the sum.
  struct Term {
    double amplitude = 0.0;  ///< [unit of the curve]
    double freq_hz = 0.0;    ///< [Hz]
    double phase = 0.0;      ///< [rad]
  };
  SinusoidCurve(double offset, std::vector<Term> terms);
  ScalarJet eval(double t) const override;

 private:
  double offset_;
  std::vector<Term> terms_;
};

/// Holds inner(0) until t_still, then blends into inner(t - t_still) with a C2 quintic
/// smoothstep over t_blend seconds: f = inner(0) + w(t) (inner(t - t_still) - inner(0)).
class StaticStartCurve final : public ScalarCurve {
 public:
  StaticStartCurve(std::shared_ptr<const ScalarCurve> inner, double t_still, double t_blend);
  ScalarJet eval(double t) const override;

 private:
  std::shared_ptr<const ScalarCurve> inner_;
  double t_still_;
  double t_blend_;
  double f0_;
};

/// Uniform B-spline of odd degree (cubic or quintic) on [t0, t0 + segments * h]; outside that
/// interval it is evaluated on the first / last segment's polynomial.
class BSplineCurve final : public ScalarCurve {
 public:
  /// Controls c_0..c_{n-1}, n = segments + degree.
  BSplineCurve(int degree, double t0, double knot_spacing, std::vector<double> controls);
  ScalarJet eval(double t) const override;

  /// Least-squares fit of samples (t_i, y_i) with the penalty lambda * integral of f'''(t)^2 dt
  /// (lambda = (2 pi cutoff_hz)^-6: a low-pass of roughly that cutoff; cutoff 0 = no penalty).
  /// Each channel of `values` (one vector per channel, same length as `times`) is fitted with
  /// the same knots. Throws std::invalid_argument when there are too few samples.
  static std::vector<BSplineCurve> fit(int degree, const std::vector<double>& times,
                                       const std::vector<std::vector<double>>& values,
                                       double knot_spacing, double cutoff_hz);

 private:
  int degree_;
  double t0_;
  double h_;
  std::vector<double> c_;   // controls
  std::vector<double> d1_;  // first differences
  std::vector<double> d2_;  // second differences
};

/// A body trajectory: t [s since its start] -> kinematics. Immutable and thread-safe.
class SimTrajectory {
 public:
  virtual ~SimTrajectory() = default;
  /// Kinematics at t_s seconds after the start.
  virtual BodyKinematics at(double t_s) const = 0;
  /// Longest duration this trajectory is defined for [s] (infinity for built-ins).
  virtual double max_duration_s() const = 0;
  /// Built-in name or "file:<path>".
  virtual std::string name() const = 0;
  /// Timestamp of t_s = 0 used when SimOptions::start_time_ns < 0 [ns].
  virtual std::int64_t natural_start_ns() const = 0;
};

/// Position curves and ZYX Euler curves of E, with R_w_b = E * C.
class EulerTrajectory final : public SimTrajectory {
 public:
  /// position: x, y, z [m]; euler: yaw, pitch, roll [rad]; C: constant rotation (see file top).
  EulerTrajectory(std::string name, std::vector<std::shared_ptr<const ScalarCurve>> position,
                  std::vector<std::shared_ptr<const ScalarCurve>> euler, const Eigen::Matrix3d& C,
                  double max_duration_s, std::int64_t natural_start_ns);
  BodyKinematics at(double t_s) const override;
  double max_duration_s() const override { return max_duration_s_; }
  std::string name() const override { return name_; }
  std::int64_t natural_start_ns() const override { return natural_start_ns_; }

 private:
  std::string name_;
  std::vector<std::shared_ptr<const ScalarCurve>> position_;
  std::vector<std::shared_ptr<const ScalarCurve>> euler_;
  Eigen::Matrix3d C_;
  double max_duration_s_;
  std::int64_t natural_start_ns_;
};

/// Default t = 0 timestamp of the built-in trajectories (an EuRoC-like epoch) [ns].
constexpr std::int64_t kBuiltinStartNs = 1400000000000000000LL;

/// Body mounting rotation that makes the camera (T_b_c) level and look along world +x when E = I.
Eigen::Matrix3d level_camera_mount(const Eigen::Matrix4d& T_b_c);

/// A built-in trajectory by name (uses seed, static_duration_s and T_b_c of `options`).
/// Throws std::invalid_argument for an unknown name.
std::unique_ptr<SimTrajectory> make_builtin_trajectory(const std::string& name,
                                                       const SimOptions& options);

/// Smoothing-spline trajectory through recorded body poses (velocities/biases ignored), starting
/// `start_offset_s` after the first pose. Throws std::invalid_argument if unusable.
std::unique_ptr<SimTrajectory> fit_recorded_trajectory(const std::string& name,
                                                       const std::vector<factors::NavState>& poses,
                                                       double start_offset_s, double knot_spacing_s,
                                                       double cutoff_hz);

/// options.trajectory_file (TUM or EuRoC csv, read with datasets/trajectory_io.h) if set, else
/// the built-in options.trajectory. Throws InputError for a bad file.
std::unique_ptr<SimTrajectory> make_trajectory(const SimOptions& options);

}  // namespace vins::datasets
