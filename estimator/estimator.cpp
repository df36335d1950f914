#include "estimator/estimator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <stdexcept>

#include "estimator/failure_detector.h"
#include "estimator/keyframe_policy.h"
#include "factors/imu_preintegration.h"
#include "factors/rotation.h"
#include "initial/initializer.h"

namespace vins::estimator {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string join(const std::vector<std::string>& errors) {
  std::string s;
  for (const std::string& e : errors) s += (s.empty() ? "" : "; ") + e;
  return s;
}

}  // namespace

Estimator::Estimator(const EstimatorOptions& options,
                     const initial::InitializerOptions& init_options,
                     const factors::ImuNoiseOptions& noise, const Eigen::Isometry3d& T_b_c,
                     double focal_length_px)
    : options_(options),
      init_options_(init_options),
      noise_(noise),
      focal_length_px_(focal_length_px),
      T_b_c0_(T_b_c),
      G_(0.0, 0.0, noise.g_norm),
      td0_ns_(static_cast<std::int64_t>(std::llround(options.calibration.time_offset_s * 1e9))),
      init_buffer_(std::max(3, init_options.window_keyframes),
                   std::max(1, init_options.max_window_stride)),
      calib_{T_b_c, options.calibration.time_offset_s, T_b_c, {}},
      td_restart_s_(options.calibration.time_offset_s),
      T_b_c_prior0_(T_b_c),
      optimizer_(options, noise, focal_length_px),
      marginalizer_(options, noise, focal_length_px),
      uncertainty_(options, noise, focal_length_px),
      covariance_(options, noise, focal_length_px) {
  std::vector<std::string> errors = options.validate();
  for (const std::string& e : init_options.validate()) errors.push_back(e);
  for (const std::string& e : noise.validate()) errors.push_back(e);
  if (!(focal_length_px > 0.0)) errors.push_back("focal_length_px must be > 0");
  if (!errors.empty()) throw std::invalid_argument("Estimator: " + join(errors));
  if (options.failure.continue_after_reset) bridge_.emplace(noise, noise.g_norm);
  calib_.hold_time_offset = estimating_td();
  if (options.calibration.extrinsic == ExtrinsicMode::kCalibrate) {
    hand_eye_.emplace(options.calibration.hand_eye_pair_depth);
    extrinsic_ready_ = false;
  }
}

std::int64_t Estimator::cut_offset_ns() const {
  return estimating_td() ? static_cast<std::int64_t>(std::llround(calib_.td_s * 1e9)) : td0_ns_;
}

bool Estimator::shifts_observations() const {
  return estimating_td() || options_.calibration.rolling_shutter_readout_s > 0.0;
}

bool Estimator::estimating_td() const {
  return options_.calibration.time_offset == TimeOffsetMode::kEstimate;
}

bool Estimator::estimating_calibration() const {
  return estimates_calibration(options_.calibration);
}

void Estimator::add_imu(const factors::ImuSample& sample) {
  if (!imu_.empty() && sample.t_ns <= imu_.back().t_ns)
    throw std::invalid_argument("Estimator::add_imu: IMU times must strictly increase");
  imu_.push_back(sample);
  // Past failure.max_bridge_s after the last pose the bridge could not be used: its samples
  // are not held (the alignment, at the new window's oldest frame, needs them only up to it).
  if (bridge_ &&
      !(bridging_ && sample.t_ns - last_published_->t_ns >
                         static_cast<std::int64_t>(options_.failure.max_bridge_s * 1e9))) {
    bridge_->hold(sample);
  }
}

std::optional<factors::NavState> Estimator::latest_state() const {
  if (!initialized_ || window_.empty()) return std::nullopt;
  return to_output(window_.newest().state);
}

factors::NavState Estimator::to_output(const factors::NavState& world) const {
  if (!aligned_) return world;
  factors::NavState s = world;
  s.p_w_b = R_out_w_ * world.p_w_b + t_out_w_;
  s.v_w_b = R_out_w_ * world.v_w_b;
  s.q_w_b = q_out_w_ * world.q_w_b;
  return s;
}

Eigen::Vector3d Estimator::to_output(const Eigen::Vector3d& p_w) const {
  return aligned_ ? Eigen::Vector3d(R_out_w_ * p_w + t_out_w_) : p_w;
}

std::vector<FinalPose> Estimator::window_final_poses() const {
  // Poses a throwing add_frame finalized but did not hand over come first.
  std::vector<FinalPose> out = finalized_;
  if (!initialized_) return out;
  std::map<FrameId, factors::NavState> states;
  for (const WindowFrame& f : window_.frames()) states[f.id] = f.state;
  const std::vector<FinalPose> window = to_output(final_poses_.peek(states));
  out.insert(out.end(), window.begin(), window.end());
  return out;
}

std::vector<FinalPose> Estimator::to_output(std::vector<FinalPose> poses) const {
  for (FinalPose& p : poses) {
    p.state = to_output(p.state);
    p.state.t_ns = output_stamp_ns(p.image_t_ns);
  }
  return poses;
}

std::int64_t Estimator::output_stamp_ns(std::int64_t image_t_ns) const {
  return image_t_ns + static_cast<std::int64_t>(std::llround(calib_.td_s * 1e9));
}

factors::NavState Estimator::publish_newest(std::int64_t image_t_ns) {
  const factors::NavState out = publish(window_.newest().state);
  final_poses_.published(window_.newest().id, image_t_ns, output_stamp_ns(image_t_ns),
                         window_.newest().state);
  return out;
}

std::vector<Landmark> Estimator::window_landmarks() const {
  std::vector<Landmark> out;
  if (!initialized_) return out;
  const CameraPoses poses = window_.camera_poses(calib_.T_b_c);
  for (const auto& [id, track] : features_.tracks()) {
    if (std::optional<Landmark> l = features_.landmark(track, poses)) {
      l->p = to_output(l->p);
      out.push_back(*l);
    }
  }
  return out;
}

