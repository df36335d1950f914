// The offline pipeline behind `vins run`: dataset -> tracker -> estimator -> trajectory files.
// One thread, deterministic: the same input gives the same output bit for bit.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "app/json.h"
#include "config/config.h"
#include "datasets/euroc_reader.h"
#include "frontend/camera_model.h"
#include "frontend/frame_features.h"

namespace vins::app {

/// What to run.
struct RunRequest {
  config::Config config;           ///< loaded and validated configuration
  std::string dataset_dir;         ///< EuRoC/ASL folder
  std::string output_dir;          ///< created if missing
  double start_s = 0.0;            ///< skip images before first image + start_s [s]
  double end_s = -1.0;             ///< stop after first image + end_s [s]; < 0: to the end
  bool show_progress = true;       ///< progress line on a terminal
  bool save_tracks = false;        ///< write tracks.csv
  bool save_track_images = false;  ///< write tracks/<ns>.png overlays
  bool evaluate = true;            ///< evaluate against ground truth when the dataset has it
  /// If set: write the calibrated config (YAML) to this file. Not written when the run estimates
  /// a calibration but never initialized, or when the estimated td ended at its bound
  /// (summary.json "calibration_not_written" says why).
  std::string write_calibration;
  /// With loop closure: a map (vins run --save-map) to relocalize in, and where to save this
  /// run's map at the end (also at an interruption or when bad input stops the run).
  std::string load_map;
  std::string save_map;
  /// If set: what the estimator sees instead of each published frame's tracks (the benchmark's
  /// exact tracks, datasets::SimExactTracks). The tracker keeps its own.
  std::function<frontend::FrameFeatures(const frontend::FrameFeatures&)> replace_observations;
  /// If set: asked before each frame; true stops the run there, and every output is written for
  /// the frames processed (summary.json "interrupted": true).
  std::function<bool()> stop_requested;
  /// Decode and track the next image on a second thread while the estimator works on this one
  /// (vins run --pipelined). Deterministic, but the tracker's gyro prediction then uses the
  /// estimator's state one frame older, so the results differ slightly from a default run
  /// (with tracker.gyro_prediction off they are the same).
  bool pipelined = false;
};

/// With a camera in the config (not `camera: from_dataset`), what stands in for a dataset's
/// missing sensor.yaml files (datasets::EurocDataset::open); nullopt otherwise.
std::optional<datasets::SensorFallback> sensor_fallback(const config::Config& cfg);

/// Runs the pipeline, writing every output file into request.output_dir as it goes.
/// Returns summary.json's content. Throws InputError / ConfigError on bad input.
JsonValue run_pipeline(const RunRequest& request);

/// The run's configuration with the camera section filled in (intrinsics of `camera`,
/// T_b_c), calibration.time_offset_s set and both calibration modes switched to fixed: a
/// complete config that `vins run --config` accepts.
std::string calibrated_config_yaml(const config::Config& cfg,
                                   const frontend::CameraCalibration& camera,
                                   const Eigen::Isometry3d& T_b_c, double time_offset_s);

/// One-screen human summary of a finished run's summary.json.
std::string format_run_summary(const JsonValue& summary);

}  // namespace vins::app
