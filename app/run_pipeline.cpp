#include "app/run_pipeline.h"

#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "app/args.h"
#include "app/evaluation.h"
#include "app/loop_output.h"
#include "app/plot.h"
#include "app/progress.h"
#include "app/stage_timer.h"
#include "app/version.h"
#include "datasets/euroc_reader.h"
#include "datasets/input_error.h"
#include "datasets/trajectory_io.h"
#include "estimator/calibration.h"
#include "estimator/estimator.h"
#include "estimator/imu_forward.h"
#include "factors/rotation.h"
#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"
#include "frontend/track_writer.h"
#include "loop/loop_map.h"

namespace vins::app {

namespace fs = std::filesystem;

namespace {

constexpr std::int64_t kNsPerS = 1000000000LL;

JsonValue pose_json(const Eigen::Isometry3d& T) {
  JsonValue rows = JsonValue::array();
  for (int r = 0; r < 4; ++r) {
    JsonValue row = JsonValue::array();
    for (int c = 0; c < 4; ++c) row.push(T.matrix()(r, c));
    rows.push(row);
  }
  return rows;
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path.string(), 0,
                               "cannot write file");
  }
  out << text << std::flush;
  if (!out) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path.string(), 0,
                               "write failed");
  }
}

/// The camera calibration of the run: from the config, or from the dataset's sensor.yaml.
/// Checks that a configured camera agrees with the dataset's image size.
void resolve_camera(const config::Config& cfg, const datasets::EurocDataset& data,
                    frontend::CameraCalibration* calib, Eigen::Isometry3d* T_b_c) {
  if (cfg.camera_source == config::CameraSource::kDataset) {
    *calib = data.camera().calib;
    *T_b_c = data.camera().T_b_c;
    return;
  }
  *calib = cfg.camera;
  *T_b_c = cfg.T_b_c;
  const auto& ds = data.camera().calib;
  if (ds.width != calib->width || ds.height != calib->height) {
    throw datasets::InputError(datasets::InputErrorKind::kImageSize, cfg.source_file, 0,
                               "camera.width/height " + std::to_string(calib->width) + "x" +
                                   std::to_string(calib->height) + " differ from the dataset's " +
                                   std::to_string(ds.width) + "x" + std::to_string(ds.height));
  }
}

/// Rotation angle between two extrinsics [deg].
double rotation_change_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return factors::rotation_angle_deg(a.linear(), b.linear());
}

/// summary.json "calibration": initial and final values, modes, and when the estimates settled.
JsonValue calibration_json(const config::Config& cfg, const estimator::Estimator& estimator,
                           const Eigen::Isometry3d& T_b_c_initial, std::int64_t first_t) {
  const estimator::CalibrationOptions& o = cfg.estimator.calibration;
  JsonValue c = JsonValue::object();
  c.set("extrinsic_mode",
        o.extrinsic == estimator::ExtrinsicMode::kFixed
            ? "fixed"
            : (o.extrinsic == estimator::ExtrinsicMode::kRefine ? "refine" : "calibrate"));
  c.set("time_offset_mode",
        o.time_offset == estimator::TimeOffsetMode::kEstimate ? "estimate" : "fixed");
  c.set("time_offset_s", estimator.time_offset_s());
  c.set("time_offset_s_initial", o.time_offset_s);
  c.set("rolling_shutter_readout_s", o.rolling_shutter_readout_s);
  c.set("T_b_c", pose_json(estimator.T_b_c()));
  c.set("T_b_c_initial", pose_json(T_b_c_initial));
  c.set("rotation_change_deg", rotation_change_deg(estimator.T_b_c(), T_b_c_initial));
  c.set("translation_change_m",
        (estimator.T_b_c().translation() - T_b_c_initial.translation()).norm());
  const auto seconds = [first_t](std::int64_t t_ns) {
    return static_cast<double>(t_ns - first_t) / kNsPerS;
  };
  const estimator::CalibrationHistory& history = estimator.calibration_history();
  estimator::SettleTest test = estimator::settle_test(o);
  const auto vector_json = [](const Eigen::Vector3d& v, double unit) {
    JsonValue a = JsonValue::array();
    for (int k = 0; k < 3; ++k) a.push(v(k) * unit);
    return a;
  };
  if (test.extrinsic) {
    test.time_offset = false;
    const auto at = history.settled_at(test);
    c.set("extrinsic_converged", estimator.extrinsic_converged());
    c.set("extrinsic_converged_at_s", at ? JsonValue(seconds(*at)) : JsonValue());
    JsonValue sigma;
    if (const estimator::CalibrationSample* s = history.last_with_extrinsic_sigma()) {
      sigma = JsonValue::object();
      sigma.set("at_s", seconds(s->t_ns));
      sigma.set("translation_m", vector_json(*s->sigma->translation_m, 1.0));
      sigma.set("rotation_deg", vector_json(*s->sigma->rotation_rad, 180.0 / M_PI));
    }
    c.set("T_b_c_sigma", sigma);
    test = estimator::settle_test(o);
  }
  if (test.time_offset) {
    test.extrinsic = false;
    const estimator::CalibrationSample* s = history.last_with_time_offset_sigma();
    const auto released = estimator.time_offset_released_ns();
    c.set("time_offset_released_at_s", released ? JsonValue(seconds(*released)) : JsonValue());
    c.set("time_offset_sigma_s", s ? JsonValue(*s->sigma->time_offset_s) : JsonValue());
    c.set("time_offset_sigma_at_s", s ? JsonValue(seconds(s->t_ns)) : JsonValue());
    c.set("time_offset_range_s", o.time_offset_range_s);
    const bool at_bound = estimator::time_offset_at_bound(o, estimator.time_offset_s());
    c.set("time_offset_at_bound", at_bound);
    // Converged: released, settled, pinned to within the settle tolerance, and not held by the
    // bound.
    const auto at = history.settled_at(test);
    const bool converged =
        released && at && s && *s->sigma->time_offset_s < o.settle_time_offset_s && !at_bound;
    c.set("time_offset_converged", converged);
    c.set("time_offset_converged_at_s",
          converged ? JsonValue(seconds(std::max(*at, *released))) : JsonValue());
  }
  if (const estimator::HandEyeBootstrap* he = estimator.hand_eye()) {
    JsonValue h = JsonValue::object();
    const auto at = estimator.hand_eye_converged_ns();
    h.set("converged", at.has_value());
    h.set("converged_at_s", at ? JsonValue(seconds(*at)) : JsonValue());
    const initial::ExtrinsicRotationDiagnostics& d = he->calibrator().diagnostics();
    h.set("pairs_used", d.pairs_used);
    h.set("inliers", d.inliers);
    h.set("condition", d.condition);
    h.set("visual_failures", he->visual_failures());
    if (const auto q = he->calibrator().q_b_c()) {
      Eigen::Isometry3d T = T_b_c_initial;
      T.linear() = q->normalized().toRotationMatrix();
      h.set("rotation_change_deg", rotation_change_deg(T, T_b_c_initial));
    }
    c.set("hand_eye", h);
  }
  return c;
}

