#include "app/plot.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <utility>

#include <Eigen/Core>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/input_error.h"

namespace vins::app {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(225, 225, 225);
const cv::Scalar kGroundTruthColor(70, 70, 70);
const cv::Scalar kEstimateColor(200, 110, 20);
const cv::Scalar kErrorColor(40, 40, 210);
const cv::Scalar kRmseColor(60, 160, 60);
constexpr int kShift = 4;  // sub-pixel bits for anti-aliased lines
constexpr double kSubPixel = 1 << kShift;

/// One line of a panel.
struct Series {
  std::vector<cv::Point2d> points;  ///< data coordinates; NaN breaks the line
  cv::Scalar color;
  std::string label;  ///< legend text (empty: not in the legend)
  int thickness = 2;
};

/// One axes box.
struct Panel {
  cv::Rect outer;  ///< pixels of the whole panel, labels included
  std::string title;
  std::string xlabel;
  std::string ylabel;
  std::vector<Series> series;
  bool equal_aspect = false;
};

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (std::isfinite(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  bool valid() const { return lo <= hi; }
  double span() const { return hi - lo; }
};

double nice_step(double raw) {
  if (!(raw > 0.0)) return 1.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / magnitude;
  const double nice = f < 1.5 ? 1.0 : (f < 3.0 ? 2.0 : (f < 7.0 ? 5.0 : 10.0));
  return nice * magnitude;
}

std::string tick_label(double value, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals,
                std::abs(value) < step * 1e-6 ? 0.0 : value);
  return buffer;
}

void put_text(cv::Mat& img, const std::string& text, cv::Point origin, double scale,
              const cv::Scalar& color = kBlack, int thickness = 1) {
  cv::putText(img, text, origin, kFont, scale, color, thickness, cv::LINE_AA);
}

cv::Size text_size(const std::string& text, double scale, int thickness = 1) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, thickness, &baseline);
}

void widen(Range& r, double fraction) {
  if (!r.valid()) {
    r.lo = 0.0;
    r.hi = 1.0;
  }
  if (r.span() <= 1e-12) {
    const double pad = std::max(0.5, std::abs(r.lo) * 0.1);
    r.lo -= pad;
    r.hi += pad;
    return;
  }
  const double pad = r.span() * fraction;
  r.lo -= pad;
  r.hi += pad;
}

