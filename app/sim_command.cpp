// `vins sim`: writes a synthetic EuRoC/ASL sequence with exact ground truth (datasets/simulator.h).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "app/command_runner.h"
#include "app/commands.h"
#include "config/config.h"
#include "config/config_error.h"
#include "datasets/simulator.h"

namespace vins::app {

namespace {

/// Parses "X,Y,Z" into a vector; throws UsageError naming the option.
Eigen::Vector3d parse_vec3(const std::string& option, const std::string& text) {
  Eigen::Vector3d v;
  std::stringstream in(text);
  std::string item;
  int n = 0;
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      const double x = std::stod(item, &used);
      if (n >= 3 || used != item.size()) throw std::invalid_argument(item);
      v[n++] = x;
    } catch (const std::exception&) {
      n = -100;
      break;
    }
  }
  if (n != 3) {
    throw UsageError("option '--" + option + "' expects three numbers X,Y,Z, got '" + text + "'");
  }
  return v;
}

std::string builtin_list() {
  std::string s;
  for (const auto& n : datasets::builtin_trajectory_names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

int sim_command(const std::vector<std::string>& args) {
  ArgParser parser(
      "sim",
      "Writes a synthetic EuRoC/ASL sequence (cam0 752x480 @ 20 Hz unless --camera-config,\n"
      "imu0 @ 200 Hz, ground truth\n"
      "@ 200 Hz, sim_truth.yaml with the hidden truth) of a textured room, flown along a\n"
      "built-in or recorded trajectory. Same options and seed: byte-identical output.\n"
      "See datasets/SIMULATOR.md.");
  parser.add_value("trajectory", "NAME",
                   "built-in trajectory: " + builtin_list() + " (default figure8)");
  parser.add_value("trajectory-file", "FILE",
                   "fly a recorded trajectory instead (TUM or EuRoC state csv), smoothed");
  parser.add_value("file-start", "S",
                   "with --trajectory-file: skip the first S seconds (default 0)");
  parser.add_value(
      "duration", "S",
      "sequence length in seconds (default 30; with --trajectory-file: the whole file)");
  parser.add_value("seed", "N", "seed of noise, scene, textures and random_long (default 1)");
  parser.add_value("output", "DIR", "output folder (mav0/ is created inside)", true);
  parser.add_flag("no-noise", "no IMU white noise, no bias random walk, no pixel noise");
  parser.add_value("time-offset-ms", "MS",
                   "camera time offset td: image stamp + td = capture time on the IMU clock "
                   "(default 0)");
  parser.add_value("gyr-bias", "X,Y,Z",
                   "initial gyroscope bias [rad/s] (default -0.002,0.021,0.076)");
  parser.add_value("acc-bias", "X,Y,Z",
                   "initial accelerometer bias [m/s^2] (default -0.013,0.103,0.093)");
  parser.add_value("imu-rate", "HZ", "IMU rate (default 200)");
  parser.add_value("cam-rate", "HZ", "camera rate (default 20)");
  parser.add_value("camera-config", "FILE",
                   "render through the camera of this vins-drt config (default: EuRoC's cam0)");
  parser.add_value("static-duration", "S", "static_start: seconds standing still (default 3)");
  parser.add_value("start-time-ns", "NS",
                   "first timestamp (default 1400000000000000000, or the file's own time)");
  parser.add_value("pixel-noise", "SIGMA", "per-pixel Gaussian noise [gray levels] (default 1)");
  parser.add_value("brightness-amplitude", "A",
                   "global gain 1 + A sin(2 pi t / period) (default 0)");
  parser.add_value("brightness-period", "S", "period of the brightness change (default 10)");
  parser.add_value("dark-from", "S",
                   "lights out: frames captured from S seconds on are black but for the pixel "
                   "noise (with --dark-for)");
  parser.add_value("dark-for", "S", "how long the lights are out (default 0 = never)");
  parser.add_value("exposure-ms", "MS", "motion blur: exposure time (default 0 = off)");
  parser.add_value("blur-samples", "N", "renders averaged over the exposure (default 5)");
  parser.add_value("rolling-shutter-ms", "MS",
                   "rolling shutter: readout time from the first to the last row (default 0 = "
                   "global shutter)");
  parser.add_value("supersample", "N", "N x N rays per pixel (default 1)");
  parser.add_value("occluder-rows", "N",
                   "a part of the vehicle in view: the bottom N rows show the same textured "
                   "panel in every image (default 0 = none)");
  parser.add_value("occluder-swing", "PX",
                   "the occluder swings sideways by up to PX pixels: a leg or an arm moving in "
                   "view (default 0 = fixed; needs --occluder-rows)");
  parser.add_value("occluder-swing-hz", "HZ", "frequency of the occluder's swing (default 0.5)");
  parser.add_value("low-texture", "F",
                   "fraction of surfaces with a faint texture only (default 0)");
  parser.add_value("texture-contrast", "C", "texture contrast factor (default 1)");
  parser.add_value("boxes", "N", "boxes on the floor (default 8)");
  parser.add_value("pillars", "N", "floor-to-ceiling pillars (default 4)");
  parser.add_value("clearance", "M",
                   "minimum distance of any surface from the camera (default 0.7)");
  parser.add_value("png-compression", "N",
                   "PNG compression level 0-9 (default 0: uncompressed, like EuRoC's own images)");
  parser.add_flag("no-images", "write the csv and yaml files but no PNGs");
  parser.add_flag("quiet", "no summary line on stdout");

  return run_guarded("sim", parser, args, [&parser]() {
    datasets::SimOptions o;
    if (parser.has("trajectory") && parser.has("trajectory-file")) {
      throw UsageError("give either --trajectory or --trajectory-file, not both");
    }
    o.trajectory = parser.get("trajectory", o.trajectory);
    o.trajectory_file = parser.get("trajectory-file");
    o.trajectory_file_start_s = parser.get_double("file-start", 0.0);
    o.duration_s = parser.get_double("duration", o.trajectory_file.empty() ? 30.0 : 0.0);
    const long long seed = parser.get_int("seed", 1);
    if (seed < 0) throw UsageError("option '--seed' must be >= 0");
    o.seed = static_cast<std::uint64_t>(seed);
    o.add_noise = !parser.has("no-noise");
    o.time_offset_s = parser.get_double("time-offset-ms", 0.0) * 1e-3;
    if (parser.has("gyr-bias")) o.initial_gyr_bias = parse_vec3("gyr-bias", parser.get("gyr-bias"));
    if (parser.has("acc-bias")) o.initial_acc_bias = parse_vec3("acc-bias", parser.get("acc-bias"));
    o.imu_rate_hz = parser.get_double("imu-rate", o.imu_rate_hz);
    o.cam_rate_hz = parser.get_double("cam-rate", o.cam_rate_hz);
    if (parser.has("camera-config")) {
      const config::Config rig = config::load_config(parser.get("camera-config"));
      if (rig.camera_source != config::CameraSource::kConfig) {
        throw config::ConfigError(parser.get("camera-config"), "camera",
                                  "--camera-config needs a camera section, not from_dataset");
      }
      o.camera = rig.camera;
      o.T_b_c = rig.T_b_c.matrix();
    }
    o.static_duration_s = parser.get_double("static-duration", o.static_duration_s);
    o.start_time_ns = parser.get_int("start-time-ns", o.start_time_ns);
    // Negative is the simulator's "natural start" value, not a time; 4e18 ns leaves room for
    // the sequence within int64 (year 2096).
    if (parser.has("start-time-ns") && !(o.start_time_ns >= 0 && o.start_time_ns <= 4e18))
      throw UsageError("option '--start-time-ns' must be in [0, 4e18] ns");
    o.pixel_noise_sigma = parser.get_double("pixel-noise", o.pixel_noise_sigma);
    o.brightness_amplitude = parser.get_double("brightness-amplitude", o.brightness_amplitude);
    o.brightness_period_s = parser.get_double("brightness-period", o.brightness_period_s);
    o.dark_from_s = parser.get_double("dark-from", o.dark_from_s);
    o.dark_duration_s = parser.get_double("dark-for", o.dark_duration_s);
    if (parser.has("dark-from") != parser.has("dark-for"))
      throw UsageError(parser.has("dark-from") ? "option '--dark-from' needs --dark-for"
                                               : "option '--dark-for' needs --dark-from");
    o.exposure_s = parser.get_double("exposure-ms", 0.0) * 1e-3;
    o.blur_samples = static_cast<int>(parser.get_int("blur-samples", o.blur_samples));
    o.rolling_shutter_readout_s = parser.get_double("rolling-shutter-ms", 0.0) * 1e-3;
    o.supersample = static_cast<int>(parser.get_int("supersample", o.supersample));
    o.occluder_rows = static_cast<int>(parser.get_int("occluder-rows", o.occluder_rows));
    o.occluder_swing_px = parser.get_double("occluder-swing", o.occluder_swing_px);
    o.occluder_swing_hz = parser.get_double("occluder-swing-hz", o.occluder_swing_hz);
    if (parser.has("occluder-swing-hz") && !parser.has("occluder-swing"))
      throw UsageError("option '--occluder-swing-hz' needs --occluder-swing");
    o.low_texture_fraction = parser.get_double("low-texture", o.low_texture_fraction);
    o.texture_contrast = parser.get_double("texture-contrast", o.texture_contrast);
    o.num_boxes = static_cast<int>(parser.get_int("boxes", o.num_boxes));
    o.num_pillars = static_cast<int>(parser.get_int("pillars", o.num_pillars));
    o.min_clearance_m = parser.get_double("clearance", o.min_clearance_m);
    o.png_compression = static_cast<int>(parser.get_int("png-compression", o.png_compression));
    o.write_images = !parser.has("no-images");
    // Options that only apply to one kind of trajectory would be silently ignored by another.
    if (parser.has("static-duration") && o.trajectory != "static_start")
      throw UsageError("option '--static-duration' applies to --trajectory static_start only");
    if (parser.has("file-start") && o.trajectory_file.empty())
      throw UsageError("option '--file-start' applies to --trajectory-file only");
    // A sequence needs at least two camera frames to be one.
    if (parser.has("duration") && o.duration_s > 0.0 && o.duration_s * o.cam_rate_hz < 1.0)
      throw UsageError("option '--duration' is shorter than one camera period (1 / --cam-rate)");
    const auto errors = o.validate();
    if (!errors.empty()) {
      std::string msg = "invalid options: ";
      for (std::size_t i = 0; i < errors.size(); ++i) msg += (i ? "; " : "") + errors[i];
      throw UsageError(msg);
    }

    const auto t0 = std::chrono::steady_clock::now();
    const datasets::Simulator sim(o);
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    std::function<void(std::size_t, std::size_t)> progress;
    if (tty) {
      progress = [t0](std::size_t done, std::size_t total) {
        if (done % 10 != 0 && done != total) return;
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::fprintf(stderr, "\rvins sim: image %zu/%zu (%.1f s)", done, total, s);
        if (done == total) std::fputc('\n', stderr);
        std::fflush(stderr);
      };
    }
    sim.write(parser.get("output"), progress);
    if (!parser.has("quiet")) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf(
          "vins sim: %s, %.3f s, %zu images%s, %zu IMU samples, min distance to a surface %.2f m, "
          "%.1f s -> %s\n",
          sim.trajectory().name().c_str(), sim.seconds_since_start(sim.end_ns()),
          sim.frames().size(), o.write_images ? "" : " listed (no PNGs written)", sim.imu().size(),
          sim.min_surface_distance_m(), s, parser.get("output").c_str());
    }
    return 0;
  });
}

}  // namespace vins::app