/// calibration.csv: one row per tracked frame with the estimates at that time, appended as the
/// estimator's history grows and flushed per row (like the trajectory: a run that dies keeps
/// what it estimated). The file is created at the first sample.
class CalibrationCsvWriter {
 public:
  CalibrationCsvWriter(fs::path path, std::int64_t first_t)
      : path_(std::move(path)), first_t_(first_t) {}

  /// Writes the samples added to `history` since the last call.
  void append(const estimator::CalibrationHistory& history) {
    const std::vector<estimator::CalibrationSample>& samples = history.samples();
    if (written_ == samples.size()) return;
    if (!out_.is_open()) open();
    for (; written_ < samples.size(); ++written_) write(samples[written_]);
    out_ << std::flush;
    if (!out_) {
      throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path_.string(), 0,
                                 "write failed");
    }
  }

 private:
  void open() {
    out_.open(path_);
    if (!out_) {
      throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path_.string(), 0,
                                 "cannot write file");
    }
    out_.precision(12);
    out_ << "# t_s (since the first image), td_s, t_bc x y z [m], q_bc x y z w, sigma_td_s, "
            "sigma_t_bc x y z [m], sigma_R_bc x y z [deg] (sigmas empty where not estimated or "
            "not computed)\n";
  }

  void write(const estimator::CalibrationSample& s) {
    const auto optional_fields = [this](const auto& value, int n, double unit) {
      for (int k = 0; k < n; ++k) {
        out_ << ',';
        if (value) out_ << (*value)(k)*unit;
      }
    };
    const Eigen::Quaterniond q(s.T_b_c.linear());
    const Eigen::Vector3d& p = s.T_b_c.translation();
    out_ << static_cast<double>(s.t_ns - first_t_) / kNsPerS << ',' << s.td_s << ',' << p.x() << ','
         << p.y() << ',' << p.z() << ',' << q.x() << ',' << q.y() << ',' << q.z() << ',' << q.w();
    const estimator::CalibrationSigma sigma = s.sigma.value_or(estimator::CalibrationSigma{});
    std::optional<Eigen::Matrix<double, 1, 1>> td;
    if (sigma.time_offset_s) td = Eigen::Matrix<double, 1, 1>(*sigma.time_offset_s);
    optional_fields(td, 1, 1.0);
    optional_fields(sigma.translation_m, 3, 1.0);
    optional_fields(sigma.rotation_rad, 3, 180.0 / M_PI);
    out_ << '\n';
  }

  fs::path path_;
  std::int64_t first_t_;
  std::ofstream out_;
  std::size_t written_ = 0;
};

/// landmarks.csv: the map points, one row per triangulated track as it leaves the window (and
/// the window's own at the end), in the frame of trajectory.tum; flushed per frame.
class LandmarkCsvWriter {
 public:
  explicit LandmarkCsvWriter(fs::path path) : path_(std::move(path)), out_(path_) {
    if (!out_) {
      throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path_.string(), 0,
                                 "cannot write file");
    }
    out_ << "# id, x y z [m] (the world frame of trajectory.tum), frames (that observed it), "
            "first_t_ns, last_t_ns (image stamps of its first and last observation)\n";
    out_ << std::fixed;
    out_.precision(6);
  }

  void write(const std::vector<estimator::Landmark>& landmarks) {
    if (landmarks.empty()) return;
    for (const estimator::Landmark& l : landmarks) {
      out_ << l.id << ',' << l.p.x() << ',' << l.p.y() << ',' << l.p.z() << ',' << l.frames << ','
           << l.first_t_ns << ',' << l.last_t_ns << '\n';
    }
    out_ << std::flush;
    if (!out_) {
      throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path_.string(), 0,
                                 "write failed");
    }
    written_ += landmarks.size();
  }

  std::size_t written() const { return written_; }

 private:
  fs::path path_;
  std::ofstream out_;
  std::size_t written_ = 0;
};

/// trajectory_smoothed.tum: each published pose once the window is done with it, stamped image
/// stamp + the time offset when it is written (a td estimate that moved back keeps the rows in
/// order), flushed per row; keeps the poses for the evaluation and how long each waited.
class SmoothedWriter {
 public:
  explicit SmoothedWriter(const fs::path& path) : tum_(path.string()) {}

  /// Writes the final poses given at the frame with image stamp now_ns.
  void write(const std::vector<estimator::FinalPose>& poses, std::int64_t now_ns) {
    for (const estimator::FinalPose& p : poses) {
      factors::NavState state = p.state;
      if (!poses_.empty() && state.t_ns <= poses_.back().t_ns) state.t_ns = poses_.back().t_ns + 1;
      tum_.write(state);
      poses_.push_back(state);
      const double lag_s = static_cast<double>(now_ns - p.image_t_ns) / kNsPerS;
      lag_sum_s_ += lag_s;
      lag_max_s_ = std::max(lag_max_s_, lag_s);
    }
  }

  const std::vector<factors::NavState>& poses() const { return poses_; }

  /// summary.json's `smoothed`: poses written and their lag (image stamp to writing).
  JsonValue json() const {
    JsonValue out = JsonValue::object();
    out.set("poses_written", static_cast<unsigned long long>(poses_.size()));
    const double n = static_cast<double>(poses_.size());
    out.set("lag_mean_s", poses_.empty() ? JsonValue() : JsonValue(lag_sum_s_ / n));
    out.set("lag_max_s", poses_.empty() ? JsonValue() : JsonValue(lag_max_s_));
    return out;
  }

