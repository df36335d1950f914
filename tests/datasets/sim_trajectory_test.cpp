// Simulator trajectories: analytic derivatives, static start, noise-free IMU integrates back to
// the truth, smoothing spline fits, real recorded trajectories.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "datasets/input_error.h"
#include "datasets/sim_trajectory.h"
#include "datasets/simulator.h"
#include "datasets/trajectory_io.h"
#include "factors/imu_preintegration.h"
#include "factors/rotation.h"

namespace vins::datasets {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double rotation_error_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return factors::log_quat(a.conjugate() * b).norm() / kDeg;
}

TEST(SimTrajectory, AnalyticDerivativesMatchFiniteDifferences) {
  SimOptions options;
  options.static_duration_s = 3.0;
  const double h = 1e-5;
  for (const std::string& name : builtin_trajectory_names()) {
    SCOPED_TRACE(name);
    const auto traj = make_builtin_trajectory(name, options);
    for (double t : {0.31, 2.9, 3.2, 3.77, 4.4, 4.6, 7.77, 13.2, 41.0}) {
      SCOPED_TRACE(t);
      const BodyKinematics k = traj->at(t);
      const BodyKinematics kp = traj->at(t + h);
      const BodyKinematics km = traj->at(t - h);
      EXPECT_LT(((kp.p_w_b - km.p_w_b) / (2 * h) - k.v_w_b).norm(), 1e-6);
      EXPECT_LT(((kp.v_w_b - km.v_w_b) / (2 * h) - k.a_w_b).norm(), 1e-6);
      const Eigen::Vector3d omega_num =
          factors::log_quat(km.q_w_b.conjugate() * kp.q_w_b) / (2 * h);
      EXPECT_LT((omega_num - k.omega_b).norm(), 1e-6);
      EXPECT_LT(((kp.omega_b - km.omega_b) / (2 * h) - k.alpha_b).norm(), 1e-6);
      EXPECT_NEAR(k.q_w_b.norm(), 1.0, 1e-12);
    }
  }
}

TEST(SimTrajectory, CameraIsLevelAndLooksAlongXAtRest) {
  SimOptions options;
  const Eigen::Matrix3d C = level_camera_mount(options.T_b_c);
  const Eigen::Matrix3d R_w_c = C * options.T_b_c.topLeftCorner<3, 3>();
  EXPECT_LT((R_w_c.col(2) - Eigen::Vector3d::UnitX()).norm(), 1e-9);  // optical axis
  EXPECT_LT((R_w_c.col(1) + Eigen::Vector3d::UnitZ()).norm(), 1e-9);  // image down
  // EuRoC-like mounting: the body x axis points (nearly) up, as on the real MAV.
  EXPECT_GT(C.col(0).z(), 0.99);
}

TEST(SimTrajectory, StaticStartStandsStillThenMovesSmoothly) {
  SimOptions options;
  options.static_duration_s = 2.0;
  const auto traj = make_builtin_trajectory("static_start", options);
  const BodyKinematics k0 = traj->at(0.0);
  for (double t = 0.0; t <= 2.0; t += 0.05) {
    const BodyKinematics k = traj->at(t);
    EXPECT_EQ(k.p_w_b, k0.p_w_b);
    EXPECT_EQ(k.v_w_b.norm(), 0.0);
    EXPECT_EQ(k.a_w_b.norm(), 0.0);
    EXPECT_EQ(k.omega_b.norm(), 0.0);
    EXPECT_TRUE(k.q_w_b.isApprox(k0.q_w_b, 1e-15));
  }
  // C2: acceleration and angular velocity are continuous across the start and end of the blend.
  for (double tb : {2.0, 3.5}) {
    const BodyKinematics a = traj->at(tb - 1e-7);
    const BodyKinematics b = traj->at(tb + 1e-7);
    EXPECT_LT((a.a_w_b - b.a_w_b).norm(), 1e-5);
    EXPECT_LT((a.alpha_b - b.alpha_b).norm(), 1e-5);
  }
  EXPECT_GT(traj->at(6.0).v_w_b.norm(), 0.3);  // really moving afterwards
}

