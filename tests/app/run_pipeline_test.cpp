// app::run_pipeline in-process: RunRequest::replace_observations decides what the estimator
// sees of each published frame, and only that.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "app/run_pipeline.h"
#include "config/config.h"
#include "datasets/simulator.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

double number(const JsonValue& o, const char* key) {
  const JsonValue* v = o.find(key);
  return v ? v->number() : -1.0;
}

TEST(RunPipeline, ReplacedObservationsAreWhatTheEstimatorSees) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_run_pipeline_test_" + std::to_string(getpid()));
  fs::remove_all(dir);
  datasets::SimOptions o;
  o.trajectory = "figure8";
  o.duration_s = 5.0;
  o.seed = 4;
  datasets::Simulator(o).write((dir / "data").string());
  RunRequest request;
  request.config =
      config::load_config(std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml");
  request.dataset_dir = (dir / "data").string();
  request.show_progress = false;
  request.evaluate = false;

  request.output_dir = (dir / "plain").string();
  const JsonValue plain = run_pipeline(request);
  ASSERT_GT(number(plain, "poses_written"), 0.0);

  int calls = 0;
  request.output_dir = (dir / "same").string();
  request.replace_observations = [&calls](const frontend::FrameFeatures& f) {
    ++calls;
    return f;
  };
  const JsonValue same = run_pipeline(request);
  EXPECT_EQ(calls, number(plain, "frames_published"));
  EXPECT_EQ(number(same, "poses_written"), number(plain, "poses_written"));

  request.output_dir = (dir / "none").string();
  request.replace_observations = [](const frontend::FrameFeatures& f) {
    frontend::FrameFeatures empty;
    empty.t_ns = f.t_ns;
    return empty;
  };
  const JsonValue none = run_pipeline(request);
  EXPECT_EQ(number(none, "poses_written"), 0.0);
  EXPECT_FALSE(none.find("initialized")->boolean());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace vins::app
