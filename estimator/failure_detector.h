// Failure detection after each window solve: decides when the estimator must reset.
#pragma once

#include <optional>
#include <string>

#include "estimator/estimator_options.h"
#include "factors/nav_state.h"

namespace vins::estimator {

/// What the detector looks at after one solve.
struct FailureCheckInput {
  int num_tracked = 0;       ///< triangulated tracks observed in the newest frame after the solve
  double starved_s = 0.0;    ///< how long num_tracked has been below the minimum (0: it is not) [s]
  bool solver_ok = true;     ///< false when the solver failed or returned non-finite values
  factors::NavState before;  ///< newest state as predicted before the solve
  factors::NavState after;   ///< newest state after the solve
};

/// Returns the failure reason, or nothing when the estimate looks healthy.
std::optional<std::string> detect_failure(const FailureCheckInput& input,
                                          const FailureOptions& options);

/// True if every component of the state is finite.
bool is_finite(const factors::NavState& state);

}  // namespace vins::estimator
