#include "initial/drt_velocity_gravity.h"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "factors/rotation.h"
#include "initial/constrained_ls.h"

namespace vins::initial {

namespace {

/// One extra view of a feature: the constraint sum_k C_k c_k = 0 over frames (l, r, i).
struct ViewConstraint {
  int frame[3];
  Eigen::Matrix3d C[3];
};

/// A feature's best pair and the depth functional d_l = u'(c_r - c_l).
struct FeatureGeom {
  int l = 0;
  int r = 0;
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  Eigen::Vector3d ray_l = Eigen::Vector3d::Zero();
  double sine = 0.0;
  std::vector<ViewConstraint> views;
};

std::vector<FeatureGeom> build_geometry(const std::map<std::uint64_t, Track>& tracks,
                                        const std::vector<Eigen::Matrix3d>& R_0k,
                                        double min_ray_sine) {
  std::vector<FeatureGeom> out;
  std::vector<Eigen::Vector3d> rays;
  for (const auto& [id, track] : tracks) {
    if (track.size() < 3) continue;
    rays.resize(track.size());
    for (std::size_t k = 0; k < track.size(); ++k)
      rays[k] = R_0k[track[k].frame] * track[k].bearing_b;
    int bl = -1;
    int br = -1;
    double best = 0.0;
    for (std::size_t a = 0; a < track.size(); ++a) {
      for (std::size_t b = a + 1; b < track.size(); ++b) {
        const double s = rays[a].cross(rays[b]).norm();
        if (s > best) {
          best = s;
          bl = static_cast<int>(a);
          br = static_cast<int>(b);
        }
      }
    }
    if (best < min_ray_sine) continue;
    FeatureGeom fg;
    fg.l = track[bl].frame;
    fg.r = track[br].frame;
    const Eigen::Vector3d& rl = rays[bl];
    const Eigen::Vector3d& rr = rays[br];
    const Eigen::Vector3d n = rr.cross(rl);
    const Eigen::Vector3d w = n / n.squaredNorm();
    fg.u = w.cross(rr);
    fg.ray_l = rl;
    fg.sine = best;
    const Eigen::Matrix3d rl_u = rl * fg.u.transpose();
    for (std::size_t i = 0; i < track.size(); ++i) {
      if (static_cast<int>(i) == bl) continue;
      const Eigen::Matrix3d Ri = factors::skew(rays[i]);
      ViewConstraint vc;
      vc.frame[0] = fg.l;
      vc.C[0] = Ri * (Eigen::Matrix3d::Identity() - rl_u);
      vc.frame[1] = fg.r;
      vc.C[1] = Ri * rl_u;
      vc.frame[2] = track[i].frame;
      vc.C[2] = -Ri;
      fg.views.push_back(vc);
    }
    out.push_back(std::move(fg));
  }
  return out;
}

/// Reweights every view constraint by s^2 / rho^2: rho is the distance of the feature's point
/// X = c_l + r_l u'(c_r - c_l) from the view's centre, so the residual r_i x (X - c_i) becomes an
/// angle and near and far features count by their bearing error instead of by their depth; s is
/// the sine of the best pair's ray angle, so a depth from little parallax counts less.
void reweight(const std::vector<FeatureGeom>& geoms, const std::vector<Eigen::Vector3d>& centres,
              double min_distance, std::vector<double>* weight) {
  std::size_t c = 0;
  for (const auto& fg : geoms) {
    const Eigen::Vector3d& cl = centres[fg.l];
    const Eigen::Vector3d X = cl + fg.ray_l * fg.u.dot(centres[fg.r] - cl);
    for (const auto& vc : fg.views) {
      const double rho = std::max(min_distance, (X - centres[vc.frame[2]]).norm());
      (*weight)[c++] = fg.sine * fg.sine / (rho * rho);
    }
  }
}

/// Normal matrix of the weighted constraints in the centre differences d_k = c_k - c_0
/// (k = 1 .. n-1; the constraints' blocks sum to zero, so c_0 drops out), from 3x3 blocks.
Eigen::MatrixXd visual_normal_matrix(const std::vector<FeatureGeom>& geoms,
                                     const std::vector<double>& weight, int n) {
  const int m = 3 * (n - 1);
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(m, m);
  std::size_t c = 0;
  for (const auto& fg : geoms) {
    for (const auto& vc : fg.views) {
      const double w = weight[c++];
      for (int s = 0; s < 3; ++s) {
        if (vc.frame[s] == 0) continue;
        const Eigen::Matrix3d wCs = w * vc.C[s].transpose();
        for (int t = 0; t < 3; ++t) {
          if (vc.frame[t] == 0) continue;
          N.block<3, 3>(3 * (vc.frame[s] - 1), 3 * (vc.frame[t] - 1)).noalias() += wCs * vc.C[t];
        }
      }
    }
  }
  return N;
}

/// The [v_0; G] rows and columns of the [v_0; ba; G] normal equations.
Eigen::Matrix<double, 6, 6> select6(const Eigen::Matrix<double, 9, 9>& N9) {
  Eigen::Matrix<double, 6, 6> N;
  N << N9.topLeftCorner<3, 3>(), N9.topRightCorner<3, 3>(), N9.bottomLeftCorner<3, 3>(),
      N9.bottomRightCorner<3, 3>();
  return N;
}

Eigen::Matrix<double, 6, 1> select6(const Eigen::Matrix<double, 9, 1>& r9) {
  Eigen::Matrix<double, 6, 1> r;
  r << r9.head<3>(), r9.tail<3>();
  return r;
}

/// A_k, B_k of p_k = v_0 t_k - 1/2 G t_k^2 + A_k and v_k = v_0 - G t_k + B_k, and their
/// first-order dependence QA_k = d A_k / d ba, QB_k = d B_k / d ba.
void chain_imu(const std::vector<ImuInterval>& intervals, const std::vector<Eigen::Matrix3d>& R_0k,
               std::vector<Eigen::Vector3d>* A, std::vector<Eigen::Vector3d>* B,
               std::vector<Eigen::Matrix3d>* QA, std::vector<Eigen::Matrix3d>* QB) {
  const std::size_t n = intervals.size() + 1;
  A->assign(n, Eigen::Vector3d::Zero());
  B->assign(n, Eigen::Vector3d::Zero());
  QA->assign(n, Eigen::Matrix3d::Zero());
  QB->assign(n, Eigen::Matrix3d::Zero());
  for (std::size_t k = 0; k + 1 < n; ++k) {
    (*A)[k + 1] = (*A)[k] + (*B)[k] * intervals[k].dt + R_0k[k] * intervals[k].alpha;
    (*B)[k + 1] = (*B)[k] + R_0k[k] * intervals[k].beta;
    (*QA)[k + 1] = (*QA)[k] + (*QB)[k] * intervals[k].dt + R_0k[k] * intervals[k].dalpha_dba;
    (*QB)[k + 1] = (*QB)[k] + R_0k[k] * intervals[k].dbeta_dba;
  }
}

bool gravity_plausible(const Eigen::Vector3d& G_unc, const DrtSolveParams& p) {
  return G_unc.allFinite() && std::abs(G_unc.norm() - p.g_norm) <= p.max_gravity_error;
}

/// The linear model of a solve for the error prediction: normal equations (N, r, b'b) of the
/// unknowns x (G last), M = -d r / d ba (ba assumed in the preintegration), independent rows,
/// and the estimated body positions p_k with their error e_k = Px_k dx + Q_k ba.
struct LinearModel {
  Eigen::MatrixXd N;
  Eigen::VectorXd r;
  double bb = 0.0;
  Eigen::MatrixXd M;
  int dof = 0;
  std::vector<Eigen::MatrixXd> Px;
  std::vector<Eigen::Matrix3d> Q;
  std::vector<Eigen::Vector3d> p;
  double removed_cost = 0.0;  ///< residual the noise-bias corrections took out, at the solution
};

ErrorPrediction predict_errors(const LinearModel& lm, const Eigen::VectorXd& x, double bound) {
  ErrorPrediction e;
  const Eigen::MatrixXd Pi = constrained_ls_response(lm.N, lm.r, x);
  if (Pi.size() == 0 || lm.p.size() < 2) return e;
  const int n = static_cast<int>(x.size());
  // Data made with a true bias ba solve to x + S ba when ba is held at zero (r lacks M ba).
  const Eigen::MatrixXd S = Pi * lm.M;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& pk : lm.p) mean += pk;
  mean /= static_cast<double>(lm.p.size());
  double D = 0.0;
  Eigen::RowVectorXd j = Eigen::RowVectorXd::Zero(n);
  Eigen::RowVector3d q = Eigen::RowVector3d::Zero();
  for (std::size_t k = 0; k < lm.p.size(); ++k) {
    const Eigen::Vector3d c = lm.p[k] - mean;
    D += c.squaredNorm();
    j += c.transpose() * lm.Px[k];
    q += c.transpose() * lm.Q[k];
  }
  if (!(D > 0.0)) return e;
  j /= D;
  q /= D;
  // Scale of the fit estimate -> truth is 1 - c'e / D to first order (rotations do not change it).
  e.dscale_dba = -(j * S + q);
  e.dgravity_dba = S.bottomRows<3>();
  const double g = x.tail<3>().norm();
  const Eigen::Vector3d u = x.tail<3>() / g;
  const Eigen::Matrix3d T = Eigen::Matrix3d::Identity() - u * u.transpose();
  const Eigen::Matrix3d TS = T * e.dgravity_dba;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(TS.transpose() * TS);
  constexpr double kDeg = 180.0 / M_PI;
  e.scale_bias = bound * e.dscale_dba.norm();
  e.gravity_bias_deg = bound * std::sqrt(std::max(0.0, es.eigenvalues()(2))) / g * kDeg;
  const double cost = std::max(0.0, lm.bb - 2.0 * lm.r.dot(x) + x.dot(lm.N * x) + lm.removed_cost);
  const double s2 = lm.dof > 0 ? cost / lm.dof : 0.0;
  e.residual_sigma = std::sqrt(s2);
  const Eigen::MatrixXd C = s2 * Pi * lm.N * Pi.transpose();
  e.scale_noise = std::sqrt(std::max(0.0, (j * C * j.transpose())(0)));
  const Eigen::Matrix3d Cg = T * C.bottomRightCorner<3, 3>() * T;
  e.gravity_noise_deg = std::sqrt(std::max(0.0, Cg.trace())) / g * kDeg;
  e.scale = e.scale_bias + e.scale_noise;
  e.gravity_deg = e.gravity_bias_deg + e.gravity_noise_deg;
  e.valid = e.dscale_dba.allFinite() && e.dgravity_dba.allFinite() && std::isfinite(e.scale_noise);
  return e;
}

}  // namespace

