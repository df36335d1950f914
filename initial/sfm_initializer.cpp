#include "initial/sfm_initializer.h"

#include <cmath>
#include <memory>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "frontend/cv_pose.h"

namespace vins::initial {

namespace {

/// Camera pose as the map reference (camera of frame l) -> camera k: x_k = R X + t.
struct CamPose {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  bool valid = false;
};

/// Observations per frame: id -> normalized xy.
using FrameObs = std::vector<std::map<std::uint64_t, Eigen::Vector2d>>;

bool triangulate_two(const CamPose& a, const Eigen::Vector2d& xa, const CamPose& b,
                     const Eigen::Vector2d& xb, Eigen::Vector3d* X) {
  Eigen::Matrix<double, 3, 4> Pa;
  Eigen::Matrix<double, 3, 4> Pb;
  Pa << a.q.toRotationMatrix(), a.t;
  Pb << b.q.toRotationMatrix(), b.t;
  Eigen::Matrix4d D;
  D.row(0) = xa.x() * Pa.row(2) - Pa.row(0);
  D.row(1) = xa.y() * Pa.row(2) - Pa.row(1);
  D.row(2) = xb.x() * Pb.row(2) - Pb.row(0);
  D.row(3) = xb.y() * Pb.row(2) - Pb.row(1);
  Eigen::JacobiSVD<Eigen::Matrix4d> svd(D, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return false;
  const Eigen::Vector3d P = h.head<3>() / h(3);
  if ((a.q * P + a.t).z() <= 0.0 || (b.q * P + b.t).z() <= 0.0) return false;
  *X = P;
  return true;
}

void triangulate_pair(int a, int b, const FrameObs& obs, const std::vector<CamPose>& poses,
                      std::map<std::uint64_t, Eigen::Vector3d>* points) {
  for (const auto& [id, xa] : obs[a]) {
    if (points->count(id)) continue;
    const auto it = obs[b].find(id);
    if (it == obs[b].end()) continue;
    Eigen::Vector3d X;
    if (triangulate_two(poses[a], xa, poses[b], it->second, &X)) (*points)[id] = X;
  }
}

bool pnp(int k, const FrameObs& obs, const std::map<std::uint64_t, Eigen::Vector3d>& points,
         const CamPose& guess, CamPose* out) {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const auto& [id, x] : obs[k]) {
    const auto it = points.find(id);
    if (it == points.end()) continue;
    object.emplace_back(it->second.x(), it->second.y(), it->second.z());
    image.emplace_back(x.x(), x.y());
  }
  if (object.size() < 10) return false;
  cv::Mat rvec;
  cv::Mat tvec;
  frontend::rvec_tvec_from_pose(guess.q.toRotationMatrix(), guess.t, &rvec, &tvec);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  if (!cv::solvePnP(object, image, K, cv::Mat(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE)) {
    return false;
  }
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  if (!frontend::pose_from_rvec_tvec(rvec, tvec, &R, &t)) return false;
  out->q = Eigen::Quaterniond(R).normalized();
  out->t = t;
  out->valid = true;
  return true;
}

/// Normalized-plane reprojection error of a reference-frame point.
struct ReprojectionError {
  explicit ReprojectionError(const Eigen::Vector2d& xy) : xy_(xy) {}
  template <typename T>
  bool operator()(const T* q, const T* t, const T* X, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> qm(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> tm(t);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> Xm(X);
    const Eigen::Matrix<T, 3, 1> p = qm * Xm + tm;
    r[0] = p.x() / p.z() - T(xy_.x());
    r[1] = p.y() / p.z() - T(xy_.y());
    return true;
  }
  Eigen::Vector2d xy_;
};

void bundle_adjust(int l, int last, const FrameObs& obs, std::vector<CamPose>* poses,
                   std::map<std::uint64_t, Eigen::Vector3d>* points, int iterations) {
  if (iterations <= 0) return;
  const int n = static_cast<int>(poses->size());
  std::vector<Eigen::Vector4d> q(n);
  for (int k = 0; k < n; ++k) q[k] = (*poses)[k].q.coeffs();
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ceres::EigenQuaternionManifold manifold;
  for (int k = 0; k < n; ++k) {
    problem.AddParameterBlock(q[k].data(), 4, &manifold);
    problem.AddParameterBlock((*poses)[k].t.data(), 3);
  }
  ceres::HuberLoss loss(2.0 / 460.0);
  for (int k = 0; k < n; ++k) {
    for (const auto& [id, x] : obs[k]) {
      auto it = points->find(id);
      if (it == points->end()) continue;
      // The problem takes ownership of the cost function (Ceres 2.1 raw-pointer API).
      auto cost = std::make_unique<ceres::AutoDiffCostFunction<ReprojectionError, 2, 4, 3, 3>>(
          std::make_unique<ReprojectionError>(x).release());
      problem.AddResidualBlock(cost.release(), &loss, q[k].data(), (*poses)[k].t.data(),
                               it->second.data());
    }
  }
  problem.SetParameterBlockConstant(q[l].data());
  problem.SetParameterBlockConstant((*poses)[l].t.data());
  problem.SetParameterBlockConstant((*poses)[last].t.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = iterations;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  for (int k = 0; k < n; ++k) (*poses)[k].q = Eigen::Quaterniond(q[k]).normalized();
}

/// Basis of the tangent plane orthogonal to g (3x2).
Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& g) {
  const Eigen::Vector3d a = g.normalized();
  Eigen::Vector3d tmp = std::abs(a.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d b1 = (tmp - a * a.dot(tmp)).normalized();
  const Eigen::Vector3d b2 = a.cross(b1);
  Eigen::Matrix<double, 3, 2> B;
  B << b1, b2;
  return B;
}

}  // namespace

SfmOutput run_sfm_initializer(const InitWindow& window,
                              const std::map<std::uint64_t, Track>& tracks,
                              const std::vector<ImuInterval>& intervals0,
                              const InitializerOptions& options) {
  SfmOutput out;
  const int n = static_cast<int>(window.keyframes.size());
  const int last = n - 1;
  FrameObs obs(n);
  for (const auto& [id, t] : tracks) {
    if (t.size() < 2) continue;
    for (const auto& o : t) obs[o.frame][id] = o.xy;
  }

  // 1. Reference frame l: the first frame with enough correspondences and parallax to the last.
  const double min_parallax = std::tan(options.sfm_min_parallax_deg * M_PI / 180.0);
  int l = -1;
  bool enough_corr = false;
  Eigen::Matrix3d R_rel = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_rel = Eigen::Vector3d::Zero();
  for (int k = 0; k < last && l < 0; ++k) {
    std::vector<cv::Point2d> pk;
    std::vector<cv::Point2d> pl;
    double parallax = 0.0;
    for (const auto& [id, x] : obs[k]) {
      const auto it = obs[last].find(id);
      if (it == obs[last].end()) continue;
      pk.emplace_back(x.x(), x.y());
      pl.emplace_back(it->second.x(), it->second.y());
      parallax += (x - it->second).norm();
    }
    if (static_cast<int>(pk.size()) < options.sfm_min_correspondences) continue;
    enough_corr = true;
    if (parallax / static_cast<double>(pk.size()) < min_parallax) continue;
    const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
    cv::Mat mask;
    const cv::Mat E = cv::findEssentialMat(pk, pl, K, cv::RANSAC, 0.999,
                                           options.sfm_ransac_threshold, 1000, mask);
    if (E.rows != 3 || E.cols != 3) continue;
    cv::Mat R_cv;
    cv::Mat t_cv;
    const int inliers = cv::recoverPose(E, pk, pl, K, R_cv, t_cv, mask);
    if (inliers < 12) continue;
    cv::cv2eigen(R_cv, R_rel);
    cv::cv2eigen(t_cv, t_rel);
    l = k;
  }
  if (l < 0) {
    out.reason = enough_corr ? InitFailure::kLowExcitation : InitFailure::kTooFewFeatures;
    return out;
  }

  // 2. Global SfM in the camera frame of l.
  std::vector<CamPose> poses(n);
  poses[l].valid = true;
  poses[last].q = Eigen::Quaterniond(R_rel).normalized();
  poses[last].t = t_rel;
  poses[last].valid = true;
  std::map<std::uint64_t, Eigen::Vector3d> points;
  triangulate_pair(l, last, obs, poses, &points);
  for (int k = l + 1; k < last; ++k) {
    if (!pnp(k, obs, points, poses[k - 1], &poses[k])) {
      out.reason = InitFailure::kTooFewFeatures;
      return out;
    }
    triangulate_pair(k, last, obs, poses, &points);
  }
  for (int k = l + 1; k < last; ++k) triangulate_pair(l, k, obs, poses, &points);
  for (int k = l - 1; k >= 0; --k) {
    if (!pnp(k, obs, points, poses[k + 1], &poses[k])) {
      out.reason = InitFailure::kTooFewFeatures;
      return out;
    }
    triangulate_pair(k, l, obs, poses, &points);
  }
  for (const auto& [id, t] : tracks) {
    if (t.size() < 2 || points.count(id)) continue;
    Eigen::Vector3d X;
    if (triangulate_two(poses[t.front().frame], t.front().xy, poses[t.back().frame], t.back().xy,
                        &X))
      points[id] = X;
  }
  bundle_adjust(l, last, obs, &poses, &points, options.sfm_ba_iterations);

  // Camera -> reference rotations, camera centres, body rotations in the reference frame.
  const Eigen::Matrix3d R_b_c = window.T_b_c.linear();
  const Eigen::Vector3d p_b_c = window.T_b_c.translation();
  std::vector<Eigen::Matrix3d> R_r_b(n);
  std::vector<Eigen::Vector3d> c(n);
  for (int k = 0; k < n; ++k) {
    const Eigen::Matrix3d R_r_c = poses[k].q.toRotationMatrix().transpose();
    c[k] = -R_r_c * poses[k].t;
    R_r_b[k] = R_r_c * R_b_c.transpose();
    if (!R_r_b[k].allFinite() || !c[k].allFinite()) {
      out.reason = InitFailure::kNotConverged;
      return out;
    }
  }

  // 3. Gyro bias: J bg = 2 vec(gamma^-1 q_vis) in least squares.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int k = 0; k < last; ++k) {
    const Eigen::Quaterniond q_vis(R_r_b[k].transpose() * R_r_b[k + 1]);
    const Eigen::Quaterniond d = intervals0[k].gamma.conjugate() * q_vis.normalized();
    const Eigen::Matrix3d& J = intervals0[k].dgamma_dbg;
    A += J.transpose() * J;
    const Eigen::Vector3d dv = d.w() < 0 ? Eigen::Vector3d(-d.vec()) : Eigen::Vector3d(d.vec());
    b += J.transpose() * (2.0 * dv);
  }
  out.bg = A.ldlt().solve(b);
  if (!out.bg.allFinite() || out.bg.norm() > options.max_gyro_bias) {
    out.reason = InitFailure::kNotConverged;
    return out;
  }
  const auto intervals = make_intervals(window, out.bg);

  // 4. LinearAlignment: unknowns [v^b_0 .. v^b_{n-1}, G (or w on the tangent plane), s].
  auto solve_alignment = [&](bool refine, const Eigen::Vector3d& G0, Eigen::VectorXd* x) {
    const int ng = refine ? 2 : 3;
    const int dim = 3 * n + ng + 1;
    const Eigen::Matrix<double, 3, 2> Bt = tangent_basis(G0);
    Eigen::MatrixXd N = Eigen::MatrixXd::Zero(dim, dim);
    Eigen::VectorXd r = Eigen::VectorXd::Zero(dim);
    for (int k = 0; k < last; ++k) {
      const double dt = intervals[k].dt;
      const Eigen::Matrix3d Rk_T = R_r_b[k].transpose();
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6, dim);
      Eigen::Matrix<double, 6, 1> z;
      Eigen::Matrix<double, 6, 3> HG;
      H.block<3, 3>(0, 3 * k) = -dt * Eigen::Matrix3d::Identity();
      HG.topRows<3>() = 0.5 * dt * dt * Rk_T;
      H.block<3, 1>(0, dim - 1) = Rk_T * (c[k + 1] - c[k]);
      z.head<3>() = intervals[k].alpha + Rk_T * (R_r_b[k + 1] - R_r_b[k]) * p_b_c;
      H.block<3, 3>(3, 3 * k) = -Eigen::Matrix3d::Identity();
      H.block<3, 3>(3, 3 * (k + 1)) = Rk_T * R_r_b[k + 1];
      HG.bottomRows<3>() = dt * Rk_T;
      z.tail<3>() = intervals[k].beta;
      if (refine) {
        H.block<6, 2>(0, 3 * n) = HG * Bt;
        z -= HG * G0;
      } else {
        H.block<6, 3>(0, 3 * n) = HG;
      }
      N += H.transpose() * H;
      r += H.transpose() * z;
    }
    Eigen::LDLT<Eigen::MatrixXd> ldlt(N);
    if (ldlt.info() != Eigen::Success) return false;
    *x = ldlt.solve(r);
    if (!x->allFinite()) return false;
    return true;
  };
  Eigen::VectorXd x;
  if (!solve_alignment(false, Eigen::Vector3d::UnitZ(), &x)) {
    out.reason = InitFailure::kNotConverged;
    return out;
  }
  out.vg.G_unconstrained = x.segment<3>(3 * n);
  out.vg.scale_unconstrained = x(3 * n + 3);
  if (!(out.vg.scale_unconstrained > 0.0)) {
    out.reason = InitFailure::kImplausibleScale;
    return out;
  }
  if (std::abs(out.vg.G_unconstrained.norm() - window.g_norm) > options.max_gravity_error) {
    out.reason = InitFailure::kImplausibleGravity;
    return out;
  }
  // 5. Gravity refinement on the sphere |G| = g_norm.
  Eigen::Vector3d G = window.g_norm * out.vg.G_unconstrained.normalized();
  for (int it = 0; it < 4; ++it) {
    if (!solve_alignment(true, G, &x)) {
      out.reason = InitFailure::kNotConverged;
      return out;
    }
    G = window.g_norm * (G + tangent_basis(G) * x.segment<2>(3 * n)).normalized();
  }
  const double s = x(3 * n + 2);
  if (!(s > 0.0)) {
    out.reason = InitFailure::kImplausibleScale;
    return out;
  }

  // 6. Express everything in the first body frame b0.
  const Eigen::Matrix3d R_0_r = R_r_b[0].transpose();
  out.R_0k.resize(n);
  out.vg.p_b0.resize(n);
  out.vg.v_b0.resize(n);
  const Eigen::Vector3d p_r_b0 = s * c[0] - R_r_b[0] * p_b_c;
  for (int k = 0; k < n; ++k) {
    out.R_0k[k] = R_0_r * R_r_b[k];
    out.vg.p_b0[k] = R_0_r * (s * c[k] - R_r_b[k] * p_b_c - p_r_b0);
    out.vg.v_b0[k] = R_0_r * R_r_b[k] * x.segment<3>(3 * k);
  }
  out.vg.G = R_0_r * G;
  out.vg.G_unconstrained = R_0_r * out.vg.G_unconstrained;
  out.vg.scale = s;
  out.vg.num_features = static_cast<int>(points.size());
  out.vg.reason = InitFailure::kNone;
  out.reason = InitFailure::kNone;
  return out;
}

}  // namespace vins::initial
