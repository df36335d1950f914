// trajectory_smoothed.tum (output.write_smoothed): every published pose again, written when the
// window is done with it. On simulated sequences it has the rows of trajectory.tum and is
// closer to the ground truth; with the time offset estimated its early poses carry the
// released offset, not the start value.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "app/pipeline_test_util.h"
#include "app/run_pipeline.h"
#include "config/config.h"
#include "datasets/simulator.h"
#include "datasets/trajectory_io.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

datasets::SimOptions figure8(double duration_s, double time_offset_s = 0.0) {
  datasets::SimOptions o;
  o.trajectory = "figure8";
  o.duration_s = duration_s;
  o.seed = 1;
  o.time_offset_s = time_offset_s;
  return o;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / (name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  return dir;
}

RunRequest smoothed_request(const fs::path& data, const fs::path& out) {
  RunRequest request = vins::test::sim_config_request(data.string());
  request.config.output.write_smoothed = true;
  request.evaluate = true;
  request.output_dir = out.string();
  return request;
}

double ate(const JsonValue& summary) {
  const JsonValue* e = summary.find("evaluation");
  return e ? e->find("ate_rmse_m")->number() : NAN;
}

double smoothed_ate(const JsonValue& summary) {
  const JsonValue* s = summary.find("smoothed");
  const JsonValue* e = s ? s->find("evaluation") : nullptr;
  return e ? e->find("ate_rmse_m")->number() : NAN;
}

/// trajectory.tum and trajectory_smoothed.tum of a run folder, with as many rows, over 150.
struct Trajectories {
  std::vector<factors::NavState> realtime;
  std::vector<factors::NavState> smoothed;
};
Trajectories read_both(const fs::path& run_dir) {
  Trajectories t;
  t.realtime = datasets::read_tum((run_dir / "trajectory.tum").string()).states;
  t.smoothed = datasets::read_tum((run_dir / "trajectory_smoothed.tum").string()).states;
  EXPECT_GT(t.realtime.size(), 150u);
  EXPECT_EQ(t.smoothed.size(), t.realtime.size());
  return t;
}

TEST(SmoothedTrajectory, HasEveryPoseAndIsCloserToTheTruth) {
  const fs::path dir = fresh_dir("vins_smoothed_test");
  datasets::Simulator(figure8(10.0)).write((dir / "data").string());
  RunRequest request = smoothed_request(dir / "data", dir / "run");
  const JsonValue summary = run_pipeline(request);

  const auto [realtime, smoothed] = read_both(dir / "run");
  ASSERT_EQ(smoothed.size(), realtime.size());
  for (std::size_t i = 0; i < realtime.size(); ++i)
    ASSERT_EQ(smoothed[i].t_ns, realtime[i].t_ns) << i;  // the time offset is fixed
  // The newest frame is written at the end as it was published.
  EXPECT_EQ(smoothed.back().p_w_b, realtime.back().p_w_b);
  EXPECT_NE(smoothed.front().p_w_b, realtime.front().p_w_b);

  const JsonValue* s = summary.find("smoothed");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->find("poses_written")->number(), static_cast<double>(smoothed.size()));
  const double lag_mean = s->find("lag_mean_s")->number();
  const double lag_max = s->find("lag_max_s")->number();
  std::cout << "ATE " << 100.0 * ate(summary) << " cm, smoothed " << 100.0 * smoothed_ate(summary)
            << " cm; lag " << lag_mean << " s on average, at most " << lag_max << " s\n";
  EXPECT_GT(lag_mean, 0.5);
  EXPECT_LT(lag_max, 3.0);
  EXPECT_GE(lag_max, lag_mean);
  EXPECT_LT(smoothed_ate(summary), 0.6 * ate(summary));
  EXPECT_LT(smoothed_ate(summary), 0.004);
  EXPECT_NE(format_run_summary(summary).find("smoothed      " + std::to_string(smoothed.size()) +
                                             " poses in trajectory_smoothed.tum, written "),
            std::string::npos)
      << format_run_summary(summary);

  // Without the key there is no file and no summary entry.
  request.config.output.write_smoothed = false;
  request.output_dir = (dir / "off").string();
  const JsonValue off = run_pipeline(request);
  EXPECT_FALSE(fs::exists(dir / "off" / "trajectory_smoothed.tum"));
  EXPECT_EQ(off.find("smoothed"), nullptr);
  fs::remove_all(dir);
}