 private:
  datasets::TumWriter tum_;
  std::vector<factors::NavState> poses_;
  double lag_sum_s_ = 0.0;
  double lag_max_s_ = 0.0;
};

/// Predicted pixels of the previous image's tracks at the next image: each bearing turned by
/// the camera rotation q_c0_c1 the gyro measured in between (the tracker's search seeds). Empty
/// without a rotation (the IMU does not cover the interval); tracks that would leave the image
/// or turn behind the camera get no seed.
std::map<std::uint64_t, Eigen::Vector2d> rotated_tracks(
    const frontend::FrameFeatures& previous, const frontend::CameraModel& camera,
    const std::optional<Eigen::Quaterniond>& q_c0_c1) {
  std::map<std::uint64_t, Eigen::Vector2d> seeds;
  if (!q_c0_c1) return seeds;
  const Eigen::Matrix3d R_c1_c0 = q_c0_c1->conjugate().toRotationMatrix();
  for (const frontend::FeatureObservation& f : previous.features) {
    const Eigen::Vector3d p = R_c1_c0 * Eigen::Vector3d(f.xy.x(), f.xy.y(), 1.0);
    if (!(p.z() > 0.1 * p.norm())) continue;
    const Eigen::Vector2d uv = camera.project(p);
    if (uv.allFinite() && camera.in_image(uv)) seeds.emplace(f.id, uv);
  }
  return seeds;
}

}  // namespace

std::string calibrated_config_yaml(const config::Config& cfg,
                                   const frontend::CameraCalibration& camera,
                                   const Eigen::Isometry3d& T_b_c, double time_offset_s) {
  config::Config c = cfg;
  c.camera_source = config::CameraSource::kConfig;
  c.camera = camera;
  c.T_b_c = T_b_c;
  c.estimator.calibration.time_offset_s = time_offset_s;
  c.estimator.calibration.extrinsic = estimator::ExtrinsicMode::kFixed;
  c.estimator.calibration.time_offset = estimator::TimeOffsetMode::kFixed;
  return "# Calibrated camera-IMU extrinsic (camera.T_b_c) and time offset\n"
         "# (calibration.time_offset_s) written by `vins run --write-calibration`, with the\n"
         "# calibration switched to fixed; set calibration.extrinsic: refine and\n"
         "# calibration.time_offset: estimate to keep refining them.\n" +
         config::to_yaml(c);
}

std::optional<datasets::SensorFallback> sensor_fallback(const config::Config& cfg) {
  if (cfg.camera_source == config::CameraSource::kDataset) return std::nullopt;
  return datasets::SensorFallback{cfg.camera, cfg.T_b_c, cfg.source_file};
}