factors::NavState Estimator::publish(const factors::NavState& world) {
  if (bridging_) {
    bridging_ = false;
    // The oldest window frame after the last published pose: the new initialization's states
    // reach back over its window, so the IMU need carry the pose only that far (dead reckoning
    // drifts with the square of the time).
    const factors::NavState* anchor = &world;
    for (int i = 0; i < window_.size(); ++i) {
      if (window_.at(i).state.t_ns >= last_published_->t_ns) {
        anchor = &window_.at(i).state;
        break;
      }
    }
    const std::optional<factors::NavState> carried = bridge_->state_at(anchor->t_ns);
    const double bridged_s = static_cast<double>(anchor->t_ns - last_published_->t_ns) * 1e-9;
    bool continued = false;
    if (carried && bridged_s <= options_.failure.max_bridge_s) {
      // Both frames are gravity-aligned: the new one differs by a yaw and an origin. The yaw is
      // that of the carried attitude against the new one, the origin puts the new pose where
      // the IMU carried the old one.
      const Eigen::Matrix3d d =
          carried->q_w_b.toRotationMatrix() * anchor->q_w_b.toRotationMatrix().transpose();
      const double yaw = std::atan2(d(1, 0) - d(0, 1), d(0, 0) + d(1, 1));
      const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      continued =
          (carried->v_w_b - R * anchor->v_w_b).norm() <= options_.failure.max_bridge_velocity_error;
      if (continued) {
        R_out_w_ = R;
        q_out_w_ = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
        t_out_w_ = carried->p_w_b - R * anchor->p_w_b;
      }
    }
    aligned_ = continued;  // otherwise a frame of its own
    for (std::size_t i = bridge_first_reset_; i < resets_.size(); ++i) {
      resets_[i].bridged_s = bridged_s;
      resets_[i].continued = continued;
    }
    // A fresh bridge: the old one may have stopped taking samples (the gap would be
    // interpolated over); it carries from the next sample on.
    bridge_.emplace(noise_, noise_.g_norm);
  }
  const factors::NavState out = to_output(world);
  last_published_ = out;
  if (bridge_) bridge_->set_estimate(out);
  return out;
}

std::optional<Eigen::Quaterniond> RotationPredictor::predict(
    const std::vector<factors::ImuSample>& imu, std::int64_t t0_ns, std::int64_t t1_ns) const {
  if (!ready) return std::nullopt;  // calibrate mode: R_bc not known yet
  const std::int64_t a = t0_ns + cut_offset_ns, b = t1_ns + cut_offset_ns;
  if (imu.empty() || b <= a || imu.front().t_ns > a || imu.back().t_ns < b) return std::nullopt;
  // The one IMU integrator (midpoint, interpolated at both ends); only its rotation is used.
  const Eigen::Quaterniond q_b0_b =
      factors::ImuPreintegration::from_samples(imu, a, b, noise, Eigen::Vector3d::Zero(), bg)
          .gamma();
  return (q_b_c.conjugate() * q_b0_b * q_b_c).normalized();
}

RotationPredictor Estimator::rotation_predictor() const {
  RotationPredictor p;
  p.ready = extrinsic_ready_;
  p.cut_offset_ns = cut_offset_ns();
  p.bg = initialized_ && !window_.empty() ? window_.newest().state.bg : Eigen::Vector3d::Zero();
  p.q_b_c = Eigen::Quaterniond(calib_.T_b_c.linear());
  p.noise = noise_;
  return p;
}

std::optional<Eigen::Quaterniond> Estimator::predict_camera_rotation(std::int64_t t0_ns,
                                                                     std::int64_t t1_ns) const {
  return rotation_predictor().predict(imu_, t0_ns, t1_ns);
}

factors::ImuPreintegration Estimator::preintegrate(std::int64_t t0_ns, std::int64_t t1_ns,
                                                   const Eigen::Vector3d& ba,
                                                   const Eigen::Vector3d& bg) {
  const auto start = Clock::now();
  // Samples from the last one at or before t0 to the first one at or after t1; the ends are
  // held constant where the buffer does not reach.
  auto first =
      std::upper_bound(imu_.begin(), imu_.end(), t0_ns,
                       [](std::int64_t t, const factors::ImuSample& s) { return t < s.t_ns; });
  if (first != imu_.begin()) --first;
  auto last =
      std::lower_bound(imu_.begin(), imu_.end(), t1_ns,
                       [](const factors::ImuSample& s, std::int64_t t) { return s.t_ns < t; });
  if (last != imu_.end()) ++last;
  if (imu_.empty() || first >= last || t1_ns <= t0_ns) {
    throw std::runtime_error("no IMU samples for the interval " + std::to_string(t0_ns) + " .. " +
                             std::to_string(t1_ns));
  }
  std::vector<factors::ImuSample> samples(first, last);
  if (samples.front().t_ns > t0_ns) {
    factors::ImuSample s = samples.front();
    s.t_ns = t0_ns;
    samples.insert(samples.begin(), s);
  }
  if (samples.back().t_ns < t1_ns) {
    factors::ImuSample s = samples.back();
    s.t_ns = t1_ns;
    samples.push_back(s);
  }
  factors::ImuPreintegration preint =
      factors::ImuPreintegration::from_samples(samples, t0_ns, t1_ns, noise_, ba, bg);
  timings_.add("preintegration", ms_since(start));
  return preint;
}

void Estimator::trim_imu(std::int64_t keep_from_ns) {
  auto it =
      std::upper_bound(imu_.begin(), imu_.end(), keep_from_ns,
                       [](std::int64_t t, const factors::ImuSample& s) { return t < s.t_ns; });
  if (it != imu_.begin()) --it;
  imu_.erase(imu_.begin(), it);
}

FrameResult Estimator::add_frame(const frontend::FrameFeatures& frame) {
  if (have_frame_ && frame.t_ns <= last_frame_ns_)
    throw std::invalid_argument("Estimator::add_frame: frame times must strictly increase");
  have_frame_ = true;
  last_frame_ns_ = frame.t_ns;
  ++frames_;
  const std::int64_t t_imu_ns = frame.t_ns + cut_offset_ns();
  if (imu_.empty()) return FrameResult{};
  FrameResult result;
  if (estimating_td() && initialized_ && t_imu_ns <= newest_imu_ns_) {
    reset(frame.t_ns, "time offset moved the frame before the previous one");
  } else {
    result = initialized_ ? add_frame_tracking(frame, t_imu_ns)
                          : add_frame_initializing(frame, t_imu_ns);
  }
  result.final_poses = std::move(finalized_);
  finalized_.clear();
  return result;
}

