// Tests of the evaluation library (app/evaluation.h): association, alignments, ATE/RPE.
#include "app/evaluation.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "datasets/trajectory_io.h"
#include "factors/rotation.h"

namespace vins::app {
namespace {

using factors::NavState;

constexpr std::int64_t kT0 = 1403715273262142976LL;

/// A smooth 3D trajectory with rotation about all axes, `rate_hz` poses per second.
std::vector<NavState> make_trajectory(double duration_s, double rate_hz, std::int64_t t0_ns = kT0) {
  std::vector<NavState> states;
  const int n = static_cast<int>(duration_s * rate_hz);
  for (int i = 0; i < n; ++i) {
    const double t = i / rate_hz;
    NavState s;
    s.t_ns = t0_ns + static_cast<std::int64_t>(std::llround(t * 1e9));
    s.p_w_b = Eigen::Vector3d(3.0 * std::cos(0.3 * t), 2.0 * std::sin(0.4 * t),
                              1.0 + 0.5 * std::sin(0.7 * t));
    s.q_w_b = factors::exp_quat(
        Eigen::Vector3d(0.2 * std::sin(0.5 * t), 0.3 * std::cos(0.3 * t), 0.5 * t));
    states.push_back(s);
  }
  return states;
}

/// Applies x -> s R x + t to positions and R to orientations.
std::vector<NavState> transformed(const std::vector<NavState>& in, double s,
                                  const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  std::vector<NavState> out = in;
  const Eigen::Quaterniond q(R);
  for (auto& st : out) {
    st.p_w_b = s * (R * st.p_w_b) + t;
    st.q_w_b = (q * st.q_w_b).normalized();
  }
  return out;
}

/// n poses along x (1 m up, no rotation), one every dt_ns from kT0, the i-th at x(i).
std::vector<NavState> along_x(int n, std::int64_t dt_ns, const std::function<double(int)>& x) {
  std::vector<NavState> poses;
  for (int i = 0; i < n; ++i) {
    NavState s;
    s.t_ns = kT0 + i * dt_ns;
    s.p_w_b = Eigen::Vector3d(x(i), 0.0, 1.0);
    poses.push_back(s);
  }
  return poses;
}

/// The poses with their x mapped by f.
std::vector<NavState> mapped_x(std::vector<NavState> poses,
                               const std::function<double(double)>& f) {
  for (NavState& s : poses) s.p_w_b.x() = f(s.p_w_b.x());
  return poses;
}

Eigen::Matrix3d some_rotation() { return factors::exp_so3(Eigen::Vector3d(0.3, -0.5, 1.1)); }

Eigen::Matrix3d yaw_rotation(double yaw) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

EvalOptions options(Alignment a) {
  EvalOptions o;
  o.align = a;
  return o;
}

/// Horn's closed-form absolute orientation with unit quaternions (an independent method):
/// the rotation is the eigenvector of the largest eigenvalue of the 4x4 matrix N.
Eigen::Matrix3d horn_rotation(const std::vector<Eigen::Vector3d>& src,
                              const std::vector<Eigen::Vector3d>& dst) {
  Eigen::Vector3d ms = Eigen::Vector3d::Zero(), md = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) {
    ms += src[i];
    md += dst[i];
  }
  ms /= static_cast<double>(src.size());
  md /= static_cast<double>(src.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) S += (src[i] - ms) * (dst[i] - md).transpose();
  Eigen::Matrix4d N;
  N << S(0, 0) + S(1, 1) + S(2, 2), S(1, 2) - S(2, 1), S(2, 0) - S(0, 2), S(0, 1) - S(1, 0),
      S(1, 2) - S(2, 1), S(0, 0) - S(1, 1) - S(2, 2), S(0, 1) + S(1, 0), S(2, 0) + S(0, 2),
      S(2, 0) - S(0, 2), S(0, 1) + S(1, 0), -S(0, 0) + S(1, 1) - S(2, 2), S(1, 2) + S(2, 1),
      S(0, 1) - S(1, 0), S(2, 0) + S(0, 2), S(1, 2) + S(2, 1), -S(0, 0) - S(1, 1) + S(2, 2);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(N);
  const Eigen::Vector4d v = eig.eigenvectors().col(3);  // largest eigenvalue
  return Eigen::Quaterniond(v(0), v(1), v(2), v(3)).normalized().toRotationMatrix();
}

TEST(Evaluation, GroundTruthAgainstItselfIsZeroForEveryAlignment) {
  const auto gt = make_trajectory(30.0, 50.0);
  for (const Alignment a :
       {Alignment::kSe3, Alignment::kSim3, Alignment::kPosYaw, Alignment::kNone}) {
    const EvalResult r = evaluate(gt, gt, options(a));
    EXPECT_EQ(r.matched, gt.size());
    EXPECT_DOUBLE_EQ(r.coverage, 1.0);
    EXPECT_LT(r.ate_m.rmse, 1e-9) << to_string(a);
    EXPECT_LT(r.ate_m.max, 1e-9);
    EXPECT_LT(r.rot_deg.rmse, 1e-5);
    EXPECT_NEAR(r.sim3_scale, 1.0, 1e-12);
    EXPECT_LT(r.drift_pct, 1e-8);
    ASSERT_EQ(r.rpe.size(), 6u);  // 5 path-length entries + 1 s
    for (const auto& e : r.rpe) {
      EXPECT_GT(e.trans_m.count, 100u);
      EXPECT_LT(e.trans_m.max, 1e-9);
      EXPECT_LT(e.rot_deg.max, 1e-5);
    }
  }
}

TEST(Evaluation, RigidTransformRecoveredBySe3) {
  const auto gt = make_trajectory(30.0, 50.0);
  const Eigen::Matrix3d R = some_rotation();
  const Eigen::Vector3d t(4.0, -2.0, 7.5);
  const auto est = transformed(gt, 1.0, R, t);  // estimate world = R * gt world + t
  const EvalResult r = evaluate(gt, est, options(Alignment::kSe3));
  EXPECT_LT(r.ate_m.rmse, 1e-9);
  EXPECT_LT(r.rot_deg.rmse, 1e-5);
  // The alignment maps the estimate back: R^T, -R^T t.
  EXPECT_LT((r.transform.R - R.transpose()).norm(), 1e-9);
  EXPECT_LT((r.transform.t + R.transpose() * t).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(r.transform.scale, 1.0);
  // Without alignment the error is large.
  EXPECT_GT(evaluate(gt, est, options(Alignment::kNone)).ate_m.rmse, 1.0);
}

TEST(Evaluation, KnownScaleReportedBySim3AndAlwaysComputed) {
  const auto gt = make_trajectory(30.0, 50.0);
  const auto est = transformed(gt, 2.5, some_rotation(), Eigen::Vector3d(1, 2, 3));
  const EvalResult r = evaluate(gt, est, options(Alignment::kSim3));
  EXPECT_LT(r.ate_m.rmse, 1e-9);
  EXPECT_NEAR(r.transform.scale, 1.0 / 2.5, 1e-12);
  EXPECT_NEAR(r.sim3_scale, 1.0 / 2.5, 1e-12);
  // SE3 cannot absorb the scale, but the Sim3 scale is still reported.
  const EvalResult se3 = evaluate(gt, est, options(Alignment::kSe3));
  EXPECT_GT(se3.ate_m.rmse, 0.5);
  EXPECT_NEAR(se3.sim3_scale, 0.4, 1e-12);
  EXPECT_DOUBLE_EQ(se3.transform.scale, 1.0);
}

TEST(Evaluation, YawAndOffsetRemovedByPosYawOnly) {
  const auto gt = make_trajectory(30.0, 50.0);
  const double yaw = 2.2;
  const auto est = transformed(gt, 1.0, yaw_rotation(yaw), Eigen::Vector3d(-3, 5, 0.7));
  const EvalResult r = evaluate(gt, est, options(Alignment::kPosYaw));
  EXPECT_LT(r.ate_m.rmse, 1e-9);
  EXPECT_LT(r.rot_deg.rmse, 1e-5);
  EXPECT_NEAR(factors::yaw_of(r.transform.R), -yaw, 1e-12);
  // A roll/pitch difference cannot be absorbed by the 4-DoF alignment (gravity is observable).
  const auto tilted = transformed(gt, 1.0, some_rotation(), Eigen::Vector3d::Zero());
  EXPECT_GT(evaluate(gt, tilted, options(Alignment::kPosYaw)).ate_m.rmse, 0.3);
}

TEST(Evaluation, PosYawMatchesBruteForceYawSearch) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.2);
  const auto gt = make_trajectory(20.0, 20.0);
  auto est = transformed(gt, 1.0, yaw_rotation(0.7), Eigen::Vector3d(1, 1, 1));
  for (auto& s : est) s.p_w_b += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  std::vector<Eigen::Vector3d> src, dst;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    src.push_back(est[i].p_w_b);
    dst.push_back(gt[i].p_w_b);
  }
  const Similarity3 T = pos_yaw_alignment(src, dst);
  // Brute force: for each yaw the best translation is the centroid difference.
  const auto cost = [&](double yaw) {
    const Eigen::Matrix3d R = yaw_rotation(yaw);
    Eigen::Vector3d ms = Eigen::Vector3d::Zero(), md = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < src.size(); ++i) {
      ms += src[i];
      md += dst[i];
    }
    const Eigen::Vector3d t = (md - R * ms) / static_cast<double>(src.size());
    double c = 0.0;
    for (std::size_t i = 0; i < src.size(); ++i) c += (dst[i] - R * src[i] - t).squaredNorm();
    return c;
  };
  double best = 0.0;
  for (double yaw = -M_PI; yaw < M_PI; yaw += 1e-4) {
    if (cost(yaw) < cost(best)) best = yaw;
  }
  EXPECT_NEAR(factors::yaw_of(T.R), best, 2e-4);
  EXPECT_LE(cost(factors::yaw_of(T.R)), cost(best) + 1e-9);
}

