// Linear least squares with a norm constraint on the last three unknowns:
//   minimize ||A x - b||^2  subject to  ||x.tail(3)|| = g,
// used to enforce |G| = g_norm exactly. The other unknowns y are eliminated
// (Schur complement), leaving min G'SG - 2s'G s.t. |G| = g, whose global minimum is
// G = (S - mu I)^-1 s with mu <= sigma_min(S) (Lagrangian); mu solves the secular equation
// sum_i s_i^2 / (sigma_i - mu)^2 = g^2 by safeguarded bisection/Newton, with the "hard case"
// (s orthogonal to the smallest eigenvector) handled explicitly.
#pragma once

#include <Eigen/Core>

namespace vins::initial {

/// Solution of a norm-constrained least-squares problem.
struct ConstrainedLsResult {
  Eigen::VectorXd x;                ///< constrained solution
  Eigen::VectorXd x_unconstrained;  ///< plain least-squares solution
  bool ok = false;                  ///< false if the normal equations are singular
};

/// Solves min ||A x - b|| s.t. ||x.tail(3)|| = g given the normal equations N = A'A, r = A'b.
ConstrainedLsResult solve_norm_constrained(const Eigen::MatrixXd& N, const Eigen::VectorXd& r,
                                           double g);

/// First-order response of the constrained solution x of (N, r) with g = |x.tail(3)| to r:
/// the n x n matrix P with dx = P dr, from the bordered KKT system
/// [N + mu E, E x; (E x)', 0] (E selects the last three unknowns, mu the multiplier of
/// |x.tail(3)| = g recovered from the stationarity residual). The noise covariance of x for
/// rhs noise of covariance s2 N is s2 P N P. Empty matrix if the KKT system is singular.
Eigen::MatrixXd constrained_ls_response(const Eigen::MatrixXd& N, const Eigen::VectorXd& r,
                                        const Eigen::VectorXd& x);

}  // namespace vins::initial
