// Synthetic visual-inertial data generated directly in the tests: an analytic trajectory,
// random landmarks around it, exact normalized observations plus noise, IMU at 200 Hz.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/imu_options.h"
#include "factors/imu_types.h"
#include "factors/nav_state.h"
#include "frontend/frame_features.h"

namespace vins::estimator::testing {

/// Scene parameters.
struct SceneOptions {
  double duration_s = 10.0;         ///< length of the sequence [s]
  double imu_rate_hz = 200.0;       ///< IMU rate [Hz]
  double camera_rate_hz = 20.0;     ///< camera rate [Hz]
  double camera_offset_s = 0.0025;  ///< first image time [s] (off the IMU grid)
  int num_landmarks = 1000;         ///< landmarks on a shell around the trajectory
  double pixel_noise = 0.5;         ///< image noise [px]
  double focal_px = 460.0;          ///< focal length used to scale the pixel noise [px]
  double acc_sigma = 2.0e-3 * std::sqrt(200.0);  ///< discrete accelerometer noise [m/s^2]
  double gyr_sigma = 1.7e-4 * std::sqrt(200.0);  ///< discrete gyroscope noise [rad/s]
  Eigen::Vector3d ba{0.05, -0.03, 0.08};         ///< accelerometer bias [m/s^2]
  Eigen::Vector3d bg{0.002, -0.003, 0.001};      ///< gyroscope bias [rad/s]
  double g_norm = 9.81;                          ///< gravity [m/s^2]
  unsigned seed = 7;                             ///< random seed
};

/// The estimator's IMU noise model for a scene: the white-noise densities the scene's samples
/// were drawn with (sigma / sqrt(rate)), and random-walk densities wide enough for its constant
/// biases.
inline factors::ImuNoiseOptions imu_noise_for(const SceneOptions& o) {
  factors::ImuNoiseOptions noise;
  noise.acc_n = o.acc_sigma / std::sqrt(o.imu_rate_hz);
  noise.gyr_n = o.gyr_sigma / std::sqrt(o.imu_rate_hz);
  noise.acc_w = 3.0e-3;
  noise.gyr_w = 2.0e-5;
  noise.g_norm = o.g_norm;
  return noise;
}

/// Analytic figure-eight-like motion with yaw, pitch and roll oscillations.
struct Trajectory {
  static constexpr double kW = 2.0 * M_PI / 8.0;

