// DRT velocity and gravity (DESIGN section 6), tightly and loosely coupled.
//
// Rotations R_0k (body k -> first body frame b0) are fixed by the bias-corrected gyro. For a
// feature with rays r_k = R_0k R_b_c f_k, the two views (l, r) with the largest |r_r x r_l|
// give the depth along r_l linearly in the camera centres,
//   d_l = (r_r x r_l)'(r_r x (c_r - c_l)) / |r_r x r_l|^2,
// and every other view i adds the 3-row (rank 2) constraint r_i x (c_l + d_l r_l - c_i) = 0.
// Both solves weight each constraint by sin^2 / rho^2 (an angle, counted by the parallax of
// its depth; rho from the previous pass, reweight_iterations passes).
// Tight: c_k = v_0 t_k - 1/2 G t_k^2 + A_k + R_0k p_b_c (A_k chains alpha), so the
// constraints are affine in x = [v_0; G]; the visual normal matrix, less its smallest
// eigenvalue (debias: the noise floor that would shrink the translation), is projected onto
// x and the 6x6 normal equations are solved with |G| = g enforced exactly
// (solve_norm_constrained). Loose: the centres are unknown (c_0 = 0); the homogeneous system
// gives them up to scale (smallest eigenvector, sign by positive depths), then the alpha/beta
// equations of consecutive keyframes, each divided by its sensitivity to a constant
// acceleration error, are solved for [s; v_0 .. v_n-1; G] with |G| = g enforced the same way
// (debias: the noise inflation of the scale column removed).
// Both fill VelocityGravityResult::prediction: the first-order response of scale and gravity to
// an accelerometer bias the solve held at zero, and a residual-based noise part (ErrorPrediction).
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Core>

#include "initial/init_window.h"
#include "initial/window_data.h"

namespace vins::initial {

/// Metric trajectory in the first body frame b0 produced by a velocity/gravity solver.
struct VelocityGravityResult {
  InitFailure reason = InitFailure::kNotConverged;  ///< kNone on success
  Eigen::Vector3d G = Eigen::Vector3d::Zero();      ///< gravity vector in b0, |G| = g_norm
  Eigen::Vector3d G_unconstrained = Eigen::Vector3d::Zero();  ///< before |G| was enforced
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();  ///< accelerometer bias (0 unless estimated)
  double scale = 1.0;                            ///< metric / visual (loose), 1 (tight)
  double scale_unconstrained = 1.0;              ///< scale before |G| was enforced (loose)
  std::vector<Eigen::Vector3d> p_b0;             ///< body positions in b0 (p_b0[0] = 0) [m]
  std::vector<Eigen::Vector3d> v_b0;             ///< body velocities in b0 [m/s]
  int num_features = 0;                          ///< features that gave constraints
  int num_constraints = 0;                       ///< 3-row constraint blocks
  ErrorPrediction prediction;                    ///< predicted errors (when reason == kNone)
};

/// Tuning shared by the DRT velocity/gravity solvers.
struct DrtSolveParams {
  double g_norm = 9.81;            ///< gravity magnitude [m/s^2]
  double max_gravity_error = 0.5;  ///< allowed | |G_unconstrained| - g_norm | [m/s^2]
  double min_ray_sine = 0.005;     ///< minimum |r_r x r_l| of a feature's best pair
  int min_features = 20;           ///< minimum features giving constraints
  bool estimate_acc_bias = false;  ///< tight only: also solve for ba (first order, ridge prior)
  double acc_bias_prior = 0.01;    ///< ridge on ba relative to the mean diagonal of its block
  double acc_bias_bound = 0.15;    ///< |ba| the error prediction guards against [m/s^2]
  bool debias = true;  ///< correct the noise biases (tight: visual noise floor; loose: scale)
  int reweight_iterations = 2;       ///< solves reweighting the constraints to angular residuals
  double min_weight_distance = 0.1;  ///< floor of a feature's distance in the weights [m]
};

/// Tightly coupled solve for [v_0; G].
VelocityGravityResult solve_drt_tight(const std::map<std::uint64_t, Track>& tracks,
                                      const std::vector<ImuInterval>& intervals,
                                      const std::vector<Eigen::Matrix3d>& R_0k,
                                      const std::vector<double>& t_s, const Eigen::Vector3d& p_b_c,
                                      const DrtSolveParams& params);

/// Loosely coupled solve: visual centres up to scale, then an IMU alignment between consecutive
/// keyframes for [s; v_0 .. v_n-1; G].
VelocityGravityResult solve_drt_loose(const std::map<std::uint64_t, Track>& tracks,
                                      const std::vector<ImuInterval>& intervals,
                                      const std::vector<Eigen::Matrix3d>& R_0k,
                                      const Eigen::Vector3d& p_b_c, const DrtSolveParams& params);

}  // namespace vins::initial
