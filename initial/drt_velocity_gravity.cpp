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

/// A_k, B_k of p_k = v_0 t_k - 1/2 G t_k^2 + A_k and v_k = v_0 - G t_k + B_k.
void chain_imu(const std::vector<ImuInterval>& intervals, const std::vector<Eigen::Matrix3d>& R_0k,
               std::vector<Eigen::Vector3d>* A, std::vector<Eigen::Vector3d>* B) {
  const std::size_t n = intervals.size() + 1;
  A->assign(n, Eigen::Vector3d::Zero());
  B->assign(n, Eigen::Vector3d::Zero());
  for (std::size_t k = 0; k + 1 < n; ++k) {
    (*A)[k + 1] = (*A)[k] + (*B)[k] * intervals[k].dt + R_0k[k] * intervals[k].alpha;
    (*B)[k + 1] = (*B)[k] + R_0k[k] * intervals[k].beta;
  }
}

bool gravity_plausible(const Eigen::Vector3d& G_unc, const DrtSolveParams& p) {
  return G_unc.allFinite() && std::abs(G_unc.norm() - p.g_norm) <= p.max_gravity_error;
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
  chain_imu(intervals, R_0k, &A, &B);
  // First-order dependence of A_k, B_k on ba (used when estimate_acc_bias).
  std::vector<Eigen::Matrix3d> QA(n, Eigen::Matrix3d::Zero());
  std::vector<Eigen::Matrix3d> QB(n, Eigen::Matrix3d::Zero());
  for (std::size_t k = 0; k + 1 < n; ++k) {
    QA[k + 1] = QA[k] + QB[k] * intervals[k].dt + R_0k[k] * intervals[k].dalpha_dba;
    QB[k + 1] = QB[k] + R_0k[k] * intervals[k].dbeta_dba;
  }
  // c_k = P_k x + a_k with x = [v_0; (ba;) G].
  const int dim = params.estimate_acc_bias ? 9 : 6;
  std::vector<Eigen::MatrixXd> P(n, Eigen::MatrixXd::Zero(3, dim));
  std::vector<Eigen::Vector3d> a(n);
  for (std::size_t k = 0; k < n; ++k) {
    P[k].leftCols<3>() = t_s[k] * Eigen::Matrix3d::Identity();
    if (params.estimate_acc_bias) P[k].middleCols<3>(3) = QA[k];
    P[k].rightCols<3>() = -0.5 * t_s[k] * t_s[k] * Eigen::Matrix3d::Identity();
    a[k] = A[k] + R_0k[k] * p_b_c;
  }
  const auto geoms = build_geometry(tracks, R_0k, params.min_ray_sine);
  res.num_features = static_cast<int>(geoms.size());
  if (res.num_features < params.min_features) {
    res.reason = InitFailure::kTooFewFeatures;
    return res;
  }
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(dim, dim);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(dim);
  Eigen::MatrixXd H(3, dim);
  for (const auto& fg : geoms) {
    for (const auto& vc : fg.views) {
      H.setZero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      for (int t = 0; t < 3; ++t) {
        H += vc.C[t] * P[vc.frame[t]];
        b -= vc.C[t] * a[vc.frame[t]];
      }
      N.noalias() += H.transpose() * H;
      rhs.noalias() += H.transpose() * b;
      ++res.num_constraints;
    }
  }
  if (params.estimate_acc_bias) {
    const double ridge = params.acc_bias_prior * N.block<3, 3>(3, 3).trace() / 3.0;
    N.block<3, 3>(3, 3) += ridge * Eigen::Matrix3d::Identity();
  }
  const ConstrainedLsResult ls = solve_norm_constrained(N, rhs, params.g_norm);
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
  res.reason = InitFailure::kNone;
  return res;
}

VelocityGravityResult solve_drt_loose(const std::map<std::uint64_t, Track>& tracks,
                                      const std::vector<ImuInterval>& intervals,
                                      const std::vector<Eigen::Matrix3d>& R_0k,
                                      const std::vector<double>& t_s, const Eigen::Vector3d& p_b_c,
                                      const DrtSolveParams& params) {
  VelocityGravityResult res;
  const int n = static_cast<int>(R_0k.size());
  const auto geoms = build_geometry(tracks, R_0k, params.min_ray_sine);
  res.num_features = static_cast<int>(geoms.size());
  if (res.num_features < params.min_features || n < 3) {
    res.reason = InitFailure::kTooFewFeatures;
    return res;
  }
  // Homogeneous system in the camera centres c_1..c_{n-1} (c_0 = 0).
  const int m = 3 * (n - 1);
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(m, m);
  for (const auto& fg : geoms) {
    for (const auto& vc : fg.views) {
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, m);
      for (int t = 0; t < 3; ++t) {
        if (vc.frame[t] == 0) continue;
        H.middleCols<3>(3 * (vc.frame[t] - 1)) += vc.C[t];
      }
      N.selfadjointView<Eigen::Lower>().rankUpdate(H.transpose());
      ++res.num_constraints;
    }
  }
  N = N.selfadjointView<Eigen::Lower>();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(N);
  if (es.info() != Eigen::Success ||
      !(es.eigenvalues()(1) > 1e-12 * std::max(1e-300, es.eigenvalues()(m - 1)))) {
    res.reason = InitFailure::kNotConverged;
    return res;
  }
  Eigen::VectorXd c = es.eigenvectors().col(0);
  std::vector<Eigen::Vector3d> centres(n, Eigen::Vector3d::Zero());
  for (int k = 1; k < n; ++k) centres[k] = c.segment<3>(3 * (k - 1));
  int positive = 0;
  for (const auto& fg : geoms) {
    if (fg.u.dot(centres[fg.r] - centres[fg.l]) > 0.0) ++positive;
  }
  if (2 * positive < static_cast<int>(geoms.size())) {
    for (auto& ck : centres) ck = -ck;
  }
  // IMU alignment: s c_k - v_0 t_k + 1/2 G t_k^2 = A_k + R_0k p_bc - p_bc, unknowns [s; v_0; G].
  std::vector<Eigen::Vector3d> A;
  std::vector<Eigen::Vector3d> B;
  chain_imu(intervals, R_0k, &A, &B);
  Eigen::Matrix<double, 7, 7> Na = Eigen::Matrix<double, 7, 7>::Zero();
  Eigen::Matrix<double, 7, 1> ra = Eigen::Matrix<double, 7, 1>::Zero();
  for (int k = 1; k < n; ++k) {
    Eigen::Matrix<double, 3, 7> H;
    H << -centres[k], t_s[k] * Eigen::Matrix3d::Identity(),
        -0.5 * t_s[k] * t_s[k] * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d b = -(A[k] + R_0k[k] * p_b_c - p_b_c);
    Na += H.transpose() * H;
    ra += H.transpose() * b;
  }
  const ConstrainedLsResult ls = solve_norm_constrained(Na, ra, params.g_norm);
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
  const Eigen::Vector3d v0 = ls.x.segment<3>(1);
  res.G = ls.x.tail<3>();
  res.p_b0.resize(n);
  res.v_b0.resize(n);
  for (int k = 0; k < n; ++k) {
    res.p_b0[k] = res.scale * centres[k] - R_0k[k] * p_b_c + p_b_c;
    res.v_b0[k] = v0 - res.G * t_s[k] + B[k];
  }
  res.reason = InitFailure::kNone;
  return res;
}

}  // namespace vins::initial
