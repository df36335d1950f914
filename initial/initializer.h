// The initializer entry point: a window of keyframes in, metric gravity-aligned states out.
//
// Steps (all methods): feature count check, DRT gyro bias (rotation only), excitation check
// BEFORE any velocity/gravity/scale solve (std-dev of the window's mean accelerations from the
// preintegrated velocity deltas, rotated by the bias-corrected gyro), for sfm its own gyro bias
// (linear fit on SfM rotations), re-propagation with that bias, velocity/gravity/scale,
// plausibility checks (|G| before refinement, scale > 0, speeds), for DRT the predicted errors
// (diagnostics.prediction) and, with check_observability, kIllConditioned when they exceed the
// limits, rotation of the first body frame so that G points along +z with the first yaw set to 0
// and the first position at 0, triangulation of every feature seen twice. ba is held at zero.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "initial/gyro_bias_drt.h"
#include "initial/init_window.h"
#include "initial/initializer_options.h"

namespace vins::initial {

/// Initializes from a window with options.method; throws std::invalid_argument when the
/// window is malformed (fewer than 3 keyframes, preint size != keyframes - 1) or the options
/// are invalid. Never returns a success that failed a plausibility check.
InitResult initialize(const InitWindow& window, const InitializerOptions& options);

/// Std-dev [m/s^2] of the mean accelerations R_0k beta_k / dt_k over the intervals, with
/// rotations from the gyro corrected by bg: the excitation measure compared with
/// options.min_excitation (initialize() uses the DRT gyro-bias estimate, for every method).
double window_excitation(const InitWindow& window, const Eigen::Vector3d& bg);

/// The DRT gyro-bias step of initialize() alone: the minimized rotation-only cost of the window
/// (final_cost) and its bias. nullopt when the window has fewer pairs than initialize() needs
/// (keyframes - 1). Throws std::invalid_argument on a malformed window.
std::optional<GyroBiasResult> window_gyro_bias(const InitWindow& window,
                                               const InitializerOptions& options);

}  // namespace vins::initial