FrameResult Estimator::add_frame_initializing(const frontend::FrameFeatures& frame,
                                              std::int64_t t_imu_ns) {
  FrameResult result;
  const std::int64_t interval_ns =
      static_cast<std::int64_t>(std::llround(init_options_.keyframe_interval_s * 1e9));
  std::optional<factors::ImuPreintegration> preint;
  if (const std::optional<std::int64_t> newest = init_buffer_.newest_imu_ns()) {
    if (t_imu_ns - *newest < interval_ns) return result;
    preint = preintegrate(*newest, t_imu_ns, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  }
  init_buffer_.push(initial::InitKeyframe{frame.t_ns, frame.features}, t_imu_ns, std::move(preint));
  result.is_keyframe = true;
  if (shifts_observations()) {
    // Keep the IMU of every buffered init keyframe: the window's intervals are re-cut once td
    // moves, and the feature velocities take the gyroscope at every frame's time.
    const double range_s = options_.calibration.time_offset_range_s;
    trim_imu(*init_buffer_.oldest_imu_ns() -
             static_cast<std::int64_t>(std::llround(2.0 * range_s * 1e9)));
  } else {
    trim_imu(t_imu_ns);
  }
  if (!extrinsic_ready_ && !feed_hand_eye(frame)) return result;

  // The shortest window first (earliest initialization); longer strides for slow motion.
  for (int stride = 1; stride <= init_buffer_.max_stride() && init_buffer_.has_window(stride);
       ++stride) {
    const initial::InitWindow window = *init_buffer_.window(stride, calib_.T_b_c, noise_.g_norm);
    const std::vector<std::int64_t> imu_times = init_buffer_.imu_times(stride);
    const auto start = Clock::now();
    ++init_attempts_;
    initial::InitResult init;
    std::string why;
    try {
      init = run_initializer(window, imu_times);
      why = initial::to_string(init.reason);
    } catch (const std::exception& e) {
      init.success = false;
      why = e.what();
    }
    timings_.add("init", ms_since(start));
    if (!init.success) {
      last_init_failure_ = why;
      continue;
    }
    const double first_cost = start_tracking(init, window, imu_times);
    if (!initialized_) return result;  // the first solve already failed
    if (!init_event_) {
      init_event_ = InitEvent{frame.t_ns, initial::to_string(init_options_.method), init_attempts_};
    }
    result.initialized_now = true;
    settle_extrinsic_at_start(frame.t_ns);
    if (!initialized_) return result;
    if (estimating_td() && calib_.hold_time_offset) {
      const auto td_start = Clock::now();
      start_at_estimated_time_offset(window, frame.t_ns, first_cost);
      timings_.add("init_time_offset", ms_since(td_start));
      if (!initialized_) return result;
    }
    record_calibration(frame.t_ns);
    result.state = publish_newest(frame.t_ns);
    return result;
  }
  return result;
}

bool Estimator::feed_hand_eye(const frontend::FrameFeatures& frame) {
  hand_eye_->add_keyframe(frame.features, init_buffer_.newest_preint());
  if (!hand_eye_->converged()) return false;
  // The rotation from scratch replaces the configured one; the translation stays as given.
  calib_.T_b_c.linear() = hand_eye_->q_b_c()->normalized().toRotationMatrix();
  calib_.T_b_c_prior = calib_.T_b_c;
  T_b_c0_ = calib_.T_b_c;
  T_b_c_prior0_ = calib_.T_b_c;
  extrinsic_ready_ = true;
  hand_eye_converged_ns_ = frame.t_ns;
  return true;
}

void Estimator::record_calibration(std::int64_t t_ns) {
  if (!estimating_calibration()) return;
  CalibrationSample sample{t_ns, calib_.T_b_c, calib_.td_s, std::nullopt};
  const std::int64_t interval_ns =
      static_cast<std::int64_t>(std::llround(options_.calibration.uncertainty_interval_s * 1e9));
  // Every frame while td waits for its release, then every uncertainty_interval_s.
  if (calib_.hold_time_offset || !last_sigma_ns_ || t_ns - *last_sigma_ns_ >= interval_ns) {
    last_sigma_ns_ = t_ns;
    const auto start = Clock::now();
    sample.sigma = calibration_sigma();
    timings_.add("calibration_sigma", ms_since(start));
  }
  // td is held until the data pins it: while it is weakly observable (near-constant velocity
  // and rotation rate) a free td absorbs other model errors (figure8 with noise-free pixels: to
  // the 50 ms bound in the first free solve after the initialization, -11 ms on exact tracks).
  if (calib_.hold_time_offset && pins_time_offset(sample.sigma)) {
    calib_.hold_time_offset = false;
    if (!time_offset_released_ns_) time_offset_released_ns_ = t_ns;
  }
  history_.add(sample);
  // A converged extrinsic is kept: constant in every later solve. Converged = settled (moved
  // less than the tolerances for settle_window_s) and pinned (its latest sigmas below the same
  // tolerances): a weakly observable translation also settles, long before the data fixes it.
  // td is never held once released: it converges slowly (observable through accelerations only)
  // and a settle test would stop it early.
  const std::int64_t window_ns =
      static_cast<std::int64_t>(std::llround(options_.calibration.settle_window_s * 1e9));
  SettleTest test = settle_test(options_.calibration);
  if (test.extrinsic && !calib_.hold_extrinsic) {
    SettleTest t = test;
    t.time_offset = false;
    const CalibrationSample* pinned = history_.last_with_extrinsic_sigma();
    const bool small = pinned != nullptr &&
                       pinned->sigma->translation_m->maxCoeff() < t.translation_m &&
                       pinned->sigma->rotation_rad->maxCoeff() * 180.0 / M_PI < t.rotation_deg;
    if (small && history_.settled_for(window_ns, t)) calib_.hold_extrinsic = true;
  }
}

std::optional<Eigen::Matrix<double, 6, 6>> Estimator::newest_pose_covariance() const {
  if (!initialized_ || window_.empty()) return std::nullopt;
  std::optional<Eigen::MatrixXd> c;
  try {
    c = covariance_.compute(window_, features_, marginalizer_.prior(), calib_,
                            extrinsic_free(options_.calibration, calib_),
                            {WindowBlocks::pose_key(window_.newest().id)});
  } catch (const std::exception&) {
    return std::nullopt;  // a failing linearization leaves the pose without a covariance
  }
  if (!c) return std::nullopt;
  // Into the output frame: the position turns with its yaw, the body-frame rotation does not.
  Eigen::Matrix<double, 6, 6> R = Eigen::Matrix<double, 6, 6>::Identity();
  if (aligned_) R.topLeftCorner<3, 3>() = R_out_w_;
  return R * (*c) * R.transpose();
}

std::optional<CalibrationSigma> Estimator::calibration_sigma() const {
  try {
    return uncertainty_.compute(window_, features_, marginalizer_.prior(), calib_,
                                extrinsic_free(options_.calibration, calib_));
  } catch (const std::exception&) {
    return std::nullopt;  // a failing linearization leaves the sample without a sigma
  }
}

bool Estimator::pins_time_offset(const std::optional<CalibrationSigma>& sigma) const {
  return sigma && sigma->time_offset_s &&
         *sigma->time_offset_s < options_.calibration.time_offset_release_sigma_s;
}

double Estimator::start_tracking(const initial::InitResult& init,
                                 const initial::InitWindow& init_window,
                                 const std::vector<std::int64_t>& imu_times) {
  load_initialization(init, init_window, imu_times);
  keyframes_ += window_.size();
  const FirstSolve solved = solve_first_window();
  if (solved.failure) reset(last_frame_ns_, *solved.failure);
  return solved.final_cost;
}

void Estimator::load_initialization(const initial::InitResult& init,
                                    const initial::InitWindow& init_window,
                                    const std::vector<std::int64_t>& imu_times) {
  window_.clear();
  features_.clear();
  marginalizer_.clear();
  const int n = static_cast<int>(init_window.keyframes.size());
  const int first = std::max(0, n - (options_.window.window_size + 1));
  for (int k = first; k < n; ++k) {
    factors::NavState state = init.states[static_cast<std::size_t>(k)];
    state.t_ns = imu_times[static_cast<std::size_t>(k)];
    state.ba.setZero();
    state.bg = init.bg;
    std::optional<factors::ImuPreintegration> preint;
    if (k > first) {
      preint = init_window.preint[static_cast<std::size_t>(k - 1)];
      preint->repropagate(Eigen::Vector3d::Zero(), init.bg);
    }
    const FrameId id = next_id_++;
    window_.push(id, state, std::move(preint));
    const initial::InitKeyframe& kf = init_window.keyframes[static_cast<std::size_t>(k)];
    if (estimating_td()) calib_.td_cut_ns[id] = state.t_ns - kf.t_ns;
    features_.add_frame(id, frontend::FrameFeatures{kf.t_ns, kf.features});
  }
  newest_imu_ns_ = imu_times.back();
  const CameraPoses poses = window_.camera_poses(calib_.T_b_c);
  const TriangulationOptions& tri = options_.triangulation;
  for (const auto& [id, p_w] : init.landmarks_w)
    features_.set_world_point(id, p_w, poses, tri.min_depth_m);
  init_buffer_.clear();
  initialized_ = true;
  calib_.extrinsic_released = first_window_pins_extrinsic();
}

Estimator::FirstSolve Estimator::solve_first_window() {
  const factors::NavState before = window_.newest().state;
  SolveReport report;
  try {
    report = solve_and_clean();
  } catch (const std::exception& e) {
    return FirstSolve{std::string("solver breakdown: ") + e.what(), 0.0};
  }
  const int tracked = features_.num_triangulated_in(window_.newest().id);
  FailureCheckInput check{tracked, starvation_s(tracked, last_frame_ns_), report.ok, before,
                          window_.newest().state};
  return FirstSolve{detect_failure(check, options_.failure), report.final_cost};
}

Estimator::StartState Estimator::start_state() const {
  return StartState{window_, features_, calib_, newest_imu_ns_, starved_since_ns_};
}

void Estimator::restore(const StartState& state) {
  window_ = state.window;
  features_ = state.features;
  calib_ = state.calib;
  newest_imu_ns_ = state.newest_imu_ns;
  starved_since_ns_ = state.starved_since_ns;
}

std::vector<factors::ImuPreintegration> Estimator::recut_preintegrations(
    const initial::InitWindow& init_window, std::int64_t td_ns,
    std::vector<std::int64_t>* imu_times) {
  imu_times->clear();
  for (const initial::InitKeyframe& kf : init_window.keyframes)
    imu_times->push_back(kf.t_ns + td_ns);
  std::vector<factors::ImuPreintegration> preint;
  for (std::size_t k = 0; k + 1 < imu_times->size(); ++k) {
    preint.push_back(preintegrate((*imu_times)[k], (*imu_times)[k + 1], Eigen::Vector3d::Zero(),
                                  Eigen::Vector3d::Zero()));
  }
  return preint;
}

std::optional<std::int64_t> Estimator::gyro_time_offset(const initial::InitWindow& init_window) {
  const CalibrationOptions& c = options_.calibration;
  const double step_s = c.time_offset_range_s / kGyroTimeOffsetSteps;
  initial::InitWindow window = init_window;
  window.T_b_c = calib_.T_b_c;
  std::vector<double> cost;
  std::vector<std::int64_t> times;
  for (int i = -kGyroTimeOffsetSteps; i <= kGyroTimeOffsetSteps; ++i) {
    const std::int64_t td_ns =
        static_cast<std::int64_t>(std::llround((c.time_offset_s + i * step_s) * 1e9));
    std::optional<initial::GyroBiasResult> gb;
    try {
      window.preint = recut_preintegrations(init_window, td_ns, &times);
      gb = initial::window_gyro_bias(window, init_options_);
    } catch (const std::exception&) {
      return std::nullopt;
    }
    const bool usable = gb && gb->converged && std::isfinite(gb->final_cost);
    cost.push_back(usable ? gb->final_cost : std::numeric_limits<double>::infinity());
  }
  const int best = static_cast<int>(std::min_element(cost.begin(), cost.end()) - cost.begin());
  if (!std::isfinite(cost[static_cast<std::size_t>(best)])) return std::nullopt;
  double offset = 0.0;  // vertex of the parabola through the minimum and its neighbours [steps]
  if (best > 0 && best + 1 < static_cast<int>(cost.size())) {
    const double a = cost[best - 1], b = cost[best], d = cost[best + 1];
    const double curvature = a - 2.0 * b + d;
    if (std::isfinite(curvature) && curvature > 0.0)
      offset = std::clamp(0.5 * (a - d) / curvature, -0.5, 0.5);
  }
  const double td_s = c.time_offset_s + (best - kGyroTimeOffsetSteps + offset) * step_s;
  return static_cast<std::int64_t>(std::llround(td_s * 1e9));
}

std::optional<double> Estimator::initialize_at_time_offset(const initial::InitWindow& init_window,
                                                           std::int64_t td_ns) {
  std::optional<double> cost;
  for (int i = 0; i < kMaxTimeOffsetReinitializations; ++i) {
    std::vector<std::int64_t> times;
    initial::InitWindow again;
    initial::InitResult init;
    try {
      again = init_window;
      again.T_b_c = calib_.T_b_c;
      again.preint = recut_preintegrations(init_window, td_ns, &times);
      init = run_initializer(again, times);
    } catch (const std::exception&) {
      break;
    }
    if (!init.success) break;
    const StartState before = start_state();
    calib_.td_s = static_cast<double>(td_ns) * 1e-9;
    calib_.td_cut_ns.clear();
    load_initialization(init, again, times);
    const FirstSolve solved = solve_first_window();
    if (solved.failure) {
      restore(before);
      break;
    }
    cost = solved.final_cost;
    const std::int64_t moved_to = cut_offset_ns();
    if (std::abs(moved_to - td_ns) <= kReinitializeTimeOffsetNs) break;
    td_ns = moved_to;
  }
  return cost;
}

void Estimator::start_at_estimated_time_offset(const initial::InitWindow& init_window,
                                               std::int64_t t_ns, double held_cost) {
  const std::int64_t tolerance_ns = kReinitializeTimeOffsetNs;
  const auto td_now = [this] { return cut_offset_ns(); };
  const std::int64_t td_start = td_now();  // the td the initialization was cut at
  settle_rotation_with_time_offset_at_start();
  const std::optional<std::int64_t> td_gyro = gyro_time_offset(init_window);
  if (pins_time_offset(calibration_sigma())) {
    calib_.hold_time_offset = false;
    const FirstSolve solved = solve_first_window();
    if (solved.failure) {
      reset(t_ns, *solved.failure);
      return;
    }
    double window_cost = solved.final_cost;
    if (std::abs(td_now() - td_start) > tolerance_ns)
      window_cost = initialize_at_time_offset(init_window, td_now()).value_or(window_cost);
    if (td_gyro && std::abs(*td_gyro - td_now()) > tolerance_ns) {
      const StartState from_window = start_state();
      const std::optional<double> cost = initialize_at_time_offset(init_window, *td_gyro);
      if (!cost || !(*cost < window_cost)) restore(from_window);
    }
  } else {
    // Not pinned at the start td; the initialization at the gyro's td may be (a start far off
    // inflates the window's td sigma: fast_rotation at -45 ms, 5.6 ms at the start td).
    if (!td_gyro || std::abs(*td_gyro - td_now()) <= tolerance_ns) return;
    const StartState held = start_state();
    calib_.hold_time_offset = false;
    const std::optional<double> cost = initialize_at_time_offset(init_window, *td_gyro);
    if (!cost || !(*cost < held_cost) || !pins_time_offset(calibration_sigma())) {
      restore(held);
      return;
    }
  }
  if (!time_offset_released_ns_) time_offset_released_ns_ = t_ns;
  settle_extrinsic_at_start(t_ns);
  if (!initialized_) return;
  settle_time_offset_at_start(t_ns);
}

FrameResult Estimator::add_frame_tracking(const frontend::FrameFeatures& frame,
                                          std::int64_t t_imu_ns) {
  FrameResult result;
  const factors::NavState& last = window_.newest().state;
  factors::ImuPreintegration preint = preintegrate(newest_imu_ns_, t_imu_ns, last.ba, last.bg);
  factors::NavState predicted = preint.predict(last, G_);
  predicted.t_ns = t_imu_ns;
  const FrameId id = next_id_++;
  window_.push(id, predicted, std::move(preint));
  newest_imu_ns_ = t_imu_ns;
  if (estimating_td()) calib_.td_cut_ns[id] = t_imu_ns - frame.t_ns;
  if (shifts_observations()) {
    const double range_s = options_.calibration.time_offset_range_s;
    trim_imu(window_.at(0).state.t_ns -
             static_cast<std::int64_t>(std::llround(2.0 * range_s * 1e9)));
  } else {
    trim_imu(t_imu_ns);
  }
  features_.add_frame(id, frame);

  // Is the second-newest frame a keyframe? Parallax to the last keyframe before it.
  const int n = window_.size();
  KeyframeDecision decision;
  decision.is_keyframe = true;
  if (n >= 3) {
    const Eigen::Matrix3d R_b_c = calib_.T_b_c.linear();
    const Eigen::Matrix3d R_w_ca = window_.at(n - 3).state.q_w_b.toRotationMatrix() * R_b_c;
    const Eigen::Matrix3d R_w_cb = window_.at(n - 2).state.q_w_b.toRotationMatrix() * R_b_c;
    decision = decide_keyframe(
        features_.parallax(window_.at(n - 3).id, window_.at(n - 2).id, R_w_ca.transpose() * R_w_cb,
                           options_.pixels_follow_angle),
        options_.window, focal_length_px_);
  }

  SolveReport report;
  try {
    report = solve_and_clean();
  } catch (const std::exception& e) {
    reset(frame.t_ns, std::string("solver breakdown: ") + e.what());
    return result;
  }
  const int tracked = features_.num_triangulated_in(window_.newest().id);
  FailureCheckInput check{tracked, starvation_s(tracked, frame.t_ns), report.ok, predicted,
                          window_.newest().state};
  if (const auto why = detect_failure(check, options_.failure)) {
    reset(frame.t_ns, *why);
    return result;
  }

  const auto start = Clock::now();
  const SlideAction action = slide_action(decision, window_.size(), options_.window);
  std::vector<Landmark> retired;
  try {
    slide(action, &retired);
  } catch (const std::exception& e) {
    reset(frame.t_ns, std::string("marginalization breakdown: ") + e.what());
    return result;
  }
  if (decision.is_keyframe && n >= 3) ++keyframes_;
  // The extrinsic is free from the first keyframe after the initialization on, whatever the
  // window size. With the default 10-keyframe window the first marginalization comes at that
  // keyframe; a 20-keyframe window, waiting for its first marginalization, held it 1.3 s longer
  // (figure8 seeds 1 / 4 refined from 3 deg / 3 cm: 3.60 / 6.05x the true extrinsic's ATE, 1.79 /
  // 1.41x released here).
  if (decision.is_keyframe) calib_.extrinsic_released = true;
  timings_.add("marginalization", ms_since(start));

  if (estimating_td()) {
    for (auto it = calib_.td_cut_ns.begin(); it != calib_.td_cut_ns.end();)
      it = window_.index_of(it->first) < 0 ? calib_.td_cut_ns.erase(it) : std::next(it);
  }
  record_calibration(frame.t_ns);

  result.is_keyframe = decision.is_keyframe;
  result.state = publish_newest(frame.t_ns);
  // After publish: the first pose of a new initialization sets the output frame.
  for (Landmark& l : retired) l.p = to_output(l.p);
  result.landmarks = std::move(retired);
  return result;
}

void Estimator::slide(SlideAction action, std::vector<Landmark>* retired) {
  const int n = window_.size();
  if (action == SlideAction::kMarginalizeOldest) {
    // Final once marginalized: a marginalization that throws resets, and the reset gives the
    // window's frames, this one included, their published poses.
    const FrameId oldest = window_.at(0).id;
    const factors::NavState final_state = window_.at(0).state;
    marginalizer_.marginalize_oldest(window_, features_, calib_);
    std::vector<FinalPose> final = to_output(final_poses_.finalize(oldest, final_state));
    const CameraPoses poses = window_.camera_poses(calib_.T_b_c);
    if (options_.keyframe_points && !final.empty() && final.front().keyframe)
      final.front().points = keyframe_points(oldest, poses);
    finalized_.insert(finalized_.end(), final.begin(), final.end());
    features_.remove_frame(window_.remove_oldest(), poses, retired);
  } else if (action == SlideAction::kDropSecondNewest && n >= 3) {
    const FrameId dropped = window_.at(n - 2).id;
    final_poses_.dropped(dropped, window_.at(n - 2).state, window_.at(n - 3).id,
                         window_.at(n - 3).state);
    marginalizer_.drop_frame(dropped, window_, features_, calib_);
    const CameraPoses poses = window_.camera_poses(calib_.T_b_c);
    features_.remove_frame(window_.drop_second_newest(), poses, retired);
  }
}

std::vector<KeyframePoint> Estimator::keyframe_points(FrameId id, const CameraPoses& poses) const {
  std::vector<KeyframePoint> points;
  for (const auto& [track_id, track] : features_.tracks()) {
    if (track.status != TrackStatus::kTriangulated || track.observations.count(id) == 0 ||
        poses.count(track.anchor()) == 0)
      continue;
    points.push_back({track_id, to_output(features_.world_point(track, poses))});
  }
  return points;
}

double Estimator::starvation_s(int num_tracked, std::int64_t t_ns) {
  if (num_tracked >= options_.failure.min_tracked_features) {
    starved_since_ns_.reset();
    return 0.0;
  }
  if (!starved_since_ns_) starved_since_ns_ = t_ns;
  return static_cast<double>(t_ns - *starved_since_ns_) * 1e-9;
}

void Estimator::reset(std::int64_t t_ns, const std::string& reason) {
  resets_.push_back(ResetEvent{t_ns, reason, std::nullopt, false});
  // The trajectory continues from the last published pose, if there was one; a reset before
  // any pose after the previous reset leaves that one pending.
  if (bridge_ && last_published_ && !bridging_) {
    bridging_ = true;
    bridge_first_reset_ = resets_.size() - 1;
  }
  std::vector<FinalPose> final = final_poses_.discard();  // stamped as published
  for (FinalPose& p : final) {
    const std::int64_t stamp_ns = p.state.t_ns;
    p.state = to_output(p.state);
    p.state.t_ns = stamp_ns;
  }
  finalized_.insert(finalized_.end(), final.begin(), final.end());
  initialized_ = false;
  starved_since_ns_.reset();
  window_.clear();
  features_.clear();
  marginalizer_.clear();
  init_buffer_.clear();
  // A converged (held) calibration is kept for the restart; otherwise the start values come back.
  if (calib_.hold_extrinsic) T_b_c0_ = calib_.T_b_c;
  const bool hold_extrinsic = calib_.hold_extrinsic;
  calib_ = Calibration{T_b_c0_, td_restart_s_, T_b_c_prior0_, {}, hold_extrinsic, estimating_td()};
  last_sigma_ns_.reset();
}

std::optional<CalibrationSigma> Estimator::first_window_extrinsic_sigma() const {
  const CalibrationOptions& c = options_.calibration;
  if (c.extrinsic == ExtrinsicMode::kFixed || calib_.hold_extrinsic) return std::nullopt;
  if (!(c.extrinsic_first_window_ratio > 0.0) || !(c.extrinsic_prior_translation_m > 0.0) ||
      !(c.extrinsic_prior_rotation_deg > 0.0))
    return std::nullopt;
  std::optional<CalibrationSigma> sigma;
  try {
    sigma = uncertainty_.compute(window_, features_, nullptr, calib_, true);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (!sigma || !sigma->translation_m || !sigma->rotation_rad) return std::nullopt;
  return sigma;
}

bool Estimator::first_window_pins_extrinsic() const {
  const CalibrationOptions& c = options_.calibration;
  const std::optional<CalibrationSigma> sigma = first_window_extrinsic_sigma();
  const double r = c.extrinsic_first_window_ratio;
  return sigma && sigma->translation_m->maxCoeff() < r * c.extrinsic_prior_translation_m &&
         sigma->rotation_rad->maxCoeff() * 180.0 / M_PI < r * c.extrinsic_prior_rotation_deg;
}

void Estimator::settle_first_window(std::int64_t t_ns,
                                    const std::function<double(const Calibration&)>& step_of) {
  const StartState start = start_state();
  double last_step = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kMaxStartSettleSolves; ++i) {
    const Calibration before = calib_;
    try {
      solve_and_clean();
    } catch (const std::exception& e) {
      reset(t_ns, std::string("solver breakdown: ") + e.what());
      return;
    }
    const double step = step_of(before);
    if (step < 1.0) return;
    if (step > 0.5 * last_step) break;
    last_step = step;
  }
  restore(start);
}

void Estimator::settle_extrinsic_at_start(std::int64_t t_ns) {
  // fast_rotation refined from 3 deg / 3 cm: the first solve takes R_bc to 0.3 deg, but the
  // first poses keep the initialization's error (9 cm for 0.1 s) unless the window is solved
  // until the extrinsic stops.
  if (!calib_.extrinsic_released) return;
  settle_first_window(t_ns, [this](const Calibration& before) { return extrinsic_step(before); });
}

double Estimator::extrinsic_step(const Calibration& before) const {
  const CalibrationOptions& c = options_.calibration;
  const double rotation_deg =
      factors::rotation_angle_deg(before.T_b_c.linear(), calib_.T_b_c.linear());
  const double translation_m = (calib_.T_b_c.translation() - before.T_b_c.translation()).norm();
  return std::max(rotation_deg / (kStartSettleFraction * c.settle_rotation_deg),
                  translation_m / (kStartSettleFraction * c.settle_translation_m));
}

double Estimator::time_offset_step(const Calibration& before) const {
  return std::abs(calib_.td_s - before.td_s) / options_.calibration.time_offset_recut_s;
}

void Estimator::settle_rotation_with_time_offset_at_start() {
  // fast_rotation refined from 3 deg / 3 cm, td estimated, true td -30 ms: the first window pins
  // td (sigma 4.3 ms) and R_bc (0.8 deg) but not the lever arm (1.3 cm), so the extrinsic was
  // held there, and its 3 deg pulled the window's td to -12 ms and the gyro cost's minimum to
  // -10 ms; the initializations there failed (implausible gravity) and the first poses were 22 cm
  // off (ATE 2.6 cm, 0.27 cm with the true extrinsic). Solved with both free, the window reaches
  // -29.98 ms and 2.99 deg in four solves, and the keyframes are initialized again there (ATE
  // 0.50 cm). The td steps do not contract on the way (1.5, 10, 3.5 ms), so the test is where the
  // solves stop, not how. The rotation is only required to be better known than its prior says:
  // a start 40 ms off inflates the window's sigmas (R_bc 3.8 deg, td over the release).
  if (calib_.extrinsic_released) return;
  const std::optional<CalibrationSigma> sigma = first_window_extrinsic_sigma();
  if (!sigma || !(sigma->rotation_rad->maxCoeff() * 180.0 / M_PI <
                  options_.calibration.extrinsic_prior_rotation_deg))
    return;
  const StartState held = start_state();
  calib_.extrinsic_released = true;
  calib_.hold_time_offset = false;
  for (int i = 0; i < kMaxStartSettleSolves; ++i) {
    const Calibration before = calib_;
    if (solve_first_window().failure) break;
    if (std::max(extrinsic_step(before), time_offset_step(before)) >= 1.0) continue;
    if (pins_time_offset(calibration_sigma()) &&
        !time_offset_at_bound(options_.calibration, calib_.td_s))
      return;
    break;
  }
  restore(held);
}

void Estimator::settle_time_offset_at_start(std::int64_t t_ns) {
  // The initialization used the start td. When the first window already pins td (its sigma is
  // below the release threshold: fast rotation), one solve per frame would take several frames
  // to move td there, and the first poses would carry the start td's error (fast_rotation at
  // -10 ms: 7 cm in the first 0.5 s). So the first window is solved (and re-cut) until td stops.
  // The steps must contract (fast_rotation, with the velocities differenced from the tracks of
  // the eleventh session: 7.5, 1.9, 0.5, 0.15 ms); where they do not, the sigma was optimistic
  // and td would walk to its bound (a synthetic window at sigma 1.97 ms: steps of 10 ms), so the
  // window goes back to its state before the first extra solve.
  if (!estimating_td() || calib_.hold_time_offset) return;
  settle_first_window(t_ns, [this](const Calibration& before) { return time_offset_step(before); });
}

void Estimator::recut_time_offset() {
  const std::int64_t td_ns = static_cast<std::int64_t>(std::llround(calib_.td_s * 1e9));
  const std::int64_t threshold_ns =
      static_cast<std::int64_t>(std::llround(options_.calibration.time_offset_recut_s * 1e9));
  const int n = window_.size();
  std::vector<bool> moved(static_cast<std::size_t>(n), false);
  std::vector<std::int64_t> new_t(static_cast<std::size_t>(n));
  bool any = false;
  for (int k = 0; k < n; ++k) {
    const WindowFrame& f = window_.at(k);
    const auto cut = calib_.td_cut_ns.find(f.id);
    new_t[static_cast<std::size_t>(k)] = f.state.t_ns;
    if (cut == calib_.td_cut_ns.end() || std::abs(td_ns - cut->second) <= threshold_ns) continue;
    new_t[static_cast<std::size_t>(k)] = f.state.t_ns + (td_ns - cut->second);
    moved[static_cast<std::size_t>(k)] = true;
    any = true;
  }
  if (!any) return;
  for (int k = 1; k < n; ++k) {
    if (new_t[static_cast<std::size_t>(k)] <= new_t[static_cast<std::size_t>(k - 1)]) return;
  }
  std::map<FrameId, factors::StateShift> shifts;
  for (int k = 0; k < n; ++k) {
    if (!moved[static_cast<std::size_t>(k)]) continue;
    WindowFrame& f = window_.at(k);
    const std::int64_t shift_ns = new_t[static_cast<std::size_t>(k)] - f.state.t_ns;
    const double dt = static_cast<double>(shift_ns) * 1e-9;
    auto s =
        std::lower_bound(imu_.begin(), imu_.end(), f.state.t_ns,
                         [](const factors::ImuSample& x, std::int64_t t) { return x.t_ns < t; });
    if (s == imu_.end() && !imu_.empty()) --s;
    // Moved along the trajectory to first order in the rotation and second order in the
    // position: the IMU terms are tight enough that a velocity left at the old time costs more
    // than the shift gains (the synthetic test window, 10 ms: IMU cost 0.14 -> 66000; with it,
    // 24).
    factors::StateShift& d = shifts[f.id];
    d.dp = f.state.v_w_b * dt;
    if (s != imu_.end()) {
      d.dv = (f.state.q_w_b * (s->acc - f.state.ba) - G_) * dt;
      d.dp += 0.5 * d.dv * dt;
      d.dq = factors::exp_quat((s->gyr - f.state.bg) * dt);
    }
    f.state.p_w_b += d.dp;
    f.state.v_w_b += d.dv;
    f.state.q_w_b = (f.state.q_w_b * d.dq).normalized();
    f.state.t_ns = new_t[static_cast<std::size_t>(k)];
    calib_.td_cut_ns[f.id] += shift_ns;
  }
  marginalizer_.shift_states(shifts);
  for (int k = 1; k < n; ++k) {
    if (!moved[static_cast<std::size_t>(k)] && !moved[static_cast<std::size_t>(k - 1)]) continue;
    const factors::NavState& prev = window_.at(k - 1).state;
    window_.at(k).preint = preintegrate(prev.t_ns, window_.at(k).state.t_ns, prev.ba, prev.bg);
  }
  newest_imu_ns_ = window_.newest().state.t_ns;
}

factors::ImuSample Estimator::imu_at(std::int64_t t_ns) const {
  const auto after =
      std::lower_bound(imu_.begin(), imu_.end(), t_ns,
                       [](const factors::ImuSample& x, std::int64_t t) { return x.t_ns < t; });
  if (after == imu_.end()) return imu_.back();
  if (after == imu_.begin() || after->t_ns == t_ns) return *after;
  return factors::interpolate_sample(*std::prev(after), *after, t_ns);
}

Eigen::Vector3d Estimator::gyro_at(std::int64_t t_ns) const { return imu_at(t_ns).gyr; }

initial::InitResult Estimator::run_initializer(const initial::InitWindow& window,
                                               const std::vector<std::int64_t>& imu_times) const {
  if (!(options_.calibration.rolling_shutter_readout_s > 0.0) || imu_.empty())
    return initial::initialize(window, init_options_);
  // Rotation only, the gyroscope bias not yet known: the camera turned by Exp(w_c delay) between
  // the frame time and the row's capture, so the bearing at the frame time is that rotation of
  // the observed one. (The window's terms, seeded with the observations as given, use the
  // states' motion instead: FeatureManager::predict_velocities.)
  initial::InitWindow out = window;
  const Eigen::Matrix3d R_c_b = window.T_b_c.linear().transpose();
  for (std::size_t k = 0; k < out.keyframes.size() && k < imu_times.size(); ++k) {
    const Eigen::Vector3d w_c = R_c_b * gyro_at(imu_times[k]);
    for (frontend::FeatureObservation& f : out.keyframes[k].features) {
      const Eigen::Vector3d b =
          factors::exp_so3(w_c * f.capture_delay_s) * Eigen::Vector3d(f.xy.x(), f.xy.y(), 1.0);
      if (b.z() > 1e-9) f.xy = b.head<2>() / b.z();
      f.capture_delay_s = 0.0;
    }
  }
  return initial::initialize(out, init_options_);
}

std::map<FrameId, CameraRates> Estimator::camera_rates() const {
  std::map<FrameId, CameraRates> rates;
  if (imu_.empty()) return rates;
  const Eigen::Matrix3d R_c_b = calib_.T_b_c.linear().transpose();
  const Eigen::Vector3d t_b_c = calib_.T_b_c.translation();
  for (int k = 0; k < window_.size(); ++k) {
    const WindowFrame& f = window_.at(k);
    const Eigen::Vector3d w_b = gyro_at(f.state.t_ns) - f.state.bg;
    const Eigen::Vector3d v_b = f.state.q_w_b.conjugate() * f.state.v_w_b;
    CameraRates& r = rates[f.id];
    r.angular = R_c_b * w_b;
    r.linear = R_c_b * (v_b + w_b.cross(t_b_c));
    if (options_.calibration.rolling_shutter_readout_s > 0.0) {
      // For the row shifts: the angular acceleration as a backward difference of the gyroscope
      // over 10 ms (the newest frame has no later samples), the camera centre's acceleration
      // from the accelerometer (specific force = R_b_w (a + G)).
      constexpr std::int64_t kStepNs = 10000000;
      const Eigen::Vector3d alpha_b =
          (w_b - (gyro_at(f.state.t_ns - kStepNs) - f.state.bg)) / (kStepNs * 1e-9);
      const Eigen::Vector3d a_b = (imu_at(f.state.t_ns).acc - f.state.ba) -
                                  f.state.q_w_b.conjugate() * G_ + alpha_b.cross(t_b_c) +
                                  w_b.cross(w_b.cross(t_b_c));
      r.angular_acceleration = R_c_b * alpha_b;
      r.linear_acceleration = R_c_b * a_b;
    }
  }
  return rates;
}

SolveReport Estimator::solve_and_clean() {
  const TriangulationOptions& tri = options_.triangulation;
  const CameraPoses poses = window_.camera_poses(calib_.T_b_c);
  features_.triangulate(poses, tri);
  if (shifts_observations()) features_.predict_velocities(poses, camera_rates());
  const SolveReport report = optimizer_.solve(window_, features_, marginalizer_.prior(), calib_);
  timings_.add("solve", report.time_ms);
  if (estimating_td() && report.ok) recut_time_offset();
  window_.repropagate_drifted(options_.solver.repropagate_acc_bias_change,
                              options_.solver.repropagate_gyr_bias_change);
  features_.remove_outliers(window_.camera_poses(calib_.T_b_c),
                            options_.solver.outlier_reprojection_px / focal_length_px_,
                            tri.min_depth_m, options_.pixels_follow_angle);
  return report;
}

}  // namespace vins::estimator
