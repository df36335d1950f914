// Options of the visual-inertial initializers.
#pragma once

#include <string>
#include <vector>

namespace vins::initial {

/// Which initializer to run.
enum class InitMethod { kDrtTight, kDrtLoose, kSfm };

struct InitializerOptions {
  InitMethod method = InitMethod::kDrtTight;  ///< drt_tight | drt_loose | sfm
  int window_keyframes = 10;                  ///< keyframes in an initialization window
  double keyframe_interval_s = 0.22;          ///< target spacing of keyframes [s]
  double min_excitation = 0.25;  ///< minimum std-dev of specific force over the window [m/s^2]
  int min_features = 20;         ///< features seen in at least 3 keyframes
  double max_gravity_error = 0.5;  ///< allowed | |G| - g_norm | before refinement [m/s^2]

  /// Error strings (empty when valid), each naming the offending field.
  std::vector<std::string> validate() const;
};

}  // namespace vins::initial
