#include "estimator/feature_manager.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/SVD>

#include "factors/rotation.h"

namespace vins::estimator {

namespace {

Eigen::Vector3d homogeneous(const Eigen::Vector2d& xy) {
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0);
}

}  // namespace

int FeatureManager::add_frame(FrameId frame, const frontend::FrameFeatures& features) {
  int tracked = 0;
  for (const frontend::FeatureObservation& f : features.features) {
    auto it = tracks_.find(f.id);
    if (it == tracks_.end()) {
      Track track;
      track.id = f.id;
      track.first_t_ns = features.t_ns;
      it = tracks_.emplace(f.id, std::move(track)).first;
    } else {
      ++tracked;
    }
    ++it->second.frames_seen;
    it->second.last_t_ns = features.t_ns;
    it->second.observations[frame] =
        TrackObservation{f.xy, Eigen::Vector2d::Zero(), f.capture_delay_s, Eigen::Vector2d::Zero()};
  }
  return tracked;
}

void FeatureManager::predict_velocities(const CameraPoses& T_w_c,
                                        const std::map<FrameId, CameraRates>& rates) {
  for (auto& [id, track] : tracks_) {
    if (track.status != TrackStatus::kTriangulated || T_w_c.count(track.anchor()) == 0) continue;
    const Eigen::Vector3d p_w = world_point(track, T_w_c);
    for (auto& [frame, obs] : track.observations) {
      const auto pose = T_w_c.find(frame);
      const auto rate = rates.find(frame);
      if (pose == T_w_c.end() || rate == rates.end()) continue;
      const Eigen::Vector3d p_c = pose->second.inverse() * p_w;
      const double depth = p_c.z();
      if (!(depth > 1e-6)) continue;
      // A static point in a moving camera: dp/dt = -w x p - v, at the point's projection (at the
      // observed ray the velocity would carry the observation's own noise).
      const Eigen::Vector3d dp = -rate->second.angular.cross(p_c) - rate->second.linear;
      obs.velocity = (dp.head<2>() - p_c.head<2>() / depth * dp.z()) / depth;
      if (obs.capture_delay_s > 0.0) {
        // Rolling shutter: the camera pose at the row's capture, delay d later, is
        // R Exp(w d + alpha d^2 / 2) and c + R (u d + a d^2 / 2) (to second order in d), so the
        // point is at Exp(-w d - alpha d^2 / 2) (p - u d - a d^2 / 2) in it.
        const double d = obs.capture_delay_s;
        const CameraRates& r = rate->second;
        const Eigen::Vector3d turn = r.angular * d + 0.5 * d * d * r.angular_acceleration;
        const Eigen::Vector3d move = r.linear * d + 0.5 * d * d * r.linear_acceleration;
        const Eigen::Vector3d p_row = factors::exp_so3(-turn) * (p_c - move);
        if (p_row.z() > 1e-6) obs.shift = p_row.head<2>() / p_row.z() - p_c.head<2>() / depth;
      }
    }
  }
}

ParallaxStats FeatureManager::parallax(FrameId a, FrameId b, const Eigen::Matrix3d& R_ca_cb,
                                       bool angular) const {
  ParallaxStats stats;
  double sum = 0.0;
  for (const auto& [id, track] : tracks_) {
    auto ia = track.observations.find(a);
    if (ia == track.observations.end()) continue;
    auto ib = track.observations.find(b);
    if (ib == track.observations.end()) continue;
    const Eigen::Vector3d f = R_ca_cb * homogeneous(ib->second.xy);
    if (angular) {
      const Eigen::Vector3d ray = homogeneous(ia->second.xy);
      sum += std::atan2(ray.cross(f).norm(), ray.dot(f));
    } else {
      if (f.z() <= 1e-9) continue;
      sum += (ia->second.xy - f.head<2>() / f.z()).norm();
    }
    ++stats.common;
  }
  if (stats.common > 0) stats.mean_parallax = sum / stats.common;
  return stats;
}