TEST(Evaluation, UmeyamaAgreesWithEigenAndHorn) {
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<Eigen::Vector3d> src, dst;
  const Eigen::Matrix3d R = some_rotation();
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d x(3 * gauss(rng), 2 * gauss(rng), gauss(rng));
    src.push_back(x);
    dst.push_back(1.7 * (R * x) + Eigen::Vector3d(1, -2, 3) +
                  0.1 * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
  }
  Eigen::Matrix3Xd S(3, src.size()), D(3, dst.size());
  for (std::size_t i = 0; i < src.size(); ++i) {
    S.col(static_cast<Eigen::Index>(i)) = src[i];
    D.col(static_cast<Eigen::Index>(i)) = dst[i];
  }
  for (const bool with_scale : {false, true}) {
    const Similarity3 ours = umeyama_alignment(src, dst, with_scale);
    const Eigen::Matrix4d eigen_T = Eigen::umeyama(S, D, with_scale);
    const double eigen_scale = eigen_T.block<3, 3>(0, 0).col(0).norm();
    EXPECT_NEAR(ours.scale, with_scale ? eigen_scale : 1.0, 1e-9);
    EXPECT_LT((ours.scale * ours.R - eigen_T.block<3, 3>(0, 0)).norm(), 1e-9);
    EXPECT_LT((ours.t - eigen_T.block<3, 1>(0, 3)).norm(), 1e-9);
    // Horn's quaternion method gives the same rotation (it does not depend on the scale).
    EXPECT_LT((ours.R - horn_rotation(src, dst)).norm(), 1e-9);
  }
  EXPECT_NEAR(umeyama_alignment(src, dst, true).scale, 1.7, 0.01);
}

