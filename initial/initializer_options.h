// Options of the visual-inertial initializers.
#pragma once

#include <string>
#include <vector>

namespace vins::initial {

/// Which initializer to run.
enum class InitMethod { kDrtTight, kDrtLoose, kSfm };

/// Name of a method as used in configs and on the command line ("drt_tight", ...).
std::string to_string(InitMethod method);

/// Parses "drt_tight" | "drt_loose" | "sfm"; false (and *method untouched) otherwise.
bool parse_init_method(const std::string& name, InitMethod* method);

struct InitializerOptions {
  InitMethod method = InitMethod::kDrtTight;  ///< drt_tight | drt_loose | sfm
  int window_keyframes = 10;                  ///< keyframes in an initialization window
  double keyframe_interval_s = 0.15;          ///< target spacing of keyframes [s]
  int max_window_stride = 3;  ///< run: also try windows of every 2nd..N-th keyframe (slow motion)
  double min_excitation = 0.25;    ///< minimum std-dev of specific force over the window [m/s^2]
  int min_features = 20;           ///< features seen in at least 3 keyframes
  double max_gravity_error = 0.5;  ///< allowed | |G| - g_norm | before refinement [m/s^2]

  int min_pair_features = 15;          ///< common features for a keyframe pair in the DRT gyro cost
  double gyro_robust_scale = 1e-4;     ///< Cauchy scale on the per-pair smallest eigenvalue [-]
  int gyro_max_iterations = 100;       ///< L-BFGS iterations of the DRT gyro-bias solve
  double max_gyro_bias = 0.5;          ///< larger estimated |bg| is a failure [rad/s]
  double min_feature_angle_deg = 0.3;  ///< a feature's best two rays must differ by this [deg]
  double max_speed = 30.0;             ///< larger estimated speed means a wrong scale [m/s]
  double sfm_min_parallax_deg = 3.7;   ///< sfm: mean parallax of the reference pair (~30 px) [deg]
  int sfm_min_correspondences = 20;    ///< sfm: correspondences of the reference pair
  int sfm_ba_iterations = 20;          ///< sfm: vision-only bundle adjustment iterations
  double sfm_ransac_threshold =
      0.002;  ///< sfm: essential-matrix RANSAC threshold (~1 px at 460 px) [normalized]

  bool estimate_acc_bias = true;  ///< drt_tight: also estimate ba (ridge prior); off: ba = 0
  double acc_bias_prior = 0.01;   ///< ridge on ba relative to its normal-equation diagonal [-]

  bool check_observability = false;  ///< drt: reject a solve whose predicted errors are too large
  double acc_bias_bound =
      0.15;  ///< |ba| the check guards against (EuRoC ADIS16448 ground truth: 0.14) [m/s^2]
  double max_predicted_scale_error = 0.10;  ///< larger predicted scale error: kIllConditioned [-]
  double max_predicted_gravity_deg = 3.0;   ///< larger predicted gravity error: kIllConditioned

  /// Whether check_observability acts on `m`'s solves: a DRT solve that holds the accelerometer
  /// bias at zero (drt_loose, or drt_tight without estimate_acc_bias); the prediction it checks
  /// is of that bias.
  bool observability_check_applies(InitMethod m) const {
    return m == InitMethod::kDrtLoose || (m == InitMethod::kDrtTight && !estimate_acc_bias);
  }

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const;
};

}  // namespace vins::initial