JsonValue run_pipeline(const RunRequest& request) {
  const auto wall_start = std::chrono::steady_clock::now();
  const config::Config& cfg = request.config;
  const datasets::EurocDataset data =
      datasets::EurocDataset::open(request.dataset_dir, sensor_fallback(cfg));
  data.check_imu_gaps(cfg.imu_max_gap_s);
  const std::vector<datasets::ImageEntry>& listed = data.images();
  const double span_s = static_cast<double>(listed.back().t_ns - listed.front().t_ns) * 1e-9;
  if (request.start_s > span_s) {
    std::ostringstream msg;
    msg << "option '--start' (" << request.start_s << " s) is past the last image (" << span_s
        << " s after the first)";
    throw UsageError(msg.str());
  }

  frontend::CameraCalibration calib;
  Eigen::Isometry3d T_b_c;
  resolve_camera(cfg, data, &calib, &T_b_c);
  const std::shared_ptr<const frontend::CameraModel> camera = frontend::make_camera(calib);
  const cv::Mat usable_pixels = config::tracker_usable_pixels(cfg, calib.width, calib.height);

  // A calibration file or map that cannot be written is found before the run, not after it.
  for (const std::string& file : {request.write_calibration, request.save_map}) {
    if (const fs::path folder = fs::path(file).parent_path();
        !file.empty() && !folder.empty() && !fs::is_directory(folder)) {
      throw datasets::InputError(
          datasets::InputErrorKind::kMissingPath, file, 0,
          "cannot write file: folder " + folder.string() + " does not exist");
    }
  }
  std::vector<loop::MapKeyframe> map;
  if (!request.load_map.empty()) map = loop::read_map(request.load_map);

  const fs::path out_dir = request.output_dir;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec || !fs::is_directory(out_dir)) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, out_dir.string(), 0,
                               "cannot create the output folder");
  }
  write_text(out_dir / "config.yaml", config::to_yaml(cfg));

  std::optional<datasets::TumWriter> tum;
  std::optional<datasets::EurocStateWriter> csv;
  if (cfg.output.write_tum) tum.emplace((out_dir / "trajectory.tum").string());
  if (cfg.output.write_csv) csv.emplace((out_dir / "trajectory.csv").string());
  // The IMU-rate poses a controller would read: the newest estimate carried forward by every
  // IMU sample as it arrives.
  std::optional<datasets::TumWriter> imu_rate_tum;
  std::optional<estimator::ImuForward> imu_forward;
  if (cfg.output.write_imu_rate) {
    imu_rate_tum.emplace((out_dir / "trajectory_imu.tum").string());
    imu_forward.emplace(cfg.imu, cfg.imu.g_norm);
  }
  std::size_t imu_rate_poses = 0;
  std::optional<LandmarkCsvWriter> landmarks_csv;
  if (cfg.output.write_landmarks) landmarks_csv.emplace(out_dir / "landmarks.csv");
  // pose_covariance.csv: per row of trajectory.tum (same stamp) the pose's marginal covariance;
  // a pose whose covariance cannot be computed gets no row.
  std::optional<datasets::PoseCovarianceWriter> covariance_csv;
  std::vector<datasets::PoseCovariance> covariances;
  if (cfg.output.write_covariance)
    covariance_csv.emplace((out_dir / "pose_covariance.csv").string());
  std::optional<SmoothedWriter> smoothed;
  if (cfg.output.write_smoothed) smoothed.emplace(out_dir / "trajectory_smoothed.tum");

  std::optional<LoopOutput> loop_output;
  if (cfg.loop.enable) loop_output.emplace(cfg.loop, camera, out_dir, map, request.save_map);
  std::vector<loop::MapKeyframe>().swap(map);  // the loop closer holds its own copy

  frontend::FeatureTracker tracker(cfg.tracker, camera, usable_pixels);
  std::optional<frontend::TrackWriter> track_writer;
  if (request.save_tracks || request.save_track_images) {
    track_writer.emplace((out_dir / "tracks.csv").string(),
                         request.save_track_images ? (out_dir / "tracks").string() : "",
                         usable_pixels);
  }
  estimator::EstimatorOptions estimator_options = cfg.estimator;
  estimator_options.pixels_follow_angle = calib.pixels_follow_angle();
  estimator_options.keyframe_points = cfg.loop.enable;
  estimator::Estimator estimator(estimator_options, cfg.initializer, cfg.imu, T_b_c,
                                 calib.intrinsics[0] * calib.image_scale());

  const auto& images = data.images();
  const auto& imu = data.imu();
  const estimator::CalibrationOptions& calib_options = cfg.estimator.calibration;
  const std::int64_t td_ns =
      static_cast<std::int64_t>(std::llround(calib_options.time_offset_s * 1e9));
  // With an estimated time offset frames are cut at stamp + td for td up to the range away.
  const std::int64_t imu_ahead_ns =
      calib_options.time_offset == estimator::TimeOffsetMode::kEstimate
          ? static_cast<std::int64_t>(std::llround(calib_options.time_offset_range_s * 1e9))
          : 0;
  const std::int64_t first_t = images.empty() ? 0 : images.front().t_ns;
  CalibrationCsvWriter calibration_csv(out_dir / "calibration.csv", first_t);
  const std::int64_t start_t = first_t + static_cast<std::int64_t>(request.start_s * 1e9);
  const std::int64_t end_t = request.end_s < 0.0 || request.end_s > span_s
                                 ? std::numeric_limits<std::int64_t>::max()
                                 : first_t + static_cast<std::int64_t>(request.end_s * 1e9);

  estimator::StageTimings app_timings;
  const auto in_range = [start_t, end_t](const datasets::ImageEntry& e) {
    return e.t_ns >= start_t && e.t_ns <= end_t;
  };
  ProgressLine progress(request.show_progress, static_cast<std::size_t>(std::count_if(
                                                   images.begin(), images.end(), in_range)));
  std::size_t processed = 0, published = 0, skipped_outside_imu = 0, features_sum = 0;
  std::size_t imu_index = 0;
  std::int64_t first_processed_t = 0, last_processed_t = 0;
  std::int64_t first_pose_image_t = 0;  // the first pose's image stamp (its row adds td to it)
  std::vector<factors::NavState> estimate;
  frontend::FrameFeatures previous;  // the last image's tracks, for the gyro prediction
  bool have_previous = false;
  bool interrupted = false;
  // What the window still holds: the landmarks and final poses not yet written. At the end of
  // the data, at an interruption and when a frame's input is bad (the error goes on).
  const auto write_window = [&]() {
    if (landmarks_csv) landmarks_csv->write(estimator.window_landmarks());
    if (smoothed) smoothed->write(estimator.window_final_poses(), last_processed_t);
    if (loop_output) {
      // Keyframes a throwing add_frame finalized but did not hand over come first in it.
      loop_output->add_final_poses(estimator.window_final_poses(), estimator.T_b_c());
      loop_output->finish();
    }
  };
  std::size_t resets_seen = 0;  // resets before the newest initialization

  // Whether image i is processed: in the range, and its IMU time within the IMU's span.
  const auto imu_covers = [&](std::size_t i) {
    const std::int64_t t_imu = images[i].t_ns + td_ns;
    return !imu.empty() && t_imu >= imu.front().t_ns && t_imu <= imu.back().t_ns;
  };
  // Decoding and tracking one image: the frontend, run in turn or, pipelined, for the next
  // image on a second thread. `predict` gives the camera rotation since `seed_from`'s image
  // (null: no gyro prediction). It owns the tracker while it runs.
  struct FrontendFrame {
    std::size_t index = 0;
    cv::Mat gray;
    frontend::FrameFeatures features;
    bool published = false;
    estimator::StageTimings timings;  // decode, tracking
  };
  const auto run_frontend = [&data, &images, &tracker, &camera](
                                std::size_t i, const frontend::FrameFeatures* seed_from,
                                const std::function<std::optional<Eigen::Quaterniond>()>& predict) {
    FrontendFrame f;
    f.index = i;
    {
      const ScopedStageTime t(f.timings, "decode");
      f.gray = data.load_image(i);
    }
    {
      const ScopedStageTime t(f.timings, "tracking");
      if (seed_from) tracker.set_predictions(rotated_tracks(*seed_from, *camera, predict()));
      f.features = tracker.track(images[i].t_ns, f.gray);
    }
    f.published = tracker.last_published();
    return f;
  };
  // Pipelined: the next image's frontend, started before this image's estimator step.
  std::future<FrontendFrame> pending;

  try {
    for (std::size_t i = 0; i < images.size(); ++i) {
      const std::int64_t t_img = images[i].t_ns;
      if (!in_range(images[i])) continue;
      if (request.stop_requested && request.stop_requested()) {
        interrupted = true;
        break;
      }
      const std::int64_t t_imu = t_img + td_ns;
      if (!imu_covers(i)) {
        ++skipped_outside_imu;
        continue;
      }
      const ScopedStageTime frame_time(app_timings, "frame");
      // IMU up to and including the first sample at or after the frame time.
      while (imu_index < imu.size() &&
             (imu_index == 0 || imu[imu_index - 1].t_ns < t_imu + imu_ahead_ns)) {
        estimator.add_imu(imu[imu_index]);
        if (imu_forward) {
          if (const auto state = imu_forward->add(imu[imu_index])) {
            imu_rate_tum->write(state->t_ns, state->p_w_b, state->q_w_b);
            ++imu_rate_poses;
          }
        }
        ++imu_index;
      }
      FrontendFrame front;
      if (pending.valid()) {
        // The time this thread waits for the frontend; its decode and tracking ran beside the
        // estimator's previous step, so in pipelined runs they overlap `frame`.
        const ScopedStageTime wait(app_timings, "frontend_wait");
        front = pending.get();  // an image's bad input is its error here, as in turn
        if (front.index != i) throw std::logic_error("pipelined frontend out of step");
      } else {
        front =
            run_frontend(i, cfg.tracker.gyro_prediction && have_previous ? &previous : nullptr,
                         [&]() { return estimator.predict_camera_rotation(previous.t_ns, t_img); });
      }
      for (const auto& [stage, samples] : front.timings.all()) {
        for (const double ms : samples) app_timings.add(stage, ms);
      }
      const cv::Mat gray = front.gray;
      frontend::FrameFeatures features = std::move(front.features);
      if (cfg.tracker.gyro_prediction) {
        previous = features;
        have_previous = true;
      }
      if (request.pipelined) {
        // The next processed image's frontend, seeded with the estimator's state as it is now
        // (before this image's step), runs while the estimator works on this image.
        std::size_t next = i + 1;
        while (next < images.size() && in_range(images[next]) && !imu_covers(next)) ++next;
        if (next < images.size() && in_range(images[next])) {
          const bool seed = cfg.tracker.gyro_prediction;
          pending =
              std::async(std::launch::async, [&run_frontend, &imu, next, seed, from = features,
                                              predictor = estimator.rotation_predictor(),
                                              t_next = images[next].t_ns]() {
                return run_frontend(next, seed ? &from : nullptr,
                                    [&]() { return predictor.predict(imu, from.t_ns, t_next); });
              });
        }
      }
      if (track_writer) track_writer->write(features, gray);
      if (processed++ == 0) first_processed_t = t_img;
      last_processed_t = t_img;
      if (front.published) {
        ++published;
        if (request.replace_observations) features = request.replace_observations(features);
        if (calib_options.rolling_shutter_readout_s > 0.0) {
          // Row v of a rolling shutter is captured readout * v / height after row 0.
          for (frontend::FeatureObservation& f : features.features)
            f.capture_delay_s = calib_options.rolling_shutter_readout_s * f.uv.y() / calib.height;
        }
        features_sum += features.features.size();
        if (loop_output) {
          const ScopedStageTime t(app_timings, "loop_image");
          loop_output->add_image(t_img, gray, features);
        }
        const estimator::FrameResult result = estimator.add_frame(features);
        if (loop_output) {
          // The keyframes are in the output frame of the poses they were published with.
          const ScopedStageTime t(app_timings, "loop");
          loop_output->add_final_poses(result.final_poses, estimator.T_b_c());
          // At the first pose after resets: whether it continues the old ones is known then.
          if (result.state && estimator.resets().size() > resets_seen) {
            loop_output->reset(estimator.resets().back().continued);
            resets_seen = estimator.resets().size();
          }
        }
        if (result.state) {
          // Each pose is the body's at the capture of the image, stamped on the IMU clock (the
          // ground truth's): image stamp + the time offset (its current estimate when estimated).
          factors::NavState state = *result.state;
          state.t_ns = estimator.output_stamp_ns(t_img);
          if (!estimate.empty() && state.t_ns <= estimate.back().t_ns)
            state.t_ns = estimate.back().t_ns + 1;  // a td estimate that moved back: keep order
          if (estimate.empty()) first_pose_image_t = t_img;
          if (tum) tum->write(state.t_ns, state.p_w_b, state.q_w_b);
          if (covariance_csv) {
            if (const auto c = estimator.newest_pose_covariance()) {
              covariance_csv->write(state.t_ns, *c);
              covariances.push_back({state.t_ns, *c});
            }
          }
          if (csv) csv->write(state);
          if (loop_output) loop_output->write_pose(state);
          if (imu_forward) imu_forward->set_estimate(state);
          estimate.push_back(state);
        } else if (imu_forward && !estimator.initialized()) {
          imu_forward->clear_estimate();  // reset: nothing to carry forward until the next pose
        }
        if (landmarks_csv) landmarks_csv->write(result.landmarks);
        if (smoothed) smoothed->write(result.final_poses, t_img);
        calibration_csv.append(estimator.calibration_history());
      }
      progress.update(processed, estimator.initialized() ? "tracking" : "initializing");
    }
  } catch (...) {
    progress.finish();
    try {
      write_window();
    } catch (...) {  // the first error is the one to report
    }
    throw;
  }
  if (pending.valid()) pending.wait();  // an interruption: the next image's frontend ends first
  progress.finish();
  write_window();

  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double data_span_s =
      processed > 1 ? static_cast<double>(last_processed_t - first_processed_t) / kNsPerS : 0.0;

  JsonValue summary = JsonValue::object();
  summary.set("vins_version", version());
  summary.set("source_commit", source_commit());
  summary.set("dataset", request.dataset_dir);
  summary.set("config", cfg.source_file);
  summary.set("frames", static_cast<unsigned long long>(images.size()));
  summary.set("frames_processed", static_cast<unsigned long long>(processed));
  summary.set("frames_published", static_cast<unsigned long long>(published));
  summary.set("interrupted", interrupted);
  summary.set("pipelined", request.pipelined);
  summary.set("mean_features",
              published ? static_cast<double>(features_sum) / static_cast<double>(published) : 0.0);
  summary.set("poses_written", static_cast<unsigned long long>(estimate.size()));
  if (cfg.output.write_imu_rate)
    summary.set("imu_rate_poses_written", static_cast<unsigned long long>(imu_rate_poses));
  if (landmarks_csv)
    summary.set("landmarks_written", static_cast<unsigned long long>(landmarks_csv->written()));
  if (covariance_csv)
    summary.set("covariances_written", static_cast<unsigned long long>(covariances.size()));
  summary.set("keyframes", estimator.keyframes());
  const auto init = estimator.init_event();
  summary.set("initialized", init.has_value());
  summary.set("init_time_s",
              init && !estimate.empty()
                  ? JsonValue(static_cast<double>(first_pose_image_t - first_processed_t) / kNsPerS)
                  : JsonValue());
  summary.set("init_method", config::method_name(cfg.initializer.method));
  summary.set("init_attempts", estimator.init_attempts());
  if (!init && !estimator.last_init_failure().empty()) {
    summary.set("last_init_failure", estimator.last_init_failure());
  }
  JsonValue resets = JsonValue::array();
  for (const auto& r : estimator.resets()) {
    JsonValue item = JsonValue::object();
    item.set("t_s", static_cast<double>(r.t_ns - first_t) / kNsPerS);
    item.set("reason", r.reason);
    item.set("bridged_s", r.bridged_s ? JsonValue(*r.bridged_s) : JsonValue());
    item.set("continued", r.continued);
    resets.push(item);
  }
  summary.set("resets", resets);
  summary.set("wall_s", wall_s);
  summary.set("processed_span_s", data_span_s);
  summary.set("realtime_factor", wall_s > 0.0 ? data_span_s / wall_s : 0.0);
  JsonValue report = JsonValue::object();
  report.set("imu_gaps", data.report().imu_gaps);
  report.set("longest_imu_gap_s", data.report().longest_imu_gap_s);
  report.set("camera_gaps", data.report().camera_gaps);
  report.set("longest_camera_gap_s", data.report().longest_camera_gap_s);
  report.set("images_outside_imu", static_cast<unsigned long long>(skipped_outside_imu));
  JsonValue substituted = JsonValue::array();
  for (const std::string& file : data.substituted()) substituted.push(file);
  report.set("missing_sensor_yaml", substituted);
  summary.set("dataset_report", report);
  summary.set("calibration", calibration_json(cfg, estimator, T_b_c, first_t));
  // The start values would pass for calibrated ones (after `calibrate`, a rotation as given);
  // so would a td that the bound stopped.
  const bool td_at_bound =
      calib_options.time_offset == estimator::TimeOffsetMode::kEstimate &&
      estimator::time_offset_at_bound(calib_options, estimator.time_offset_s());
  std::string not_written;
  if (!init && estimator::estimates_calibration(calib_options)) {
    not_written = "nothing was estimated: the run never initialized";
  } else if (interrupted && estimator::estimates_calibration(calib_options)) {
    not_written = "the run was interrupted before the end of its data";
  } else if (init && td_at_bound) {
    not_written =
        "the time offset ended at its bound (calibration.time_offset_s +- "
        "calibration.time_offset_range_s): widen the range and run again";
  }
  const bool write_calibration = !request.write_calibration.empty() && not_written.empty();
  if (!request.write_calibration.empty() && !write_calibration)
    summary.set("calibration_not_written", not_written);
  JsonValue timing = JsonValue::object();
  const std::array<const estimator::StageTimings*, 2> sources = {&app_timings,
                                                                 &estimator.timings()};
  for (const estimator::StageTimings* source : sources) {
    for (const auto& [stage, samples] : source->all()) {
      timing.set(stage, timing_json(estimator::summarize(samples)));
    }
  }
  summary.set("timing_ms", timing);

  std::optional<EvalResult> evaluated;
  if (request.evaluate && data.reference_poses() && estimate.size() >= 2) {
    try {
      evaluated = evaluate(*data.reference_poses(), estimate, EvalOptions{});
      JsonValue evaluation = to_json(*evaluated);
      evaluation.set("groundtruth", data.reference_path());
      if (!covariances.empty())
        evaluation.set("nees", to_json(nees(*evaluated, estimate, covariances)));
      summary.set("evaluation", evaluation);
    } catch (const EvalError& e) {
      summary.set("evaluation_error", e.what());
    }
  }
  if (loop_output) {
    JsonValue loop_json = loop_output->json();
    if (request.evaluate && data.reference_poses()) {
      const auto evaluate_into = [&](const char* key, const std::vector<factors::NavState>& poses) {
        if (poses.size() < 2) return;
        try {
          loop_json.set(key, to_json(evaluate(*data.reference_poses(), poses, EvalOptions{})));
        } catch (const EvalError& e) {
          loop_json.set(std::string(key) + "_error", e.what());
        }
      };
      evaluate_into("evaluation", loop_output->poses());
      evaluate_into("evaluation_keyframes", loop_output->keyframe_poses());
    }
    summary.set("loop", loop_json);
  }
  if (smoothed) {
    JsonValue smoothed_json = smoothed->json();
    if (request.evaluate && data.reference_poses() && smoothed->poses().size() >= 2) {
      try {
        JsonValue evaluation =
            to_json(evaluate(*data.reference_poses(), smoothed->poses(), EvalOptions{}));
        evaluation.set("groundtruth", data.reference_path());
        smoothed_json.set("evaluation", evaluation);
      } catch (const EvalError& e) {
        smoothed_json.set("evaluation_error", e.what());
      }
    }
    summary.set("smoothed", smoothed_json);
  }
  // The summary before the plot: a second Ctrl-C while the plot is drawn ends the process.
  write_text(out_dir / "summary.json", summary.dump(2) + "\n");
  if (cfg.output.write_plot && estimate.size() >= 2) {
    const std::string title = "vins run: " + request.dataset_dir;
    write_png(
        evaluated ? render_eval_plot(*evaluated, title) : render_trajectory_plot(estimate, title),
        (out_dir / "trajectory.png").string());
  }
  if (write_calibration) {
    write_text(request.write_calibration,
               calibrated_config_yaml(cfg, calib, estimator.T_b_c(), estimator.time_offset_s()));
  }
  return summary;
}