TEST(Evaluation, GaussianNoiseGivesExpectedRmse) {
  const double sigma = 0.05;
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, sigma);
  const auto gt = make_trajectory(200.0, 50.0);  // 10,000 poses
  auto est = gt;
  for (auto& s : est) s.p_w_b += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  const double expected = sigma * std::sqrt(3.0);  // E|e|^2 = 3 sigma^2
  for (const Alignment a : {Alignment::kNone, Alignment::kSe3, Alignment::kPosYaw}) {
    const EvalResult r = evaluate(gt, est, options(a));
    EXPECT_NEAR(r.ate_m.rmse, expected, 0.02 * expected) << to_string(a);
    // |e| follows a Maxwell distribution: mean = 2 sigma sqrt(2/pi).
    EXPECT_NEAR(r.ate_m.mean, 2.0 * sigma * std::sqrt(2.0 / M_PI), 0.02 * expected);
  }
}

TEST(Evaluation, PathLengthRpeAndDriftOfAScaleError) {
  // Straight line along x, 1/64 m (exact in binary) every 10 ms; the estimate is 1 % too
  // long: 1 % translation error on every segment, drift 1 %.
  const auto gt = along_x(2000, 10000000LL, [](int i) { return i / 64.0; });
  const auto est = mapped_x(gt, [](double x) { return 1.01 * x; });
  EvalOptions o = options(Alignment::kNone);
  o.rpe_lengths_m = {2.0, 5.0};
  o.rpe_deltas_s = {1.0};
  const EvalResult r = evaluate(gt, est, o);
  ASSERT_EQ(r.rpe.size(), 3u);
  EXPECT_DOUBLE_EQ(r.path_length_m, 1999 / 64.0);
  EXPECT_EQ(r.rpe[0].kind, RpeEntry::Kind::kDistance);
  EXPECT_NEAR(r.rpe[0].trans_m.mean, 0.02, 1e-9);
  EXPECT_NEAR(r.rpe[0].trans_pct, 1.0, 1e-6);
  EXPECT_EQ(r.rpe[0].trans_m.count, 1872u);  // 2 m = 128 steps: starts 0 .. 1871
  EXPECT_NEAR(r.rpe[1].trans_pct, 1.0, 1e-6);
  EXPECT_NEAR(r.drift_pct, 1.0, 1e-6);
  EXPECT_EQ(r.rpe[2].kind, RpeEntry::Kind::kTime);
  EXPECT_NEAR(r.rpe[2].trans_m.mean, 0.015625, 1e-9);  // 1 s = 100/64 m, 1 % of it
  // Sim3 absorbs the scale.
  o.align = Alignment::kSim3;
  EXPECT_LT(evaluate(gt, est, o).drift_pct, 1e-6);
}

TEST(Evaluation, RpeIsOverTheLengthAndDriftPoolsAllSegmentsAsKitti) {
  // Straight line along x, 1/8 m every 0.1 s; the estimate 1 % too long. A 0.3 m segment ends
  // at the first pose at least 0.3 m on, 0.375 m (3 steps): its error 1 % of 0.375 m is
  // 1.25 % of its length, as KITTI's devkit divides by the length (not 1 % of the distance).
  // (It ends 0.075 m past its length, over 20 % of it, but with no gap in time: it counts.)
  const auto gt = along_x(400, 100000000LL, [](int i) { return i / 8.0; });
  // Beyond 25 m the estimate is also 2 % too long: longer segments see more of it.
  const auto est = mapped_x(gt, [](double x) { return 1.01 * x + 0.02 * std::max(0.0, x - 25.0); });
  EvalOptions o = options(Alignment::kNone);
  o.rpe_lengths_m = {0.3, 20.0};
  o.rpe_deltas_s = {};
  const EvalResult r = evaluate(gt, est, o);
  ASSERT_EQ(r.rpe.size(), 2u);
  EXPECT_EQ(r.rpe[0].trans_m.count, 397u);  // starts 0 .. 396
  EXPECT_EQ(r.rpe[1].trans_m.count, 240u);  // 20 m = 160 steps: starts 0 .. 239
  // Segments wholly before 25 m: 1.25 %; after: 3.75 %; the 20 m ones by their share past 25 m.
  double short_sum = 0.0, long_sum = 0.0;
  for (int i = 0; i < 397; ++i) {
    const double a = i / 8.0, b = (i + 3) / 8.0;
    short_sum +=
        100.0 * (0.01 * (b - a) + 0.02 * (std::max(0.0, b - 25.0) - std::max(0.0, a - 25.0))) / 0.3;
  }
  for (int i = 0; i < 240; ++i) {
    const double a = i / 8.0, b = (i + 160) / 8.0;
    long_sum += 100.0 *
                (0.01 * (b - a) + 0.02 * (std::max(0.0, b - 25.0) - std::max(0.0, a - 25.0))) /
                20.0;
  }
  EXPECT_NEAR(r.rpe[0].trans_pct, short_sum / 397, 1e-9);
  EXPECT_NEAR(r.rpe[1].trans_pct, long_sum / 240, 1e-9);
  // Drift: the mean over all 637 segments, as KITTI averages, not the mean of the two means.
  EXPECT_NEAR(r.drift_pct, (short_sum + long_sum) / 637, 1e-9);
  EXPECT_GT(std::abs(r.drift_pct - 0.5 * (r.rpe[0].trans_pct + r.rpe[1].trans_pct)), 0.05);
  EXPECT_EQ(r.rpe[0].over_gaps, 0u);
}

