// Analytic test trajectory (sinusoids in position and ZYX Euler angles) with exact IMU readings.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/imu_types.h"
#include "factors/nav_state.h"

namespace vins::factors::testing {

/// Smooth 6-DoF motion with analytic first and second derivatives.
class AnalyticTrajectory {
 public:
  /// g_norm [m/s^2]; ba, bg: constant biases added to the synthesized readings.
  AnalyticTrajectory(double g_norm, const Eigen::Vector3d& ba, const Eigen::Vector3d& bg)
      : G_(0.0, 0.0, g_norm), ba_(ba), bg_(bg) {}

  /// Gravity vector G = (0, 0, g_norm).
  const Eigen::Vector3d& G() const { return G_; }

  /// True navigation state at t_ns (biases = the constant biases).
  NavState state(std::int64_t t_ns) const {
    const double t = 1e-9 * static_cast<double>(t_ns);
    NavState s;
    s.t_ns = t_ns;
    s.p_w_b = Eigen::Vector3d(1.5 * std::sin(0.9 * t) + 0.3 * t, 1.0 * std::cos(0.6 * t),
                              0.4 * std::sin(1.3 * t + 0.2));
    s.v_w_b = Eigen::Vector3d(1.35 * std::cos(0.9 * t) + 0.3, -0.6 * std::sin(0.6 * t),
                              0.52 * std::cos(1.3 * t + 0.2));
    s.q_w_b = rotation(t);
    s.ba = ba_;
    s.bg = bg_;
    return s;
  }

  /// Exact IMU reading at t_ns: gyr = w_b + bg, acc = R^T (a + G) + ba.
  ImuSample imu(std::int64_t t_ns) const {
    const double t = 1e-9 * static_cast<double>(t_ns);
    const Eigen::Vector3d a(-1.215 * std::sin(0.9 * t), -0.36 * std::cos(0.6 * t),
                            -0.676 * std::sin(1.3 * t + 0.2));
    double roll, pitch, yaw, droll, dpitch, dyaw;
    euler(t, &roll, &pitch, &yaw, &droll, &dpitch, &dyaw);
    const Eigen::Vector3d w_b(droll - dyaw * std::sin(pitch),
                              dpitch * std::cos(roll) + dyaw * std::cos(pitch) * std::sin(roll),
                              -dpitch * std::sin(roll) + dyaw * std::cos(pitch) * std::cos(roll));
    ImuSample s;
    s.t_ns = t_ns;
    s.gyr = w_b + bg_;
    s.acc = rotation(t).toRotationMatrix().transpose() * (a + G_) + ba_;
    return s;
  }

  /// Samples every period_ns over [t0_ns, t1_ns].
  std::vector<ImuSample> samples(std::int64_t t0_ns, std::int64_t t1_ns,
                                 std::int64_t period_ns) const {
    std::vector<ImuSample> out;
    for (std::int64_t t = t0_ns; t <= t1_ns; t += period_ns) {
      out.push_back(imu(t));
    }
    return out;
  }

 private:
  static void euler(double t, double* roll, double* pitch, double* yaw, double* droll,
                    double* dpitch, double* dyaw) {
    *roll = 0.3 * std::sin(1.1 * t);
    *pitch = 0.25 * std::sin(0.7 * t + 0.5);
    *yaw = 0.8 * std::sin(0.5 * t) + 0.4 * t;
    *droll = 0.33 * std::cos(1.1 * t);
    *dpitch = 0.175 * std::cos(0.7 * t + 0.5);
    *dyaw = 0.4 * std::cos(0.5 * t) + 0.4;
  }

  static Eigen::Quaterniond rotation(double t) {
    double roll, pitch, yaw, droll, dpitch, dyaw;
    euler(t, &roll, &pitch, &yaw, &droll, &dpitch, &dyaw);
    return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
  }

  Eigen::Vector3d G_;
  Eigen::Vector3d ba_;
  Eigen::Vector3d bg_;
};

}  // namespace vins::factors::testing
