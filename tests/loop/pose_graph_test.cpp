// The 4-DOF pose graph of loop/pose_graph.h: the ZYX helpers it takes from factors/rotation.h,
// the graph's bookkeeping (drift, new nodes, bad indices), and the solve on a simulated drifting
// loop around a circle.
#include "loop/pose_graph.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "factors/rotation.h"

namespace vins::loop {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

using factors::yaw_of;

Eigen::Matrix3d rot_z(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Eigen::Matrix3d rot_y(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}

Eigen::Matrix3d rot_x(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

Eigen::Matrix3d ypr(double yaw, double pitch, double roll) {
  return rot_z(yaw) * rot_y(pitch) * rot_x(roll);
}

Eigen::Isometry3d pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = p;
  return T;
}

/// a - b moved into (-pi, pi].
double angle_diff(double a, double b) { return std::remainder(a - b, 2.0 * kPi); }

double pitch_of(const Eigen::Matrix3d& R) { return std::asin(std::clamp(-R(2, 0), -1.0, 1.0)); }
double roll_of(const Eigen::Matrix3d& R) { return std::atan2(R(2, 1), R(2, 2)); }

/// Largest absolute difference of the 3x4 parts of two poses.
double max_abs_diff(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix().topRows<3>() - b.matrix().topRows<3>()).cwiseAbs().maxCoeff();
}

/// A loop around a circle and its drifting odometry.
struct Circle {
  std::vector<Eigen::Isometry3d> truth;
  std::vector<Eigen::Isometry3d> odometry;

  /// The true pose of keyframe j in the body frame of keyframe i, as a loop detector would
  /// measure it.
  Eigen::Isometry3d true_relative(int i, int j) const { return truth[i].inverse() * truth[j]; }
};

/// n keyframes on a 3 m circle (the last one back on the first), heading along the circle, with
/// a roll and pitch wobble of up to 5 deg and a 5 cm height wobble. The odometry accumulates the
/// true relative poses with a world-z yaw error of yaw_drift per keyframe (about gravity: roll
/// and pitch stay right, as a VIO's do), a scale error and a constant body-frame offset per step.
Circle make_circle(int n, double yaw_drift, double scale_error, const Eigen::Vector3d& step_bias) {
  Circle c;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * kPi * k / (n - 1);
    const Eigen::Vector3d p(3.0 * std::sin(a), 3.0 * (1.0 - std::cos(a)), 0.05 * std::sin(2 * a));
    c.truth.push_back(pose(ypr(a, 4.0 * kDeg * std::sin(5 * a), 5.0 * kDeg * std::sin(3 * a)), p));
  }
  c.odometry.push_back(c.truth[0]);
  for (int k = 1; k < n; ++k) {
    const Eigen::Isometry3d& prev = c.odometry[k - 1];
    const Eigen::Vector3d step = (1.0 + scale_error) * c.true_relative(k - 1, k).translation();
    const Eigen::Matrix3d R = rot_z(yaw_drift * k) * c.truth[k].linear();
    c.odometry.push_back(pose(R, prev.translation() + prev.linear() * (step + step_bias)));
  }
  return c;
}

/// The drifting circle of the loop tests: 0.2 deg of yaw, 1 % scale and 2 mm sideways per
/// keyframe (steps are 0.32 m), i.e. about 12 deg and 0.9 m off at the end.
Circle drifting_circle() { return make_circle(60, 0.2 * kDeg, 0.01, Eigen::Vector3d(0, 0.002, 0)); }

/// Sigmas that match drifting_circle(): an odometry edge is off by about 3.5 mrad and 5 mm per
/// keyframe; the loops are the true relative poses, so they are made far tighter.
PoseGraphOptions circle_options() {
  PoseGraphOptions o;
  o.odometry_sigma_m = 0.005;
  o.odometry_sigma_rad = 0.0035;
  o.loop_sigma_m = 0.001;
  o.loop_sigma_rad = 0.00005;
  o.loop_sigma_per_m = 0.0;  // the loops are exact whatever the distance
  return o;
}