// A -10 ms offset estimated from 0: trajectory.tum's first poses are written while td is held at
// its start (its first row is stamped image + 0); the smoothed ones are written after its release
// and carry it.
TEST(SmoothedTrajectory, EarlyPosesCarryTheReleasedTimeOffset) {
  const fs::path dir = fresh_dir("vins_smoothed_td_test");
  const datasets::Simulator sim(figure8(10.0, -0.010));
  sim.write((dir / "data").string());
  RunRequest request = smoothed_request(dir / "data", dir / "run");
  request.config.estimator.calibration.time_offset = estimator::TimeOffsetMode::kEstimate;
  const JsonValue summary = run_pipeline(request);

  const auto [realtime, smoothed] = read_both(dir / "run");
  ASSERT_FALSE(smoothed.empty());
  const double shift_ms = static_cast<double>(smoothed.front().t_ns - realtime.front().t_ns) * 1e-6;
  std::cout << "first pose stamped " << shift_ms << " ms from trajectory.tum's; ATE "
            << 100.0 * ate(summary) << " cm, smoothed " << 100.0 * smoothed_ate(summary) << " cm\n";
  EXPECT_NEAR(shift_ms, -10.0, 2.0);
  EXPECT_LT(smoothed_ate(summary), 0.4 * ate(summary));
  EXPECT_LT(smoothed_ate(summary), 0.004);
  fs::remove_all(dir);
}

// The camera blind from 8 to 9.6 s: the window the reset discards is written as published, and
// the smoothed trajectory goes on across the reset like trajectory.tum.
TEST(SmoothedTrajectory, AResetKeepsEveryPose) {
  const fs::path dir = fresh_dir("vins_smoothed_reset_test");
  const datasets::Simulator sim(figure8(16.0));
  sim.write((dir / "data").string());
  RunRequest request = smoothed_request(dir / "data", dir / "run");
  const vins::test::BlindResetRuns runs =
      vins::test::run_blind_reset(request, sim.frames().front().stamp_ns, dir);
  ASSERT_EQ(runs.continued.find("resets")->size(), 1u);
  ASSERT_TRUE(runs.continued.find("resets")->at(0).find("continued")->boolean());
  const auto [realtime, smoothed] = read_both(dir / "continued");
  ASSERT_EQ(smoothed.size(), realtime.size());
  for (std::size_t i = 0; i < realtime.size(); ++i) ASSERT_EQ(smoothed[i].t_ns, realtime[i].t_ns);
  // The frames the reset discards keep their published poses; those that left the window
  // before it have their final ones.
  const std::int64_t reset_ns =
      sim.frames().front().stamp_ns +
      static_cast<std::int64_t>(
          std::llround(runs.continued.find("resets")->at(0).find("t_s")->number() * 1e9));
  std::size_t last = 0;
  while (last + 1 < realtime.size() && realtime[last + 1].t_ns < reset_ns) ++last;
  EXPECT_EQ(smoothed[last].p_w_b, realtime[last].p_w_b);
  EXPECT_TRUE(smoothed[last].q_w_b.coeffs() == realtime[last].q_w_b.coeffs());
  ASSERT_GT(last, 60u);
  EXPECT_NE(smoothed[last - 60].p_w_b, realtime[last - 60].p_w_b);  // 3 s before the reset
  std::cout << "across the reset: ATE " << 100.0 * ate(runs.continued) << " cm, smoothed "
            << 100.0 * smoothed_ate(runs.continued)
            << " cm; restarted: " << 100.0 * ate(runs.restarted) << " / "
            << 100.0 * smoothed_ate(runs.restarted) << " cm\n";
  EXPECT_LT(smoothed_ate(runs.continued), ate(runs.continued));
  // Without the continuation the smoothed poses after the reset are in a frame of their own, as
  // trajectory.tum's.
  EXPECT_GT(smoothed_ate(runs.restarted), 10.0 * smoothed_ate(runs.continued));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace vins::app
