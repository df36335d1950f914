// The VINS-Mono style baseline initializer (seed 001, section 4), `method: sfm`:
// reference pair with enough parallax (essential matrix + recoverPose on normalized points),
// global SfM (two-view triangulation, PnP for the other frames, vision-only bundle adjustment
// in Ceres), gyro bias by the linear least squares on the relative rotations
// (solveGyroscopeBias), LinearAlignment for every frame's velocity, gravity and the scale, then
// gravity refinement on the sphere (tangent-plane parametrization, 4 iterations).
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Core>

#include "initial/drt_velocity_gravity.h"
#include "initial/init_window.h"
#include "initial/initializer_options.h"
#include "initial/window_data.h"

namespace vins::initial {

/// Result of the baseline in the first body frame b0.
struct SfmOutput {
  InitFailure reason = InitFailure::kNotConverged;  ///< kNone on success
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();     ///< gyro bias [rad/s]
  std::vector<Eigen::Matrix3d> R_0k;                ///< body rotations body k -> b0
  VelocityGravityResult vg;                         ///< positions, velocities, G, scale in b0
};

/// Runs the baseline on a window (intervals0: preintegrations at zero bias).
SfmOutput run_sfm_initializer(const InitWindow& window,
                              const std::map<std::uint64_t, Track>& tracks,
                              const std::vector<ImuInterval>& intervals0,
                              const InitializerOptions& options);

}  // namespace vins::initial
