#include "factors/imu_preintegration.h"

#include <stdexcept>
#include <string>

#include "factors/rotation.h"

namespace vins::factors {

namespace {
constexpr double kNsToS = 1e-9;
}

ImuSample interpolate_sample(const ImuSample& a, const ImuSample& b, std::int64_t t_ns) {
  if (t_ns == a.t_ns) {
    return a;
  }
  if (t_ns == b.t_ns) {
    return b;
  }
  const double s = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  ImuSample out;
  out.t_ns = t_ns;
  out.gyr = (1.0 - s) * a.gyr + s * b.gyr;
  out.acc = (1.0 - s) * a.acc + s * b.acc;
  return out;
}

ImuPreintegration::ImuPreintegration(const ImuNoiseOptions& noise, const Eigen::Vector3d& ba_lin,
                                     const Eigen::Vector3d& bg_lin, const ImuSample& first)
    : noise_(noise), ba_lin_(ba_lin), bg_lin_(bg_lin), samples_{first} {
  const std::vector<std::string> errors = noise.validate();
  if (!errors.empty()) {
    throw std::invalid_argument("ImuPreintegration: invalid noise options: " + errors.front());
  }
}

void ImuPreintegration::reset() {
  dt_s_ = 0.0;
  alpha_.setZero();
  beta_.setZero();
  gamma_.setIdentity();
  jacobian_.setIdentity();
  covariance_.setZero();
}

void ImuPreintegration::add(const ImuSample& s) {
  if (s.t_ns <= samples_.back().t_ns) {
    throw std::invalid_argument("ImuPreintegration::add: sample at " + std::to_string(s.t_ns) +
                                " ns is not after the last one at " +
                                std::to_string(samples_.back().t_ns) + " ns");
  }
  step(samples_.back(), s, true);
  samples_.push_back(s);
}

void ImuPreintegration::step(const ImuSample& s0, const ImuSample& s1, bool with_covariance) {
  const double dt = static_cast<double>(s1.t_ns - s0.t_ns) * kNsToS;
  const double dt2 = dt * dt;
  const Eigen::Vector3d w = 0.5 * (s0.gyr + s1.gyr) - bg_lin_;
  const Eigen::Vector3d wdt = w * dt;
  const Eigen::Matrix3d R0 = gamma_.toRotationMatrix();
  const Eigen::Quaterniond gamma1 = (gamma_ * exp_quat(wdt)).normalized();
  const Eigen::Matrix3d R1 = gamma1.toRotationMatrix();
  const Eigen::Vector3d a0 = s0.acc - ba_lin_;
  const Eigen::Vector3d a1 = s1.acc - ba_lin_;
  const Eigen::Vector3d acc = 0.5 * (R0 * a0 + R1 * a1);

  alpha_ += beta_ * dt + 0.5 * acc * dt2;
  beta_ += acc * dt;
  gamma_ = gamma1;
  dt_s_ = static_cast<double>(s1.t_ns - samples_.front().t_ns) * kNsToS;

  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d dR_T = exp_so3(wdt).transpose();
  const Eigen::Matrix3d Jr = right_jacobian(wdt);
  const Eigen::Matrix3d R0a0 = R0 * skew(a0);
  const Eigen::Matrix3d R1a1 = R1 * skew(a1);

  Matrix15 F = Matrix15::Identity();
  F.block<3, 3>(0, 3) = -0.25 * dt2 * (R0a0 + R1a1 * dR_T);
  F.block<3, 3>(0, 6) = I * dt;
  F.block<3, 3>(0, 9) = -0.25 * dt2 * (R0 + R1);
  F.block<3, 3>(0, 12) = 0.25 * dt2 * dt * R1a1 * Jr;
  F.block<3, 3>(3, 3) = dR_T;
  F.block<3, 3>(3, 12) = -Jr * dt;
  F.block<3, 3>(6, 3) = -0.5 * dt * (R0a0 + R1a1 * dR_T);
  F.block<3, 3>(6, 9) = -0.5 * dt * (R0 + R1);
  F.block<3, 3>(6, 12) = 0.5 * dt2 * R1a1 * Jr;

  jacobian_ = F * jacobian_;
  if (!with_covariance) return;

  Eigen::Matrix<double, 15, 18> V = Eigen::Matrix<double, 15, 18>::Zero();
  V.block<3, 3>(0, 0) = -0.25 * dt2 * R0;
  V.block<3, 3>(0, 3) = 0.125 * dt2 * dt * R1a1 * Jr;
  V.block<3, 3>(0, 6) = -0.25 * dt2 * R1;
  V.block<3, 3>(0, 9) = V.block<3, 3>(0, 3);
  V.block<3, 3>(3, 3) = -0.5 * dt * Jr;
  V.block<3, 3>(3, 9) = V.block<3, 3>(3, 3);
  V.block<3, 3>(6, 0) = -0.5 * dt * R0;
  V.block<3, 3>(6, 3) = 0.25 * dt2 * R1a1 * Jr;
  V.block<3, 3>(6, 6) = -0.5 * dt * R1;
  V.block<3, 3>(6, 9) = V.block<3, 3>(6, 3);
  V.block<3, 3>(9, 12) = I;
  V.block<3, 3>(12, 15) = I;

  const double var_a = 2.0 * noise_.acc_n * noise_.acc_n / dt;
  const double var_g = 2.0 * noise_.gyr_n * noise_.gyr_n / dt;
  Eigen::Matrix<double, 18, 1> q;
  q << Eigen::Vector3d::Constant(var_a), Eigen::Vector3d::Constant(var_g),
      Eigen::Vector3d::Constant(var_a), Eigen::Vector3d::Constant(var_g),
      Eigen::Vector3d::Constant(noise_.acc_w * noise_.acc_w * dt),
      Eigen::Vector3d::Constant(noise_.gyr_w * noise_.gyr_w * dt);

  covariance_ = F * covariance_ * F.transpose() + V * q.asDiagonal() * V.transpose();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
}

ImuPreintegration ImuPreintegration::from_samples(const std::vector<ImuSample>& sorted,
                                                  std::int64_t t0_ns, std::int64_t t1_ns,
                                                  const ImuNoiseOptions& noise,
                                                  const Eigen::Vector3d& ba_lin,
                                                  const Eigen::Vector3d& bg_lin) {
  if (t1_ns < t0_ns) {
    throw std::invalid_argument("ImuPreintegration::from_samples: t1 < t0");
  }
  if (sorted.empty() || sorted.front().t_ns > t0_ns || sorted.back().t_ns < t1_ns) {
    throw std::invalid_argument("ImuPreintegration::from_samples: IMU samples do not cover [" +
                                std::to_string(t0_ns) + ", " + std::to_string(t1_ns) + "] ns");
  }
  // Index of the last sample with t <= t.
  auto last_at_or_before = [&sorted](std::int64_t t) {
    std::size_t lo = 0;
    std::size_t hi = sorted.size();
    while (hi - lo > 1) {
      const std::size_t mid = (lo + hi) / 2;
      if (sorted[mid].t_ns <= t) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    return lo;
  };
  auto sample_at = [&](std::int64_t t) {
    const std::size_t k = last_at_or_before(t);
    if (sorted[k].t_ns == t || k + 1 >= sorted.size()) {
      return sorted[k];
    }
    return interpolate_sample(sorted[k], sorted[k + 1], t);
  };
  ImuPreintegration out(noise, ba_lin, bg_lin, sample_at(t0_ns));
  for (std::size_t k = last_at_or_before(t0_ns) + 1; k < sorted.size() && sorted[k].t_ns < t1_ns;
       ++k) {
    if (sorted[k].t_ns > out.t1_ns()) {
      out.add(sorted[k]);
    }
  }
  if (t1_ns > out.t1_ns()) {
    out.add(sample_at(t1_ns));
  }
  return out;
}

void ImuPreintegration::append(const ImuPreintegration& next) {
  if (next.t0_ns() != t1_ns()) {
    throw std::invalid_argument("ImuPreintegration::append: next interval starts at " +
                                std::to_string(next.t0_ns()) + " ns, expected " +
                                std::to_string(t1_ns()) + " ns");
  }
  for (std::size_t k = 1; k < next.samples_.size(); ++k) {
    add(next.samples_[k]);
  }
}

void ImuPreintegration::repropagate(const Eigen::Vector3d& ba_lin, const Eigen::Vector3d& bg_lin) {
  ba_lin_ = ba_lin;
  bg_lin_ = bg_lin;
  reset();
  for (std::size_t k = 1; k < samples_.size(); ++k) {
    step(samples_[k - 1], samples_[k], true);
  }
}

ImuPreintegration::Deltas ImuPreintegration::deltas_at(const Eigen::Vector3d& ba_lin,
                                                       const Eigen::Vector3d& bg_lin) const {
  ImuPreintegration p = *this;
  p.ba_lin_ = ba_lin;
  p.bg_lin_ = bg_lin;
  p.reset();
  for (std::size_t k = 1; k < samples_.size(); ++k) {
    p.step(samples_[k - 1], samples_[k], false);
  }
  return Deltas{p.dt_s_, p.alpha_, p.beta_, p.gamma_, p.jacobian_};
}

Eigen::Vector3d ImuPreintegration::corrected_alpha(const Eigen::Vector3d& ba,
                                                   const Eigen::Vector3d& bg) const {
  return alpha_ + jacobian_.block<3, 3>(0, 9) * (ba - ba_lin_) +
         jacobian_.block<3, 3>(0, 12) * (bg - bg_lin_);
}

Eigen::Vector3d ImuPreintegration::corrected_beta(const Eigen::Vector3d& ba,
                                                  const Eigen::Vector3d& bg) const {
  return beta_ + jacobian_.block<3, 3>(6, 9) * (ba - ba_lin_) +
         jacobian_.block<3, 3>(6, 12) * (bg - bg_lin_);
}

Eigen::Quaterniond ImuPreintegration::corrected_gamma(const Eigen::Vector3d& bg) const {
  return (gamma_ * exp_quat(jacobian_.block<3, 3>(3, 12) * (bg - bg_lin_))).normalized();
}

ImuPreintegration::Vector15 ImuPreintegration::residual(const NavState& i, const NavState& j,
                                                        const Eigen::Vector3d& G,
                                                        ImuResidualJacobians* jac) const {
  const double dt = dt_s_;
  const Eigen::Matrix3d Ri_T = i.q_w_b.toRotationMatrix().transpose();
  const Eigen::Vector3d dp = j.p_w_b - i.p_w_b - i.v_w_b * dt + 0.5 * G * dt * dt;
  const Eigen::Vector3d dv = j.v_w_b - i.v_w_b + G * dt;
  const Eigen::Vector3d phi = jacobian_.block<3, 3>(3, 12) * (i.bg - bg_lin_);
  const Eigen::Quaterniond gamma_c = (gamma_ * exp_quat(phi)).normalized();
  const Eigen::Quaterniond err = gamma_c.conjugate() * i.q_w_b.conjugate() * j.q_w_b;
  const Eigen::Vector3d r_q = log_quat(err);

  Vector15 r;
  r.segment<3>(0) = Ri_T * dp - corrected_alpha(i.ba, i.bg);
  r.segment<3>(3) = r_q;
  r.segment<3>(6) = Ri_T * dv - corrected_beta(i.ba, i.bg);
  r.segment<3>(9) = j.ba - i.ba;
  r.segment<3>(12) = j.bg - i.bg;
  if (jac == nullptr) {
    return r;
  }

  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d Jr_inv = right_jacobian_inv(r_q);
  const Eigen::Matrix3d Rj = j.q_w_b.toRotationMatrix();
  jac->pose_i.setZero();
  jac->speed_bias_i.setZero();
  jac->pose_j.setZero();
  jac->speed_bias_j.setZero();

  jac->pose_i.block<3, 3>(0, 0) = -Ri_T;
  jac->pose_i.block<3, 3>(0, 3) = skew(Ri_T * dp);
  jac->pose_i.block<3, 3>(3, 3) = -Jr_inv * Rj.transpose() * Ri_T.transpose();
  jac->pose_i.block<3, 3>(6, 3) = skew(Ri_T * dv);

  jac->speed_bias_i.block<3, 3>(0, 0) = -Ri_T * dt;
  jac->speed_bias_i.block<3, 3>(0, 3) = -jacobian_.block<3, 3>(0, 9);
  jac->speed_bias_i.block<3, 3>(0, 6) = -jacobian_.block<3, 3>(0, 12);
  jac->speed_bias_i.block<3, 3>(3, 6) = -Jr_inv * err.toRotationMatrix().transpose() *
                                        right_jacobian(phi) * jacobian_.block<3, 3>(3, 12);
  jac->speed_bias_i.block<3, 3>(6, 0) = -Ri_T;
  jac->speed_bias_i.block<3, 3>(6, 3) = -jacobian_.block<3, 3>(6, 9);
  jac->speed_bias_i.block<3, 3>(6, 6) = -jacobian_.block<3, 3>(6, 12);
  jac->speed_bias_i.block<3, 3>(9, 3) = -I;
  jac->speed_bias_i.block<3, 3>(12, 6) = -I;

  jac->pose_j.block<3, 3>(0, 0) = Ri_T;
  jac->pose_j.block<3, 3>(3, 3) = Jr_inv;

  jac->speed_bias_j.block<3, 3>(6, 0) = Ri_T;
  jac->speed_bias_j.block<3, 3>(9, 3) = I;
  jac->speed_bias_j.block<3, 3>(12, 6) = I;
  return r;
}

NavState ImuPreintegration::predict(const NavState& i, const Eigen::Vector3d& G) const {
  const double dt = dt_s_;
  const Eigen::Matrix3d Ri = i.q_w_b.toRotationMatrix();
  NavState j = i;
  j.t_ns = t1_ns();
  j.p_w_b = i.p_w_b + i.v_w_b * dt - 0.5 * G * dt * dt + Ri * corrected_alpha(i.ba, i.bg);
  j.v_w_b = i.v_w_b - G * dt + Ri * corrected_beta(i.ba, i.bg);
  j.q_w_b = (i.q_w_b * corrected_gamma(i.bg)).normalized();
  return j;
}

}  // namespace vins::factors
