#include "initial/constrained_ls.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace vins::initial {

ConstrainedLsResult solve_norm_constrained(const Eigen::MatrixXd& N, const Eigen::VectorXd& r,
                                           double g) {
  ConstrainedLsResult out;
  const int n = static_cast<int>(N.rows());
  const int m = n - 3;
  if (m < 0 || N.cols() != n || r.size() != n) return out;

  // Unconstrained solution (for diagnostics), via a rank-revealing decomposition.
  Eigen::LDLT<Eigen::MatrixXd> ldlt(N);
  if (ldlt.info() != Eigen::Success) return out;
  out.x_unconstrained = ldlt.solve(r);

  // Reduced problem in G: S = N_GG - N_Gy N_yy^-1 N_yG, s = r_G - N_Gy N_yy^-1 r_y.
  Eigen::Matrix3d S = N.bottomRightCorner<3, 3>();
  Eigen::Vector3d s = r.tail<3>();
  Eigen::MatrixXd Nyy_inv_NyG;
  Eigen::VectorXd Nyy_inv_ry;
  if (m > 0) {
    const Eigen::MatrixXd Nyy = N.topLeftCorner(m, m);
    Eigen::LDLT<Eigen::MatrixXd> ly(Nyy);
    if (ly.info() != Eigen::Success ||
        !(ly.vectorD().minCoeff() > 1e-12 * (1.0 + ly.vectorD().maxCoeff())))
      return out;
    Nyy_inv_NyG = ly.solve(N.topRightCorner(m, 3));
    Nyy_inv_ry = ly.solve(r.head(m));
    S -= N.bottomLeftCorner(3, m) * Nyy_inv_NyG;
    s -= N.bottomLeftCorner(3, m) * Nyy_inv_ry;
  }
  S = 0.5 * (S + S.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  const Eigen::Vector3d sigma = es.eigenvalues();  // ascending
  const Eigen::Matrix3d Q = es.eigenvectors();
  const Eigen::Vector3d sp = Q.transpose() * s;
  const double g2 = g * g;
  auto norm2_at = [&](double mu) {
    double v = 0.0;
    for (int i = 0; i < 3; ++i) v += sp(i) * sp(i) / ((sigma(i) - mu) * (sigma(i) - mu));
    return v;
  };

  Eigen::Vector3d Gp;
  const double tiny = 1e-12 * (std::abs(sigma(2)) + 1.0);
  // Hard case: component along the smallest eigenvector vanishes and the rest is short.
  bool hard = false;
  if (std::abs(sp(0)) <= 1e-10 * (sp.norm() + 1e-300) || sp.norm() == 0.0) {
    double rest = 0.0;
    for (int i = 1; i < 3; ++i) {
      const double d = sigma(i) - sigma(0);
      if (d > tiny) rest += sp(i) * sp(i) / (d * d);
    }
    if (rest <= g2) {
      hard = true;
      for (int i = 1; i < 3; ++i) {
        const double d = sigma(i) - sigma(0);
        Gp(i) = d > tiny ? sp(i) / d : 0.0;
      }
      Gp(0) = std::sqrt(std::max(0.0, g2 - rest));
    }
  }
  if (!hard) {
    // f(mu) = |G(mu)|^2 increases on (-inf, sigma_0); bracket the root and bisect/Newton.
    double hi = sigma(0);
    double lo = sigma(0) - sp.norm() / g - 1e-12;
    double mu = lo;
    for (int it = 0; it < 200; ++it) {
      const double f = norm2_at(mu) - g2;
      if (f > 0.0) {
        hi = mu;
      } else {
        lo = mu;
      }
      // Newton step on 1/|G| - 1/g (nearly linear in mu), fall back to bisection.
      double df = 0.0;
      for (int i = 0; i < 3; ++i) {
        const double d = sigma(i) - mu;
        df += 2.0 * sp(i) * sp(i) / (d * d * d);
      }
      const double nrm = std::sqrt(norm2_at(mu));
      const double h = 1.0 / nrm - 1.0 / g;
      const double dh = -0.5 * df / (nrm * nrm * nrm);
      double next = (dh != 0.0 && std::isfinite(dh)) ? mu - h / dh : 0.5 * (lo + hi);
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      if (std::abs(next - mu) <= 1e-15 * (std::abs(mu) + 1.0)) {
        mu = next;
        break;
      }
      mu = next;
    }
    for (int i = 0; i < 3; ++i) Gp(i) = sp(i) / (sigma(i) - mu);
    Gp *= g / Gp.norm();
  }
  const Eigen::Vector3d G = Q * Gp;
  out.x.resize(n);
  out.x.tail<3>() = G;
  if (m > 0) out.x.head(m) = Nyy_inv_ry - Nyy_inv_NyG * G;
  out.ok = out.x.allFinite();
  return out;
}

Eigen::MatrixXd constrained_ls_response(const Eigen::MatrixXd& N, const Eigen::VectorXd& r,
                                        const Eigen::VectorXd& x) {
  const int n = static_cast<int>(N.rows());
  if (n < 3 || N.cols() != n || r.size() != n || x.size() != n) return {};
  const Eigen::Vector3d xg = x.tail<3>();
  const double g2 = xg.squaredNorm();
  if (!(g2 > 0.0)) return {};
  // Stationarity: (N x - r) + mu E x = 0, so on the constrained block mu = -x_G'(N x - r)_G / g^2.
  const Eigen::VectorXd grad = N * x - r;
  const double mu = -xg.dot(grad.tail<3>()) / g2;
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + 1, n + 1);
  K.topLeftCorner(n, n) = N;
  K.block<3, 3>(n - 3, n - 3) += mu * Eigen::Matrix3d::Identity();
  K.block<3, 1>(n - 3, n) = xg;
  K.block<1, 3>(n, n - 3) = xg.transpose();
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(K);
  if (!lu.isInvertible()) return {};
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 1, n);
  rhs.topRows(n).setIdentity();
  const Eigen::MatrixXd Z = lu.solve(rhs);
  if (!Z.allFinite()) return {};
  return Z.topRows(n);
}

}  // namespace vins::initial
