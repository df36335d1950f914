// Hand-eye extrinsic rotation calibrator on synthetic rotation pairs, and the visual relative
// rotation from normalized point correspondences.
#include "initial/extrinsic_rotation.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "factors/rotation.h"

namespace vins::initial {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
}

Eigen::Quaterniond random_rotation(std::mt19937& rng, double min_deg, double max_deg) {
  std::uniform_real_distribution<double> a(min_deg * kDeg, max_deg * kDeg);
  return factors::exp_quat(a(rng) * random_unit(rng));
}

double angle_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) / kDeg;
}

struct PairSpec {
  int count = 200;
  double noise_deg = 0.3;                        // per-axis sigma of the visual rotation noise
  double outlier_fraction = 0.2;                 // visual rotations replaced by unrelated ones
  bool single_axis = false;                      // all body rotations about one axis
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();  // gyro bias in the measured gamma [rad/s]
  double dt_s = 0.25;                            // pair duration for the bias effect [s]
};

struct PairSet {
  Eigen::Quaterniond q_b_c;
  std::vector<Eigen::Quaterniond> q_c, q_b;
  std::vector<Eigen::Matrix3d> J;
};

PairSet make_pairs(const PairSpec& spec, unsigned seed) {
  std::mt19937 rng(seed);
  PairSet s;
  s.q_b_c = random_rotation(rng, 70.0, 150.0);
  const Eigen::Vector3d axis = random_unit(rng);
  std::normal_distribution<double> noise(0.0, spec.noise_deg * kDeg);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < spec.count; ++i) {
    Eigen::Quaterniond q_b_true;
    if (spec.single_axis) {
      std::uniform_real_distribution<double> a(3.0 * kDeg, 20.0 * kDeg);
      q_b_true = factors::exp_quat(a(rng) * (u(rng) < 0.5 ? -axis : axis));
    } else {
      q_b_true = random_rotation(rng, 5.0, 30.0);
    }
    Eigen::Quaterniond q_c = s.q_b_c.conjugate() * q_b_true * s.q_b_c;
    q_c = q_c * factors::exp_quat(Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    if (u(rng) < spec.outlier_fraction) q_c = random_rotation(rng, 3.0, 40.0);
    // Gyro integrated with zero bias while the sensor has bias bg: gamma_meas Exp(J bg) = truth,
    // with the small-rotation Jacobian J ~= -dt I.
    const Eigen::Matrix3d J = -spec.dt_s * Eigen::Matrix3d::Identity();
    s.q_c.push_back(q_c);
    s.q_b.push_back(q_b_true * factors::exp_quat(-J * spec.bg));
    s.J.push_back(J);
  }
  return s;
}

TEST(ExtrinsicRotation, RecoversRotationWithNoiseAndOutliers) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const PairSet s = make_pairs(PairSpec{}, seed);
    ExtrinsicRotationCalibrator calib;
    for (std::size_t i = 0; i < s.q_c.size(); ++i) calib.add_pair(s.q_c[i], s.q_b[i]);
    ASSERT_TRUE(calib.converged()) << "seed " << seed;
    ASSERT_TRUE(calib.q_b_c().has_value());
    EXPECT_LT(angle_deg(*calib.q_b_c(), s.q_b_c), 0.2) << "seed " << seed;
    const ExtrinsicRotationDiagnostics& d = calib.diagnostics();
    EXPECT_EQ(d.pairs_added, 200);
    EXPECT_EQ(d.pairs_used, 200);
    EXPECT_GE(d.inliers, 140);
    EXPECT_LE(d.inliers, 175);
    EXPECT_GT(d.condition, calib.options().min_condition);
    EXPECT_LT(d.residual_median_deg, 1.0);
    EXPECT_GT(d.residual_mean_deg, 0.05);
    EXPECT_LE(d.residual_max_deg, calib.options().outlier_threshold_deg);
  }
}