namespace {

/// The calibration lines of the run summary: one per estimated quantity, none when both are fixed.
void format_calibration(const JsonValue& c, bool initialized, std::ostream& out) {
  const auto given = [&c](const char* key) {
    const JsonValue* v = c.find(key);
    return v != nullptr && v->kind() != JsonValue::Kind::kNull ? v : nullptr;
  };
  const auto number = [&given](const char* key) {
    const JsonValue* v = given(key);
    return v ? v->number() : std::nan("");
  };
  const auto fixed = [&out](int precision) -> std::ostream& {
    out.precision(precision);
    return out;
  };
  if (given("rolling_shutter_readout_s") && number("rolling_shutter_readout_s") > 0.0) {
    fixed(1) << "shutter       rolling, readout " << 1e3 * number("rolling_shutter_readout_s")
             << " ms (calibration.rolling_shutter_readout_s)\n";
  }
  if (given("time_offset_mode") && given("time_offset_mode")->text() == "estimate") {
    fixed(3) << "time offset   " << 1e3 * number("time_offset_s") << " ms (start "
             << 1e3 * number("time_offset_s_initial") << " ms)";
    if (!initialized) {
      out << ", never estimated (not initialized)\n";
    } else {
      if (given("time_offset_sigma_s"))
        out << ", sigma " << 1e3 * number("time_offset_sigma_s") << " ms";
      if (given("time_offset_released_at_s")) {
        fixed(2) << ", released at " << number("time_offset_released_at_s") << " s";
      } else {
        out << ", never released (held at the start value)";
      }
      if (given("time_offset_at_bound") && given("time_offset_at_bound")->boolean()) {
        fixed(3) << ", AT ITS BOUND (start +- " << 1e3 * number("time_offset_range_s")
                 << " ms: widen calibration.time_offset_range_s)";
      }
      if (given("time_offset_converged_at_s")) {
        fixed(2) << ", converged at " << number("time_offset_converged_at_s") << " s\n";
      } else {
        out << ", not converged\n";
      }
    }
  }
  if (given("extrinsic_mode") && given("extrinsic_mode")->text() != "fixed") {
    fixed(3) << "extrinsic     " << given("extrinsic_mode")->text() << ": moved "
             << number("rotation_change_deg") << " deg and ";
    fixed(2) << 100.0 * number("translation_change_m") << " cm from the start, ";
    if (!initialized) {
      out << "never estimated (not initialized)\n";
    } else if (given("extrinsic_converged") && given("extrinsic_converged")->boolean()) {
      out << "converged";
      if (given("extrinsic_converged_at_s"))
        fixed(2) << " at " << number("extrinsic_converged_at_s") << " s";
      out << '\n';
    } else {
      out << "not converged (free to the end)\n";
    }
    out << "             ";
    if (const JsonValue* T = given("T_b_c"); T && T->size() == 4) {
      fixed(4) << " t_bc [" << T->at(0).at(3).number() << ' ' << T->at(1).at(3).number() << ' '
               << T->at(2).at(3).number() << "] m";
    }
    const JsonValue* sigma = given("T_b_c_sigma");
    const JsonValue* t = sigma ? sigma->find("translation_m") : nullptr;
    const JsonValue* r = sigma ? sigma->find("rotation_deg") : nullptr;
    if (t && r && t->size() == 3 && r->size() == 3) {
      fixed(2) << ", sigma " << 100.0 * t->at(0).number() << " / " << 100.0 * t->at(1).number()
               << " / " << 100.0 * t->at(2).number() << " cm, ";
      fixed(3) << r->at(0).number() << " / " << r->at(1).number() << " / " << r->at(2).number()
               << " deg";
    }
    out << '\n';
  }
  if (const JsonValue* he = given("hand_eye")) {
    const JsonValue* at = he->find("converged_at_s");
    out << "hand-eye      ";
    if (at && at->kind() != JsonValue::Kind::kNull) {
      fixed(2) << "converged at " << at->number() << " s";
    } else {
      out << "not converged";
    }
    const JsonValue* pairs = he->find("pairs_used");
    const JsonValue* condition = he->find("condition");
    fixed(3) << " (" << (pairs ? static_cast<long long>(pairs->number()) : 0)
             << " pairs, condition " << (condition ? condition->number() : 0.0) << ")\n";
  }
}

/// The "data" line: the recoverable oddities of the dataset, when there are any.
void format_dataset_report(const JsonValue& report, std::ostream& out) {
  const auto count = [&report](const char* key) {
    const JsonValue* v = report.find(key);
    return v ? static_cast<long long>(v->number()) : 0LL;
  };
  const auto longest = [&report](const char* key) {
    const JsonValue* v = report.find(key);
    return v ? v->number() : 0.0;
  };
  std::vector<std::string> parts;
  std::ostringstream part;
  part.setf(std::ios::fixed);
  part.precision(3);
  if (const long long n = count("camera_gaps"); n > 0) {
    part << n << " camera gap" << (n == 1 ? "" : "s") << " (longest "
         << longest("longest_camera_gap_s") << " s)";
    parts.push_back(part.str());
    part.str("");
  }
  if (const long long n = count("imu_gaps"); n > 0) {
    part << n << " IMU gap" << (n == 1 ? "" : "s") << " (longest " << longest("longest_imu_gap_s")
         << " s)";
    parts.push_back(part.str());
    part.str("");
  }
  if (const long long n = count("images_outside_imu"); n > 0) {
    part << n << " image" << (n == 1 ? "" : "s") << " outside the IMU span (skipped)";
    parts.push_back(part.str());
    part.str("");
  }
  if (const JsonValue* missing = report.find("missing_sensor_yaml");
      missing != nullptr && missing->size() > 0) {
    part << "no";
    for (std::size_t i = 0; i < missing->size(); ++i)
      part << (i > 0 ? " or " : " ")
           << fs::path(missing->at(i).text()).parent_path().filename().string() << "/sensor.yaml";
    part << " (the config's camera, the rates measured from the stamps)";
    parts.push_back(part.str());
  }
  if (parts.empty()) return;
  out << "data          ";
  for (std::size_t i = 0; i < parts.size(); ++i) out << (i > 0 ? ", " : "") << parts[i];
  out << '\n';
}

/// The smoothed trajectory's line: poses, their lag and, with ground truth, their ATE.
void format_smoothed(const JsonValue& smoothed, std::ostream& out) {
  const JsonValue* written = smoothed.find("poses_written");
  const JsonValue* lag = smoothed.find("lag_mean_s");
  const JsonValue* lag_max = smoothed.find("lag_max_s");
  out << "smoothed      " << static_cast<long long>(written ? written->number() : 0.0)
      << " poses in trajectory_smoothed.tum";
  if (lag != nullptr && lag->kind() != JsonValue::Kind::kNull && lag_max != nullptr) {
    out.precision(2);
    out << ", written " << lag->number() << " s after their frame on average (at most "
        << lag_max->number() << " s)";
  }
  const JsonValue* eval = smoothed.find("evaluation");
  if (const JsonValue* ate = eval ? eval->find("ate_rmse_m") : nullptr) {
    out.precision(4);
    out << ", ATE " << ate->number() << " m RMSE";
  } else if (const JsonValue* err = smoothed.find("evaluation_error")) {
    out << "; evaluation: " << err->text();
  }
  out << '\n';
}

/// The loop closure's line: keyframes, loops and, with ground truth, the ATE of its two files.
void format_loop(const JsonValue& loop, std::ostream& out) {
  const auto count = [&loop](const char* key) {
    const JsonValue* v = loop.find(key);
    return static_cast<long long>(v ? v->number() : 0.0);
  };
  out << "loop closure  " << count("keyframes") << " keyframes, " << count("loops_accepted")
      << " loops";
  if (count("loops_joining_segments") > 0)
    out << " (" << count("loops_joining_segments") << " joining segments)";
  if (count("map_keyframes_loaded") > 0) {
    bool joined = false;
    if (const JsonValue* loops = loop.find("loops"))
      for (std::size_t i = 0; i < loops->size(); ++i)
        joined = joined || (loops->at(i).find("old_from_map")->boolean() &&
                            loops->at(i).find("joins_segments")->boolean());
    out << ", map of " << count("map_keyframes_loaded") << " keyframes loaded"
        << (joined ? " and joined" : ", never joined (another place?)");
  }
  if (loop.find("map_keyframes_saved"))
    out << ", " << count("map_keyframes_saved") << " keyframes saved as the map";
  out.precision(4);
  for (const auto& [key, file] :
       {std::pair<const char*, const char*>{"evaluation_keyframes", "keyframes_loop.tum"},
        {"evaluation", "trajectory_loop.tum"}}) {
    const JsonValue* eval = loop.find(key);
    if (const JsonValue* ate = eval ? eval->find("ate_rmse_m") : nullptr) {
      out << ", " << file << " ATE " << ate->number() << " m RMSE";
    } else if (const JsonValue* err = loop.find(std::string(key) + "_error")) {
      out << "; " << file << " evaluation: " << err->text();
    }
  }
  out << '\n';
}

}  // namespace

