#include "factors/rotation.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace vins::factors {
namespace {

Eigen::Vector3d random_rotvec(std::mt19937& rng, double max_angle) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, max_angle);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized() * u(rng);
}

Eigen::Vector4d wxyz(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

TEST(Rotation, SkewIsCrossProduct) {
  const Eigen::Vector3d a(0.3, -1.2, 2.0);
  const Eigen::Vector3d b(-0.7, 0.4, 1.1);
  EXPECT_LT((skew(a) * b - a.cross(b)).norm(), 1e-15);
  EXPECT_LT((skew(a) + skew(a).transpose()).norm(), 1e-15);
}

TEST(Rotation, ExpLogRoundTrips) {
  std::mt19937 rng(1);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d phi = random_rotvec(rng, M_PI - 1e-3);
    EXPECT_LT((log_quat(exp_quat(phi)) - phi).norm(), 1e-12) << phi.transpose();
    EXPECT_LT((log_so3(exp_so3(phi)) - phi).norm(), 1e-9) << phi.transpose();
    EXPECT_LT((exp_so3(phi) - exp_quat(phi).toRotationMatrix()).norm(), 1e-14);
    EXPECT_LT(
        (exp_so3(phi) - Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix()).norm(),
        1e-14);
    const Eigen::Quaterniond q = exp_quat(phi);
    EXPECT_LT((exp_quat(log_quat(q)).coeffs() - q.coeffs()).norm(), 1e-14);
    // The negated quaternion is the same rotation: same log.
    const Eigen::Quaterniond neg(-q.w(), -q.x(), -q.y(), -q.z());
    EXPECT_LT((log_quat(neg) - phi).norm(), 1e-12);
  }
}

TEST(Rotation, SmallAngleLimits) {
  for (double angle : {1e-4, 1e-7, 1e-9, 1e-12, 0.0}) {
    const Eigen::Vector3d phi = angle * Eigen::Vector3d(0.48, -0.6, 0.64);
    EXPECT_LT((log_quat(exp_quat(phi)) - phi).norm(), 1e-15 + 1e-12 * angle) << angle;
    EXPECT_LT((exp_so3(phi) - (Eigen::Matrix3d::Identity() + skew(phi))).norm(),
              1e-15 + angle * angle);
    EXPECT_LT((small_angle_quat(phi).coeffs() - exp_quat(phi).coeffs()).norm(),
              1e-15 + angle * angle);
    EXPECT_LT((right_jacobian(phi) - (Eigen::Matrix3d::Identity() - 0.5 * skew(phi))).norm(),
              1e-15 + angle * angle);
    EXPECT_LT((right_jacobian_inv(phi) * right_jacobian(phi) - Eigen::Matrix3d::Identity()).norm(),
              1e-14);
  }
  // Series and closed-form branches agree around the switch-over.
  const Eigen::Vector3d dir = Eigen::Vector3d(1.0, 2.0, -2.0) / 3.0;
  EXPECT_LT((right_jacobian(0.99e-5 * dir) - right_jacobian(1.01e-5 * dir)).norm(), 1e-6);
  EXPECT_LT((right_jacobian_inv(0.99e-5 * dir) - right_jacobian_inv(1.01e-5 * dir)).norm(), 1e-6);
}

// Exp(phi + d) ~= Exp(phi) Exp(Jr(phi) d), checked by central finite differences.
TEST(Rotation, RightJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(2);
  const double h = 1e-6;
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d phi = random_rotvec(rng, 3.0);
    Eigen::Matrix3d numeric;
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d e = h * Eigen::Vector3d::Unit(c);
      const Eigen::Quaterniond qp = exp_quat(phi).conjugate() * exp_quat(phi + e);
      const Eigen::Quaterniond qm = exp_quat(phi).conjugate() * exp_quat(phi - e);
      numeric.col(c) = (log_quat(qp) - log_quat(qm)) / (2.0 * h);
    }
    EXPECT_LT((numeric - right_jacobian(phi)).norm(), 1e-8) << phi.transpose();
    EXPECT_LT((right_jacobian_inv(phi) * right_jacobian(phi) - Eigen::Matrix3d::Identity()).norm(),
              1e-12);
    // Log(Exp(phi) Exp(d)) ~= phi + Jr^-1(phi) d.
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d e = h * Eigen::Vector3d::Unit(c);
      const Eigen::Vector3d col =
          (log_quat(exp_quat(phi) * exp_quat(e)) - log_quat(exp_quat(phi) * exp_quat(-e))) /
          (2.0 * h);
      EXPECT_LT((col - right_jacobian_inv(phi).col(c)).norm(), 1e-7);
    }
  }
}