void draw_panel(cv::Mat& img, const Panel& panel) {
  const cv::Rect area(panel.outer.x + 78, panel.outer.y + 34, panel.outer.width - 98,
                      panel.outer.height - 34 - 52);
  Range xr, yr;
  for (const auto& s : panel.series) {
    for (const auto& p : s.points) {
      if (std::isfinite(p.x) && std::isfinite(p.y)) {
        xr.add(p.x);
        yr.add(p.y);
      }
    }
  }
  widen(xr, 0.03);
  widen(yr, 0.06);
  if (panel.equal_aspect) {
    const double scale = std::min(area.width / xr.span(), area.height / yr.span());
    const double cx = 0.5 * (xr.lo + xr.hi);
    const double cy = 0.5 * (yr.lo + yr.hi);
    xr.lo = cx - 0.5 * area.width / scale;
    xr.hi = cx + 0.5 * area.width / scale;
    yr.lo = cy - 0.5 * area.height / scale;
    yr.hi = cy + 0.5 * area.height / scale;
  }
  const auto to_pixel = [&](const cv::Point2d& p) {
    const double px = area.x + (p.x - xr.lo) / xr.span() * area.width;
    const double py = area.y + area.height - (p.y - yr.lo) / yr.span() * area.height;
    return cv::Point(static_cast<int>(std::lround(px * kSubPixel)),
                     static_cast<int>(std::lround(py * kSubPixel)));
  };

  // Grid and tick labels.
  const double tick_scale = 0.45;
  const double x_step = nice_step(xr.span() / std::max(2.0, area.width / 110.0));
  const double y_step = nice_step(yr.span() / std::max(2.0, area.height / 55.0));
  for (double v = std::ceil(xr.lo / x_step) * x_step; v <= xr.hi; v += x_step) {
    const int px = area.x + static_cast<int>(std::lround((v - xr.lo) / xr.span() * area.width));
    cv::line(img, {px, area.y}, {px, area.y + area.height}, kGrid, 1);
    const std::string label = tick_label(v, x_step);
    const cv::Size ts = text_size(label, tick_scale);
    put_text(img, label, {px - ts.width / 2, area.y + area.height + 20}, tick_scale);
  }
  for (double v = std::ceil(yr.lo / y_step) * y_step; v <= yr.hi; v += y_step) {
    const int py =
        area.y + area.height - static_cast<int>(std::lround((v - yr.lo) / yr.span() * area.height));
    cv::line(img, {area.x, py}, {area.x + area.width, py}, kGrid, 1);
    const std::string label = tick_label(v, y_step);
    const cv::Size ts = text_size(label, tick_scale);
    put_text(img, label, {area.x - ts.width - 8, py + ts.height / 2}, tick_scale);
  }

  // Data, clipped to the axes box.
  cv::Mat clip = img(area);
  const cv::Point offset(-area.x * static_cast<int>(kSubPixel),
                         -area.y * static_cast<int>(kSubPixel));
  for (const auto& s : panel.series) {
    std::vector<cv::Point> run;
    const auto flush = [&] {
      if (run.size() >= 2) {
        for (auto& q : run) q += offset;
        cv::polylines(clip, run, false, s.color, s.thickness, cv::LINE_AA, kShift);
      } else if (run.size() == 1) {
        cv::circle(clip, run[0] + offset, (2 + 2 * s.thickness) * static_cast<int>(kSubPixel),
                   s.color, cv::FILLED, cv::LINE_AA, kShift);
      }
      run.clear();
    };
    for (const auto& p : s.points) {
      if (std::isfinite(p.x) && std::isfinite(p.y)) {
        run.push_back(to_pixel(p));
      } else {
        flush();
      }
    }
    flush();
  }
  cv::rectangle(img, area, kBlack, 1);

  // Labels.
  const double label_scale = 0.55;
  const cv::Size title_size = text_size(panel.title, 0.62, 2);
  put_text(img, panel.title, {area.x + (area.width - title_size.width) / 2, panel.outer.y + 22},
           0.62, kBlack, 2);
  put_text(img, panel.ylabel, {panel.outer.x + 8, panel.outer.y + 22}, label_scale);
  const cv::Size xl = text_size(panel.xlabel, label_scale);
  put_text(img, panel.xlabel, {area.x + (area.width - xl.width) / 2, area.y + area.height + 44},
           label_scale);

  // Legend inside the axes, in the corner that hides the fewest data points (top right first).
  int rows = 0;
  int width = 0;
  for (const auto& s : panel.series) {
    if (s.label.empty()) continue;
    ++rows;
    width = std::max(width, text_size(s.label, 0.5).width);
  }
  if (rows > 0) {
    const cv::Size size(width + 50, rows * 22 + 8);
    const int left = area.x + 8, right = area.x + area.width - size.width - 8;
    const int top = area.y + 8, bottom = area.y + area.height - size.height - 8;
    const cv::Rect corners[] = {{right, top, size.width, size.height},
                                {left, top, size.width, size.height},
                                {right, bottom, size.width, size.height},
                                {left, bottom, size.width, size.height}};
    const auto hidden = [&](const cv::Rect& r) {
      int n = 0;
      for (const auto& s : panel.series) {
        for (const auto& p : s.points) {
          if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
          const cv::Point q = to_pixel(p);
          n += r.contains({q.x / static_cast<int>(kSubPixel), q.y / static_cast<int>(kSubPixel)});
        }
      }
      return n;
    };
    cv::Rect box = corners[0];
    int fewest = hidden(box);
    for (const cv::Rect& c : corners) {
      const int n = hidden(c);
      if (n < fewest) {
        fewest = n;
        box = c;
      }
    }
    cv::rectangle(img, box, kWhite, cv::FILLED);
    cv::rectangle(img, box, cv::Scalar(150, 150, 150), 1);
    int row = 0;
    for (const auto& s : panel.series) {
      if (s.label.empty()) continue;
      const int y = box.y + 16 + row * 22;
      cv::line(img, {box.x + 8, y - 4}, {box.x + 34, y - 4}, s.color, std::max(2, s.thickness),
               cv::LINE_AA);
      put_text(img, s.label, {box.x + 40, y + 1}, 0.5);
      ++row;
    }
  }
}

std::string format_value(const char* format, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, v);
  return buffer;
}

void draw_title(cv::Mat& img, const std::string& title, const std::string& subtitle) {
  put_text(img, title, {20, 34}, 0.85, kBlack, 2);
  put_text(img, subtitle, {20, 62}, 0.55, cv::Scalar(60, 60, 60));
}

Series make_series(const std::vector<cv::Point2d>& points, const cv::Scalar& color,
                   const std::string& label, int thickness = 2) {
  Series s;
  s.points = points;
  s.color = color;
  s.label = label;
  s.thickness = thickness;
  return s;
}

/// One trajectory of the position panels: times in s from the plot's start, positions in m.
struct PositionTrack {
  cv::Scalar color;
  std::string label;  ///< legend text of the top-down view
  std::vector<double> t;
  std::vector<Eigen::Vector3d> p;
};