VelocityGravityResult solve_drt_tight(const std::map<std::uint64_t, Track>& tracks,
                                      const std::vector<ImuInterval>& intervals,
                                      const std::vector<Eigen::Matrix3d>& R_0k,
                                      const std::vector<double>& t_s, const Eigen::Vector3d& p_b_c,
                                      const DrtSolveParams& params) {
  VelocityGravityResult res;
  const std::size_t n = R_0k.size();
  std::vector<Eigen::Vector3d> A;
  std::vector<Eigen::Vector3d> B;
  std::vector<Eigen::Matrix3d> QA;
  std::vector<Eigen::Matrix3d> QB;
  chain_imu(intervals, R_0k, &A, &B, &QA, &QB);
  // c_k = P_k [v_0; ba; G] + a_k (ba to first order); ba is solved for or held at zero.
  std::vector<Eigen::Matrix<double, 3, 9>> P(n);
  std::vector<Eigen::Vector3d> a(n);
  for (std::size_t k = 0; k < n; ++k) {
    P[k].leftCols<3>() = t_s[k] * Eigen::Matrix3d::Identity();
    P[k].middleCols<3>(3) = QA[k];
    P[k].rightCols<3>() = -0.5 * t_s[k] * t_s[k] * Eigen::Matrix3d::Identity();
    a[k] = A[k] + R_0k[k] * p_b_c;
  }
  const auto geoms = build_geometry(tracks, R_0k, params.min_ray_sine);
  res.num_features = static_cast<int>(geoms.size());
  if (res.num_features < params.min_features || n < 3) {
    res.reason = InitFailure::kTooFewFeatures;
    return res;
  }
  Eigen::Matrix<double, 9, 9> N9;
  Eigen::Matrix<double, 9, 1> rhs9;
  double bb = 0.0;
  std::vector<double> weight;
  for (const auto& fg : geoms) weight.insert(weight.end(), fg.views.size(), 1.0);
  res.num_constraints = static_cast<int>(weight.size());
  // The constraints only see d_k = c_k - c_0 = D_k x + d0_k (k >= 1; P_0 = 0): the visual
  // normal matrix Nv of d is built once per weighting and projected onto x.
  const int m = 3 * (static_cast<int>(n) - 1);
  Eigen::MatrixXd D(m, 9);
  Eigen::VectorXd d0(m);
  for (std::size_t k = 1; k < n; ++k) {
    D.middleRows<3>(3 * (k - 1)) = P[k];
    d0.segment<3>(3 * (k - 1)) = a[k] - a[0];
  }
  Eigen::MatrixXd Nv;
  double noise_floor = 0.0;
  const auto accumulate = [&]() {
    Nv = visual_normal_matrix(geoms, weight, static_cast<int>(n));
    if (params.debias) {
      // The bearing noise makes Nv's smallest eigenvalue positive, and with it every centre
      // configuration cheaper the smaller it is: the solve would shrink the translation. Less
      // that eigenvalue, Nv is still positive semi-definite but scaling the best visual
      // configuration costs nothing, so the IMU alone fixes the scale.
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Nv, Eigen::EigenvaluesOnly);
      if (es.info() == Eigen::Success) {
        noise_floor = es.eigenvalues()(0);
        Nv.diagonal().array() -= noise_floor;
      }
    }
    const Eigen::MatrixXd NvD = Nv * D;
    N9 = D.transpose() * NvD;
    rhs9 = -NvD.transpose() * d0;
    bb = d0.dot(Nv * d0);
  };
  accumulate();
  for (int it = 0; it < params.reweight_iterations; ++it) {
    const Eigen::Matrix<double, 6, 6> Nr = select6(N9);
    const ConstrainedLsResult ls0 = solve_norm_constrained(Nr, select6(rhs9), params.g_norm);
    if (!ls0.ok) break;
    Eigen::Matrix<double, 9, 1> x9 = Eigen::Matrix<double, 9, 1>::Zero();
    x9.head<3>() = ls0.x.head<3>();
    x9.tail<3>() = ls0.x.tail<3>();
    std::vector<Eigen::Vector3d> centres(n);
    for (std::size_t k = 0; k < n; ++k) centres[k] = P[k] * x9 + a[k];
    reweight(geoms, centres, params.min_weight_distance, &weight);
    accumulate();
  }
  // Unknowns x = [v_0; G] (ba held) or [v_0; ba; G]; M = N_x,ba is -d rhs / d ba.
  const std::vector<int> sel = params.estimate_acc_bias
                                   ? std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}
                                   : std::vector<int>{0, 1, 2, 6, 7, 8};
  const int dim = static_cast<int>(sel.size());
  LinearModel lm;
  lm.N.resize(dim, dim);
  lm.r.resize(dim);
  lm.M.resize(dim, 3);
  for (int i = 0; i < dim; ++i) {
    lm.r(i) = rhs9(sel[i]);
    for (int j = 0; j < dim; ++j) lm.N(i, j) = N9(sel[i], sel[j]);
    for (int j = 0; j < 3; ++j) lm.M(i, j) = N9(sel[i], 3 + j);
  }
  lm.bb = bb;
  lm.dof = 2 * res.num_constraints - (dim - 1);
  Eigen::MatrixXd N = lm.N;
  if (params.estimate_acc_bias) {
    const double ridge = params.acc_bias_prior * N.block<3, 3>(3, 3).trace() / 3.0;
    N.block<3, 3>(3, 3) += ridge * Eigen::Matrix3d::Identity();
  }
  const ConstrainedLsResult ls = solve_norm_constrained(N, lm.r, params.g_norm);
  if (!ls.ok) {
    res.reason = InitFailure::kNotConverged;
    return res;
  }
  res.G_unconstrained = ls.x_unconstrained.tail<3>();
  if (!gravity_plausible(res.G_unconstrained, params)) {
    res.reason = InitFailure::kImplausibleGravity;
    return res;
  }
  const Eigen::Vector3d v0 = ls.x.head<3>();
  if (params.estimate_acc_bias) res.ba = ls.x.segment<3>(3);
  res.G = ls.x.tail<3>();
  res.p_b0.resize(n);
  res.v_b0.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    res.p_b0[k] = v0 * t_s[k] - 0.5 * res.G * t_s[k] * t_s[k] + A[k] + QA[k] * res.ba;
    res.v_b0[k] = v0 - res.G * t_s[k] + B[k] + QB[k] * res.ba;
  }
  if (!params.estimate_acc_bias) {
    // Positions p_k = v_0 t_k - 1/2 G t_k^2 + A_k; a true ba adds QA_k ba to the truth.
    for (std::size_t k = 0; k < n; ++k) {
      Eigen::MatrixXd Px(3, 6);
      Px << t_s[k] * Eigen::Matrix3d::Identity(),
          -0.5 * t_s[k] * t_s[k] * Eigen::Matrix3d::Identity();
      lm.Px.push_back(Px);
      lm.Q.push_back(-QA[k]);
    }
    lm.p = res.p_b0;
    Eigen::Matrix<double, 9, 1> x9 = Eigen::Matrix<double, 9, 1>::Zero();
    x9.head<3>() = ls.x.head<3>();
    x9.tail<3>() = ls.x.tail<3>();
    lm.removed_cost = noise_floor * (D * x9 + d0).squaredNorm();
    res.prediction = predict_errors(lm, ls.x, params.acc_bias_bound);
  }
  res.reason = InitFailure::kNone;
  return res;
}