TEST(ExtrinsicRotation, ExactPairsGiveExactRotation) {
  PairSpec spec;
  spec.count = 30;
  spec.noise_deg = 0.0;
  spec.outlier_fraction = 0.0;
  const PairSet s = make_pairs(spec, 7);
  ExtrinsicRotationCalibrator calib;
  for (std::size_t i = 0; i < s.q_c.size(); ++i) calib.add_pair(s.q_c[i], s.q_b[i]);
  ASSERT_TRUE(calib.converged());
  EXPECT_LT(angle_deg(*calib.q_b_c(), s.q_b_c), 1e-6);
  EXPECT_LT(calib.diagnostics().smallest_sv, 1e-8);
}

TEST(ExtrinsicRotation, SingleAxisRotationDoesNotConverge) {
  PairSpec spec;
  spec.single_axis = true;
  spec.outlier_fraction = 0.0;
  const PairSet s = make_pairs(spec, 4);
  ExtrinsicRotationCalibrator calib;
  for (std::size_t i = 0; i < s.q_c.size(); ++i) calib.add_pair(s.q_c[i], s.q_b[i]);
  EXPECT_FALSE(calib.converged());
  EXPECT_LT(calib.diagnostics().condition, 0.5 * calib.options().min_condition);
  EXPECT_GE(calib.diagnostics().inliers, 190);
}

TEST(ExtrinsicRotation, ConvergesOnlyWithEnoughPairs) {
  const PairSet s = make_pairs(PairSpec{}, 5);
  ExtrinsicRotationCalibrator calib;
  EXPECT_FALSE(calib.q_b_c().has_value());
  calib.add_pair(s.q_c[0], s.q_b[0]);
  EXPECT_FALSE(calib.q_b_c().has_value());
  EXPECT_FALSE(calib.converged());
  int converged_at = -1;
  for (std::size_t i = 1; i < s.q_c.size() && converged_at < 0; ++i) {
    calib.add_pair(s.q_c[i], s.q_b[i]);
    if (calib.converged()) converged_at = static_cast<int>(i) + 1;
  }
  EXPECT_GE(converged_at, calib.options().min_pairs);
  EXPECT_LE(converged_at, 80);
  // At the moment of convergence (few pairs, 0.3 deg noise per axis) the estimate is rough.
  EXPECT_LT(angle_deg(*calib.q_b_c(), s.q_b_c), 1.5);
  calib.reset();
  EXPECT_FALSE(calib.q_b_c().has_value());
  EXPECT_EQ(calib.diagnostics().pairs_added, 0);
}

TEST(ExtrinsicRotation, SmallRotationsAreIgnored) {
  std::mt19937 rng(9);
  ExtrinsicRotationCalibrator calib;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Quaterniond q = random_rotation(rng, 0.0, 0.9);
    calib.add_pair(q, q);
  }
  EXPECT_EQ(calib.diagnostics().pairs_small, 50);
  EXPECT_EQ(calib.diagnostics().pairs_used, 0);
  EXPECT_FALSE(calib.q_b_c().has_value());
  EXPECT_FALSE(calib.converged());
}

TEST(ExtrinsicRotation, FitsGyroBiasWhenJacobiansAreGiven) {
  PairSpec spec;
  spec.bg = Eigen::Vector3d(-0.01, 0.03, 0.08);
  const PairSet s = make_pairs(spec, 11);
  ExtrinsicRotationCalibrator with_bias;
  ExtrinsicRotationOptions no_fit_options;
  no_fit_options.estimate_gyro_bias = false;
  ExtrinsicRotationCalibrator without_bias(no_fit_options);
  for (std::size_t i = 0; i < s.q_c.size(); ++i) {
    with_bias.add_pair(s.q_c[i], s.q_b[i], s.J[i]);
    without_bias.add_pair(s.q_c[i], s.q_b[i], s.J[i]);
  }
  ASSERT_TRUE(with_bias.converged());
  EXPECT_LT(angle_deg(*with_bias.q_b_c(), s.q_b_c), 0.2);
  EXPECT_LT((with_bias.gyro_bias() - spec.bg).norm(), 0.01) << with_bias.gyro_bias().transpose();
  EXPECT_EQ(without_bias.gyro_bias(), Eigen::Vector3d::Zero());
  EXPECT_GT(without_bias.diagnostics().residual_median_deg,
            with_bias.diagnostics().residual_median_deg + 0.5);
}