PoseGraph graph_of(const Circle& c, const PoseGraphOptions& options) {
  PoseGraph g(options);
  for (const Eigen::Isometry3d& T : c.odometry) g.add_node(T);
  return g;
}

double position_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double yaw_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return std::abs(angle_diff(yaw_of(a.linear()), yaw_of(b.linear()))) / kDeg;
}

TEST(YawOf, RoundTripsThroughRotZ) {
  for (double yaw : {-kPi + 1e-9, -3.0, -1.2, 0.0, 0.4, 2.5, kPi - 1e-9, kPi}) {
    for (double pitch : {-80.0 * kDeg, -30.0 * kDeg, 0.0, 10.0 * kDeg, 80.0 * kDeg}) {
      for (double roll : {-170.0 * kDeg, -5.0 * kDeg, 0.0, 45.0 * kDeg, 179.0 * kDeg}) {
        const Eigen::Matrix3d R = ypr(yaw, pitch, roll);
        EXPECT_NEAR(angle_diff(yaw_of(R), yaw), 0.0, 1e-12)
            << "yaw " << yaw << " pitch " << pitch << " roll " << roll;
        // The yaw taken out of R, put back: R = rot_z(yaw_of(R)) * (the tilt alone).
        const Eigen::Matrix3d tilt = rot_z(-yaw_of(R)) * R;
        EXPECT_NEAR((tilt - rot_y(pitch) * rot_x(roll)).cwiseAbs().maxCoeff(), 0.0, 1e-12);
        EXPECT_NEAR((factors::yaw_pitch_roll(yaw, pitch, roll) - R).cwiseAbs().maxCoeff(), 0.0,
                    1e-12);
        double p = 0.0, r = 0.0;
        factors::pitch_roll_of(R, &p, &r);
        EXPECT_NEAR(p, pitch, 1e-12);
        EXPECT_NEAR(angle_diff(r, roll), 0.0, 1e-12);
      }
    }
    const Eigen::Matrix3d Rz = rot_z(yaw);
    EXPECT_NEAR(
        (Rz * Eigen::Vector3d::UnitX() - Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0)).norm(),
        0.0, 1e-15);
    EXPECT_NEAR((Rz * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-15);
    EXPECT_NEAR(angle_diff(yaw_of(Rz), yaw), 0.0, 1e-15);
  }
}

TEST(PoseGraph, FreshNodesAreCorrectedToTheirOdometry) {
  // corrected() rebuilds the rotation from the stored yaw and the odometry's roll and pitch, so
  // this checks their extraction too, with yaw on both sides of +-pi.
  PoseGraph g;
  int k = 0;
  for (double yaw : {-kPi + 1e-6, -2.0, 0.3, kPi - 1e-6}) {
    for (double pitch : {-80.0 * kDeg, 0.0, 35.0 * kDeg, 80.0 * kDeg}) {
      for (double roll : {-175.0 * kDeg, 0.0, 60.0 * kDeg}) {
        const Eigen::Isometry3d T = pose(ypr(yaw, pitch, roll), Eigen::Vector3d(k, -2.0 * k, 0.5));
        ASSERT_EQ(g.add_node(T), k);
        EXPECT_LT(max_abs_diff(g.corrected(k), T), 1e-12) << "node " << k;
        EXPECT_LT(max_abs_diff(g.odometry(k), T), 1e-15) << "node " << k;
        ++k;
      }
    }
  }
  EXPECT_EQ(g.size(), k);
  EXPECT_EQ(g.num_loops(), 0);
}

