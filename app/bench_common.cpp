#include "app/bench_common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "factors/cpu_clock.h"

namespace vins::app {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kMotionSpeed = 0.05;  ///< motion starts when |v| exceeds this [m/s] ...
constexpr double kMotionRate = 0.05;   ///< ... or |omega| exceeds this [rad/s]

}  // namespace

bool passes(const Check& c) {
  if (!std::isfinite(c.value)) return false;
  if (c.op == "<") return c.value < c.threshold;
  if (c.op == "<=") return c.value <= c.threshold;
  if (c.op == ">=") return c.value >= c.threshold;
  return c.value == c.threshold;
}

JsonValue checks_json(const std::vector<Check>& checks) {
  JsonValue a = JsonValue::array();
  for (const Check& c : checks) {
    JsonValue o = JsonValue::object();
    o.set("target", c.name);
    o.set("value", c.value);
    o.set("op", c.op);
    o.set("threshold", c.threshold);
    o.set("met", passes(c));
    a.push(o);
  }
  return a;
}

std::string fmt(double v, int precision) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", precision, v);
  return buf;
}

double num(const JsonValue& o, const char* key) {
  const JsonValue* v = o.find(key);
  return v ? v->number() : kNan;
}

JsonValue eval_json(const std::vector<factors::NavState>& gt,
                    const std::vector<factors::NavState>& est, Alignment align) {
  JsonValue o = JsonValue::object();
  EvalOptions options;
  options.align = align;
  try {
    const EvalResult r = evaluate(gt, est, options);
    o.set("ate_rmse_m", r.ate_m.rmse);
    o.set("ate_max_m", r.ate_m.max);
    o.set("rot_rmse_deg", r.rot_deg.rmse);
    o.set("path_length_m", r.path_length_m);
    o.set("ate_pct_of_distance",
          r.path_length_m > 0.0 ? 100.0 * r.ate_m.rmse / r.path_length_m : kNan);
    o.set("drift_pct", r.drift_pct);
    o.set("matched", static_cast<unsigned long long>(r.matched));
    o.set("coverage", r.coverage);
  } catch (const EvalError& e) {
    o.set("error", e.what());
  }
  return o;
}

double motion_start_s(const datasets::Simulator& sim) {
  const auto& frames = sim.frames();
  if (frames.empty()) return 0.0;
  const std::int64_t first = frames.front().capture_ns;
  for (std::int64_t t = sim.start_ns(); t <= sim.end_ns(); t += 5000000) {
    const datasets::BodyKinematics k = sim.kinematics(t);
    if (k.v_w_b.norm() > kMotionSpeed || k.omega_b.norm() > kMotionRate) {
      return std::max(0.0, static_cast<double>(t - first) * 1e-9);
    }
  }
  return static_cast<double>(sim.end_ns() - first) * 1e-9;
}

Stopwatch::Stopwatch()
    : wall0_(std::chrono::steady_clock::now()),
      thread0_(factors::thread_cpu_ms()),
      process0_(factors::process_cpu_ms()) {}

double Stopwatch::wall() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
}

double Stopwatch::thread_cpu() const { return 1e-3 * (factors::thread_cpu_ms() - thread0_); }

double Stopwatch::process_cpu() const { return 1e-3 * (factors::process_cpu_ms() - process0_); }

}  // namespace vins::app