VelocityGravityResult solve_drt_loose(const std::map<std::uint64_t, Track>& tracks,
                                      const std::vector<ImuInterval>& intervals,
                                      const std::vector<Eigen::Matrix3d>& R_0k,
                                      const Eigen::Vector3d& p_b_c, const DrtSolveParams& params) {
  VelocityGravityResult res;
  const int n = static_cast<int>(R_0k.size());
  const auto geoms = build_geometry(tracks, R_0k, params.min_ray_sine);
  res.num_features = static_cast<int>(geoms.size());
  if (res.num_features < params.min_features || n < 3) {
    res.reason = InitFailure::kTooFewFeatures;
    return res;
  }
  // Homogeneous system in the camera centres c_1..c_{n-1} (c_0 = 0); the reweighting is
  // invariant to the unknown scale (it multiplies every weight alike).
  const int m = 3 * (n - 1);
  std::vector<double> weight;
  for (const auto& fg : geoms) weight.insert(weight.end(), fg.views.size(), 1.0);
  res.num_constraints = static_cast<int>(weight.size());
  std::vector<Eigen::Vector3d> centres(n, Eigen::Vector3d::Zero());
  Eigen::MatrixXd cov_c;
  for (int it = 0; it <= params.reweight_iterations; ++it) {
    const Eigen::MatrixXd N = visual_normal_matrix(geoms, weight, n);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(N);
    if (es.info() != Eigen::Success ||
        !(es.eigenvalues()(1) > 1e-12 * std::max(1e-300, es.eigenvalues()(m - 1)))) {
      res.reason = InitFailure::kNotConverged;
      return res;
    }
    const Eigen::VectorXd c = es.eigenvectors().col(0);
    for (int k = 1; k < n; ++k) centres[k] = c.segment<3>(3 * (k - 1));
    if (it == params.reweight_iterations) {
      if (!params.debias) break;
      // First-order covariance of the unit-norm centres: sigma^2 sum_i v_i v_i' / (l_i - l_0),
      // sigma^2 = l_0 / redundancy (each constraint has rank 2).
      const double redundancy = std::max(1.0, 2.0 * res.num_constraints - (m - 1));
      const double s2 = es.eigenvalues()(0) / redundancy;
      cov_c = Eigen::MatrixXd::Zero(m, m);
      for (int i = 1; i < m; ++i) {
        const double gap = es.eigenvalues()(i) - es.eigenvalues()(0);
        cov_c.noalias() +=
            (s2 / gap) * es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose();
      }
      break;
    }
    // The distance floor, relative: the centres are unit-norm as a whole.
    reweight(geoms, centres, 0.1 / std::sqrt(static_cast<double>(n)), &weight);
  }
  int positive = 0;
  for (const auto& fg : geoms) {
    if (fg.u.dot(centres[fg.r] - centres[fg.l]) > 0.0) ++positive;
  }
  if (2 * positive < static_cast<int>(geoms.size())) {
    for (auto& ck : centres) ck = -ck;
  }
  // IMU alignment between consecutive keyframes, unknowns x = [s; v_0 .. v_{n-1}; G]:
  //   s (c_k+1 - c_k) - v_k dt + 1/2 G dt^2 = R_0k alpha_k + (R_0k+1 - R_0k) p_bc
  //   v_k+1 - v_k + G dt = R_0k beta_k.
  // Each row is divided by its sensitivity to a constant accelerometer error (1/2 dt^2 and dt),
  // so both are accelerations [m/s^2] and the bias the initializer holds at zero costs the same
  // in each; free velocities keep that bias from accumulating over the whole window.
  // A true ba adds dalpha_dba ba and dbeta_dba ba to z: M = -d r / d ba = -sum H' Z.
  const int dim = 1 + 3 * n + 3;
  LinearModel lm;
  lm.N = Eigen::MatrixXd::Zero(dim, dim);
  lm.r = Eigen::VectorXd::Zero(dim);
  lm.M = Eigen::MatrixXd::Zero(dim, 3);
  Eigen::MatrixXd H(6, dim);
  Eigen::Matrix<double, 6, 1> z;
  Eigen::Matrix<double, 6, 3> Z;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  for (int k = 0; k + 1 < n; ++k) {
    const double dt = intervals[k].dt;
    const double wa = 2.0 / (dt * dt);
    const double wb = 1.0 / dt;
    H.setZero();
    H.block<3, 1>(0, 0) = wa * (centres[k + 1] - centres[k]);
    H.block<3, 3>(0, 1 + 3 * k) = -wa * dt * I;
    H.block<3, 3>(0, dim - 3) = wa * 0.5 * dt * dt * I;
    z.head<3>() = wa * (R_0k[k] * intervals[k].alpha + (R_0k[k + 1] - R_0k[k]) * p_b_c);
    Z.topRows<3>() = wa * R_0k[k] * intervals[k].dalpha_dba;
    H.block<3, 3>(3, 1 + 3 * k) = -wb * I;
    H.block<3, 3>(3, 1 + 3 * (k + 1)) = wb * I;
    H.block<3, 3>(3, dim - 3) = wb * dt * I;
    z.tail<3>() = wb * R_0k[k] * intervals[k].beta;
    Z.bottomRows<3>() = wb * R_0k[k] * intervals[k].dbeta_dba;
    lm.N.noalias() += H.transpose() * H;
    lm.r.noalias() += H.transpose() * z;
    lm.M.noalias() -= H.transpose() * Z;
    lm.bb += z.squaredNorm();
  }
  double scale_inflation = 0.0;
  if (params.debias) {
    // Errors in variables: the noise of the visual centres inflates the scale column's
    // self-product by sum wa^2 E|dc_k+1 - dc_k|^2, which biases s low (by 3 % on figure8, where
    // the inflation is 1-11 % of the information on s left after v and G).
    double inflation = 0.0;
    for (int k = 0; k + 1 < n; ++k) {
      const double wa = 2.0 / (intervals[k].dt * intervals[k].dt);
      const int i1 = 3 * k;
      double e = cov_c.block<3, 3>(i1, i1).trace();
      if (k > 0) {
        const int i0 = 3 * (k - 1);
        e += cov_c.block<3, 3>(i0, i0).trace() - 2.0 * cov_c.block<3, 3>(i0, i1).trace();
      }
      inflation += wa * wa * e;
    }
    lm.N(0, 0) -= inflation;
    scale_inflation = inflation;
  }
  const ConstrainedLsResult ls = solve_norm_constrained(lm.N, lm.r, params.g_norm);
  if (!ls.ok) {
    res.reason = InitFailure::kNotConverged;
    return res;
  }
  res.G_unconstrained = ls.x_unconstrained.tail<3>();
  res.scale_unconstrained = ls.x_unconstrained(0);
  res.scale = ls.x(0);
  if (!(res.scale > 0.0) || !(res.scale_unconstrained > 0.0)) {
    res.reason = InitFailure::kImplausibleScale;
    return res;
  }
  if (!gravity_plausible(res.G_unconstrained, params)) {
    res.reason = InitFailure::kImplausibleGravity;
    return res;
  }
  res.G = ls.x.tail<3>();
  res.p_b0.resize(n);
  res.v_b0.resize(n);
  for (int k = 0; k < n; ++k) {
    res.p_b0[k] = res.scale * centres[k] - R_0k[k] * p_b_c + p_b_c;
    res.v_b0[k] = ls.x.segment<3>(1 + 3 * k);
  }
  // Positions p_k = s c_k + const: the error of s moves them along c_k.
  lm.dof = 6 * (n - 1) - (dim - 1);
  for (int k = 0; k < n; ++k) {
    Eigen::MatrixXd Px = Eigen::MatrixXd::Zero(3, dim);
    Px.col(0) = centres[k];
    lm.Px.push_back(Px);
    lm.Q.push_back(Eigen::Matrix3d::Zero());
  }
  lm.p = res.p_b0;
  lm.removed_cost = scale_inflation * ls.x(0) * ls.x(0);
  res.prediction = predict_errors(lm, ls.x, params.acc_bias_bound);
  res.reason = InitFailure::kNone;
  return res;
}

}  // namespace vins::initial