TEST(PoseGraph, OdometryOnlyGraphStaysAtTheOdometry) {
  // A wobbling path that turns through +-pi several times, so the edges' yaws are wrapped.
  PoseGraph g;
  for (int k = 0; k < 40; ++k) {
    const double yaw = 0.5 * k;
    const Eigen::Matrix3d R = ypr(yaw, 0.1 * std::sin(0.7 * k), 0.08 * std::cos(1.3 * k));
    g.add_node(pose(R, Eigen::Vector3d(0.3 * k, std::sin(0.5 * k), 0.01 * k)));
  }
  ASSERT_TRUE(g.optimize());
  double worst = 0.0;
  for (int k = 0; k < g.size(); ++k)
    worst = std::max(worst, max_abs_diff(g.corrected(k), g.odometry(k)));
  EXPECT_LT(worst, 1e-9);  // measured 2.2e-16
}

TEST(PoseGraph, LoopRemovesTheDrift) {
  const Circle c = drifting_circle();
  const int last = static_cast<int>(c.truth.size()) - 1;
  PoseGraph g = graph_of(c, circle_options());
  g.add_loop(0, last, c.true_relative(0, last));
  ASSERT_EQ(g.num_loops(), 1);
  ASSERT_TRUE(g.optimize());

  const double odo_m = position_error(c.odometry[last], c.truth[last]);
  const double odo_deg = yaw_error_deg(c.odometry[last], c.truth[last]);
  const double fixed_m = position_error(g.corrected(last), c.truth[last]);
  const double fixed_deg = yaw_error_deg(g.corrected(last), c.truth[last]);
  double worst_m = 0.0;
  for (int k = 0; k <= last; ++k)
    worst_m = std::max(worst_m, position_error(g.corrected(k), c.truth[k]));
  // Measured: the odometry ends 0.603 m and 11.80 deg off; corrected, 0.43 mm and 0.0009 deg.
  // What is left is the loop's share of the disagreement, about E sigma_loop^2 / sigma_chain^2
  // with the chain's sigma over 59 keyframes and 4 neighbours near sqrt(2) sigma_odometry. The
  // bounds leave a factor 5 to 10 for solver tolerances.
  EXPECT_GT(odo_m, 0.5);
  EXPECT_GT(odo_deg, 10.0);
  EXPECT_LT(fixed_m, odo_m / 10.0);
  EXPECT_LT(fixed_m, 0.002);
  EXPECT_LT(fixed_deg, 0.01);
  // One loop cannot know where the middle of the circle was: its nodes stay up to 7.5 cm off
  // (measured), against 0.60 m for the odometry's end.
  EXPECT_LT(worst_m, 0.15);
  for (int k = 0; k <= last; ++k) {
    const Eigen::Matrix3d Rc = g.corrected(k).linear();
    const Eigen::Matrix3d Ro = g.odometry(k).linear();
    EXPECT_NEAR(roll_of(Rc), roll_of(Ro), 1e-12) << "node " << k;
    EXPECT_NEAR(pitch_of(Rc), pitch_of(Ro), 1e-12) << "node " << k;
  }
}

TEST(PoseGraph, HuberKeepsAWrongLoopFromPullingTheGraph) {
  const Circle c = drifting_circle();
  const int last = static_cast<int>(c.truth.size()) - 1;
  const auto solve = [&](double huber, bool with_wrong_loop) {
    PoseGraphOptions o = circle_options();
    o.loop_huber = huber;
    PoseGraph g = graph_of(c, o);
    for (const auto& [i, j] : {std::pair{0, last}, {1, last}, {0, last - 1}, {2, last - 2}})
      g.add_loop(i, j, c.true_relative(i, j));
    if (with_wrong_loop) {
      Eigen::Isometry3d wrong = c.true_relative(1, last - 1);
      wrong.translation() += Eigen::Vector3d(2.0, 0.0, 0.0);
      g.add_loop(1, last - 1, wrong);
    }
    EXPECT_TRUE(g.optimize());
    std::vector<Eigen::Isometry3d> poses;
    for (int k = 0; k <= last; ++k) poses.push_back(g.corrected(k));
    return poses;
  };
  const auto worst_difference = [&](const std::vector<Eigen::Isometry3d>& a,
                                    const std::vector<Eigen::Isometry3d>& b) {
    double worst = 0.0;
    for (int k = 0; k <= last; ++k) worst = std::max(worst, position_error(a[k], b[k]));
    return worst;
  };
  const double robust = worst_difference(solve(1.0, true), solve(1.0, false));
  // A Huber scale far above any residual here makes the loss plain least squares.
  const double plain = worst_difference(solve(1e9, true), solve(1e9, false));
  // Measured: the wrong loop moves some node by 1.5 mm with Huber, by 0.90 m without it.
  EXPECT_LT(robust, 0.005);
  EXPECT_GT(plain, 0.3);
}