void FeatureManager::remove_frame(FrameId frame, const CameraPoses& T_w_c,
                                  std::vector<Landmark>* retired) {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    Track& track = it->second;
    auto obs = track.observations.find(frame);
    if (obs == track.observations.end()) {
      ++it;
      continue;
    }
    const bool was_anchor = obs == track.observations.begin();
    Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
    bool have_point = false;
    if (was_anchor && track.status == TrackStatus::kTriangulated && T_w_c.count(frame) > 0) {
      p_w = world_point(track, T_w_c);
      have_point = true;
    }
    track.observations.erase(obs);
    if (track.observations.empty()) {
      if (have_point && retired != nullptr) retired->push_back(landmark_at(track, p_w));
      it = tracks_.erase(it);
      continue;
    }
    if (was_anchor) {
      auto pose = T_w_c.find(track.anchor());
      if (have_point && pose != T_w_c.end()) {
        const double depth = (pose->second.inverse() * p_w).z();
        if (depth > 1e-6) {
          track.inv_depth = 1.0 / depth;
        } else {
          track.status = TrackStatus::kUninitialized;
        }
      } else {
        track.status = TrackStatus::kUninitialized;
      }
    }
    ++it;
  }
}

std::optional<Landmark> FeatureManager::landmark(const Track& track,
                                                 const CameraPoses& T_w_c) const {
  if (track.status != TrackStatus::kTriangulated || T_w_c.count(track.anchor()) == 0)
    return std::nullopt;
  return landmark_at(track, world_point(track, T_w_c));
}

Landmark FeatureManager::landmark_at(const Track& track, const Eigen::Vector3d& p_w) {
  return Landmark{track.id, p_w, track.frames_seen, track.first_t_ns, track.last_t_ns};
}

Eigen::Matrix2d angular_metric(const Eigen::Vector2d& xy) {
  const double rho = xy.norm();
  if (rho < 1e-9) return Eigen::Matrix2d::Identity();
  const Eigen::Vector2d radial = xy / rho;
  const Eigen::Matrix2d along = radial * radial.transpose();
  return along / (1.0 + rho * rho) + (std::atan(rho) / rho) * (Eigen::Matrix2d::Identity() - along);
}