TEST(Evaluation, APathLengthSegmentOverAGapInTheEstimateIsLeftOut) {
  // 1 m/s along x, a pose every 0.1 s, the estimate without poses between 10 and 15 s. A
  // 1.05 m segment starting at 9.0 .. 10.0 s would end after the gap, 5-6 m on (past its length
  // by more than 20 % of it, on a 5 s step): those 11 are left out (and counted); one starting
  // at 8.9 s ends at 10.0 s, 1.1 m on, and counts.
  const auto gt = along_x(300, 100000000LL, [](int i) { return 0.1 * i; });
  std::vector<NavState> est(gt.begin(), gt.begin() + 101);
  est.insert(est.end(), gt.begin() + 150, gt.end());
  EvalOptions o = options(Alignment::kNone);
  o.rpe_lengths_m = {1.05};
  o.rpe_deltas_s = {};
  const EvalResult r = evaluate(gt, est, o);
  ASSERT_EQ(r.rpe.size(), 1u);
  EXPECT_EQ(r.rpe[0].over_gaps, 11u);
  EXPECT_EQ(r.rpe[0].trans_m.count, 251u - 11u - 11u);  // the last 11 starts have no end
  EXPECT_NE(to_json(r).dump(0).find("\"left_out_over_gaps\":11"), std::string::npos);
  EXPECT_NE(format_report(r).find("(11 segment(s) left out: they span a gap in the estimate, "
                                  "ending over 20 % of their length past it after over 3 median "
                                  "pose spacings without a pose)"),
            std::string::npos);
  // Standing still is no gap: 70 poses at rest, then 30 steps of 0.35 m (10 Hz), the estimate
  // 1 % too long. A 0.5 m segment ends 0.7 m on, 40 % past its length, yet every one counts.
  const auto still_gt = along_x(100, 100000000LL, [](int i) { return 0.35 * std::max(0, i - 70); });
  const auto still_est = mapped_x(still_gt, [](double x) { return 1.01 * x; });
  o.rpe_lengths_m = {0.5};
  const EvalResult still = evaluate(still_gt, still_est, o);
  EXPECT_EQ(still.rpe[0].over_gaps, 0u);
  EXPECT_EQ(still.rpe[0].trans_m.count, 71u + 27u);  // starts 0 .. 70 end at 72; 71 .. 97 at +2
  EXPECT_NEAR(still.drift_pct, 100.0 * 0.01 * 0.7 / 0.5, 1e-9);
}

TEST(Evaluation, TimeRpeOfAGyroDrift) {
  // Same positions, orientation drifting about body z by 0.01 rad/s: 0.573 deg per second.
  std::vector<NavState> gt, est;
  for (int i = 0; i < 1000; ++i) {
    NavState s;
    s.t_ns = kT0 + i * 20000000LL;
    s.p_w_b = Eigen::Vector3d(0.02 * i, 0.0, 0.0);
    gt.push_back(s);
    s.q_w_b = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * 0.02 * i, Eigen::Vector3d::UnitZ()));
    est.push_back(s);
  }
  EvalOptions o = options(Alignment::kNone);
  o.rpe_deltas_s = {1.0, 5.0};
  const EvalResult r = evaluate(gt, est, o);
  const auto& one = r.rpe[r.rpe.size() - 2];
  const auto& five = r.rpe.back();
  EXPECT_DOUBLE_EQ(one.delta, 1.0);
  EXPECT_NEAR(one.rot_deg.mean, 0.01 * 180.0 / M_PI, 1e-9);
  EXPECT_NEAR(five.rot_deg.mean, 0.05 * 180.0 / M_PI, 1e-9);
  EXPECT_EQ(five.rot_deg.count, 1000u - 250u);
}

TEST(Evaluation, AssociationIsNearestAndOneToOne) {
  const auto gt = make_trajectory(10.0, 20.0);  // every 50 ms
  auto est = make_trajectory(10.0, 200.0);      // every 5 ms
  const Association a = associate(gt, est, 0.01);
  ASSERT_EQ(a.gt_index.size(), gt.size());
  for (std::size_t k = 0; k < a.gt_index.size(); ++k) {
    EXPECT_EQ(a.gt_index[k], k);
    EXPECT_EQ(est[a.est_index[k]].t_ns, gt[k].t_ns);  // the exact-time estimate wins
  }
  EXPECT_EQ(a.max_abs_dt_s, 0.0);
  // Shift the estimate by 3 ms: the nearest estimate is 2 ms early (3 ms late for the first).
  for (auto& s : est) s.t_ns += 3000000;
  const Association b = associate(gt, est, 0.01);
  ASSERT_EQ(b.gt_index.size(), gt.size());
  EXPECT_EQ(est[b.est_index[5]].t_ns, gt[5].t_ns - 2000000);
  EXPECT_NEAR(b.max_abs_dt_s, 0.003, 1e-12);
  EXPECT_TRUE(associate(gt, est, 0.001).gt_index.empty());
}