TEST(PoseGraph, DriftIsAYawRotationThatMapsOdometryToCorrected) {
  const Circle c = drifting_circle();
  const int last = static_cast<int>(c.truth.size()) - 1;
  PoseGraph g = graph_of(c, circle_options());
  g.add_loop(0, last, c.true_relative(0, last));
  ASSERT_TRUE(g.optimize());
  double largest_yaw = 0.0;
  for (int k = 0; k <= last; ++k) {
    const Eigen::Isometry3d D = g.drift(k);
    EXPECT_NEAR(D.linear()(2, 2), 1.0, 1e-12) << "node " << k;
    EXPECT_NEAR(D.linear().row(2).head<2>().norm(), 0.0, 1e-12) << "node " << k;
    EXPECT_NEAR(D.linear().col(2).head<2>().norm(), 0.0, 1e-12) << "node " << k;
    EXPECT_LT(max_abs_diff(D * g.odometry(k), g.corrected(k)), 1e-12) << "node " << k;
    largest_yaw = std::max(largest_yaw, std::abs(yaw_of(D.linear())));
  }
  // The check above means something only if the graph was actually moved.
  EXPECT_GT(largest_yaw, 10.0 * kDeg);  // measured 11.80 deg
}

TEST(PoseGraph, AddLoopRejectsBadIndices) {
  PoseGraph g;
  for (int k = 0; k < 3; ++k) g.add_node(pose(rot_z(0.1 * k), Eigen::Vector3d(k, 0.0, 0.0)));
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  EXPECT_THROW(g.add_loop(1, 1, T), std::out_of_range);
  EXPECT_THROW(g.add_loop(2, 1, T), std::out_of_range);
  EXPECT_THROW(g.add_loop(-1, 1, T), std::out_of_range);
  EXPECT_THROW(g.add_loop(0, 3, T), std::out_of_range);
  EXPECT_EQ(g.num_loops(), 0);
  EXPECT_NO_THROW(g.add_loop(0, 2, T));
  EXPECT_EQ(g.num_loops(), 1);
}

TEST(PoseGraph, OptimizeOnAnEmptyOrOneNodeGraphChangesNothing) {
  PoseGraph empty;
  EXPECT_TRUE(empty.optimize());
  EXPECT_EQ(empty.size(), 0);

  PoseGraph one;
  const Eigen::Isometry3d T = pose(ypr(2.0, 0.3, -0.2), Eigen::Vector3d(1.0, 2.0, 3.0));
  one.add_node(T);
  EXPECT_THROW(one.add_loop(0, 0, Eigen::Isometry3d::Identity()), std::out_of_range);
  const Eigen::Isometry3d before = one.corrected(0);
  EXPECT_TRUE(one.optimize());
  EXPECT_EQ(one.size(), 1);
  EXPECT_EQ(max_abs_diff(one.corrected(0), before), 0.0);
  EXPECT_LT(max_abs_diff(one.corrected(0), T), 1e-12);
}

