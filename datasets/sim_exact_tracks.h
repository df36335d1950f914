// Exact feature observations of a simulated sequence: a tracker's tracks (their ids and
// lifetimes) with each observation replaced by the exact projection of the landmark under the
// track's first pixel. This separates the frontend's errors from the estimator's: on exact
// tracks only the IMU noise and the motion limit what the estimator recovers.
//
// An observation is dropped where its landmark is hidden (or outside the image), and so is the
// rest of a track once the tracked position is more than lost_track_px from the exact one (the
// track was lost, or slides along an edge or a T-junction).
//
// Optionally each exact observation gets white Gaussian noise of pixel_noise_px per axis (stream
// kStreamTrackNoise of the sequence's seed, drawn in the order of the calls): a frontend whose
// errors are known to be independent, to test what the estimator makes of tracking noise.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>

#include <Eigen/Core>

#include "datasets/sim_random.h"
#include "datasets/simulator.h"
#include "frontend/camera_model.h"
#include "frontend/frame_features.h"

namespace vins::datasets {

/// Replaces tracked observations by exact ones, frame by frame, for one run of a tracker.
class SimExactTracks {
 public:
  /// `sim` must outlive this object. pixel_noise_px >= 0 (std::invalid_argument otherwise).
  explicit SimExactTracks(const Simulator& sim, double lost_track_px = 3.0,
                          double pixel_noise_px = 0.0);

  /// The exact version of `tracked` (whose t_ns must be the stamp of one of sim's frames, else
  /// std::invalid_argument). Frames must come in time order, as from the tracker.
  frontend::FrameFeatures replace(const frontend::FrameFeatures& tracked);

 private:
  const Simulator& sim_;
  std::shared_ptr<const frontend::CameraModel> camera_;
  double lost_track_px_;
  double pixel_noise_px_;
  SimRandom noise_;
  std::map<std::int64_t, std::size_t> frame_of_stamp_;
  std::map<std::uint64_t, std::optional<Eigen::Vector3d>> landmark_;  ///< by track id
};

}  // namespace vins::datasets