TEST(Evaluation, ShiftedTimeBaseGivesClearError) {
  const auto gt = make_trajectory(20.0, 20.0);
  const auto est = make_trajectory(20.0, 20.0, kT0 + 100000000000LL);  // 100 s later
  try {
    evaluate(gt, est, EvalOptions{});
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()),
              "only 0 of 400 estimate poses match a ground-truth pose within 0.01 s (need 10): "
              "time bases differ by 100.000 s (estimate starts at 1403715373.262 s, ground "
              "truth at 1403715273.262 s; the time spans do not overlap)");
  }
  // Times from 1000 s against 1.4e9 s differ by a factor near 1e6, yet in microseconds the
  // estimate would not fall in the ground truth's span: the time bases differ, not the units.
  const auto late = make_trajectory(20.0, 20.0, 1000000000000LL);
  try {
    evaluate(gt, late, EvalOptions{});
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_NE(
        std::string(e.what()).find(": time bases differ by -1403714273.262 s (estimate starts "
                                   "at 1000.000 s"),
        std::string::npos)
        << e.what();
  }
}

// An estimate on a clock 0.1234 s behind the ground truth's: --t-offset puts it back.
TEST(Evaluation, TimeOffsetShiftsTheEstimateBeforeTheAssociation) {
  const auto gt = make_trajectory(20.0, 200.0);
  auto est = make_trajectory(20.0, 20.0);
  for (NavState& s : est) s.t_ns -= 123400000;
  const EvalResult off = evaluate(gt, est, EvalOptions{});
  EXPECT_GT(off.ate_m.rmse, 0.05);
  EvalOptions o;
  o.t_offset_s = 0.1234;
  const EvalResult on = evaluate(gt, est, o);
  EXPECT_EQ(on.matched, 400u);
  EXPECT_LT(on.ate_m.rmse, 1e-9);
  EXPECT_LT(on.max_abs_dt_s, 1e-9);
  EXPECT_EQ(on.t_offset_s, 0.1234);
  EXPECT_EQ(on.matches.front().t_ns, est.front().t_ns + 123400000);  // ground-truth time
  for (const double bad : {std::nan(""), 4.1e9, -1e300}) {
    o.t_offset_s = bad;
    ASSERT_EQ(o.validate().size(), 1u);
    EXPECT_EQ(o.validate()[0], "t_offset_s must be within +-4e9 s");
  }
  // Too few matches: the message says the stamps were shifted.
  o.t_offset_s = 100.0;
  try {
    evaluate(gt, est, o);
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("only 0 of 400 estimate poses match a ground-truth pose "
                                          "within 0.01 s after adding 100 s to their stamps (need "
                                          "10): time bases differ by 99.877 s",
                                          0),
              0u)
        << e.what();
  }
}

// An estimate exact for 2 s that then drifts sideways at 5 cm/s: aligned on its first 2 s, the
// error is the drift itself; aligned on everything, the fit spreads it.
TEST(Evaluation, AligningOnTheFirstSecondsShowsTheDriftFromTheStart) {
  const auto gt = along_x(200, 50000000, [](int i) { return 0.05 * i; });  // 1 m/s, 10 s
  auto est = gt;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const double t = 0.05 * static_cast<double>(i);
    if (t > 2.0) est[i].p_w_b.y() += 0.05 * (t - 2.0);
  }
  EvalOptions first;
  first.align_first_s = 2.0;
  const EvalResult r = evaluate(gt, est, first);
  EXPECT_EQ(r.aligned_on, 41u);  // 0 to 2 s
  EXPECT_EQ(r.align_first_s, 2.0);
  EXPECT_LT(r.transform.t.norm(), 1e-9);
  EXPECT_NEAR(r.ate_m.max, 0.05 * 7.95, 1e-9);
  double sum = 0.0;
  for (int i = 41; i < 200; ++i) sum += std::pow(0.05 * (0.05 * i - 2.0), 2);
  EXPECT_NEAR(r.ate_m.rmse, std::sqrt(sum / 200.0), 1e-9);
  const EvalResult all = evaluate(gt, est, EvalOptions{});
  EXPECT_EQ(all.aligned_on, 200u);
  EXPECT_LT(all.ate_m.max, 0.6 * r.ate_m.max);

  // Too short a span to fit the alignment: one pose for posyaw, two for se3.
  first.align_first_s = 0.01;
  try {
    evaluate(gt, est, first);
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()),
              "only 1 matched pose(s) in the first 0.01 s to align on (posyaw needs 2): lengthen "
              "--align-first");
  }
  first.align_first_s = 0.06;
  first.align = Alignment::kSe3;
  EXPECT_THROW(evaluate(gt, est, first), EvalError);
  first.align = Alignment::kNone;
  EXPECT_EQ(evaluate(gt, est, first).aligned_on, 0u);  // nothing is fitted
  // A span past the end takes every pose, as no --align-first does.
  first.align = Alignment::kPosYaw;
  first.align_first_s = 1e300;
  const EvalResult everything = evaluate(gt, est, first);
  EXPECT_EQ(everything.aligned_on, 200u);
  EXPECT_EQ(everything.ate_m.rmse, all.ate_m.rmse);
  first.align_first_s = -1.0;
  ASSERT_EQ(first.validate().size(), 1u);
  EXPECT_EQ(first.validate()[0], "align_first_s must be >= 0 s");
}