  Eigen::Vector3d p(double t) const {
    return {2.0 * std::cos(kW * t), 1.0 * std::sin(2.0 * kW * t), 0.3 * std::sin(3.0 * kW * t)};
  }
  Eigen::Vector3d v(double t) const {
    return {-2.0 * kW * std::sin(kW * t), 2.0 * kW * std::cos(2.0 * kW * t),
            0.9 * kW * std::cos(3.0 * kW * t)};
  }
  Eigen::Vector3d a(double t) const {
    return {-2.0 * kW * kW * std::cos(kW * t), -4.0 * kW * kW * std::sin(2.0 * kW * t),
            -2.7 * kW * kW * std::sin(3.0 * kW * t)};
  }
  // ZYX Euler angles and rates.
  Eigen::Vector3d euler(double t) const {  // roll, pitch, yaw
    return {0.10 * std::sin(1.7 * t + 0.3), 0.15 * std::sin(1.1 * t), 0.6 * std::sin(0.5 * t)};
  }
  Eigen::Vector3d euler_rate(double t) const {
    return {0.17 * std::cos(1.7 * t + 0.3), 0.165 * std::cos(1.1 * t), 0.3 * std::cos(0.5 * t)};
  }
  Eigen::Matrix3d R(double t) const {
    const Eigen::Vector3d e = euler(t);
    return (Eigen::AngleAxisd(e.z(), Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(e.x(), Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
  }
  /// Angular velocity in the body frame [rad/s].
  Eigen::Vector3d omega_b(double t) const {
    const Eigen::Vector3d e = euler(t), de = euler_rate(t);
    const Eigen::Matrix3d Rx =
        Eigen::AngleAxisd(e.x(), Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Matrix3d Ry =
        Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()).toRotationMatrix();
    return Rx.transpose() * Ry.transpose() * Eigen::Vector3d(0, 0, de.z()) +
           Rx.transpose() * Eigen::Vector3d(0, de.y(), 0) + Eigen::Vector3d(de.x(), 0, 0);
  }
  factors::NavState state(double t, const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) const {
    factors::NavState s;
    s.t_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    s.p_w_b = p(t);
    s.q_w_b = Eigen::Quaterniond(R(t));
    s.v_w_b = v(t);
    s.ba = ba;
    s.bg = bg;
    return s;
  }
};

/// A generated sequence.
struct Scene {
  std::vector<factors::ImuSample> imu;
  std::vector<frontend::FrameFeatures> frames;
  std::vector<factors::NavState> truth;  ///< per frame
  /// The world points; feature id = 1000 * index + the visit (a point seen again is a new id).
  std::vector<Eigen::Vector3d> landmarks;
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  factors::ImuNoiseOptions noise;  ///< the estimator's noise model matching the samples
};

/// Camera looking along body x (camera z = body x, camera x = -body y, camera y = -body z),
/// slightly offset from the IMU.
inline Eigen::Isometry3d default_T_b_c() {
  Eigen::Matrix3d R_b_c;
  R_b_c << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_b_c * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.05, -0.02, 0.01);
  return T;
}

inline Scene make_scene(const SceneOptions& o) {
  Scene scene;
  scene.T_b_c = default_T_b_c();
  scene.noise = imu_noise_for(o);
  const Trajectory traj;
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);

  const Eigen::Vector3d G(0, 0, o.g_norm);
  const int n_imu = static_cast<int>(std::floor(o.duration_s * o.imu_rate_hz)) + 1;
  for (int k = 0; k < n_imu; ++k) {
    const double t = k / o.imu_rate_hz;
    factors::ImuSample s;
    s.t_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    const Eigen::Vector3d noise_a(n01(rng), n01(rng), n01(rng));
    const Eigen::Vector3d noise_g(n01(rng), n01(rng), n01(rng));
    s.acc = traj.R(t).transpose() * (traj.a(t) + G) + o.ba + o.acc_sigma * noise_a;
    s.gyr = traj.omega_b(t) + o.bg + o.gyr_sigma * noise_g;
    scene.imu.push_back(s);
  }

  std::vector<Eigen::Vector3d> landmarks;
  for (int i = 0; i < o.num_landmarks; ++i) {
    const double az = 2.0 * M_PI * u01(rng);
    const double el = (u01(rng) - 0.5) * 1.2;
    const double r = 6.0 + 4.0 * u01(rng);
    landmarks.emplace_back(r * std::cos(el) * std::cos(az), r * std::cos(el) * std::sin(az),
                           r * std::sin(el));
  }

  scene.landmarks = landmarks;
  std::vector<int> visit(landmarks.size(), 0);
  std::vector<bool> visible(landmarks.size(), false);
  std::vector<int> length(landmarks.size(), 0);
  const double sigma_xy = o.pixel_noise / o.focal_px;
  for (int f = 0;; ++f) {
    const double t = o.camera_offset_s + f / o.camera_rate_hz;
    if (t > o.duration_s - 0.01) break;
    const factors::NavState truth = traj.state(t, o.ba, o.bg);
    Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();
    T_w_b.linear() = traj.R(t);
    T_w_b.translation() = traj.p(t);
    const Eigen::Isometry3d T_c_w = (T_w_b * scene.T_b_c).inverse();
    frontend::FrameFeatures frame;
    frame.t_ns = truth.t_ns;
    for (std::size_t i = 0; i < landmarks.size(); ++i) {
      const Eigen::Vector3d p_c = T_c_w * landmarks[i];
      const bool in_view =
          p_c.z() > 0.5 && std::abs(p_c.x() / p_c.z()) < 0.75 && std::abs(p_c.y() / p_c.z()) < 0.5;
      if (!in_view) {
        visible[i] = false;
        continue;
      }
      if (!visible[i]) {
        visible[i] = true;
        ++visit[i];
        length[i] = 0;
      }
      ++length[i];
      frontend::FeatureObservation obs;
      obs.id = static_cast<std::uint64_t>(i) * 1000u + static_cast<std::uint64_t>(visit[i]);
      obs.xy = p_c.head<2>() / p_c.z() + sigma_xy * Eigen::Vector2d(n01(rng), n01(rng));
      obs.uv = o.focal_px * obs.xy;
      obs.track_length = length[i];
      frame.features.push_back(obs);
    }
    scene.frames.push_back(frame);
    scene.truth.push_back(truth);
  }
  return scene;
}

/// RMSE of positions after the best rigid (SE3) alignment of estimate onto truth [m].
inline double ate_rmse_se3(const std::vector<Eigen::Vector3d>& est,
                           const std::vector<Eigen::Vector3d>& gt) {
  const std::size_t n = est.size();
  Eigen::Vector3d me = Eigen::Vector3d::Zero(), mg = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    me += est[k];
    mg += gt[k];
  }
  me /= static_cast<double>(n);
  mg /= static_cast<double>(n);
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (std::size_t k = 0; k < n; ++k) S += (gt[k] - mg) * (est[k] - me).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
  const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
  double sum = 0.0;
  for (std::size_t k = 0; k < n; ++k) sum += (R * (est[k] - me) + mg - gt[k]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(n));
}

}  // namespace vins::estimator::testing
