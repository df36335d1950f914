// Synthetic initialization windows for the initializer tests: a smooth analytic trajectory,
// random landmarks in front of the camera, exact bearings (optional pixel noise), IMU samples
// at 200 Hz from the analytic angular velocity and specific force (optional noise, known bias).
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/imu_preintegration.h"
#include "factors/rotation.h"
#include "initial/init_window.h"

namespace vins::initial::synth {

/// What to generate.
struct SyntheticSpec {
  int keyframes = 10;              ///< keyframes in the window
  double interval_s = 0.22;        ///< keyframe spacing [s]
  double t0_s = 1.0;               ///< time of the first keyframe [s]
  double motion_scale = 1.0;       ///< 0: static body, 1: full excitation
  bool constant_velocity = false;  ///< straight line at constant speed, no rotation
  int landmarks = 300;             ///< landmarks in the scene
  double pixel_noise_px = 0.0;     ///< bearing noise (sigma, at f = 460 px)
  bool imu_noise = false;          ///< add white IMU noise at the noise densities
  Eigen::Vector3d bg = Eigen::Vector3d(0.02, -0.015, 0.01);  ///< true gyro bias [rad/s]
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();              ///< true accelerometer bias [m/s^2]
  unsigned seed = 7;                                         ///< random seed
};

/// The noisy spec of the accuracy tests: 1 px bearing noise, IMU noise, the given seed.
inline SyntheticSpec noisy_spec(unsigned seed) {
  SyntheticSpec spec;
  spec.seed = seed;
  spec.pixel_noise_px = 1.0;
  spec.imu_noise = true;
  return spec;
}

/// The generated window and the truth.
struct SyntheticWindow {
  InitWindow window;                     ///< initializer input
  std::vector<factors::NavState> truth;  ///< true body states at the keyframes (world z up)
};

/// Analytic motion: position, velocity, acceleration, rotation, body angular velocity.
class SyntheticMotion {
 public:
  SyntheticMotion(double scale, bool constant_velocity) : s_(scale), cv_(constant_velocity) {
    R_base_ << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // body z (camera forward) -> world x
  }
  void at(double t, Eigen::Vector3d* p, Eigen::Vector3d* v, Eigen::Vector3d* a, Eigen::Matrix3d* R,
          Eigen::Vector3d* w_b) const {
    if (cv_) {
      *p = Eigen::Vector3d(0.1 * t, 0.4 * t, 0.05 * t);
      *v = Eigen::Vector3d(0.1, 0.4, 0.05);
      a->setZero();
      *R = R_base_;
      w_b->setZero();
      return;
    }
    const Eigen::Vector3d A(0.6 * s_, 0.5 * s_, 0.3 * s_);
    const Eigen::Vector3d W(1.3, 1.7, 2.1);
    const Eigen::Vector3d P(0.0, 0.5, 1.0);
    for (int i = 0; i < 3; ++i) {
      (*p)(i) = A(i) * std::sin(W(i) * t + P(i));
      (*v)(i) = A(i) * W(i) * std::cos(W(i) * t + P(i));
      (*a)(i) = -A(i) * W(i) * W(i) * std::sin(W(i) * t + P(i));
    }
    const Eigen::Vector3d B(0.25 * s_, 0.2 * s_, 0.3 * s_);
    const Eigen::Vector3d U(0.9, 1.4, 1.1);
    Eigen::Vector3d phi;
    Eigen::Vector3d phi_dot;
    for (int i = 0; i < 3; ++i) {
      phi(i) = B(i) * std::sin(U(i) * t);
      phi_dot(i) = B(i) * U(i) * std::cos(U(i) * t);
    }
    *R = R_base_ * factors::exp_so3(phi);
    *w_b = factors::right_jacobian(phi) * phi_dot;
  }

