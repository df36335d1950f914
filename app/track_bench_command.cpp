// `vins track-bench`: speed of the KLT tracker alone (ms per image) on a EuRoC/ASL folder.
// A benchmark, not a test: it prints numbers and asserts nothing.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "app/command_runner.h"
#include "app/commands.h"
#include "app/json.h"
#include "app/run_pipeline.h"
#include "app/stage_timer.h"
#include "config/config.h"
#include "datasets/euroc_reader.h"
#include "factors/cpu_clock.h"
#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"

namespace vins::app {
namespace {

using factors::thread_cpu_ms;

}  // namespace

int track_bench_command(const std::vector<std::string>& args) {
  ArgParser parser("track-bench",
                   "Times FeatureTracker::track() over the cam0 images of a EuRoC/ASL folder\n"
                   "(decoding excluded) and prints ms per image (mean, p50, p99, max), in total\n"
                   "and per tracker stage (thread CPU time), as a table and as JSON.\n"
                   "Single-threaded OpenCV unless --threads is given.");
  parser.add_value("dataset", "DIR", "EuRoC/ASL folder (containing mav0/)", true);
  parser.add_value("config", "FILE", "take tracker options from this config (default: built-in)");
  parser.add_value("set", "KEY=VALUE", "override a config key (needs --config)", false, true);
  parser.add_value("max-features", "N", "override tracker max_features (default 150)");
  parser.add_value("frames", "N", "use only the first N images (default: all)");
  parser.add_value("repeat", "R", "run the sequence R times with a fresh tracker (default 1)");
  parser.add_value("threads", "N", "OpenCV threads (default 1: one core)");
  parser.add_flag("json", "print only the JSON");
  return run_guarded("track-bench", parser, args, [&parser]() {
    frontend::TrackerOptions options;
    std::optional<config::Config> cfg;
    if (parser.has("config")) {
      cfg = config::load_config(parser.get("config"), parser.get_all("set"));
      options = cfg->tracker;
    } else if (parser.has("set")) {
      throw UsageError("option '--set' needs --config");
    }
    if (parser.has("max-features")) {
      options.max_features = static_cast<int>(parser.get_int("max-features", 150));
    }
    const long long frames_limit = parser.get_int("frames", -1);
    const long long repeat = parser.get_int("repeat", 1);
    const long long threads = parser.get_int("threads", 1);
    if (repeat < 1 || repeat > 1000) throw UsageError("option '--repeat' must be in [1, 1000]");
    if (threads < 1 || threads > 256) throw UsageError("option '--threads' must be in [1, 256]");
    if (parser.has("frames") && frames_limit < 2) {
      throw UsageError("option '--frames' must be at least 2");
    }
    const std::vector<std::string> errors = options.validate();
    if (!errors.empty()) throw UsageError("tracker options: " + errors.front());
    cv::setNumThreads(static_cast<int>(threads));

    const datasets::EurocDataset data = datasets::EurocDataset::open(
        parser.get("dataset"), cfg ? sensor_fallback(*cfg) : std::nullopt);
    const frontend::CameraCalibration& calib = data.camera().calib;
    const std::shared_ptr<const frontend::CameraModel> camera = frontend::make_camera(calib);
    const cv::Mat usable_pixels =
        cfg ? config::tracker_usable_pixels(*cfg, calib.width, calib.height) : cv::Mat();
    std::size_t n = data.images().size();
    if (frames_limit > 0 && static_cast<std::size_t>(frames_limit) < n) {
      n = static_cast<std::size_t>(frames_limit);
    }

    std::vector<double> wall_ms, cpu_ms;
    // Per-stage thread CPU time reported by the tracker, in the order of the pipeline.
    const std::vector<std::string> stage_names = {"equalize", "pyramid", "flow",   "check",
                                                  "refine",   "ransac",  "detect", "output"};
    std::vector<std::vector<double>> stage_ms(stage_names.size());
    double features = 0.0, detected = 0.0, lost_flow = 0.0, lost_border = 0.0, lost_mask = 0.0,
           lost_fb = 0.0, lost_ransac = 0.0, lost_crowded = 0.0, age_sum = 0.0, refined = 0.0,
           reanchored = 0.0, lost_refine = 0.0;
    std::map<std::uint64_t, int> observations_per_id;  // over all repeats (ids restart)
    double tracks = 0.0, track_observations = 0.0;
    for (long long r = 0; r < repeat; ++r) {
      frontend::FeatureTracker tracker(options, camera, usable_pixels);
      observations_per_id.clear();
      for (std::size_t i = 0; i < n; ++i) {
        const cv::Mat gray = data.load_image(i);
        const double cpu0 = thread_cpu_ms();
        const auto wall0 = std::chrono::steady_clock::now();
        const frontend::FrameFeatures f = tracker.track(data.images()[i].t_ns, gray);
        const auto wall1 = std::chrono::steady_clock::now();
        cpu_ms.push_back(thread_cpu_ms() - cpu0);
        wall_ms.push_back(std::chrono::duration<double, std::milli>(wall1 - wall0).count());
        const frontend::TrackerStats& s = tracker.last_stats();
        const double stages[] = {s.ms.equalize, s.ms.pyramid, s.ms.flow,   s.ms.check,
                                 s.ms.refine,   s.ms.ransac,  s.ms.detect, s.ms.output};
        for (std::size_t k = 0; k < stage_names.size(); ++k) stage_ms[k].push_back(stages[k]);
        features += s.total;
        for (const frontend::FeatureObservation& o : f.features) {
          ++observations_per_id[o.id];
          age_sum += o.track_length;
        }
        detected += s.detected;
        lost_flow += s.lost_flow;
        lost_border += s.lost_border;
        lost_mask += s.lost_mask;
        lost_fb += s.lost_fb;
        lost_ransac += s.lost_ransac;
        lost_crowded += s.lost_crowded;
        refined += s.refined;
        reanchored += s.reanchored;
        lost_refine += s.lost_refine;
      }
      tracks += static_cast<double>(observations_per_id.size());
      for (const auto& [id, k] : observations_per_id) track_observations += k;
    }
    const double count = static_cast<double>(wall_ms.size());
    const estimator::TimingStats t = estimator::summarize(wall_ms);
    const estimator::TimingStats c = estimator::summarize(cpu_ms);

    JsonValue json = JsonValue::object();
    json.set("dataset", parser.get("dataset"));
    json.set("images", static_cast<unsigned long long>(n));
    json.set("repeat", repeat);
    json.set("threads", threads);
    json.set("max_features", options.max_features);
    json.set("equalize", options.equalize);
    json.set("tracker_mask", cfg && !cfg->tracker_mask.file.empty()
                                 ? JsonValue(cfg->tracker_mask.file)
                                 : JsonValue());
    json.set("tracker_mask_ignores",
             cfg && !cfg->tracker_mask.file.empty()
                 ? JsonValue(config::mask_ignores_name(cfg->tracker_mask.ignores))
                 : JsonValue());
    json.set("track_wall_ms", timing_json(t));
    json.set("track_cpu_ms", timing_json(c));
    JsonValue stages_json = JsonValue::object();
    std::vector<estimator::TimingStats> stage_stats;
    for (std::size_t k = 0; k < stage_names.size(); ++k) {
      stage_stats.push_back(estimator::summarize(stage_ms[k]));
      stages_json.set(stage_names[k], timing_json(stage_stats.back()));
    }
    json.set("stage_cpu_ms", stages_json);
    JsonValue per_image = JsonValue::object();
    per_image.set("features", features / count);
    per_image.set("mean_feature_age", features > 0.0 ? age_sum / features : 0.0);
    per_image.set("detected", detected / count);
    per_image.set("lost_flow", lost_flow / count);
    per_image.set("lost_border", lost_border / count);
    per_image.set("lost_mask", lost_mask / count);
    per_image.set("lost_forward_backward", lost_fb / count);
    per_image.set("lost_ransac", lost_ransac / count);
    per_image.set("lost_crowded", lost_crowded / count);
    per_image.set("refined", refined / count);
    per_image.set("reanchored", reanchored / count);
    per_image.set("lost_refine", lost_refine / count);
    json.set("per_image", per_image);
    json.set("mean_track_length", tracks > 0.0 ? track_observations / tracks : 0.0);

    if (!parser.has("json")) {
      char buf[256];
      std::cout << "track-bench: " << parser.get("dataset") << "\n  " << n << " images x " << repeat
                << ", max_features " << options.max_features << ", equalize "
                << (options.equalize ? "on" : "off") << ", " << threads << " OpenCV thread(s)\n\n";
      std::snprintf(buf, sizeof(buf), "  %-14s %8s %8s %8s %8s\n", "ms per image", "mean", "p50",
                    "p99", "max");
      std::cout << buf;
      std::snprintf(buf, sizeof(buf), "  %-14s %8.3f %8.3f %8.3f %8.3f\n", "track() wall", t.mean,
                    t.p50, t.p99, t.max);
      std::cout << buf;
      std::snprintf(buf, sizeof(buf), "  %-14s %8.3f %8.3f %8.3f %8.3f\n", "track() cpu", c.mean,
                    c.p50, c.p99, c.max);
      std::cout << buf;
      for (std::size_t k = 0; k < stage_names.size(); ++k) {
        const estimator::TimingStats& st = stage_stats[k];
        std::snprintf(buf, sizeof(buf), "    %-12s %8.3f %8.3f %8.3f %8.3f\n",
                      (stage_names[k] + " cpu").c_str(), st.mean, st.p50, st.p99, st.max);
        std::cout << buf;
      }
      std::cout << '\n';
      std::snprintf(
          buf, sizeof(buf),
          "  per image: %.1f features, %.1f new; lost %.1f flow, %.1f border, %.1f mask, "
          "%.1f forward-backward, %.1f ransac, %.1f crowded; refined %.1f, re-anchored %.1f, "
          "lost in refinement %.1f\n",
          features / count, detected / count, lost_flow / count, lost_border / count,
          lost_mask / count, lost_fb / count, lost_ransac / count, lost_crowded / count,
          refined / count, reanchored / count, lost_refine / count);
      std::cout << buf;
      std::snprintf(buf, sizeof(buf),
                    "  mean track length %.2f images (over ids), mean feature age %.2f images\n\n",
                    tracks > 0.0 ? track_observations / tracks : 0.0,
                    features > 0.0 ? age_sum / features : 0.0);
      std::cout << buf;
    }
    std::cout << json.dump(parser.has("json") ? 2 : 0) << '\n';
    return 0;
  });
}

}  // namespace vins::app