// A static start fixes no rotation: aligning on it alone is refused, not left to the noise.
TEST(Evaluation, AligningOnAStaticStartIsRefused) {
  auto gt = make_trajectory(10.0, 20.0);
  for (std::size_t i = 0; i < 20; ++i) gt[i].p_w_b = gt[20].p_w_b;  // still for the first 1 s
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto est = transformed(gt, 1.0, yaw, Eigen::Vector3d(1.0, 2.0, 0.0));
  EvalOptions o;
  o.align_first_s = 0.5;
  try {
    evaluate(gt, est, o);
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()),
              "the 11 poses of the first 0.5 s barely move (0.000 m horizontally; posyaw needs "
              "0.05 m to fit its rotation): lengthen --align-first");
    EXPECT_EQ(e.subject(), EvalError::Subject::kEstimate);
  }
  o.align = Alignment::kSe3;
  try {
    evaluate(gt, est, o);
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()),
              "the 11 poses of the first 0.5 s barely move (0.000 m off their main line; se3 "
              "needs 0.05 m to fit its rotation): lengthen --align-first");
  }
  o.align_first_s = 3.0;
  const EvalResult moving = evaluate(gt, est, o);
  EXPECT_LT(moving.ate_m.rmse, 1e-9);
  EXPECT_NEAR(factors::yaw_of(moving.transform.R), -0.5, 1e-9);
}

// A motion capture that sees the body at the start and the end only (TUM VI's corridors): the
// estimate is compared where the ground truth has poses, and one that lies wholly in its hole
// is refused with that hole named.
TEST(Evaluation, AGroundTruthWithAHoleIsComparedWhereItHasPoses) {
  const auto full = make_trajectory(20.0, 100.0);
  std::vector<NavState> gt;
  for (const NavState& s : full) {
    const double t = static_cast<double>(s.t_ns - kT0) * 1e-9;
    if (t < 1.5 || t >= 19.0) gt.push_back(s);
  }
  const std::vector<CoveredSpan> spans = covered_spans(gt);
  ASSERT_EQ(spans.size(), 2u);
  EXPECT_EQ(spans[0].first_ns, kT0);
  EXPECT_EQ(spans[0].last_ns, kT0 + 1490000000);
  EXPECT_EQ(spans[1].first_ns, kT0 + 19000000000);
  std::vector<NavState> est;
  for (std::size_t i = 100; i < full.size(); i += 5) est.push_back(full[i]);  // 1-20 s, 20 Hz
  EvalOptions tight;
  tight.max_dt_s = 0.005;                         // the 1.5 s pose is 10 ms from the hole's edge
  const EvalResult r = evaluate(gt, est, tight);  // 30 of 380 match: 8 %
  EXPECT_EQ(r.matched, 30u);
  EXPECT_LT(r.ate_m.rmse, 1e-9);
  // Coverage and path length over the covered stretches: 1.0-1.45 s of 0-1.49 s and 19.0-19.95 s
  // of 19.0-19.99 s, the chord across the hole left out.
  EXPECT_NEAR(r.coverage, (0.45 + 0.95) / (1.49 + 0.99), 1e-12);
  double path = 0.0;
  for (std::size_t i = 100; i + 5 < full.size(); i += 5) {
    const double t = static_cast<double>(full[i].t_ns - kT0) * 1e-9;
    if (t < 1.44 || t > 18.99) path += (full[i + 5].p_w_b - full[i].p_w_b).norm();
  }
  EXPECT_NEAR(r.path_length_m, path, 1e-9);

  std::vector<NavState> inside;
  for (const NavState& s : est) {
    const double t = static_cast<double>(s.t_ns - kT0) * 1e-9;
    if (t > 5.0 && t < 15.0) inside.push_back(s);
  }
  try {
    evaluate(gt, inside, EvalOptions{});
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()),
              "only 0 of 199 estimate poses match a ground-truth pose within 0.01 s (need 10): "
              "the estimate's poses fall where the ground truth has none: it has a hole of 17.510 "
              "s from 1403715274.752 to 1403715292.262 s");
  }
}

TEST(Evaluation, SecondsReadAsNanosecondsGivesUnitHint) {
  const auto gt = make_trajectory(20.0, 20.0);
  auto est = gt;
  for (auto& s : est) s.t_ns /= 1000000000LL;  // seconds in a column read as nanoseconds
  try {
    evaluate(gt, est, EvalOptions{});
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "estimate times look like seconds while ground truth is in nanoseconds"),
              std::string::npos)
        << e.what();
  }
}

TEST(Evaluation, OverlappingButOffsetTimesGiveMaxDtHint) {
  const auto gt = make_trajectory(20.0, 20.0);
  const auto est = make_trajectory(20.0, 20.0, kT0 + 25000000LL);  // half a period off
  try {
    evaluate(gt, est, EvalOptions{});
    FAIL() << "expected EvalError";
  } catch (const EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("the nearest ground-truth pose is typically 0.0250 s "
                                         "away (median); raise max-dt (now 0.01 s)"),
              std::string::npos)
        << e.what();
  }
  EvalOptions o;
  o.max_dt_s = 0.03;
  EXPECT_EQ(evaluate(gt, est, o).matched, 399u);
}