/// The top-down view (left; the first track's start marked) and x, y, z over time (right) of the
/// panels below the title; the tracks are drawn in order, the legend is the top-down view's.
void draw_position_panels(cv::Mat& img, const std::vector<PositionTrack>& tracks) {
  Panel top;
  top.outer = cv::Rect(0, 75, 780, 725);
  top.title = "top-down view";
  top.xlabel = "x [m]";
  top.ylabel = "y [m]";
  top.equal_aspect = true;
  for (const PositionTrack& track : tracks) {
    std::vector<cv::Point2d> xy;
    for (const Eigen::Vector3d& p : track.p) xy.emplace_back(p.x(), p.y());
    top.series.push_back(make_series(xy, track.color, track.label));
  }
  if (!tracks.empty() && !tracks.front().p.empty()) {
    const Eigen::Vector3d& start = tracks.front().p.front();
    top.series.push_back(
        make_series({{start.x(), start.y()}}, cv::Scalar(40, 170, 40), "start", 3));
  }
  draw_panel(img, top);

  const char* axis_names[] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    Panel panel;
    panel.outer = cv::Rect(780, 75 + k * 242, 820, 242);
    panel.title = std::string(axis_names[k]) + " over time";
    panel.xlabel = "time [s]";
    panel.ylabel = std::string(axis_names[k]) + " [m]";
    for (const PositionTrack& track : tracks) {
      std::vector<cv::Point2d> v;
      for (std::size_t i = 0; i < track.p.size(); ++i) v.emplace_back(track.t[i], track.p[i][k]);
      panel.series.push_back(make_series(v, track.color, ""));
    }
    draw_panel(img, panel);
  }
}

/// The position (left) and rotation (right) error panels below the position panels, without
/// series.
std::pair<Panel, Panel> error_panels() {
  Panel pos;
  pos.outer = cv::Rect(0, 810, 800, 390);
  pos.title = "position error";
  pos.xlabel = "time [s]";
  pos.ylabel = "error [m]";
  Panel rot;
  rot.outer = cv::Rect(800, 810, 800, 390);
  rot.title = "rotation error";
  rot.xlabel = "time [s]";
  rot.ylabel = "error [deg]";
  return {pos, rot};
}

}  // namespace

cv::Mat render_eval_plot(const EvalResult& r, const std::string& title) {
  cv::Mat img(1200, 1600, CV_8UC3, kWhite);
  draw_title(img, title, format_summary_line(r));
  const double t0 = r.matches.empty() ? 0.0 : static_cast<double>(r.matches.front().t_ns) * 1e-9;
  const auto t_of = [&](const MatchedPose& m) { return static_cast<double>(m.t_ns) * 1e-9 - t0; };

  PositionTrack gt{kGroundTruthColor, "ground truth", {}, {}};
  PositionTrack est{kEstimateColor, "estimate (" + to_string(r.align) + " aligned)", {}, {}};
  for (const auto& m : r.matches) {
    gt.t.push_back(t_of(m));
    gt.p.push_back(m.p_gt);
    est.t.push_back(t_of(m));
    est.p.push_back(m.p_est);
  }
  draw_position_panels(img, {gt, est});

  auto [pos, rot] = error_panels();
  std::vector<cv::Point2d> pe, re;
  for (const auto& m : r.matches) {
    pe.emplace_back(t_of(m), m.pos_err_m);
    re.emplace_back(t_of(m), m.rot_err_deg);
  }
  const double t_end = r.matches.empty() ? 1.0 : t_of(r.matches.back());
  pos.series.push_back(make_series(pe, kErrorColor, "position error"));
  pos.series.push_back(make_series({{0.0, r.ate_m.rmse}, {t_end, r.ate_m.rmse}}, kRmseColor,
                                   "rmse " + format_value("%.4f m", r.ate_m.rmse), 1));
  pos.series.push_back(make_series({{0.0, 0.0}}, kWhite, "", 1));  // keep 0 in range
  rot.series.push_back(make_series(re, kErrorColor, "rotation angle error"));
  rot.series.push_back(make_series({{0.0, r.rot_deg.rmse}, {t_end, r.rot_deg.rmse}}, kRmseColor,
                                   "rmse " + format_value("%.3f deg", r.rot_deg.rmse), 1));
  rot.series.push_back(make_series({{0.0, 0.0}}, kWhite, "", 1));
  draw_panel(img, pos);
  draw_panel(img, rot);
  return img;
}

