// IMU preintegration between two instants (midpoint rule): the only IMU integrator in the project.
//
// Definitions (seed 001, section 2.2), with G = (0, 0, g_norm) and R_i = R(q_w_b at t0):
//   p_j = p_i + v_i dt - 1/2 G dt^2 + R_i alpha,   v_j = v_i - G dt + R_i beta,   q_j = q_i gamma.
// One midpoint step from sample k to k+1 (dt = t_{k+1} - t_k, biases fixed at the linearization):
//   w = (gyr_k + gyr_{k+1}) / 2 - bg,  gamma_{k+1} = gamma_k Exp(w dt),
//   a = (gamma_k (acc_k - ba) + gamma_{k+1} (acc_{k+1} - ba)) / 2,
//   alpha += beta dt + a dt^2 / 2,  beta += a dt.
//
// 15-dim error state, in this order everywhere (VINS order):
//   [0 alpha (position), 3 gamma (rotation, right perturbation gamma Exp(dtheta)), 6 beta
//   (velocity),
//    9 ba, 12 bg].
// jacobian() is d(error at t1) / d(error at t0) accumulated from the identity; its bias columns are
// the first-order bias-correction Jacobians: dalpha/dba = J(0,9), dalpha/dbg = J(0,12),
// dgamma/dbg = J(3,12), dbeta/dba = J(6,9), dbeta/dbg = J(6,12).
//
// Noise (18-dim midpoint model of seed 001 Tables 3, 4): n = [n_a0, n_g0, n_a1, n_g1, w_ba, w_bg].
// Discretization of the continuous densities (acc_n, gyr_n [unit/sqrt(Hz)], acc_w, gyr_w) for a
// step of length dt: a sample's white noise has sigma_d = density / sqrt(dt). In the midpoint rule
// each sample is shared by two consecutive steps, while the 18-dim model treats n_*0 and n_*1 of
// every step as independent; giving each of them the variance 2 sigma_d^2 makes the step-averaged
// noise (n_0 + n_1) / 2 have variance sigma_d^2 = density^2 / dt, which reproduces the
// continuous-time covariance (checked against a Monte Carlo with per-sample noise in the tests).
// The bias random walk increment over one step has sigma = density * sqrt(dt) and enters with an
// identity block. Derivations of F, V and of the Jacobians: factors/DERIVATIONS.md.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/imu_options.h"
#include "factors/imu_types.h"
#include "factors/nav_state.h"

namespace vins::factors {

/// Minimal (tangent) Jacobians of the unweighted 15-dim IMU residual.
/// Pose tangent = [dp (world, additive), dtheta (right: q Exp(dtheta))]; speed-bias = [v, ba, bg].
struct ImuResidualJacobians {
  Eigen::Matrix<double, 15, 6> pose_i;        ///< d r / d [dp_i, dtheta_i]
  Eigen::Matrix<double, 15, 9> speed_bias_i;  ///< d r / d [v_i, ba_i, bg_i]
  Eigen::Matrix<double, 15, 6> pose_j;        ///< d r / d [dp_j, dtheta_j]
  Eigen::Matrix<double, 15, 9> speed_bias_j;  ///< d r / d [v_j, ba_j, bg_j]
};

/// Preintegrated IMU measurement from t0 to t1 with its Jacobian and covariance.
class ImuPreintegration {
 public:
  using Matrix15 = Eigen::Matrix<double, 15, 15>;  ///< error-state matrix
  using Vector15 = Eigen::Matrix<double, 15, 1>;   ///< error-state vector

  /// Starts an empty preintegration at first.t_ns, linearized at the biases ba_lin [m/s^2], bg_lin
  /// [rad/s]; throws std::invalid_argument if noise.validate() reports errors.
  ImuPreintegration(const ImuNoiseOptions& noise, const Eigen::Vector3d& ba_lin,
                    const Eigen::Vector3d& bg_lin, const ImuSample& first);

  /// Midpoint step from the previous sample to s; throws std::invalid_argument unless s.t_ns >
  /// t1_ns().
  void add(const ImuSample& s);

  /// Preintegration over [t0_ns, t1_ns] from time-sorted samples, linearly interpolated at t0 and
  /// t1; throws std::invalid_argument if the samples do not cover [t0_ns, t1_ns] or t1_ns < t0_ns.
  static ImuPreintegration from_samples(const std::vector<ImuSample>& sorted, std::int64_t t0_ns,
                                        std::int64_t t1_ns, const ImuNoiseOptions& noise,
                                        const Eigen::Vector3d& ba_lin,
                                        const Eigen::Vector3d& bg_lin);