std::string format_run_summary(const JsonValue& s) {
  std::ostringstream out;
  const auto num = [&s](const char* key) {
    const JsonValue* v = s.find(key);
    return v ? v->number() : 0.0;
  };
  out.setf(std::ios::fixed);
  out.precision(1);
  const JsonValue* interrupted = s.find("interrupted");
  out << "frames        " << static_cast<long long>(num("frames_processed")) << " of "
      << static_cast<long long>(num("frames")) << " processed"
      << (interrupted && interrupted->boolean() ? " (interrupted)" : "") << ", "
      << static_cast<long long>(num("frames_published")) << " published, " << num("mean_features")
      << " features on average\n";
  const JsonValue* init = s.find("initialized");
  const bool initialized = init && init->boolean();
  out << "initialized   ";
  if (initialized) {
    out.precision(2);
    out << "yes, " << num("init_time_s") << " s after the first frame ("
        << s.find("init_method")->text() << ")\n";
  } else {
    out << "no (no pose written)\n";
  }
  out << "poses         " << static_cast<long long>(num("poses_written")) << " written";
  if (s.find("landmarks_written") != nullptr)
    out << ", " << static_cast<long long>(num("landmarks_written")) << " landmarks";
  out << '\n';
  const JsonValue* resets = s.find("resets");
  out << "resets        " << (resets ? resets->size() : 0);
  if (resets && resets->size() > 0) {
    // Whether the trajectory goes on in one frame across them (failure.continue_after_reset).
    std::size_t continued = 0;
    double longest = 0.0;
    for (std::size_t i = 0; i < resets->size(); ++i) {
      const JsonValue& r = resets->at(i);
      const JsonValue* c = r.find("continued");
      if (c && c->boolean()) {
        ++continued;
        longest = std::max(longest, r.find("bridged_s")->number());
      }
    }
    std::ostringstream line;
    line.precision(2);
    line << std::fixed;
    if (continued == resets->size()) {
      line << " (the trajectory continues across " << (continued == 1 ? "it" : "each")
           << ": the IMU carried the pose for " << (continued == 1 ? "" : "at most ") << longest
           << " s)";
    } else {
      line << " (" << continued << " continued by the IMU; after the "
           << (resets->size() - continued == 1 ? "other" : "others")
           << " the poses are in a new frame or none followed)";
    }
    out << line.str();
  }
  out << '\n';
  if (const JsonValue* report = s.find("dataset_report")) format_dataset_report(*report, out);
  out.precision(2);
  out << "time          " << num("wall_s") << " s wall for " << num("processed_span_s")
      << " s of data (" << num("realtime_factor") << "x real time)\n";
  if (const JsonValue* eval = s.find("evaluation")) {
    const JsonValue* ate = eval->find("ate_rmse_m");
    const JsonValue* align = eval->find("align");
    out.precision(4);
    const JsonValue* source = eval->find("groundtruth");
    // A bag's reference poses are of the tracked body, not of the IMU: said where they are used.
    // TUM VI's motion capture often covers the start and the end only: how much is said too.
    const bool body_poses = source != nullptr && fs::path(source->text()).extension() == ".tum";
    const bool mocap =
        source != nullptr && fs::path(source->text()).parent_path().filename() == "mocap0";
    out << "ATE           " << (ate ? ate->number() : 0.0) << " m RMSE ("
        << (align ? align->text() : "") << " alignment"
        << (body_poses ? ", against the poses of " + source->text() : std::string());
    if (mocap) {
      const JsonValue* matched = eval->find("matched");
      const JsonValue* poses = eval->find("est_poses");
      out << ", against " << source->text() << ": "
          << static_cast<long long>(matched ? matched->number() : 0.0) << " of "
          << static_cast<long long>(poses ? poses->number() : 0.0) << " poses matched";
    }
    out << ")\n";
    if (const JsonValue* n = eval->find("nees"))
      out << "              " << format_nees_line(nees_from_json(*n)) << '\n';
  } else if (const JsonValue* err = s.find("evaluation_error")) {
    out << "evaluation    " << err->text() << '\n';
  }
  if (const JsonValue* smoothed = s.find("smoothed")) format_smoothed(*smoothed, out);
  if (const JsonValue* loop = s.find("loop")) format_loop(*loop, out);
  if (const JsonValue* calibration = s.find("calibration"))
    format_calibration(*calibration, initialized, out);
  return out.str();
}

}  // namespace vins::app