TEST(PoseGraph, FailedSolveKeepsThePreviousPoses) {
  const Circle c = drifting_circle();
  const int last = static_cast<int>(c.truth.size()) - 1;
  PoseGraph g = graph_of(c, circle_options());
  g.add_loop(0, last, c.true_relative(0, last));
  ASSERT_TRUE(g.optimize());
  std::vector<Eigen::Isometry3d> before;
  for (int k = 0; k <= last; ++k) before.push_back(g.corrected(k));
  // A NaN measurement cannot give a usable solution.
  Eigen::Isometry3d broken = c.true_relative(1, last);
  broken.translation().x() = std::numeric_limits<double>::quiet_NaN();
  g.add_loop(1, last, broken);
  EXPECT_FALSE(g.optimize());
  for (int k = 0; k <= last; ++k)
    EXPECT_EQ(max_abs_diff(g.corrected(k), before[k]), 0.0) << "node " << k;
}

TEST(PoseGraph, NewNodeStartsAtOdometryMovedByTheNewestDrift) {
  const Circle c = make_circle(61, 0.2 * kDeg, 0.01, Eigen::Vector3d(0, 0.002, 0));
  const int last = 59;  // the 61st keyframe comes after the loop is closed
  PoseGraph g(circle_options());
  for (int k = 0; k <= last; ++k) g.add_node(c.odometry[k]);
  g.add_loop(0, last, c.true_relative(0, last));
  ASSERT_TRUE(g.optimize());
  const Eigen::Isometry3d D = g.drift(last);
  // The drift must be large, or "moved by the drift" and "left at the odometry" would agree.
  ASSERT_GT(D.translation().norm(), 0.1);  // measured 0.61 m
  ASSERT_EQ(g.add_node(c.odometry[last + 1]), last + 1);
  EXPECT_LT(max_abs_diff(g.corrected(last + 1), D * c.odometry[last + 1]), 1e-12);
  // ... which puts it near the truth: measured 4.2 mm off, against 0.61 m for its odometry.
  EXPECT_LT(position_error(g.corrected(last + 1), c.truth[last + 1]), 0.01);
}

TEST(PoseGraph, IdenticalGraphsGiveBitIdenticalPoses) {
  const Circle c = drifting_circle();
  const int last = static_cast<int>(c.truth.size()) - 1;
  const auto solve = [&] {
    PoseGraph g = graph_of(c, circle_options());
    g.add_loop(0, last, c.true_relative(0, last));
    g.add_loop(1, last, c.true_relative(1, last));
    EXPECT_TRUE(g.optimize());
    return g;
  };
  const PoseGraph a = solve();
  const PoseGraph b = solve();
  for (int k = 0; k <= last; ++k) {
    const Eigen::Matrix4d A = a.corrected(k).matrix();
    const Eigen::Matrix4d B = b.corrected(k).matrix();
    for (int e = 0; e < 16; ++e) EXPECT_EQ(A(e), B(e)) << "node " << k << " entry " << e;
  }
}

