#include "initial/window_data.h"

#include <Eigen/Eigenvalues>

namespace vins::initial {

namespace {

ImuInterval interval_of(double dt, const Eigen::Vector3d& alpha, const Eigen::Vector3d& beta,
                        const Eigen::Quaterniond& gamma,
                        const factors::ImuPreintegration::Matrix15& J) {
  ImuInterval in;
  in.dt = dt;
  in.alpha = alpha;
  in.beta = beta;
  in.gamma = gamma.normalized();
  in.dalpha_dbg = J.block<3, 3>(0, 12);
  in.dgamma_dbg = J.block<3, 3>(3, 12);
  in.dbeta_dbg = J.block<3, 3>(6, 12);
  in.dalpha_dba = J.block<3, 3>(0, 9);
  in.dbeta_dba = J.block<3, 3>(6, 9);
  return in;
}

}  // namespace

ImuInterval make_interval(const factors::ImuPreintegration& p) {
  return interval_of(p.dt_s(), p.alpha(), p.beta(), p.gamma(), p.jacobian());
}

std::vector<ImuInterval> make_intervals(const InitWindow& window, const Eigen::Vector3d& bg) {
  std::vector<ImuInterval> out;
  out.reserve(window.preint.size());
  for (const auto& p : window.preint) {
    if (bg.isZero(0.0)) {
      out.push_back(make_interval(p));
    } else {
      const factors::ImuPreintegration::Deltas d = p.deltas_at(Eigen::Vector3d::Zero(), bg);
      out.push_back(interval_of(d.dt_s, d.alpha, d.beta, d.gamma, d.jacobian));
    }
  }
  return out;
}

std::map<std::uint64_t, Track> make_tracks(const InitWindow& window) {
  const Eigen::Matrix3d R_b_c = window.T_b_c.linear();
  std::map<std::uint64_t, Track> tracks;
  for (int k = 0; k < static_cast<int>(window.keyframes.size()); ++k) {
    for (const auto& f : window.keyframes[k].features) {
      Track& t = tracks[f.id];
      if (!t.empty() && t.back().frame == k) continue;  // duplicate id in one image
      TrackObs o;
      o.frame = k;
      o.xy = f.xy;
      o.bearing_b = R_b_c * Eigen::Vector3d(f.xy.x(), f.xy.y(), 1.0).normalized();
      t.push_back(o);
    }
  }
  return tracks;
}

std::vector<double> relative_times(const InitWindow& window) {
  std::vector<double> t;
  t.reserve(window.keyframes.size());
  for (const auto& kf : window.keyframes) {
    t.push_back(1e-9 * static_cast<double>(kf.t_ns - window.keyframes.front().t_ns));
  }
  return t;
}

std::vector<Eigen::Matrix3d> chain_rotations(const std::vector<ImuInterval>& intervals) {
  std::vector<Eigen::Matrix3d> R(intervals.size() + 1, Eigen::Matrix3d::Identity());
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (std::size_t k = 0; k < intervals.size(); ++k) {
    q = (q * intervals[k].gamma).normalized();
    R[k + 1] = q.toRotationMatrix();
  }
  return R;
}

bool triangulate_rays(const std::vector<Eigen::Vector3d>& centres,
                      const std::vector<Eigen::Vector3d>& directions, Eigen::Vector3d* point) {
  if (centres.size() < 2 || centres.size() != directions.size()) return false;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const Eigen::Matrix3d P =
        Eigen::Matrix3d::Identity() - directions[i] * directions[i].transpose();
    A += P;
    b += P * centres[i];
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
  // Smallest eigenvalue ~ sum of squared sines of the ray angles to the mean direction.
  if (!(es.eigenvalues()(0) > 1e-6)) return false;
  const Eigen::Vector3d X = A.ldlt().solve(b);
  for (std::size_t i = 0; i < centres.size(); ++i) {
    if (directions[i].dot(X - centres[i]) <= 0.0) return false;
  }
  *point = X;
  return true;
}

}  // namespace vins::initial