TEST(Evaluation, TumInSecondsAndNanosecondsGiveIdenticalResults) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("vins_eval_units_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const auto gt = make_trajectory(20.0, 50.0);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.03);
  auto est = transformed(gt, 1.0, yaw_rotation(0.4), Eigen::Vector3d(1, 2, 0));
  for (auto& s : est) {
    s.p_w_b += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    s.t_ns += 1234567;  // 1.23 ms off the ground truth
  }
  {
    datasets::TumWriter seconds_file((dir / "gt_s.tum").string());
    std::ofstream ns_file(dir / "gt_ns.tum");
    for (const auto& s : gt) {
      seconds_file.write(s);
      ns_file << s.t_ns << ' ' << std::setprecision(17) << s.p_w_b.x() << ' ' << s.p_w_b.y() << ' '
              << s.p_w_b.z() << ' ' << s.q_w_b.x() << ' ' << s.q_w_b.y() << ' ' << s.q_w_b.z()
              << ' ' << s.q_w_b.w() << '\n';
    }
    datasets::TumWriter est_file((dir / "est.tum").string());
    for (const auto& s : est) est_file.write(s);
  }
  const auto gt_s = datasets::read_trajectory((dir / "gt_s.tum").string());
  const auto gt_ns = datasets::read_trajectory((dir / "gt_ns.tum").string());
  const auto est_read = datasets::read_trajectory((dir / "est.tum").string());
  fs::remove_all(dir);
  EXPECT_EQ(gt_s.unit, datasets::TimeUnit::kSeconds);
  EXPECT_EQ(gt_ns.unit, datasets::TimeUnit::kNanoseconds);
  const EvalResult a = evaluate(gt_s.states, est_read.states, EvalOptions{});
  const EvalResult b = evaluate(gt_ns.states, est_read.states, EvalOptions{});
  EXPECT_EQ(a.matched, gt.size());
  EXPECT_EQ(a.matched, b.matched);
  EXPECT_NEAR(a.max_abs_dt_s, 0.001234567, 1e-12);
  EXPECT_EQ(a.max_abs_dt_s, b.max_abs_dt_s);
  EXPECT_NEAR(a.ate_m.rmse, b.ate_m.rmse, 1e-8);  // positions printed with 9 vs 17 digits
  EXPECT_NEAR(a.drift_pct, b.drift_pct, 1e-6);
  EXPECT_NEAR(a.ate_m.rmse, 0.03 * std::sqrt(3.0), 0.1 * 0.03 * std::sqrt(3.0));
}

TEST(Evaluation, RealV102GroundTruthTransformedAndSubsampled) {
  const auto file =
      datasets::read_euroc_state_csv(std::string(VINS_SHARED_DATA_DIR) +
                                     "/groundtruth/V1_02_medium_state_groundtruth_estimate0.csv");
  // A 20 Hz estimate in another world frame (yaw + offset), stamped 2 ms late.
  std::vector<NavState> est;
  for (std::size_t i = 0; i < file.size(); i += 10) est.push_back(file[i]);
  est = transformed(est, 1.0, yaw_rotation(-1.3), Eigen::Vector3d(10, -4, 0.5));
  for (auto& s : est) s.t_ns += 2000000;
  const EvalResult r = evaluate(file, est, EvalOptions{});
  EXPECT_EQ(r.matched, est.size());
  EXPECT_GT(r.coverage, 0.99);
  EXPECT_LT(r.ate_m.rmse, 1e-6);  // the 6-digit file values survive exactly
  EXPECT_LT(r.rot_deg.rmse, 1e-4);
  EXPECT_NEAR(r.sim3_scale, 1.0, 1e-9);
  EXPECT_GT(r.path_length_m, 60.0);  // V1_02 is about 76 m long
  EXPECT_LT(r.path_length_m, 90.0);
  EXPECT_LT(r.drift_pct, 1e-5);
}

