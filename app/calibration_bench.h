// `vins bench --suite calibration`: the protocol of issue 9 (online calibration) on simulated
// sequences (figure8 by default, the trajectory the issue names; any built-in trajectory or a
// recorded one), one set per seed, so that its numbers can be reproduced and their spread over
// noise realizations seen.
//
// Per seed three sequences are simulated: without offset and with td = +5 ms and -10 ms (the
// same captures, pixels and IMU, only the image stamps differ). Seven runs:
// - reference: the true extrinsic, calibration fixed, no offset (what the ratios divide by);
// - td 0 / td +5ms / td -10ms: `time_offset: estimate` from 0;
// - refine: `extrinsic: refine` from T_b_c perturbed by 3 deg about the camera's (1,1,1) axis
//   (right-multiplied) and 3 cm along the body's (1,1,1) direction;
// - calibrate: `extrinsic: calibrate` from the identity rotation (true translation);
// - refine+td: both unknown, as on a new rig: refine's start with `time_offset: estimate` from 0
//   on the -10 ms sequence (recorded; the issue sets no target for it).
// "t sigma" is the norm of the per-axis translation sigmas at the end (the data and the
// refinement prior): the error a consistent estimate should show.
// Targets (issue 9): td within 0.5 ms and ATE (posyaw) within 1.2x of the reference; refine
// within 0.3 deg and 1 cm at the end and ATE within 1.5x; calibrate within 0.5 deg of the truth
// after at most 10 s of motion (the estimate in calibration.csv at that time).
// With exact_tracks the estimator sees the KLT tracks' exact projections instead of the tracked
// positions: what remains is what the IMU noise and the motion leave to the estimator; with
// track_noise_px those exact observations get white Gaussian noise of that sigma per axis (a
// frontend with known, independent errors).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "app/json.h"
#include "config/config.h"

namespace vins::app {

/// What the calibration suite runs.
struct CalibrationBenchOptions {
  std::vector<std::uint64_t> seeds{1};  ///< one set of sequences per seed
  std::string trajectory = "figure8";   ///< built-in trajectory (when no trajectory_file)
  std::string trajectory_file;          ///< EuRoC state csv or TUM file to fly instead
  double duration_s = 30.0;             ///< sequence length [s]
  bool exact_tracks = false;    ///< the estimator sees exact tracks (datasets::SimExactTracks)
  double track_noise_px = 0.0;  ///< with exact_tracks: white noise on them, sigma per axis [px]
  std::filesystem::path work;   ///< sequences and runs go to work/seed<N>/...
  bool keep = false;            ///< keep the simulated datasets
  bool show_progress = false;   ///< progress lines on stderr
};

/// The suite's JSON (cases, targets, all_targets_met) and its printed table.
struct CalibrationBenchResult {
  JsonValue json;
  std::string table;
  bool all_met = false;
};

/// Simulates, runs and evaluates the suite. `cfg` is the base configuration; each case sets
/// the calibration modes, the start values and the camera source it needs.
CalibrationBenchResult run_calibration_bench(const config::Config& cfg,
                                             const CalibrationBenchOptions& options);

}  // namespace vins::app