TEST(ExtrinsicRotation, InvalidOptionsThrow) {
  ExtrinsicRotationOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.min_pairs = 1;
  EXPECT_FALSE(o.validate().empty());
  EXPECT_THROW(ExtrinsicRotationCalibrator{o}, std::invalid_argument);
  o = ExtrinsicRotationOptions{};
  o.outlier_threshold_deg = 0.5 * o.huber_threshold_deg;
  EXPECT_FALSE(o.validate().empty());
  o = ExtrinsicRotationOptions{};
  o.min_condition = 0.0;
  EXPECT_FALSE(o.validate().empty());
  RelativeRotationOptions r;
  EXPECT_TRUE(r.validate().empty());
  r.ransac_threshold = 0.0;
  EXPECT_FALSE(r.validate().empty());
}

TEST(ExtrinsicRotation, NonFinitePairsAreSkipped) {
  const PairSet s = make_pairs(PairSpec{}, 6);
  ExtrinsicRotationCalibrator calib;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  calib.add_pair(Eigen::Quaterniond(nan, 0, 0, 0), s.q_b[0]);
  EXPECT_EQ(calib.diagnostics().pairs_added, 1);
  EXPECT_EQ(calib.diagnostics().pairs_used, 0);
  for (std::size_t i = 0; i < s.q_c.size(); ++i) calib.add_pair(s.q_c[i], s.q_b[i]);
  EXPECT_TRUE(calib.converged());
}

// --- relative rotation from points ---

struct PointSet {
  Eigen::Quaterniond q_k_k1;  // R_{c_k c_k+1}
  std::vector<Eigen::Vector2d> xy_k, xy_k1;
};

PointSet make_points(unsigned seed, int n, double noise_px, double outlier_fraction,
                     double baseline_m = 0.3) {
  std::mt19937 rng(seed);
  PointSet s;
  s.q_k_k1 = random_rotation(rng, 5.0, 15.0);
  const Eigen::Vector3d p_k_k1 = baseline_m * random_unit(rng);  // camera k+1 centre in k [m]
  std::uniform_real_distribution<double> xy(-0.6, 0.6), depth(2.0, 6.0), u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_px / 460.0);
  while (static_cast<int>(s.xy_k.size()) < n) {
    const double z = depth(rng);
    const Eigen::Vector3d X_k(xy(rng) * z, xy(rng) * z, z);
    const Eigen::Vector3d X_k1 = s.q_k_k1.conjugate() * (X_k - p_k_k1);
    if (X_k1.z() < 0.5) continue;
    Eigen::Vector2d a = X_k.head<2>() / X_k.z();
    Eigen::Vector2d b = X_k1.head<2>() / X_k1.z();
    a += Eigen::Vector2d(noise(rng), noise(rng));
    b += Eigen::Vector2d(noise(rng), noise(rng));
    if (u(rng) < outlier_fraction) b = Eigen::Vector2d(xy(rng), xy(rng));
    s.xy_k.push_back(a);
    s.xy_k1.push_back(b);
  }
  return s;
}

TEST(RelativeRotationFromPoints, ExactPoints) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const PointSet s = make_points(seed, 100, 0.0, 0.0);
    const auto q = relative_rotation_from_points(s.xy_k, s.xy_k1);
    ASSERT_TRUE(q.has_value()) << "seed " << seed;
    EXPECT_LT(angle_deg(*q, s.q_k_k1), 0.1) << "seed " << seed;
  }
}