TEST(Evaluation, StatsAndOptions) {
  const ErrorStats s = compute_stats({3.0, 1.0, 2.0, 4.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(30.0 / 4.0));
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_TRUE(std::isnan(compute_stats({}).rmse));
  EXPECT_EQ(parse_alignment("sim3"), Alignment::kSim3);
  EXPECT_THROW(parse_alignment("se2"), std::invalid_argument);
  EvalOptions bad;
  bad.max_dt_s = 0.0;
  EXPECT_EQ(bad.validate().size(), 1u);
  EXPECT_THROW(evaluate(make_trajectory(5, 10), make_trajectory(5, 10), bad),
               std::invalid_argument);
}

TEST(Evaluation, JsonHasTheDocumentedKeys) {
  const auto gt = make_trajectory(30.0, 20.0);
  const JsonValue j = to_json(evaluate(gt, gt, EvalOptions{}));
  for (const char* key :
       {"align", "matched", "coverage", "ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m",
        "rot_rmse_deg", "scale", "drift_pct", "rpe", "transform"}) {
    EXPECT_NE(j.find(key), nullptr) << key;
  }
  EXPECT_EQ(j.find("align")->text(), "posyaw");
  EXPECT_EQ(j.find("matched")->number(), 600.0);
  EXPECT_EQ(j.find("rpe")->size(), 6u);
  const std::string text = j.dump(0);
  EXPECT_EQ(text.rfind("{\"align\":\"posyaw\",\"max_dt_s\":0.01,", 0), 0u) << text;
}

/// An estimate of `gt` with errors drawn from `c` (position in the world, rotation as a right
/// increment), and c as every pose's covariance.
struct NoisyEstimate {
  std::vector<NavState> est;
  std::vector<datasets::PoseCovariance> covariances;
};
NoisyEstimate noisy_estimate(const std::vector<NavState>& gt,
                             const Eigen::Matrix<double, 6, 6>& c) {
  std::mt19937 rng(11);
  std::normal_distribution<double> unit(0.0, 1.0);
  const Eigen::Matrix<double, 6, 6> L = c.llt().matrixL();
  NoisyEstimate out;
  for (const NavState& g : gt) {
    Eigen::Matrix<double, 6, 1> z;
    for (int i = 0; i < 6; ++i) z(i) = unit(rng);
    const Eigen::Matrix<double, 6, 1> e = L * z;
    NavState s = g;
    s.p_w_b += e.head<3>();
    // R_gt = R_est Exp(dtheta): the estimate is the truth turned back by dtheta.
    s.q_w_b = (g.q_w_b * factors::exp_quat(-e.tail<3>())).normalized();
    out.est.push_back(s);
    out.covariances.push_back({s.t_ns, c});
  }
  return out;
}

TEST(Evaluation, NeesIsThreeForErrorsDrawnFromTheCovariance) {
  const std::vector<NavState> gt = make_trajectory(200.0, 20.0);
  Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Zero();
  c.topLeftCorner<3, 3>() << 4e-4, 1e-4, 0, 1e-4, 2e-4, 0, 0, 0, 9e-4;
  c.bottomRightCorner<3, 3>() << 1e-5, 0, 2e-6, 0, 4e-5, 0, 2e-6, 0, 2e-5;
  const NoisyEstimate noisy = noisy_estimate(gt, c);
  EvalOptions options;
  options.align = Alignment::kNone;
  const EvalResult r = evaluate(gt, noisy.est, options);
  const NeesResult n = nees(r, noisy.est, noisy.covariances);
  EXPECT_EQ(n.poses, gt.size());
  EXPECT_NEAR(n.position_mean, 3.0, 0.15);
  EXPECT_NEAR(n.rotation_mean, 3.0, 0.15);
  EXPECT_NEAR(n.position_within_95, 0.95, 0.015);
  EXPECT_NEAR(n.rotation_within_95, 0.95, 0.015);
  EXPECT_NEAR(n.position_sigma_m, std::sqrt(15e-4), 1e-12);
  EXPECT_NEAR(n.rotation_sigma_deg, std::sqrt(7e-5) * 180.0 / M_PI, 1e-12);

  // Covariances four times too large: a quarter of the NEES.
  std::vector<datasets::PoseCovariance> large = noisy.covariances;
  for (datasets::PoseCovariance& p : large) p.covariance *= 4.0;
  const NeesResult conservative = nees(r, noisy.est, large);
  EXPECT_NEAR(conservative.position_mean, n.position_mean / 4.0, 1e-9);
  EXPECT_NEAR(conservative.rotation_mean, n.rotation_mean / 4.0, 1e-9);

  // The alignment turns the position covariance with the estimate: the same NEES after a yaw
  // and a shift of the whole estimate, aligned back by posyaw.
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  NoisyEstimate moved = noisy;
  for (NavState& s : moved.est) {
    s.p_w_b = yaw * s.p_w_b + Eigen::Vector3d(5, -2, 1);
    s.q_w_b = yaw * s.q_w_b;
  }
  for (datasets::PoseCovariance& p : moved.covariances) {
    const Eigen::Matrix3d R = yaw.toRotationMatrix();
    p.covariance.topLeftCorner<3, 3>() = R * p.covariance.topLeftCorner<3, 3>() * R.transpose();
  }
  options.align = Alignment::kPosYaw;
  const NeesResult aligned = nees(evaluate(gt, moved.est, options), moved.est, moved.covariances);
  EXPECT_NEAR(aligned.position_mean, n.position_mean, 0.05);
  EXPECT_NEAR(aligned.rotation_mean, n.rotation_mean, 1e-3);
}

TEST(Evaluation, NeesNeedsACovarianceAtAMatchedStamp) {
  const std::vector<NavState> gt = make_trajectory(20.0, 20.0);
  const NoisyEstimate noisy = noisy_estimate(gt, 1e-4 * Eigen::Matrix<double, 6, 6>::Identity());
  const EvalResult r = evaluate(gt, noisy.est, EvalOptions{});
  std::vector<datasets::PoseCovariance> elsewhere = noisy.covariances;
  for (datasets::PoseCovariance& p : elsewhere) p.t_ns += 1;
  try {
    nees(r, noisy.est, elsewhere);
    ADD_FAILURE() << "no EvalError";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()),
              "no matched pose of the estimate has a covariance (their stamps differ)");
    EXPECT_EQ(e.subject(), EvalError::Subject::kEstimate);
  }
  // Covariances for half the poses: NEES over those.
  std::vector<datasets::PoseCovariance> half;
  for (std::size_t i = 0; i < noisy.covariances.size(); i += 2)
    half.push_back(noisy.covariances[i]);
  EXPECT_EQ(nees(r, noisy.est, half).poses, half.size());
}

}  // namespace
}  // namespace vins::app
