// `vins info`: what a EuRoC/ASL folder holds, checked as `vins run` would read it, without
// running anything: the camera and IMU calibration, the measured rates against the nominal
// ones, gaps, the overlap of images and IMU, the ground truth; with --check-images every image
// decoded. For a dataset just converted or recorded: its problems show before a long run.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "app/command_runner.h"
#include "app/commands.h"
#include "app/evaluation.h"
#include "app/json.h"
#include "app/run_pipeline.h"
#include "config/config.h"
#include "datasets/euroc_reader.h"
#include "factors/rotation.h"
#include "frontend/camera_model.h"

namespace vins::app {
namespace {

constexpr double kNsPerS = 1e9;

double seconds(std::int64_t ns) { return static_cast<double>(ns) / kNsPerS; }

/// Median spacing of strictly increasing stamps [s]; 0 with fewer than two.
template <typename T, typename Stamp>
double median_spacing_s(const std::vector<T>& items, Stamp stamp) {
  if (items.size() < 2) return 0.0;
  std::vector<std::int64_t> d;
  d.reserve(items.size() - 1);
  for (std::size_t i = 1; i < items.size(); ++i) d.push_back(stamp(items[i]) - stamp(items[i - 1]));
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return seconds(d[d.size() / 2]);
}

/// A stream's count (under count_key), first stamp, span and measured rate (null below two).
template <typename T, typename Stamp>
JsonValue stream_json(const char* count_key, const std::vector<T>& items, Stamp stamp) {
  JsonValue j = JsonValue::object();
  j.set(count_key, static_cast<unsigned long long>(items.size()));
  j.set("first_t_ns", static_cast<long long>(stamp(items.front())));
  j.set("span_s", seconds(stamp(items.back()) - stamp(items.front())));
  const double dt = median_spacing_s(items, stamp);
  j.set("measured_rate_hz", dt > 0.0 ? JsonValue(1.0 / dt) : JsonValue());
  return j;
}

std::string fmt(const char* format, double value) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, value);
  return buf;
}

JsonValue numbers(const Eigen::VectorXd& v) {
  JsonValue a = JsonValue::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push(v[i]);
  return a;
}

