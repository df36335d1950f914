#include "estimator/failure_detector.h"

#include <cmath>
#include <sstream>

#include "factors/rotation.h"

namespace vins::estimator {

bool is_finite(const factors::NavState& s) {
  return s.p_w_b.allFinite() && s.q_w_b.coeffs().allFinite() && s.v_w_b.allFinite() &&
         s.ba.allFinite() && s.bg.allFinite();
}

std::optional<std::string> detect_failure(const FailureCheckInput& input,
                                          const FailureOptions& options) {
  std::ostringstream why;
  const bool starved = input.num_tracked < options.min_tracked_features;
  // A solve that fails while features are missing (e.g. no visual term left) failed for that.
  if (starved && (input.starved_s >= options.max_feature_starvation_s || !input.solver_ok)) {
    why << "too few features (" << input.num_tracked << " < " << options.min_tracked_features
        << " for " << input.starved_s << " s"
        << (input.starved_s < options.max_feature_starvation_s ? ", and the solve failed" : "")
        << ")";
    return why.str();
  }
  if (!input.solver_ok || !is_finite(input.after)) return std::string("solver breakdown");
  const double ba = input.after.ba.norm();
  if (ba > options.max_acc_bias) {
    why << "accelerometer bias too large (" << ba << " m/s^2)";
    return why.str();
  }
  const double bg = input.after.bg.norm();
  if (bg > options.max_gyr_bias) {
    why << "gyroscope bias too large (" << bg << " rad/s)";
    return why.str();
  }
  const double dp = (input.after.p_w_b - input.before.p_w_b).norm();
  if (dp > options.max_position_jump_m) {
    why << "position jump (" << dp << " m)";
    return why.str();
  }
  const double dq_deg =
      factors::log_quat(input.before.q_w_b.conjugate() * input.after.q_w_b).norm() * 180.0 / M_PI;
  if (dq_deg > options.max_rotation_jump_deg) {
    why << "rotation jump (" << dq_deg << " deg)";
    return why.str();
  }
  return std::nullopt;
}

}  // namespace vins::estimator