TEST(SimTrajectory, SlowHoverIsBarelyExcitedAndFastRotationIsFast) {
  SimOptions options;
  const auto hover = make_builtin_trajectory("slow_hover", options);
  const auto fast = make_builtin_trajectory("fast_rotation", options);
  double hover_acc = 0.0, hover_gyr = 0.0, fast_gyr = 0.0;
  for (double t = 0.0; t < 30.0; t += 0.01) {
    hover_acc = std::max(hover_acc, hover->at(t).a_w_b.norm());
    hover_gyr = std::max(hover_gyr, hover->at(t).omega_b.norm());
    fast_gyr = std::max(fast_gyr, fast->at(t).omega_b.norm());
  }
  EXPECT_LT(hover_acc, 0.02);
  EXPECT_LT(hover_gyr, 0.02);
  EXPECT_GT(fast_gyr, 2.5);
}

TEST(SimTrajectory, RandomLongDependsOnSeedOnly) {
  SimOptions a;
  a.seed = 11;
  SimOptions b = a;
  SimOptions c = a;
  c.seed = 12;
  const auto ta = make_builtin_trajectory("random_long", a);
  const auto tb = make_builtin_trajectory("random_long", b);
  const auto tc = make_builtin_trajectory("random_long", c);
  EXPECT_EQ(ta->at(123.4).p_w_b, tb->at(123.4).p_w_b);
  EXPECT_GT((ta->at(123.4).p_w_b - tc->at(123.4).p_w_b).norm(), 1e-3);
  double max_speed = 0.0, max_acc = 0.0, max_gyr = 0.0;
  for (double t = 0.0; t < 600.0; t += 0.1) {
    const BodyKinematics k = ta->at(t);
    max_speed = std::max(max_speed, k.v_w_b.norm());
    max_acc = std::max(max_acc, k.a_w_b.norm());
    max_gyr = std::max(max_gyr, k.omega_b.norm());
  }
  EXPECT_GT(max_speed, 0.3);
  EXPECT_LT(max_speed, 4.0);
  EXPECT_LT(max_acc, 5.0);
  EXPECT_LT(max_gyr, 2.0);
}

/// RK4 over pairs of IMU intervals (step 2 dt, the middle sample as the midpoint) from the true
/// initial state; returns the largest position [m] and rotation [deg] errors against the truth.
std::pair<double, double> integrate_rk4(const SimImuData& data, double g_norm) {
  const Eigen::Vector3d G(0.0, 0.0, g_norm);
  const auto& m = data.measurements;
  const auto& truth = data.truth;
  Eigen::Vector4d q = truth[0].q_w_b.coeffs();  // x, y, z, w
  Eigen::Vector3d v = truth[0].v_w_b;
  Eigen::Vector3d p = truth[0].p_w_b;
  struct Deriv {
    Eigen::Vector4d dq;
    Eigen::Vector3d dv, dp;
  };
  auto f = [&](const Eigen::Vector4d& qc, const Eigen::Vector3d& vc, std::size_t i) {
    const Eigen::Vector3d w = m[i].gyr - truth[i].bg;
    const Eigen::Vector3d acc = m[i].acc - truth[i].ba;
    const Eigen::Quaterniond qq(qc[3], qc[0], qc[1], qc[2]);
    const Eigen::Quaterniond dq = qq * Eigen::Quaterniond(0.0, w.x(), w.y(), w.z());
    Deriv d;
    d.dq = 0.5 * dq.coeffs();
    d.dv = qq.normalized() * acc - G;
    d.dp = vc;
    return d;
  };
  double max_p = 0.0, max_r = 0.0;
  for (std::size_t k = 0; k + 2 < m.size(); k += 2) {
    const double h = static_cast<double>(m[k + 2].t_ns - m[k].t_ns) * 1e-9;
    const Deriv k1 = f(q, v, k);
    const Deriv k2 = f(q + 0.5 * h * k1.dq, v + 0.5 * h * k1.dv, k + 1);
    const Deriv k3 = f(q + 0.5 * h * k2.dq, v + 0.5 * h * k2.dv, k + 1);
    const Deriv k4 = f(q + h * k3.dq, v + h * k3.dv, k + 2);
    q += h / 6.0 * (k1.dq + 2 * k2.dq + 2 * k3.dq + k4.dq);
    v += h / 6.0 * (k1.dv + 2 * k2.dv + 2 * k3.dv + k4.dv);
    p += h / 6.0 * (k1.dp + 2 * k2.dp + 2 * k3.dp + k4.dp);
    q.normalize();
    const factors::NavState& t = truth[k + 2];
    max_p = std::max(max_p, (p - t.p_w_b).norm());
    max_r =
        std::max(max_r, rotation_error_deg(Eigen::Quaterniond(q[3], q[0], q[1], q[2]), t.q_w_b));
  }
  return {max_p, max_r};
}