// A gap: the true circle's odometry without drift, except that from node 30 on every pose is
// 0.3 m and 2 deg off (what an IMU-carried reset leaves). Tied across the gap by tight odometry
// edges the offset would stay; with the gap edge a loop from the last node to the first pulls
// the nodes after the gap back, and those before it stay where they were.
TEST(PoseGraph, ALoopPullsBackTheNodesAfterAGapAndLeavesThoseBefore) {
  Circle c = make_circle(60, 0.0, 0.0, Eigen::Vector3d::Zero());
  const Eigen::Isometry3d offset = pose(rot_z(2.0 * kDeg), Eigen::Vector3d(0.3, -0.1, 0.0));
  for (int k = 30; k < 60; ++k) c.odometry[k] = offset * c.odometry[k];
  PoseGraphOptions o;
  o.loop_sigma_per_m = 0.0;
  const auto solve = [&](bool mark_gap) {
    PoseGraph g(o);
    for (int k = 0; k < 60; ++k)
      g.add_node(c.odometry[k], mark_gap && k == 30 ? NodeLink::kGap : NodeLink::kOdometry);
    g.add_loop(0, 59, c.true_relative(0, 59));
    g.add_loop(5, 55, c.true_relative(5, 55));
    EXPECT_TRUE(g.optimize());
    return g;
  };
  const PoseGraph gap = solve(true);
  double worst_after = 0.0, worst_before = 0.0;
  for (int k = 0; k < 30; ++k)
    worst_before = std::max(worst_before, position_error(gap.corrected(k), c.truth[k]));
  for (int k = 30; k < 60; ++k)
    worst_after = std::max(worst_after, position_error(gap.corrected(k), c.truth[k]));
  // Measured: 0.01 mm before the gap, 0.12 mm after it (the odometry there: 0.29 m off).
  EXPECT_LT(worst_before, 0.005);
  EXPECT_LT(worst_after, 0.005);
  EXPECT_GT(position_error(c.odometry[45], c.truth[45]), 0.2);
  // Without the gap the tight odometry edges hold the offset against the loops (measured: the
  // worst node 0.32 m off).
  const PoseGraph tight = solve(false);
  double worst_tight = 0.0;
  for (int k = 0; k < 60; ++k)
    worst_tight = std::max(worst_tight, position_error(tight.corrected(k), c.truth[k]));
  EXPECT_GT(worst_tight, 0.2);
}

// loop_sigma_per_m: a loop between keyframes far apart weighs less. Two loops that disagree,
// one between nodes 0.3 m apart and one between nodes 3 m apart, over the same odometry: with
// the distance term the near one wins.
TEST(PoseGraph, AFarLoopWeighsLessThanANearOne) {
  const Circle c = make_circle(60, 0.0, 0.0, Eigen::Vector3d::Zero());
  const int near_j = 59, far_j = 58;
  ASSERT_LT(position_error(c.truth[0], c.truth[near_j]), 0.01);
  ASSERT_GT(position_error(c.truth[0], c.truth[far_j]), 0.3);
  const Eigen::Isometry3d wrong = pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.05, 0, 0));
  const auto solve = [&](double per_m) {
    PoseGraphOptions o;
    o.loop_sigma_per_m = per_m;
    o.loop_huber = 1e9;  // the plain weights
    PoseGraph g(o);
    for (const Eigen::Isometry3d& T : c.odometry) g.add_node(T);
    g.add_loop(0, near_j, c.true_relative(0, near_j));
    g.add_loop(0, far_j, c.true_relative(0, far_j) * wrong);
    EXPECT_TRUE(g.optimize());
    return position_error(g.corrected(near_j), c.truth[near_j]);
  };
  const double equal = solve(0.0);
  const double weighted = solve(0.025);
  // Measured: 0.54 cm with equal weights, 0.21 cm with the distance term.
  EXPECT_LT(weighted, 0.7 * equal) << "equal " << equal << " weighted " << weighted;
}

/// The odometry poses of a segment started anew: the true poses seen from a frame offset by a
/// yaw and a translation (a new initialization is gravity-aligned too).
Eigen::Isometry3d in_frame(double yaw, const Eigen::Vector3d& t, const Eigen::Isometry3d& T) {
  return pose(rot_z(yaw), t) * T;
}