/// The camera's field of view [deg]: horizontal and vertical (the angles off the optical axis of
/// the image's left and right, top and bottom edges on the principal point's row and column,
/// added: a fisheye can exceed 180; NaN, null in JSON, where an edge pixel has no ray), the
/// largest angle off the axis of a pixel (over the border, and along the principal point's row
/// and column out to an image circle's edge), and whether some border pixel has no ray (an
/// image circle inside the image).
JsonValue field_of_view(const frontend::CameraCalibration& c) {
  const auto camera = frontend::make_camera(c);
  const auto bearing = [&](double u, double v) {
    return camera->lift_bearing(Eigen::Vector2d(u, v));
  };
  const auto off_axis_deg = [&](double u, double v) {
    const Eigen::Vector3d f = bearing(u, v);
    return std::atan2(f.head<2>().norm(), f.z()) * factors::kRadToDeg;
  };
  const double w = c.width - 1.0, h = c.height - 1.0;
  const double cu = std::clamp(c.intrinsics[2], 0.0, w), cv = std::clamp(c.intrinsics[3], 0.0, h);
  double max_off_axis = 0.0;
  bool circle = false;
  constexpr int kSamples = 64;
  for (int i = 0; i <= kSamples; ++i) {
    const double s = static_cast<double>(i) / kSamples;
    for (const Eigen::Vector2d& uv : {Eigen::Vector2d(s * w, 0.0), Eigen::Vector2d(s * w, h),
                                      Eigen::Vector2d(0.0, s * h), Eigen::Vector2d(w, s * h)}) {
      const double a = off_axis_deg(uv.x(), uv.y());
      if (std::isfinite(a)) max_off_axis = std::max(max_off_axis, a);
      circle = circle || !std::isfinite(a);
    }
  }
  // Along the principal point's row and column, outwards in 1 px steps (at most 4096 per half
  // line); where the rays end (an image circle), the edge is found by bisection.
  const Eigen::Vector2d centre(cu, cv);
  for (const Eigen::Vector2d& end : {Eigen::Vector2d(0.0, cv), Eigen::Vector2d(w, cv),
                                     Eigen::Vector2d(cu, 0.0), Eigen::Vector2d(cu, h)}) {
    const double length = (end - centre).norm();
    if (!(length > 0.0)) continue;
    const int steps = static_cast<int>(std::min(4096.0, std::ceil(length)));
    double seen = 0.0;  // fraction of the half line with a ray
    for (int k = 1; k <= steps; ++k) {
      const double s = static_cast<double>(k) / steps;
      const Eigen::Vector2d uv = centre + s * (end - centre);
      if (!std::isfinite(off_axis_deg(uv.x(), uv.y()))) {
        double not_seen = s;
        for (int it = 0; it < 50; ++it) {
          const double mid = 0.5 * (seen + not_seen);
          const Eigen::Vector2d m = centre + mid * (end - centre);
          (std::isfinite(off_axis_deg(m.x(), m.y())) ? seen : not_seen) = mid;
        }
        break;
      }
      seen = s;
    }
    const Eigen::Vector2d edge = centre + seen * (end - centre);
    max_off_axis = std::max(max_off_axis, off_axis_deg(edge.x(), edge.y()));
  }
  // The angle of an edge pixel off the axis, signed by the side of the axis its ray is on
  // (component `k` of the bearing): the field of view is the difference across the image.
  const auto signed_deg = [&](double u, double v, int k) {
    const Eigen::Vector3d f = bearing(u, v);
    return std::copysign(std::atan2(f.head<2>().norm(), f.z()), f[k]) * factors::kRadToDeg;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  JsonValue fov = JsonValue::object();
  fov.set("horizontal", w > 0.0 ? signed_deg(w, cv, 0) - signed_deg(0.0, cv, 0) : nan);
  fov.set("vertical", h > 0.0 ? signed_deg(cu, h, 1) - signed_deg(cu, 0.0, 1) : nan);
  fov.set("max_off_axis", max_off_axis);
  fov.set("image_circle", circle);
  return fov;
}

/// Everything `info` reports, as JSON (the text form is printed from it).
JsonValue describe(const datasets::EurocDataset& data, bool images_checked, double max_gap_s) {
  const auto& images = data.images();
  const auto& imu = data.imu();
  const datasets::CameraSensor& cam = data.camera();
  const frontend::CameraCalibration& c = cam.calib;
  const datasets::DatasetReport& report = data.report();
  const auto image_t = [](const datasets::ImageEntry& e) { return e.t_ns; };
  const auto imu_t = [](const factors::ImuSample& s) { return s.t_ns; };

  JsonValue j = JsonValue::object();
  j.set("dataset", data.root());
  JsonValue missing = JsonValue::array();
  for (const std::string& file : data.substituted()) missing.push(file);
  j.set("missing_sensor_yaml", missing);
  JsonValue camera = JsonValue::object();
  camera.set("width", c.width);
  camera.set("height", c.height);
  camera.set("projection", frontend::to_string(c.projection));
  if (c.projection == frontend::ProjectionModel::kOmni ||
      c.projection == frontend::ProjectionModel::kDoubleSphere) {
    camera.set("xi", c.xi);
  }
  if (frontend::has_no_distortion(c.projection)) camera.set("alpha", c.alpha);
  if (c.projection == frontend::ProjectionModel::kEucm) camera.set("beta", c.beta);
  camera.set("distortion_model", frontend::has_no_distortion(c.projection)
                                     ? "none"
                                     : frontend::to_string(c.distortion_model));
  camera.set("intrinsics", numbers(c.intrinsics));
  camera.set("fov_deg", field_of_view(c));
  // The fov model's one coefficient, w, as the sensor.yaml gives it.
  camera.set("distortion", c.distortion_model == frontend::DistortionModel::kFov
                               ? numbers(c.distortion.head<1>())
                               : numbers(c.distortion));
  camera.set("rate_hz", cam.rate_hz);
  camera.set("T_b_c_translation_m", numbers(cam.T_b_c.translation()));
  camera.set("T_b_c_rotation_deg",
             Eigen::AngleAxisd(cam.T_b_c.linear()).angle() * factors::kRadToDeg);
  j.set("camera", camera);

  JsonValue im = stream_json("count", images, image_t);
  im.set("gaps", report.camera_gaps);
  im.set("longest_gap_s", report.longest_camera_gap_s);
  if (report.camera_gaps > 0) im.set("longest_gap_line", report.longest_camera_gap_line);
  im.set("before_imu", report.images_before_imu);
  im.set("after_imu", report.images_after_imu);
  im.set("checked", images_checked);
  j.set("images", im);

  JsonValue m = stream_json("samples", imu, imu_t);
  // Without imu0/sensor.yaml there is no nominal rate and no noise to show.
  const bool imu_file =
      std::none_of(data.substituted().begin(), data.substituted().end(),
                   [](const std::string& f) { return f.find("imu0") != std::string::npos; });
  const factors::ImuNoiseOptions& n = data.imu_sensor().noise;
  m.set("rate_hz", imu_file ? JsonValue(data.imu_sensor().rate_hz) : JsonValue());
  m.set("gyroscope_noise_density", imu_file ? JsonValue(n.gyr_n) : JsonValue());
  m.set("gyroscope_random_walk", imu_file ? JsonValue(n.gyr_w) : JsonValue());
  m.set("accelerometer_noise_density", imu_file ? JsonValue(n.acc_n) : JsonValue());
  m.set("accelerometer_random_walk", imu_file ? JsonValue(n.acc_w) : JsonValue());
  m.set("gaps", report.imu_gaps);
  m.set("longest_gap_s", report.longest_imu_gap_s);
  if (report.imu_gaps > 0) m.set("longest_gap_line", report.longest_imu_gap_line);
  m.set("max_gap_s", max_gap_s);
  j.set("imu", m);

  JsonValue gt = JsonValue::object();
  if (const auto& poses = data.reference_poses()) {
    const auto pose_t = [](const factors::NavState& s) { return s.t_ns; };
    gt.set("file", data.reference_path());
    gt.set("poses", static_cast<unsigned long long>(poses->size()));
    const double dt = median_spacing_s(*poses, pose_t);
    gt.set("measured_rate_hz", dt > 0.0 ? JsonValue(1.0 / dt) : JsonValue());
    // Over the images vins run uses: those inside the IMU span.
    std::int64_t first_used = 0, last_used = 0;
    bool any_used = false;
    for (const datasets::ImageEntry& e : images) {
      if (e.t_ns < imu.front().t_ns || e.t_ns > imu.back().t_ns) continue;
      if (!any_used) first_used = e.t_ns;
      last_used = e.t_ns;
      any_used = true;
    }
    // Its covered stretches (a motion capture may see the body at the start and the end only).
    const std::vector<CoveredSpan> spans = covered_spans(*poses);
    std::int64_t covered = 0;
    for (const CoveredSpan& s : spans) {
      covered += std::max<std::int64_t>(
          0, std::min(s.last_ns, last_used) - std::max(s.first_ns, first_used));
    }
    const std::int64_t image_span = last_used - first_used;
    gt.set("covers_images_pct",
           image_span > 0 ? 100.0 * static_cast<double>(covered) / static_cast<double>(image_span)
                          : 0.0);
    gt.set("holes", static_cast<unsigned long long>(spans.size() - 1));
    double longest = 0.0;
    for (std::size_t k = 1; k < spans.size(); ++k) {
      if (seconds(spans[k].first_ns - spans[k - 1].last_ns) > longest) {
        longest = seconds(spans[k].first_ns - spans[k - 1].last_ns);
        gt.set("longest_hole_s", longest);
        gt.set("longest_hole_from_ns", static_cast<long long>(spans[k - 1].last_ns));
      }
    }
    j.set("groundtruth", gt);
  } else {
    j.set("groundtruth", JsonValue());
  }
  return j;
}

double num(const JsonValue& o, const char* key) {
  const JsonValue* v = o.find(key);
  return v != nullptr && v->kind() == JsonValue::Kind::kNumber ? v->number() : std::nan("");
}

/// A rate, or "n/a" where it could not be measured.
std::string rate(const JsonValue& o, const char* key, const char* format_spec) {
  const JsonValue* v = o.find(key);
  return v != nullptr && v->kind() == JsonValue::Kind::kNumber ? fmt(format_spec, v->number())
                                                               : std::string("n/a");
}

std::string format(const JsonValue& j) {
  std::ostringstream out;
  const JsonValue& cam = *j.find("camera");
  const JsonValue& im = *j.find("images");
  const JsonValue& imu = *j.find("imu");
  const auto list = [](const JsonValue& a, const char* f) {
    std::string s;
    for (std::size_t i = 0; i < a.size(); ++i) s += (i ? ", " : "") + fmt(f, a.at(i).number());
    return s;
  };
  out << "dataset      " << j.find("dataset")->text() << '\n';
  const JsonValue& missing = *j.find("missing_sensor_yaml");
  bool cam_missing = false, imu_missing = false;
  for (std::size_t i = 0; i < missing.size(); ++i) {
    (missing.at(i).text().find("cam0") != std::string::npos ? cam_missing : imu_missing) = true;
  }
  for (std::size_t i = 0; i < missing.size(); ++i) {
    out << "missing      " << missing.at(i).text()
        << (missing.at(i).text().find("cam0") != std::string::npos
                ? ": the config's camera stands in, its rate measured from the image stamps\n"
                : ": the IMU rate is measured from the sample stamps\n");
  }
  out << "camera       " << static_cast<int>(num(cam, "width")) << "x"
      << static_cast<int>(num(cam, "height")) << " " << cam.find("projection")->text() << " "
      << cam.find("distortion_model")->text();
  std::string parameters;
  for (const char* name : {"xi", "alpha", "beta"}) {
    if (cam.find(name) == nullptr) continue;
    parameters +=
        (parameters.empty() ? "" : ", ") + std::string(name) + " " + fmt("%.6g", num(cam, name));
  }
  if (!parameters.empty()) out << " (" << parameters << ")";
  out << ", fu fv cu cv " << list(*cam.find("intrinsics"), "%.3f") << ", distortion "
      << list(*cam.find("distortion"), "%.6g") << '\n';
  // "-" where an edge has no ray (an image circle inside the sensor).
  const auto angle = [&](const char* key) {
    const double a = num(*cam.find("fov_deg"), key);
    return std::isfinite(a) ? fmt("%.1f", a) : std::string("-");
  };
  const JsonValue* circle = cam.find("fov_deg")->find("image_circle");
  out << "             field of view " << angle("horizontal") << " x " << angle("vertical")
      << " deg"
      << (circle && circle->boolean() ? " (an image circle inside the image: some border pixels "
                                        "have no ray)"
                                      : "")
      << ", " << angle("max_off_axis") << " deg off the axis at most\n"
      << "             T_b_c: rotation " << fmt("%.3f", num(cam, "T_b_c_rotation_deg"))
      << " deg, translation (" << list(*cam.find("T_b_c_translation_m"), "%.4f") << ") m\n";
  out << "images       " << static_cast<long long>(num(im, "count")) << " over "
      << fmt("%.2f", num(im, "span_s")) << " s from "
      << fmt("%.3f", num(im, "first_t_ns") / kNsPerS) << " s, "
      << rate(im, "measured_rate_hz", "%.2f") << " Hz measured (median), "
      << (cam_missing ? std::string("no cam0/sensor.yaml")
                      : fmt("%.4g", num(cam, "rate_hz")) + " Hz in cam0/sensor.yaml")
      << '\n';
  out << "             " << static_cast<long long>(num(im, "gaps"))
      << " gap(s) over 2.5 frame periods, longest interval "
      << fmt("%.3f", num(im, "longest_gap_s")) << " s";
  if (im.find("longest_gap_line") != nullptr)
    out << " (cam0/data.csv line " << static_cast<long long>(num(im, "longest_gap_line")) << ")";
  out << '\n';
  out << "imu          " << static_cast<long long>(num(imu, "samples")) << " samples over "
      << fmt("%.2f", num(imu, "span_s")) << " s from "
      << fmt("%.3f", num(imu, "first_t_ns") / kNsPerS) << " s, "
      << rate(imu, "measured_rate_hz", "%.2f") << " Hz measured (median), "
      << (imu_missing ? std::string("no imu0/sensor.yaml")
                      : fmt("%.4g", num(imu, "rate_hz")) + " Hz in imu0/sensor.yaml")
      << '\n';
  if (imu_missing) {
    out << "             noise: none without imu0/sensor.yaml (vins run takes the config's imu "
           "section)\n";
  } else {
    out << "             noise: gyroscope " << fmt("%.3g", num(imu, "gyroscope_noise_density"))
        << " rad/s/sqrt(Hz), random walk " << fmt("%.3g", num(imu, "gyroscope_random_walk"))
        << "; accelerometer " << fmt("%.3g", num(imu, "accelerometer_noise_density"))
        << " m/s^2/sqrt(Hz), random walk " << fmt("%.3g", num(imu, "accelerometer_random_walk"))
        << '\n';
  }
  out << "             " << static_cast<long long>(num(imu, "gaps"))
      << " gap(s) over 2.5 sample periods, longest interval "
      << fmt("%.4f", num(imu, "longest_gap_s")) << " s";
  if (imu.find("longest_gap_line") != nullptr)
    out << " (imu0/data.csv line " << static_cast<long long>(num(imu, "longest_gap_line")) << ")";
  if (num(imu, "max_gap_s") > 0.0) {
    out << ", within imu.max_gap_s " << fmt("%.4g", num(imu, "max_gap_s")) << " s\n";
  } else {
    out << " (imu.max_gap_s 0: any gap accepted)\n";
  }
  const long long before = static_cast<long long>(num(im, "before_imu"));
  const long long after = static_cast<long long>(num(im, "after_imu"));
  out << "overlap      ";
  if (before + after == 0) {
    out << "every image inside the IMU span\n";
  } else {
    out << before << " image(s) before the first IMU sample, " << after
        << " after the last (vins run skips them)\n";
  }
  const JsonValue* gt = j.find("groundtruth");
  out << "groundtruth  ";
  if (gt == nullptr || gt->kind() == JsonValue::Kind::kNull) {
    out << "none (vins run will not evaluate)\n";
  } else {
    out << gt->find("file")->text() << ": " << static_cast<long long>(num(*gt, "poses"))
        << " poses, " << rate(*gt, "measured_rate_hz", "%.1f") << " Hz, covering "
        << fmt("%.1f", num(*gt, "covers_images_pct"))
        << " % of the span of the images inside the IMU's";
    if (num(*gt, "holes") > 0) {
      out << "; " << static_cast<long long>(num(*gt, "holes"))
          << " hole(s) over 0.5 s and 10 pose spacings, the longest "
          << fmt("%.2f", num(*gt, "longest_hole_s")) << " s from "
          << fmt("%.3f", num(*gt, "longest_hole_from_ns") / kNsPerS) << " s";
    }
    out << '\n';
  }
  if (im.find("checked")->boolean()) {
    out << "check        all " << static_cast<long long>(num(im, "count")) << " images decoded, "
        << static_cast<int>(num(cam, "width")) << "x" << static_cast<int>(num(cam, "height"))
        << '\n';
  }
  return out.str();
}

}  // namespace

