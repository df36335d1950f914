// Helpers of the in-process app::run_pipeline tests.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "app/run_pipeline.h"
#include "config/config.h"
#include "frontend/frame_features.h"

namespace vins::test {

/// A request to run on dataset_dir with the simulation's config, without progress or
/// evaluation (output_dir left to the caller).
inline app::RunRequest sim_config_request(const std::string& dataset_dir) {
  app::RunRequest request;
  request.config =
      config::load_config(std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml");
  request.dataset_dir = dataset_dir;
  request.show_progress = false;
  request.evaluate = false;
  return request;
}

/// A RunRequest::replace_observations that leaves the camera blind (frames without features)
/// from from_s to to_s after t0_ns, the first image's stamp: a reset the tests can place.
inline std::function<frontend::FrameFeatures(const frontend::FrameFeatures&)> blind_between(
    std::int64_t t0_ns, double from_s, double to_s) {
  return [t0_ns, from_s, to_s](const frontend::FrameFeatures& f) {
    const double t = static_cast<double>(f.t_ns - t0_ns) * 1e-9;
    if (t < from_s || t >= to_s) return f;
    frontend::FrameFeatures blind;
    blind.t_ns = f.t_ns;
    return blind;
  };
}

/// The two runs of a reset test: the camera blind from 8 to 9.6 s, the trajectory continued
/// across the reset (dir/continued) and, with failure.continue_after_reset off, restarted in a
/// frame of its own (dir/restarted).
struct BlindResetRuns {
  app::JsonValue continued;
  app::JsonValue restarted;
};
inline BlindResetRuns run_blind_reset(app::RunRequest request, std::int64_t t0_ns,
                                      const std::filesystem::path& dir) {
  request.replace_observations = blind_between(t0_ns, 8.0, 9.6);
  BlindResetRuns runs;
  request.output_dir = (dir / "continued").string();
  runs.continued = app::run_pipeline(request);
  request.config.estimator.failure.continue_after_reset = false;
  request.output_dir = (dir / "restarted").string();
  runs.restarted = app::run_pipeline(request);
  return runs;
}

}  // namespace vins::test