TEST(RelativeRotationFromPoints, NoisyPointsWithOutliers) {
  for (unsigned seed : {4u, 5u, 6u}) {
    const PointSet s = make_points(seed, 200, 0.3, 0.1);
    const auto q = relative_rotation_from_points(s.xy_k, s.xy_k1);
    ASSERT_TRUE(q.has_value()) << "seed " << seed;
    EXPECT_LT(angle_deg(*q, s.q_k_k1), 0.1) << "seed " << seed;
  }
}

TEST(RelativeRotationFromPoints, SmallOrNoBaseline) {
  // A camera that mostly turns (slow flight, hovering): the epipolar geometry degenerates, every
  // point triangulates far away, but the rotation is still determined by the bearings. Bound:
  // 1 cm at 2-6 m is 0.1-0.3 deg of parallax, which a rotation-only fit partly absorbs (measured
  // 0.005-0.03 deg at 0 and 1 mm, up to 0.14 deg at 1 cm); 0.2 deg stays well inside the
  // hand-eye's 0.5 deg target. Before, 3 of these 9 pairs gave no rotation.
  for (const double baseline_m : {0.0, 0.001, 0.01}) {
    for (unsigned seed : {11u, 12u, 13u}) {
      const PointSet s = make_points(seed, 150, 0.3, 0.1, baseline_m);
      const auto q = relative_rotation_from_points(s.xy_k, s.xy_k1);
      ASSERT_TRUE(q.has_value()) << "baseline " << baseline_m << " seed " << seed;
      std::printf("baseline %.3f m seed %u: %.4f deg\n", baseline_m, seed, angle_deg(*q, s.q_k_k1));
      EXPECT_LT(angle_deg(*q, s.q_k_k1), 0.2) << "baseline " << baseline_m << " seed " << seed;
    }
  }
}

TEST(RelativeRotationFromPoints, DirectionConvention) {
  // The result R_{c_k c_k+1} maps directions of frame k+1 into frame k: for a point far away
  // (translation negligible) R * bearing_k1 == bearing_k; its inverse is 2 x angle away.
  const PointSet s = make_points(8, 100, 0.0, 0.0);
  const auto q = relative_rotation_from_points(s.xy_k, s.xy_k1);
  ASSERT_TRUE(q.has_value());
  EXPECT_LT(angle_deg(*q, s.q_k_k1), 0.1);
  EXPECT_GT(angle_deg(*q, s.q_k_k1.conjugate()), 9.0);
  const Eigen::Vector3d X_k(1.0e4, -2.0e4, 1.0e5);
  const Eigen::Vector3d bearing_k1 = (s.q_k_k1.conjugate() * X_k).normalized();
  EXPECT_LT(((*q) * bearing_k1 - X_k.normalized()).norm(), 1e-3);
}

TEST(RelativeRotationFromPoints, TooFewOrBadPointsGiveNothing) {
  const PointSet s = make_points(9, 9, 0.0, 0.0);
  EXPECT_FALSE(relative_rotation_from_points(s.xy_k, s.xy_k1).has_value());
  const PointSet t = make_points(10, 50, 0.0, 0.0);
  std::vector<Eigen::Vector2d> shorter(t.xy_k1.begin(), t.xy_k1.end() - 1);
  EXPECT_FALSE(relative_rotation_from_points(t.xy_k, shorter).has_value());
  std::vector<Eigen::Vector2d> with_nan = t.xy_k1;
  with_nan[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(relative_rotation_from_points(t.xy_k, with_nan).has_value());
  // All correspondences unrelated: no consistent epipolar geometry.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  std::vector<Eigen::Vector2d> random(50);
  for (auto& p : random) p = Eigen::Vector2d(u(rng), u(rng));
  EXPECT_FALSE(relative_rotation_from_points(t.xy_k, random).has_value());
}

}  // namespace
}  // namespace vins::initial