cv::Mat render_comparison_plot(const std::vector<EvalResult>& results,
                               const std::vector<std::string>& labels, const std::string& title) {
  if (results.empty() || labels.size() != results.size()) {
    throw std::invalid_argument("render_comparison_plot: one label per result");
  }
  // The estimates' colours, in order (BGR), repeated beyond six.
  // (not the start marker's green).
  const std::vector<cv::Scalar> palette = {kEstimateColor,           cv::Scalar(20, 140, 230),
                                           cv::Scalar(160, 60, 160), cv::Scalar(40, 40, 210),
                                           cv::Scalar(140, 140, 0),  cv::Scalar(0, 170, 200)};
  cv::Mat img(1200, 1600, CV_8UC3, kWhite);
  draw_title(img, title,
             std::to_string(results.size()) + " estimates, " + to_string(results.front().align) +
                 " aligned");
  // One time origin for all: the earliest matched ground-truth pose.
  double t0 = std::numeric_limits<double>::infinity();
  for (const EvalResult& r : results) {
    if (!r.matches.empty()) t0 = std::min(t0, static_cast<double>(r.matches.front().t_ns) * 1e-9);
  }
  if (!std::isfinite(t0)) t0 = 0.0;
  const auto t_of = [&](const MatchedPose& m) { return static_cast<double>(m.t_ns) * 1e-9 - t0; };

  // The ground truth of the estimate that matches the most poses.
  const EvalResult* longest = &results.front();
  for (const EvalResult& r : results) {
    if (r.matches.size() > longest->matches.size()) longest = &r;
  }
  std::vector<PositionTrack> tracks = {{kGroundTruthColor, "ground truth", {}, {}}};
  for (const MatchedPose& m : longest->matches) {
    tracks.front().t.push_back(t_of(m));
    tracks.front().p.push_back(m.p_gt);
  }
  auto [pos, rot] = error_panels();
  for (std::size_t i = 0; i < results.size(); ++i) {
    const EvalResult& r = results[i];
    const cv::Scalar& color = palette[i % palette.size()];
    PositionTrack est{color, labels[i], {}, {}};
    std::vector<cv::Point2d> pe, re;
    for (const MatchedPose& m : r.matches) {
      est.t.push_back(t_of(m));
      est.p.push_back(m.p_est);
      pe.emplace_back(t_of(m), m.pos_err_m);
      re.emplace_back(t_of(m), m.rot_err_deg);
    }
    tracks.push_back(est);
    pos.series.push_back(
        make_series(pe, color, labels[i] + ": rmse " + format_value("%.4f m", r.ate_m.rmse)));
    rot.series.push_back(
        make_series(re, color, labels[i] + ": rmse " + format_value("%.3f deg", r.rot_deg.rmse)));
  }
  draw_position_panels(img, tracks);
  pos.series.push_back(make_series({{0.0, 0.0}}, kWhite, "", 1));  // keep 0 in range
  rot.series.push_back(make_series({{0.0, 0.0}}, kWhite, "", 1));
  draw_panel(img, pos);
  draw_panel(img, rot);
  return img;
}

cv::Mat render_trajectory_plot(const std::vector<factors::NavState>& states,
                               const std::string& title) {
  cv::Mat img(800, 1600, CV_8UC3, kWhite);
  std::string subtitle = std::to_string(states.size()) + " poses";
  if (states.size() >= 2) {
    subtitle += format_value(", %.2f s",
                             static_cast<double>(states.back().t_ns - states.front().t_ns) * 1e-9);
  }
  draw_title(img, title, subtitle);
  const double t0 = states.empty() ? 0.0 : static_cast<double>(states.front().t_ns) * 1e-9;
  PositionTrack est{kEstimateColor, "estimate", {}, {}};
  for (const auto& s : states) {
    est.t.push_back(static_cast<double>(s.t_ns) * 1e-9 - t0);
    est.p.push_back(s.p_w_b);
  }
  draw_position_panels(img, {est});
  return img;
}

void write_png(const cv::Mat& image, const std::string& path) {
  check_png_path(path);
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception&) {
    ok = false;  // OpenCV's own text names its source file, not the user's problem
  }
  if (!ok) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path, 0,
                               "cannot write the plot");
  }
}

void check_png_path(const std::string& path) {
  const std::filesystem::path p(path);
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != ".png") {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path, 0,
                               "a plot is written as PNG: give a file name ending in .png");
  }
  std::error_code ec;
  const std::filesystem::path folder = p.parent_path();
  if (!folder.empty() && !std::filesystem::is_directory(folder, ec)) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path, 0,
                               "folder " + folder.string() + " does not exist");
  }
  if (std::filesystem::is_directory(p, ec)) {
    throw datasets::InputError(datasets::InputErrorKind::kMissingPath, path, 0,
                               "is a folder, not a file name");
  }
}

}  // namespace vins::app