int info_command(const std::vector<std::string>& args) {
  ArgParser parser(
      "info",
      "Reads a EuRoC/ASL folder as 'vins run' would, without running, and reports\n"
      "what it holds: the camera and IMU calibration, the image and IMU rates\n"
      "measured against the sensor.yaml ones, gaps, images outside the IMU span and\n"
      "the ground truth. Bad data is the same one-line error and exit code as for\n"
      "'vins run'. --check-images also decodes every image (size and format). The IMU\n"
      "gaps are checked against imu.max_gap_s: the default's, or a config's.");
  parser.add_value("dataset", "DIR", "EuRoC/ASL folder (containing mav0/)", true);
  parser.add_value("config", "FILE",
                   "take imu.max_gap_s from this config (default 0.05 s), and its camera for a "
                   "missing sensor.yaml");
  parser.add_value("set", "KEY=VALUE", "override a config key (needs --config)", false, true);
  parser.add_flag("check-images", "decode every listed image");
  parser.add_flag("json", "print one JSON object instead of the text");
  return run_guarded("info", parser, args, [&parser]() {
    config::Config cfg;
    if (parser.has("config")) {
      cfg = config::load_config(parser.get("config"), parser.get_all("set"));
    } else if (parser.has("set")) {
      throw UsageError("option '--set' needs --config");
    }
    const datasets::EurocDataset data = datasets::EurocDataset::open(
        parser.get("dataset"), parser.has("config") ? sensor_fallback(cfg) : std::nullopt);
    data.check_imu_gaps(cfg.imu_max_gap_s);
    const bool check = parser.has("check-images");
    if (check) {
      for (std::size_t i = 0; i < data.images().size(); ++i) data.load_image(i);
    }
    const JsonValue j = describe(data, check, cfg.imu_max_gap_s);
    if (parser.has("json")) {
      std::cout << j.dump(2) << '\n';
    } else {
      std::cout << format(j);
    }
    return 0;
  });
}

}  // namespace vins::app