TEST(SimImu, NoiseFreeImuIntegratesBackToTheTruthForEveryBuiltin) {
  for (const std::string& name : builtin_trajectory_names()) {
    SCOPED_TRACE(name);
    SimOptions options;
    options.trajectory = name;
    options.add_noise = false;
    const auto traj = make_builtin_trajectory(name, options);
    const SimImuData data =
        simulate_imu(*traj, kBuiltinStartNs, kBuiltinStartNs + 10'000'000'000LL, options);
    ASSERT_EQ(data.measurements.size(), 2001u);
    const auto [max_p, max_r] = integrate_rk4(data, options.imu_noise.g_norm);
    EXPECT_LT(max_p, 1e-3);
    EXPECT_LT(max_r, 0.01);
  }
}

TEST(SimImu, PreintegrationOverOneSecondPredictsTheTruth) {
  // The project's own midpoint preintegration on the noise-free IMU, 1 s windows.
  SimOptions options;
  options.add_noise = false;
  for (const std::string& name : {std::string("figure8"), std::string("fast_rotation")}) {
    SCOPED_TRACE(name);
    const auto traj = make_builtin_trajectory(name, options);
    const SimImuData data =
        simulate_imu(*traj, kBuiltinStartNs, kBuiltinStartNs + 10'000'000'000LL, options);
    const Eigen::Vector3d G(0.0, 0.0, options.imu_noise.g_norm);
    for (std::size_t start = 0; start + 200 < data.truth.size(); start += 200) {
      const factors::NavState& s0 = data.truth[start];
      factors::ImuPreintegration pre(options.imu_noise, s0.ba, s0.bg, data.measurements[start]);
      for (std::size_t k = start + 1; k <= start + 200; ++k) pre.add(data.measurements[k]);
      const factors::NavState pred = pre.predict(s0, G);
      const factors::NavState& s1 = data.truth[start + 200];
      EXPECT_LT((pred.p_w_b - s1.p_w_b).norm(), 1e-3);
      EXPECT_LT((pred.v_w_b - s1.v_w_b).norm(), 2e-3);
      EXPECT_LT(rotation_error_deg(pred.q_w_b, s1.q_w_b), 0.01);
    }
  }
}

TEST(SimTrajectory, SmoothingSplineFitsAndDifferentiates) {
  std::vector<double> t;
  std::vector<std::vector<double>> y(1);
  for (int i = 0; i <= 2000; ++i) {
    t.push_back(i * 0.005);
    y[0].push_back(std::sin(2.0 * 3.14159265358979 * 0.5 * t.back()));
  }
  const auto curves = BSplineCurve::fit(5, t, y, 0.05, 5.0);
  ASSERT_EQ(curves.size(), 1u);
  const double w = 3.14159265358979;
  for (double s = 1.0; s < 9.0; s += 0.37) {
    const ScalarJet j = curves[0].eval(s);
    EXPECT_NEAR(j.value, std::sin(w * s), 1e-4);
    EXPECT_NEAR(j.d1, w * std::cos(w * s), 1e-3);
    EXPECT_NEAR(j.d2, -w * w * std::sin(w * s), 1e-2);
    // Derivatives are analytic: they agree with finite differences of the spline itself.
    const double h = 1e-5;
    EXPECT_NEAR((curves[0].eval(s + h).value - curves[0].eval(s - h).value) / (2 * h), j.d1, 1e-6);
    EXPECT_NEAR((curves[0].eval(s + h).d1 - curves[0].eval(s - h).d1) / (2 * h), j.d2, 1e-5);
  }
}

TEST(SimTrajectory, RecordedV101IsFollowedClosely) {
  const std::string path =
      std::string(VINS_SHARED_DATA_DIR) + "/groundtruth/V1_01_easy_body_tum_20hz.txt";
  const TrajectoryFile file = read_trajectory(path);
  SimOptions options;
  const auto traj = fit_recorded_trajectory("v101", file.states, 0.0, options.file_knot_spacing_s,
                                            options.file_cutoff_hz);
  const std::int64_t t0 = file.states.front().t_ns;
  double sum_p2 = 0.0, max_r = 0.0, max_acc = 0.0, max_gyr = 0.0;
  int n = 0;
  for (const auto& s : file.states) {
    const double t = static_cast<double>(s.t_ns - t0) * 1e-9;
    if (t < 1.0 || t > traj->max_duration_s() - 1.0) continue;
    const BodyKinematics k = traj->at(t);
    sum_p2 += (k.p_w_b - s.p_w_b).squaredNorm();
    max_r = std::max(max_r, rotation_error_deg(k.q_w_b, s.q_w_b));
    max_acc = std::max(max_acc, k.a_w_b.norm());
    max_gyr = std::max(max_gyr, k.omega_b.norm());
    ++n;
  }
  EXPECT_LT(std::sqrt(sum_p2 / n), 0.01);  // RMS position deviation [m]
  EXPECT_LT(max_r, 2.0);
  EXPECT_LT(max_acc, 6.0);  // a drone, not a rattle: plausible accelerations ...
  EXPECT_LT(max_gyr, 2.5);  // ... and rates
  EXPECT_NEAR(traj->max_duration_s(), 144.7, 0.1);
}

/// Writes a TUM file of poses 0.05 s apart moving at 1 m/s along x; `edit` changes the rows.
std::string recorded_file(const std::string& name, const std::function<void(int, double*)>& edit) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("vins_sim_recorded_" + std::to_string(::getpid()) + "_" + name))
                               .string();
  std::ofstream out(path);
  for (int i = 0; i < 200; ++i) {
    double row[2] = {100.0 + 0.05 * i, 0.05 * i};  // t [s], x [m]
    edit(i, row);
    out << std::fixed << row[0] << ' ' << row[1] << " 0 1.5 0 0 0 1\n";
  }
  return path;
}

TEST(SimTrajectory, RecordedGapsAndJumpsAreRefused) {
  const auto refused = [](const std::string& name, const std::function<void(int, double*)>& edit,
                          const std::string& message) {
    SimOptions options;
    options.trajectory_file = recorded_file(name, edit);
    try {
      make_trajectory(options);
      ADD_FAILURE() << name << " was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), options.trajectory_file + message);
    }
    std::filesystem::remove(options.trajectory_file);
  };
  refused(
      "gap", [](int i, double* row) { row[0] += i >= 100 ? 5.0 : 0.0; },
      ":101: a gap of 5.05 s before this pose (the median spacing is 0.05 s): the simulator would "
      "invent the motion in it");
  refused(
      "jump", [](int i, double* row) { row[1] += i == 120 ? 50.0 : 0.0; },
      ":121: the position jumps 50.05 m in 0.05 s (1001 m/s, at most 300): an outlier the fit "
      "would turn into motion");
}

}  // namespace
}  // namespace vins::datasets
