#include <iostream>

#include "app/command_runner.h"
#include "app/commands.h"
#include "app/interrupt.h"
#include "app/run_pipeline.h"
#include "config/config.h"

namespace vins::app {

int run_command(const std::vector<std::string>& args) {
  ArgParser parser("run",
                   "Estimates the body trajectory of a EuRoC/ASL recording and writes\n"
                   "trajectory.tum, trajectory.csv, summary.json and config.yaml into the output\n"
                   "folder (rows are flushed as they are computed).");
  parser.add_value("config", "FILE", "YAML configuration (see config/README.md)", true);
  parser.add_value("dataset", "DIR", "EuRoC/ASL folder (containing mav0/)", true);
  parser.add_value("output", "DIR", "output folder, created if missing (default: vins_output)");
  parser.add_value("set", "KEY=VALUE", "override a config key, e.g. tracker.max_features=200",
                   false, true);
  parser.add_value("start", "S", "skip the first S seconds of images (default 0)");
  parser.add_value("end", "S", "stop S seconds after the first image (default: the end)");
  parser.add_flag("quiet", "no progress line and no summary on stdout");
  parser.add_flag("save-tracks", "also write tracks.csv (t_ns,id,u,v,x_norm,y_norm)");
  parser.add_flag("save-track-images",
                  "write tracks.csv and tracks/<t_ns>.png overlays of the tracks");
  parser.add_flag("no-eval", "do not evaluate against the dataset's ground truth");
  parser.add_flag("pipelined",
                  "decode and track the next image on a second thread while the estimator "
                  "works on this one: faster on two cores, deterministic, but the tracker's gyro "
                  "prediction uses the estimator's state one frame older, so the results differ "
                  "slightly from a run without it (not with tracker.gyro_prediction: false)");
  parser.add_value("write-calibration", "FILE",
                   "write the config with the calibrated T_b_c and time offset (for --config)");
  parser.add_value(
      "load-map", "FILE",
      "with loop closure: relocalize in a map an earlier run saved (--save-map); "
      "once joined to it, trajectory_loop.tum and keyframes_loop.tum are in its frame");
  parser.add_value("save-map", "FILE",
                   "with loop closure: save the keyframes of the pose graph's largest part (the "
                   "loaded map's, with --load-map) as a map for --load-map");
  return run_guarded("run", parser, args, [&parser]() {
    RunRequest request;
    request.config = config::load_config(parser.get("config"), parser.get_all("set"));
    request.dataset_dir = parser.get("dataset");
    request.output_dir = parser.get("output", "vins_output");
    request.start_s = parser.get_double("start", 0.0);
    request.end_s = parser.get_double("end", -1.0);
    if (request.start_s < 0.0) throw UsageError("option '--start' must be >= 0");
    if (parser.has("end") && request.end_s <= request.start_s) {
      throw UsageError("option '--end' must be greater than --start");
    }
    const bool quiet = parser.has("quiet");
    request.show_progress = !quiet;
    request.save_tracks = parser.has("save-tracks");
    request.save_track_images = parser.has("save-track-images");
    request.evaluate = !parser.has("no-eval");
    request.pipelined = parser.has("pipelined");
    request.write_calibration = parser.get("write-calibration", "");
    request.load_map = parser.get("load-map", "");
    request.save_map = parser.get("save-map", "");
    for (const char* option : {"load-map", "save-map"})
      if (parser.has(option) && !request.config.loop.enable)
        throw UsageError(std::string("option '--") + option +
                         "' needs loop closure (loop.enable: true, or --set loop.enable=true)");
    const InterruptRequest interrupt;
    request.stop_requested = [&interrupt]() { return interrupt.signal_number() != 0; };
    const JsonValue summary = run_pipeline(request);
    if (!quiet) {
      std::cout << format_run_summary(summary) << "outputs in " << request.output_dir << '\n';
    }
    const JsonValue* why = summary.find("calibration_not_written");
    if (why) {
      std::cerr << "vins run: error: --write-calibration " << request.write_calibration
                << ": not written, " << why->text() << '\n';
    }
    if (interrupt.signal_number() != 0) {
      std::cerr << "vins run: stopped by " << interrupt.signal_name() << " after "
                << static_cast<long long>(summary.find("frames_processed")->number()) << " of "
                << static_cast<long long>(summary.find("frames")->number())
                << " frames; the outputs cover the frames processed\n";
      std::cout.flush();
      std::cerr.flush();
      interrupt.end_by_signal();
    }
    return why ? kNothingCalibratedExitCode : 0;
  });
}

}  // namespace vins::app
