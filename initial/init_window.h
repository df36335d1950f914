// Input and output of the visual-inertial initializers: a window of keyframes with the IMU
// preintegration between them in, metric gravity-aligned states (or a typed failure) out.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/imu_preintegration.h"
#include "factors/nav_state.h"
#include "frontend/frame_features.h"

namespace vins::initial {

/// One keyframe of an initialization window.
struct InitKeyframe {
  std::int64_t t_ns = 0;                               ///< image timestamp [ns]
  std::vector<frontend::FeatureObservation> features;  ///< xy = undistorted normalized coords
};

/// A window of keyframes; preint[k] integrates the IMU from keyframe k to k+1.
struct InitWindow {
  std::vector<InitKeyframe> keyframes;             ///< time-ordered keyframes
  std::vector<factors::ImuPreintegration> preint;  ///< size keyframes-1, zero linearized biases
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();  ///< camera pose in body
  double g_norm = 9.81;                                     ///< gravity magnitude [m/s^2]
};

/// Why an initialization attempt failed.
enum class InitFailure {
  kNone,                ///< success
  kLowExcitation,       ///< too little acceleration or parallax (detected before solving)
  kTooFewFeatures,      ///< not enough features / keyframe pairs / triangulated points
  kImplausibleScale,    ///< scale non-positive or out of range, or speeds implausible
  kImplausibleGravity,  ///< |G| before refinement too far from g_norm
  kNotConverged,        ///< a solver failed or returned a degenerate solution
  kIllConditioned,      ///< the window does not determine scale or gravity well enough: the
                        ///< predicted error (accelerometer-bias bound + noise) is too large
};

/// Lower-case name of a failure reason ("none", "low_excitation", ...).
std::string to_string(InitFailure reason);

/// First-order prediction of a solve's errors: how well the window determines scale and gravity.
/// An accelerometer bias ba that the solve held at zero shifts the solution by a linear map of
/// ba (the response of the constrained least squares to its right-hand side); the constraint
/// residual gives a noise covariance. "Scale error" is the Sim3 scale of the fit of the estimated
/// body positions onto the true ones minus 1 (first order: the error component along the centred
/// positions); "gravity error" is the angle of G in the first body frame.
struct ErrorPrediction {
  bool valid = false;  ///< false if not computed (singular KKT system, ba estimated)
  Eigen::RowVector3d dscale_dba =
      Eigen::RowVector3d::Zero();  ///< signed scale error per unmodelled ba [1/(m/s^2)]
  Eigen::Matrix3d dgravity_dba =
      Eigen::Matrix3d::Zero();     ///< error of G (estimate - truth) per unmodelled ba [s^0]
  double scale_bias = 0.0;         ///< largest |scale error| over |ba| <= acc_bias_bound [-]
  double scale_noise = 0.0;        ///< std-dev of the scale error from the residual noise [-]
  double gravity_bias_deg = 0.0;   ///< largest gravity error over |ba| <= acc_bias_bound [deg]
  double gravity_noise_deg = 0.0;  ///< RMS gravity error from the residual noise [deg]
  double residual_sigma = 0.0;     ///< RMS residual per independent constraint row
  double scale = 0.0;              ///< predicted bound: scale_bias + scale_noise [-]
  double gravity_deg = 0.0;        ///< predicted bound: gravity_bias_deg + gravity_noise_deg [deg]
};

/// Numbers describing one attempt (filled as far as the attempt got).
struct InitDiagnostics {
  double time_ms = 0.0;  ///< wall time of initialize() [ms]
  double cpu_ms = 0.0;   ///< CPU time of the calling thread in initialize() [ms] (robust to load)
  double excitation = 0.0;         ///< std-dev of acceleration [m/s^2]
  double parallax_deg = 0.0;       ///< median rotation-free parallax [deg]
  int num_pairs = 0;               ///< keyframe pairs used by the gyro-bias cost
  int num_features = 0;            ///< features seen in >= 3 keyframes
  int num_constraints = 0;         ///< linear constraints (3-row blocks)
  double gyro_cost_initial = 0.0;  ///< DRT gyro cost at bg = 0
  double gyro_cost_final = 0.0;    ///< DRT gyro cost at the estimate
  Eigen::Vector3d gravity_unrefined =
      Eigen::Vector3d::Zero();   ///< G before |G| is enforced (first body frame)
  double scale_unrefined = 0.0;  ///< scale before gravity refinement (loose/sfm)
  ErrorPrediction prediction;    ///< predicted scale/gravity errors of the DRT solve
};

/// Result of initialize().
struct InitResult {
  bool success = false;                             ///< true iff reason == kNone
  InitFailure reason = InitFailure::kNotConverged;  ///< failure reason or kNone
  std::vector<factors::NavState> states;  ///< per keyframe, world z up, first at p = 0, yaw 0
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();  ///< gyroscope bias [rad/s]
  double scale = 1.0;                            ///< metric / visual scale (1 for drt_tight)
  std::map<std::uint64_t, Eigen::Vector3d> landmarks_w;  ///< triangulated features in world [m]
  InitDiagnostics diagnostics;                           ///< what happened
};

}  // namespace vins::initial