 private:
  double s_;
  bool cv_;
  Eigen::Matrix3d R_base_;
};

/// EuRoC-like camera extrinsic (cam0 T_BS, orthonormalized).
inline Eigen::Isometry3d euroc_T_b_c() {
  Eigen::Matrix3d R;
  R << 0.0148655429818, -0.999880929698, 0.00414029679422, 0.999557249008, 0.0149672133247,
      0.025715529948, -0.0257744366974, 0.00375618835797, 0.999660727178;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(-0.0216401454975, -0.064676986768, 0.00981073058949);
  return T;
}

/// Builds a synthetic window (deterministic for a given spec).
inline SyntheticWindow make_synthetic_window(const SyntheticSpec& spec) {
  std::mt19937 rng(spec.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const SyntheticMotion motion(spec.motion_scale, spec.constant_velocity);
  const double g = 9.81;
  const Eigen::Vector3d G(0.0, 0.0, g);
  factors::ImuNoiseOptions noise;
  noise.g_norm = g;

  SyntheticWindow out;
  out.window.T_b_c = euroc_T_b_c();
  out.window.g_norm = g;
  const Eigen::Matrix3d R_b_c = out.window.T_b_c.linear();
  const Eigen::Vector3d p_b_c = out.window.T_b_c.translation();

  // Landmarks in front of the camera (world +x).
  std::vector<Eigen::Vector3d> L;
  for (int i = 0; i < spec.landmarks; ++i) {
    L.emplace_back(4.0 + 4.0 * uni(rng), -4.0 + 8.0 * uni(rng), -2.5 + 5.0 * uni(rng));
  }

  // IMU samples at 200 Hz covering the window.
  const std::int64_t dt_ns = 5000000;
  const std::int64_t t_first = static_cast<std::int64_t>(std::llround(spec.t0_s * 1e9));
  const std::int64_t interval_ns = static_cast<std::int64_t>(std::llround(spec.interval_s * 1e9));
  const std::int64_t t_last = t_first + interval_ns * (spec.keyframes - 1);
  std::vector<factors::ImuSample> samples;
  const double sd = 1.0 / std::sqrt(1e-9 * static_cast<double>(dt_ns));
  for (std::int64_t t = t_first - 2 * dt_ns; t <= t_last + 2 * dt_ns; t += dt_ns) {
    Eigen::Vector3d p, v, a, w;
    Eigen::Matrix3d R;
    motion.at(1e-9 * static_cast<double>(t), &p, &v, &a, &R, &w);
    factors::ImuSample s;
    s.t_ns = t;
    s.gyr = w + spec.bg;
    s.acc = R.transpose() * (a + G) + spec.ba;
    if (spec.imu_noise) {
      for (int i = 0; i < 3; ++i) {
        s.gyr(i) += noise.gyr_n * sd * gauss(rng);
        s.acc(i) += noise.acc_n * sd * gauss(rng);
      }
    }
    samples.push_back(s);
  }

  for (int k = 0; k < spec.keyframes; ++k) {
    const std::int64_t t = t_first + interval_ns * k;
    Eigen::Vector3d p, v, a, w;
    Eigen::Matrix3d R;
    motion.at(1e-9 * static_cast<double>(t), &p, &v, &a, &R, &w);
    factors::NavState s;
    s.t_ns = t;
    s.p_w_b = p;
    s.v_w_b = v;
    s.q_w_b = Eigen::Quaterniond(R);
    s.bg = spec.bg;
    s.ba = spec.ba;
    out.truth.push_back(s);
    InitKeyframe kf;
    kf.t_ns = t;
    const Eigen::Matrix3d R_w_c = R * R_b_c;
    const Eigen::Vector3d p_w_c = p + R * p_b_c;
    for (int i = 0; i < static_cast<int>(L.size()); ++i) {
      const Eigen::Vector3d pc = R_w_c.transpose() * (L[i] - p_w_c);
      if (pc.z() < 0.5) continue;
      Eigen::Vector2d xy = pc.head<2>() / pc.z();
      if (std::abs(xy.x()) > 0.8 || std::abs(xy.y()) > 0.5) continue;
      if (spec.pixel_noise_px > 0.0) {
        xy += (spec.pixel_noise_px / 460.0) * Eigen::Vector2d(gauss(rng), gauss(rng));
      }
      frontend::FeatureObservation o;
      o.id = static_cast<std::uint64_t>(i);
      o.xy = xy;
      o.uv = Eigen::Vector2d(460.0 * xy.x() + 376.0, 460.0 * xy.y() + 240.0);
      o.track_length = k + 1;
      kf.features.push_back(o);
    }
    out.window.keyframes.push_back(kf);
  }
  for (int k = 0; k + 1 < spec.keyframes; ++k) {
    out.window.preint.push_back(factors::ImuPreintegration::from_samples(
        samples, out.window.keyframes[k].t_ns, out.window.keyframes[k + 1].t_ns, noise,
        Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
  }
  return out;
}

}  // namespace vins::initial::synth
