// Online camera-IMU calibration helpers of the estimator (issue 9):
// - HandEyeBootstrap feeds initial::ExtrinsicRotationCalibrator from the initialization
//   keyframes (`calibration.extrinsic: calibrate`): the visual relative rotation of each new
//   keyframe to each of the previous `pair_depth` keyframes (common tracks, essential matrix)
//   against the gyro rotation over the same span (zero-bias preintegrations chained, with their
//   gyro-bias Jacobians so that the calibrator can fit the bias).
// - CalibrationHistory records the estimated T_b_c and td over time and answers when they
//   settled (the time after which they stayed within tolerances of a reference value).
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "estimator/estimator_options.h"
#include "factors/imu_preintegration.h"
#include "frontend/frame_features.h"
#include "initial/extrinsic_rotation.h"
#include "initial/extrinsic_rotation_options.h"

namespace vins::estimator {

/// Hand-eye rotation from the initialization keyframes, before initialization.
class HandEyeBootstrap {
 public:
  /// pair_depth >= 1: previous keyframes each new keyframe is paired with.
  explicit HandEyeBootstrap(int pair_depth, const initial::ExtrinsicRotationOptions& options = {});

  /// Adds an init keyframe with its features and the zero-bias preintegration from the previous
  /// keyframe (nullptr for the first keyframe or after a gap: earlier keyframes are forgotten).
  /// Returns the number of pairs added.
  int add_keyframe(const std::vector<frontend::FeatureObservation>& features,
                   const factors::ImuPreintegration* from_previous);

  /// True once the calibrator declared convergence and its estimate stayed within
  /// kStableDeg over the last kStableKeyframes keyframes (the conditioning test alone can pass
  /// while the fitted gyro bias still pulls the rotation by degrees).
  bool converged() const { return converged_; }

  /// Keyframes over which the estimate must be stable.
  static constexpr int kStableKeyframes = 4;
  /// Largest change of the estimate over those keyframes [deg].
  static constexpr double kStableDeg = 0.1;
  /// Current q_b_c estimate (camera -> body); trust it only when converged().
  std::optional<Eigen::Quaterniond> q_b_c() const { return calibrator_.q_b_c(); }
  /// The calibrator (diagnostics, fitted gyro bias).
  const initial::ExtrinsicRotationCalibrator& calibrator() const { return calibrator_; }
  /// Pairs whose visual rotation could not be estimated.
  int visual_failures() const { return visual_failures_; }

 private:
  struct Keyframe {
    std::vector<frontend::FeatureObservation> features;
    Eigen::Quaterniond gamma_from_previous = Eigen::Quaterniond::Identity();
    Eigen::Matrix3d dgamma_dbg_from_previous = Eigen::Matrix3d::Zero();
  };

  int pair_depth_;
  initial::ExtrinsicRotationCalibrator calibrator_;
  std::deque<Keyframe> keyframes_;
  std::deque<Eigen::Quaterniond> recent_;  ///< estimates after the last keyframes
  bool converged_ = false;
  int visual_failures_ = 0;
};

/// Marginal standard deviations of the estimated calibration (CalibrationUncertainty).
struct CalibrationSigma {
  std::optional<Eigen::Vector3d> translation_m;  ///< t_bc, body axes [m]; set when estimated
  std::optional<Eigen::Vector3d> rotation_rad;   ///< R_bc, camera axes [rad]; set when estimated
  std::optional<double> time_offset_s;           ///< td [s]; set when estimated
};

/// One calibration estimate after a solve.
struct CalibrationSample {
  std::int64_t t_ns = 0;                                    ///< frame (image) time [ns]
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();  ///< camera pose in body
  double td_s = 0.0;                                        ///< time offset [s]
  std::optional<CalibrationSigma> sigma;  ///< its uncertainty (nullopt: singular or not computed)
};

/// Which parts of the calibration a settle test looks at, and its tolerances.
struct SettleTest {
  bool extrinsic = true;          ///< test R_bc and t_bc
  bool time_offset = true;        ///< test td
  double rotation_deg = 0.1;      ///< R_bc tolerance [deg]
  double translation_m = 0.005;   ///< t_bc tolerance [m]
  double time_offset_s = 0.0002;  ///< td tolerance [s]
};

/// The calibration estimates over a run, in time order.
class CalibrationHistory {
 public:
  /// Appends an estimate (times must not decrease).
  void add(const CalibrationSample& sample) { samples_.push_back(sample); }
  /// Forgets everything.
  void clear() { samples_.clear(); }
  /// All estimates so far.
  const std::vector<CalibrationSample>& samples() const { return samples_; }
  /// The newest sample with extrinsic sigmas, nullptr if none.
  const CalibrationSample* last_with_extrinsic_sigma() const;
  /// The newest sample with a td sigma, nullptr if none.
  const CalibrationSample* last_with_time_offset_sigma() const;

  /// The time of the first sample after which every sample (to the last) stays within the
  /// tolerances of the last one; nullopt when empty.
  std::optional<std::int64_t> settled_at(const SettleTest& test) const;

  /// True when the samples of the last window_ns (at least two, spanning window_ns) all stay
  /// within the tolerances of the last one.
  bool settled_for(std::int64_t window_ns, const SettleTest& test) const;

  /// True when a and b agree within the tolerances.
  static bool close(const CalibrationSample& a, const CalibrationSample& b, const SettleTest& test);

 private:
  std::vector<CalibrationSample> samples_;
};

/// True when the options estimate anything: the extrinsic (refine or calibrate) or td.
bool estimates_calibration(const CalibrationOptions& options);

/// True when td_s lies on (within 1 us of) the bound of the estimated td, time_offset_s +-
/// time_offset_range_s: the data may want an offset beyond it, so the value is not an estimate.
bool time_offset_at_bound(const CalibrationOptions& options, double td_s);

/// Settle test built from the estimator's calibration options (extrinsic part when it is
/// estimated, td part when it is estimated).
SettleTest settle_test(const CalibrationOptions& options);

}  // namespace vins::estimator
