// DRT gyroscope-bias estimation (seed 000, section 2; He et al., CVPR 2023).
//
// For a keyframe pair (i, j) with common unit bearings f (in body i axes) and f' (body j
// axes), the vectors n = f x R_ij f' are all orthogonal to the baseline when R_ij is the true
// rotation body j -> body i, so the smallest eigenvalue of M = 1/N sum n n^T vanishes.
// M is quadratic in R_ij: with the six accumulated blocks F_ab = 1/N sum f_a f_b f' f'^T
// (a <= b), M_ac = sum eps_abm eps_cdn r_m^T F_bd r_n (r_m = m-th row of R_ij), so the
// features are touched once. The rotation depends on the bias through the preintegration
// Jacobian: R_ij(bg) = gamma_ij * Cay(J_ij bg / 2), Cay(c) = ((1 - c'c) I + 2[c]x + 2cc')/(1 +
// c'c), the Cayley map, which agrees with Exp(J_ij bg) up to O(|J bg|^3) (|J bg| < 0.05 rad in an
// initialization window). Cost = sum_ij rho(lambda_min(M_ij(bg))), rho = Cauchy, minimized
// from bg = 0 with Ceres' L-BFGS on automatic derivatives through the closed-form eigenvalue.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Core>

#include "initial/window_data.h"

namespace vins::initial {

/// Precomputed data of one keyframe pair for the DRT gyro-bias cost.
struct GyroPairBlocks {
  int i = 0;                         ///< first keyframe index
  int j = 0;                         ///< second keyframe index (> i)
  int count = 0;                     ///< common features
  std::array<Eigen::Matrix3d, 6> F;  ///< F_00, F_01, F_02, F_11, F_12, F_22 (averaged)
  Eigen::Matrix3d R_ij = Eigen::Matrix3d::Identity();  ///< gyro rotation body j -> body i at bg = 0
  Eigen::Matrix3d J_ij = Eigen::Matrix3d::Zero();      ///< d rotation / d bg (right perturbation)
};

/// Builds the blocks of every pair sharing at least min_common features.
std::vector<GyroPairBlocks> build_gyro_pairs(const std::map<std::uint64_t, Track>& tracks,
                                             const std::vector<ImuInterval>& intervals,
                                             int min_common);

/// lambda_min(M_ij(bg)) of one pair, templated for automatic differentiation.
template <typename T>
T pair_lambda_min(const GyroPairBlocks& pair, const T* bg);

/// The summed robust DRT cost over pairs.
class DrtGyroCost {
 public:
  /// robust_scale: Cauchy scale c^2 on lambda (<= 0: no robust loss).
  DrtGyroCost(std::vector<GyroPairBlocks> pairs, double robust_scale);

  /// Cost at bg [rad/s]; optional gradient (automatic differentiation).
  double evaluate(const Eigen::Vector3d& bg, Eigen::Vector3d* gradient = nullptr) const;

  /// Number of pairs.
  int num_pairs() const { return static_cast<int>(pairs_.size()); }

 private:
  template <typename T>
  T cost(const T* bg) const;

  std::vector<GyroPairBlocks> pairs_;
  double robust_scale_;
};

/// Outcome of the DRT gyro-bias minimization.
struct GyroBiasResult {
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();  ///< estimated gyro bias [rad/s]
  double initial_cost = 0.0;                     ///< cost at bg = 0
  double final_cost = 0.0;                       ///< cost at bg
  int iterations = 0;                            ///< solver iterations
  bool converged = false;                        ///< solver reported convergence
};

/// Minimizes the DRT cost from bg = 0.
GyroBiasResult solve_gyro_bias_drt(const DrtGyroCost& cost, int max_iterations);

}  // namespace vins::initial