// A reset the odometry did not bridge starts a new segment: no edge to the nodes before, its
// own frame, held at its odometry until a loop ties it to the first segment. The loop then moves
// the whole segment into the first one's frame, exactly (the odometry here is exact), and the
// solve keeps it there.
TEST(PoseGraph, ALoopJoinsANewSegmentIntoTheOlderFrame) {
  const Circle c = make_circle(60, 0.0, 0.0, Eigen::Vector3d::Zero());
  const Eigen::Vector3d offset(5.0, -3.0, 0.2);
  PoseGraph g;
  for (int k = 0; k < 60; ++k) {
    const bool second = k >= 30;
    g.add_node(second ? in_frame(1.0, offset, c.truth[k]) : c.truth[k],
               k == 30 ? NodeLink::kNewSegment : NodeLink::kOdometry);
  }
  EXPECT_EQ(g.segment(29), 0);
  EXPECT_EQ(g.segment(30), 1);
  EXPECT_FALSE(g.connected(0, 30));
  EXPECT_TRUE(g.connected(30, 59));
  EXPECT_EQ(g.components(), 2);
  EXPECT_FALSE(g.has_loop(59));
  // A loop inside the first segment moves nothing of the second (nothing ties them).
  g.add_loop(0, 29, c.true_relative(0, 29));
  ASSERT_TRUE(g.optimize());
  EXPECT_TRUE(g.has_loop(0));
  EXPECT_FALSE(g.has_loop(59));
  for (int k = 30; k < 60; ++k) EXPECT_LT(max_abs_diff(g.corrected(k), g.odometry(k)), 1e-9) << k;
  EXPECT_LT(max_abs_diff(g.drift(59), Eigen::Isometry3d::Identity()), 1e-9);

  g.add_loop(5, 40, c.true_relative(5, 40));
  EXPECT_TRUE(g.connected(0, 59));
  EXPECT_EQ(g.components(), 1);
  EXPECT_TRUE(g.has_loop(59));
  for (int k = 0; k < 60; ++k) EXPECT_LT(max_abs_diff(g.corrected(k), c.truth[k]), 1e-9) << k;
  ASSERT_TRUE(g.optimize());
  for (int k = 0; k < 60; ++k) EXPECT_LT(max_abs_diff(g.corrected(k), c.truth[k]), 1e-6) << k;
  // The newest node's drift takes the new frame's poses into the old one's.
  EXPECT_LT(max_abs_diff(g.drift(59) * in_frame(1.0, offset, c.truth[59]), c.truth[59]), 1e-6);
  // A node after the join starts where its segment now is.
  const int k =
      g.add_node(in_frame(1.0, offset, c.truth[59] * pose(rot_z(0.1), Eigen::Vector3d(0.3, 0, 0))));
  EXPECT_LT(
      max_abs_diff(g.corrected(k), c.truth[59] * pose(rot_z(0.1), Eigen::Vector3d(0.3, 0, 0))),
      1e-6);
}

// Three segments: C joins A first; then a loop from B's node i to C's node j, where it is i's
// side that is newer (A, in C's component, holds the oldest node), so B moves into A's frame
// and node 0 stays put.
TEST(PoseGraph, TheComponentWithTheOlderFirstNodeKeepsItsFrame) {
  const Circle c = make_circle(60, 0.0, 0.0, Eigen::Vector3d::Zero());
  PoseGraph g;
  for (int k = 0; k < 60; ++k) {
    Eigen::Isometry3d T = c.truth[k];
    if (k >= 20 && k < 40) T = in_frame(-2.0, Eigen::Vector3d(1.0, 2.0, -0.5), T);
    if (k >= 40) T = in_frame(2.5, Eigen::Vector3d(-4.0, 0.5, 0.3), T);
    g.add_node(T, k == 20 || k == 40 ? NodeLink::kNewSegment : NodeLink::kOdometry);
  }
  g.add_loop(3, 45, c.true_relative(3, 45));
  EXPECT_TRUE(g.connected(0, 45));
  EXPECT_FALSE(g.connected(0, 25));
  for (int k = 40; k < 60; ++k) EXPECT_LT(max_abs_diff(g.corrected(k), c.truth[k]), 1e-9) << k;
  g.add_loop(25, 50, c.true_relative(25, 50));
  ASSERT_TRUE(g.optimize());
  for (int k = 0; k < 60; ++k) EXPECT_LT(max_abs_diff(g.corrected(k), c.truth[k]), 1e-6) << k;
  EXPECT_LT(max_abs_diff(g.corrected(0), c.truth[0]), 1e-12);
}

}  // namespace
}  // namespace vins::loop