  /// Appends the next interval (next.t0_ns() must equal t1_ns()) by re-adding its raw samples.
  void append(const ImuPreintegration& next);

  /// Re-integrates all raw samples with new linearization biases.
  void repropagate(const Eigen::Vector3d& ba_lin, const Eigen::Vector3d& bg_lin);

  /// What repropagate(ba_lin, bg_lin) gives, except the covariance.
  struct Deltas {
    double dt_s;               ///< t1 - t0 [s]
    Eigen::Vector3d alpha;     ///< position term [m]
    Eigen::Vector3d beta;      ///< velocity term [m/s]
    Eigen::Quaterniond gamma;  ///< rotation body(t1) -> body(t0)
    Matrix15 jacobian;         ///< d error(t1) / d error(t0)
  };
  /// The terms and the Jacobian re-integrated at other linearization biases, leaving this one
  /// unchanged. It skips the covariance propagation, most of a step's arithmetic (a DRT
  /// initialization that re-integrates its window this way took 1.91 instead of 2.83 ms).
  Deltas deltas_at(const Eigen::Vector3d& ba_lin, const Eigen::Vector3d& bg_lin) const;

  std::int64_t t0_ns() const { return samples_.front().t_ns; }  ///< start time [ns]
  std::int64_t t1_ns() const { return samples_.back().t_ns; }   ///< end time [ns]
  double dt_s() const { return dt_s_; }                         ///< t1 - t0 [s]
  const Eigen::Vector3d& alpha() const { return alpha_; }       ///< position term [m]
  const Eigen::Vector3d& beta() const { return beta_; }         ///< velocity term [m/s]
  const Eigen::Quaterniond& gamma() const { return gamma_; }    ///< rotation body(t1) -> body(t0)
  const Eigen::Vector3d& ba_lin() const { return ba_lin_; }     ///< linearization acc bias [m/s^2]
  const Eigen::Vector3d& bg_lin() const { return bg_lin_; }     ///< linearization gyro bias [rad/s]
  const Matrix15& jacobian() const { return jacobian_; }        ///< d error(t1) / d error(t0)
  const Matrix15& covariance() const { return covariance_; }    ///< error-state covariance at t1
  const std::vector<ImuSample>& samples() const { return samples_; }  ///< raw samples, t0 .. t1
  const ImuNoiseOptions& noise() const { return noise_; }             ///< noise densities in use

  /// alpha corrected to first order for biases (ba, bg).
  Eigen::Vector3d corrected_alpha(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) const;
  /// beta corrected to first order for biases (ba, bg).
  Eigen::Vector3d corrected_beta(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) const;
  /// gamma corrected for the gyro bias: gamma Exp(J(3,12) (bg - bg_lin)).
  Eigen::Quaterniond corrected_gamma(const Eigen::Vector3d& bg) const;

  /// Unweighted residual (seed 001 eq. 51) between state i at t0 and state j at t1, corrected with
  /// the biases of i: [R_i^T (p_j - p_i - v_i dt + G dt^2/2) - alpha_c,
  /// Log(gamma_c^-1 q_i^-1 q_j), R_i^T (v_j - v_i + G dt) - beta_c, ba_j - ba_i, bg_j - bg_i];
  /// fills the minimal Jacobians when jac is not null.
  Vector15 residual(const NavState& i, const NavState& j, const Eigen::Vector3d& G,
                    ImuResidualJacobians* jac = nullptr) const;

  /// State at t1 from the state i at t0 (bias-corrected with i's biases, biases carried over).
  NavState predict(const NavState& i, const Eigen::Vector3d& G) const;

 private:
  void reset();
  void step(const ImuSample& s0, const ImuSample& s1, bool with_covariance);

  ImuNoiseOptions noise_;
  Eigen::Vector3d ba_lin_;
  Eigen::Vector3d bg_lin_;
  std::vector<ImuSample> samples_;
  double dt_s_ = 0.0;
  Eigen::Vector3d alpha_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d beta_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond gamma_ = Eigen::Quaterniond::Identity();
  Matrix15 jacobian_ = Matrix15::Identity();
  Matrix15 covariance_ = Matrix15::Zero();
};

/// Linear interpolation of two samples at t_ns (a.t_ns <= t_ns <= b.t_ns, a.t_ns < b.t_ns).
ImuSample interpolate_sample(const ImuSample& a, const ImuSample& b, std::int64_t t_ns);

}  // namespace vins::factors