bool triangulate_point(const std::vector<Eigen::Vector2d>& xy,
                       const std::vector<Eigen::Isometry3d>& T_w_c, Eigen::Vector3d* p_w) {
  if (xy.size() < 2 || xy.size() != T_w_c.size()) return false;
  Eigen::MatrixXd A(2 * xy.size(), 4);
  for (std::size_t k = 0; k < xy.size(); ++k) {
    const Eigen::Isometry3d T_c_w = T_w_c[k].inverse();
    Eigen::Matrix<double, 3, 4> P;
    P.leftCols<3>() = T_c_w.linear();
    P.col(3) = T_c_w.translation();
    A.row(2 * k) = xy[k].x() * P.row(2) - P.row(0);
    A.row(2 * k + 1) = xy[k].y() * P.row(2) - P.row(1);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return false;
  *p_w = h.head<3>() / h(3);
  return true;
}

int FeatureManager::triangulate(const CameraPoses& T_w_c, const TriangulationOptions& options) {
  const double min_cos = std::cos(options.min_ray_angle_deg * M_PI / 180.0);
  int count = 0;
  for (auto& [id, track] : tracks_) {
    if (track.status == TrackStatus::kTriangulated) continue;
    if (static_cast<int>(track.observations.size()) < options.min_observations) continue;
    auto anchor_pose = T_w_c.find(track.anchor());
    if (anchor_pose == T_w_c.end()) continue;
    std::vector<Eigen::Vector2d> xy;
    std::vector<Eigen::Isometry3d> poses;
    const Eigen::Vector3d ray_anchor =
        (anchor_pose->second.linear() * homogeneous(track.observations.begin()->second.at_frame()))
            .normalized();
    double best_cos = 1.0;
    for (const auto& [frame, obs] : track.observations) {
      auto pose = T_w_c.find(frame);
      if (pose == T_w_c.end()) continue;
      xy.push_back(obs.at_frame());
      poses.push_back(pose->second);
      const Eigen::Vector3d ray =
          (pose->second.linear() * homogeneous(obs.at_frame())).normalized();
      best_cos = std::min(best_cos, ray.dot(ray_anchor));
    }
    if (static_cast<int>(xy.size()) < options.min_observations || best_cos > min_cos) continue;
    Eigen::Vector3d p_w;
    if (!triangulate_point(xy, poses, &p_w)) continue;
    bool in_front = true;
    for (const Eigen::Isometry3d& pose : poses) {
      if ((pose.inverse() * p_w).z() < options.min_depth_m) in_front = false;
    }
    const double depth = (anchor_pose->second.inverse() * p_w).z();
    if (!in_front || depth > options.max_depth_m) continue;
    track.inv_depth = 1.0 / depth;
    track.status = TrackStatus::kTriangulated;
    ++count;
  }
  return count;
}

bool FeatureManager::set_world_point(std::uint64_t id, const Eigen::Vector3d& p_w,
                                     const CameraPoses& T_w_c, double min_depth_m) {
  auto it = tracks_.find(id);
  if (it == tracks_.end()) return false;
  auto pose = T_w_c.find(it->second.anchor());
  if (pose == T_w_c.end()) return false;
  const double depth = (pose->second.inverse() * p_w).z();
  if (!(depth > min_depth_m)) return false;
  it->second.inv_depth = 1.0 / depth;
  it->second.status = TrackStatus::kTriangulated;
  return true;
}

Eigen::Vector3d FeatureManager::world_point(const Track& track, const CameraPoses& T_w_c) const {
  const Eigen::Vector3d p_c =
      homogeneous(track.observations.begin()->second.at_frame()) / track.inv_depth;
  return T_w_c.at(track.anchor()) * p_c;
}

double FeatureManager::reprojection_error(const Track& track, const CameraPoses& T_w_c,
                                          bool angular) const {
  const Eigen::Vector3d p_w = world_point(track, T_w_c);
  double sum = 0.0;
  int n = 0;
  for (const auto& [frame, obs] : track.observations) {
    auto pose = T_w_c.find(frame);
    if (pose == T_w_c.end()) continue;
    const Eigen::Vector3d p_c = pose->second.inverse() * p_w;
    if (p_c.z() <= 1e-9) return std::numeric_limits<double>::infinity();
    const Eigen::Vector2d error = p_c.head<2>() / p_c.z() - obs.at_frame();
    sum += angular ? (angular_metric(obs.at_frame()) * error).norm() : error.norm();
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

std::vector<std::uint64_t> FeatureManager::remove_outliers(const CameraPoses& T_w_c,
                                                           double max_error, double min_depth_m,
                                                           bool angular) {
  std::vector<std::uint64_t> removed;
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    const Track& track = it->second;
    if (track.status != TrackStatus::kTriangulated || T_w_c.count(track.anchor()) == 0) {
      ++it;
      continue;
    }
    const bool bad_depth = !(track.inv_depth > 0.0) || 1.0 / track.inv_depth < min_depth_m;
    if (bad_depth || reprojection_error(track, T_w_c, angular) > max_error) {
      removed.push_back(it->first);
      it = tracks_.erase(it);
    } else {
      ++it;
    }
  }
  return removed;
}

void FeatureManager::set_inverse_depth(std::uint64_t id, double inv_depth) {
  auto it = tracks_.find(id);
  if (it != tracks_.end()) it->second.inv_depth = inv_depth;
}

void FeatureManager::reset_depth(std::uint64_t id) {
  auto it = tracks_.find(id);
  if (it != tracks_.end()) it->second.status = TrackStatus::kUninitialized;
}

int FeatureManager::num_triangulated() const {
  int n = 0;
  for (const auto& [id, track] : tracks_) n += track.status == TrackStatus::kTriangulated ? 1 : 0;
  return n;
}

int FeatureManager::num_observed_in(FrameId frame) const {
  int n = 0;
  for (const auto& [id, track] : tracks_) n += track.observations.count(frame) > 0 ? 1 : 0;
  return n;
}

int FeatureManager::num_triangulated_in(FrameId frame) const {
  int n = 0;
  for (const auto& [id, track] : tracks_) {
    n += track.status == TrackStatus::kTriangulated && track.observations.count(frame) > 0 ? 1 : 0;
  }
  return n;
}

}  // namespace vins::estimator