// Near pi the inverse right Jacobian stays finite and still inverts Jr.
TEST(Rotation, RightJacobianInverseNearPi) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, -2.0, 2.0) / 3.0;
  for (double angle : {M_PI - 1e-3, M_PI - 1e-9, M_PI}) {
    const Eigen::Matrix3d inv = right_jacobian_inv(angle * axis);
    EXPECT_TRUE(inv.allFinite()) << angle;
    EXPECT_LT((inv * right_jacobian(angle * axis) - Eigen::Matrix3d::Identity()).norm(), 1e-9)
        << angle;
  }
}

TEST(Rotation, QuaternionProductMatrices) {
  std::mt19937 rng(3);
  for (int k = 0; k < 20; ++k) {
    const Eigen::Quaterniond q = exp_quat(random_rotvec(rng, 3.0));
    const Eigen::Quaterniond p = exp_quat(random_rotvec(rng, 3.0));
    EXPECT_LT((wxyz(q * p) - quat_left(q) * wxyz(p)).norm(), 1e-14);
    EXPECT_LT((wxyz(p * q) - quat_right(q) * wxyz(p)).norm(), 1e-14);
  }
}

TEST(Rotation, PositiveWYawAndRotationBetween) {
  const Eigen::Quaterniond q(-0.5, 0.5, -0.5, 0.5);
  const Eigen::Quaterniond pq = positive_w(q);
  EXPECT_GE(pq.w(), 0.0);
  EXPECT_LT((pq.toRotationMatrix() - q.toRotationMatrix()).norm(), 1e-15);

  const double yaw = 2.5;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  EXPECT_NEAR(yaw_of(R), yaw, 1e-12);

  const Eigen::Vector3d from = Eigen::Vector3d(0.2, -0.5, 0.9).normalized();
  const Eigen::Vector3d to = Eigen::Vector3d(-0.3, 0.1, 0.4).normalized();
  const Eigen::Matrix3d Rb = rotation_between(from, to);
  EXPECT_LT((Rb * from - to).norm(), 1e-14);
  EXPECT_NEAR(log_so3(Rb).norm(), std::acos(from.dot(to)), 1e-12);
}

TEST(Rotation, RotationAngleBetweenTwoRotations) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, -2.0, 0.5).normalized();
  const Eigen::Matrix3d a = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (const double deg : {0.0, 3.0, 90.0, 179.0}) {
    const Eigen::Matrix3d b = a * Eigen::AngleAxisd(deg * M_PI / 180.0, axis).toRotationMatrix();
    EXPECT_NEAR(rotation_angle_deg(a, b), deg, 1e-6) << deg;
    EXPECT_NEAR(rotation_angle_deg(b, a), deg, 1e-6) << deg;
  }
}

TEST(Rotation, RotationFittingMapsDirectionsOntoDirections) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Matrix3d R = exp_so3(random_rotvec(rng, M_PI - 1e-3));
    std::vector<Eigen::Vector3d> from, to, noisy;
    for (int i = 0; i < 50; ++i) {
      from.push_back(Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized());
      to.push_back(R * from.back());
      noisy.push_back((to.back() + 1e-3 * Eigen::Vector3d(n(rng), n(rng), n(rng))).normalized());
    }
    EXPECT_LT(rotation_angle_deg(rotation_fitting(from, to), R), 1e-6) << trial;
    // 1 mrad of noise per direction over 50 directions: about 0.14 mrad (0.008 deg) of error.
    EXPECT_LT(rotation_angle_deg(rotation_fitting(from, noisy), R), 0.03) << trial;
    // Two directions are enough; the result is a rotation, never a reflection.
    const Eigen::Matrix3d two = rotation_fitting({from[0], from[1]}, {to[0], to[1]});
    EXPECT_LT(rotation_angle_deg(two, R), 1e-6) << trial;
    EXPECT_NEAR(two.determinant(), 1.0, 1e-12) << trial;
  }
  EXPECT_THROW(rotation_fitting({Eigen::Vector3d::UnitX()}, {Eigen::Vector3d::UnitY()}),
               std::invalid_argument);
  EXPECT_THROW(rotation_fitting({Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()},
                                {Eigen::Vector3d::UnitY()}),
               std::invalid_argument);
}

}  // namespace
}  // namespace vins::factors
