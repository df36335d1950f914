// pose_covariance.csv (output.write_covariance): the marginal covariance of every written pose,
// and its consistency with the errors (NEES) on simulated sequences. With the configs' inflated
// noise (the VINS-Mono habit: IMU densities about twice the simulator's, 1 px of pixel noise
// where the tracks err by tenths) the covariances are larger than the errors; with the
// simulator's own noise they are about right.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "app/evaluation.h"
#include "app/pipeline_test_util.h"
#include "app/run_pipeline.h"
#include "config/config.h"
#include "datasets/simulator.h"
#include "datasets/trajectory_io.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

class PoseCovariance : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("vins_pose_covariance_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    datasets::SimOptions o;
    o.trajectory = "figure8";
    o.duration_s = 10.0;
    o.seed = 1;
    datasets::Simulator(o).write((dir_ / "data").string());
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static RunRequest request(const std::string& name) {
    RunRequest r = vins::test::sim_config_request((dir_ / "data").string());
    r.config.output.write_covariance = true;
    r.evaluate = true;
    r.output_dir = (dir_ / name).string();
    return r;
  }

  static NeesResult nees_of(const JsonValue& summary) {
    const JsonValue* n = summary.find("evaluation")->find("nees");
    EXPECT_NE(n, nullptr);
    return n ? nees_from_json(*n) : NeesResult{};
  }

  static fs::path dir_;
};
fs::path PoseCovariance::dir_;

TEST_F(PoseCovariance, EveryPoseHasOneAndTheDefaultsAreConservative) {
  const JsonValue summary = run_pipeline(request("defaults"));
  const std::vector<factors::NavState> poses =
      datasets::read_tum((dir_ / "defaults" / "trajectory.tum").string()).states;
  const std::vector<datasets::PoseCovariance> covariances =
      datasets::read_pose_covariance((dir_ / "defaults" / "pose_covariance.csv").string());
  ASSERT_GT(poses.size(), 150u);
  ASSERT_EQ(covariances.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) ASSERT_EQ(covariances[i].t_ns, poses[i].t_ns);
  EXPECT_EQ(summary.find("covariances_written")->number(), static_cast<double>(poses.size()));
  const NeesResult n = nees_of(summary);
  std::cout << "defaults: NEES position " << n.position_mean << ", rotation " << n.rotation_mean
            << ", position sigma " << 100.0 * n.position_sigma_m << " cm\n";
  EXPECT_EQ(n.poses, poses.size());
  EXPECT_LT(n.position_mean, 1.0);
  EXPECT_LT(n.rotation_mean, 1.5);
  EXPECT_NE(format_run_summary(summary).find("              NEES position "), std::string::npos);

  RunRequest off = request("off");
  off.config.output.write_covariance = false;
  const JsonValue without = run_pipeline(off);
  EXPECT_FALSE(fs::exists(dir_ / "off" / "pose_covariance.csv"));
  EXPECT_EQ(without.find("covariances_written"), nullptr);
  EXPECT_EQ(without.find("evaluation")->find("nees"), nullptr);
}

TEST_F(PoseCovariance, WithTheSimulatorsNoiseTheyFitTheErrors) {
  RunRequest r = request("true_noise");
  // The simulator's IMU noise (SimOptions::imu_noise) and about the KLT tracks' pixel error.
  const factors::ImuNoiseOptions sim = datasets::SimOptions{}.imu_noise;
  r.config.imu.acc_n = sim.acc_n;
  r.config.imu.acc_w = sim.acc_w;
  r.config.imu.gyr_n = sim.gyr_n;
  r.config.imu.gyr_w = sim.gyr_w;
  r.config.estimator.solver.pixel_sigma = 0.3;
  const NeesResult n = nees_of(run_pipeline(r));
  const NeesResult defaults = nees_of(run_pipeline(request("defaults_again")));
  std::cout << "simulator's noise: NEES position " << n.position_mean << ", rotation "
            << n.rotation_mean << ", position sigma " << 100.0 * n.position_sigma_m << " cm\n";
  // Measured 1.08 / 1.68 over these 10 s (1.47 / 3.07 over 30 s), against 0.23 / 0.36 with the
  // defaults: within a factor of six of a consistent 3 either way.
  EXPECT_GT(n.position_mean, 0.5);
  EXPECT_LT(n.position_mean, 18.0);
  EXPECT_GT(n.rotation_mean, 0.5);
  EXPECT_LT(n.rotation_mean, 18.0);
  EXPECT_GT(n.position_mean, 3.0 * defaults.position_mean);
  EXPECT_GT(n.rotation_mean, 3.0 * defaults.rotation_mean);
}

}  // namespace
}  // namespace vins::app
