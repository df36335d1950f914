// Plots and degenerate inputs of the evaluation: static trajectories, tiny paths.
#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "app/evaluation.h"
#include "app/plot.h"

namespace vins::app {
namespace {

using factors::NavState;

std::vector<NavState> still(int n, const Eigen::Vector3d& p) {
  std::vector<NavState> states(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    states[static_cast<std::size_t>(i)].t_ns = 1000000000LL + i * 50000000LL;
    states[static_cast<std::size_t>(i)].p_w_b = p;
  }
  return states;
}

int dark_pixels(const cv::Mat& image) {
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return cv::countNonZero(gray < 200);
}

TEST(EvalDegenerate, StaticTrajectoriesHaveNoDriftButAnAte) {
  const auto gt = still(100, Eigen::Vector3d(1, 2, 3));
  const auto est = still(100, Eigen::Vector3d(0, 0, 0));
  const EvalResult none = evaluate(gt, est, [] {
    EvalOptions o;
    o.align = Alignment::kNone;
    return o;
  }());
  EXPECT_NEAR(none.ate_m.rmse, std::sqrt(14.0), 1e-12);
  EXPECT_EQ(none.path_length_m, 0.0);
  EXPECT_TRUE(std::isnan(none.drift_pct));
  EXPECT_TRUE(std::isnan(none.sim3_scale));  // undefined without motion
  const EvalResult posyaw = evaluate(gt, est, EvalOptions{});
  EXPECT_LT(posyaw.ate_m.rmse, 1e-12);
  EvalOptions sim3;
  sim3.align = Alignment::kSim3;
  EXPECT_THROW(evaluate(gt, est, sim3), EvalError);
  // Null in JSON, "-" in the table.
  EXPECT_NE(to_json(posyaw).dump(0).find("\"drift_pct\":null"), std::string::npos);
  EXPECT_NE(format_report(posyaw).find("drift        - (path too short"), std::string::npos);
  // The figure still renders.
  EXPECT_GT(dark_pixels(render_eval_plot(posyaw, "static")), 5000);
}

TEST(EvalPlot, FiguresHaveTheDocumentedSizeAndContent) {
  std::vector<NavState> gt;
  for (int i = 0; i < 400; ++i) {
    NavState s;
    s.t_ns = 1000000000LL + i * 50000000LL;
    const double t = 0.05 * i;
    s.p_w_b = Eigen::Vector3d(std::cos(0.3 * t), std::sin(0.3 * t), 0.1 * t);
    gt.push_back(s);
  }
  auto est = gt;
  for (std::size_t i = 0; i < est.size(); ++i) est[i].p_w_b.x() += 0.001 * static_cast<double>(i);
  const EvalResult r = evaluate(gt, est, EvalOptions{});
  const cv::Mat figure = render_eval_plot(r, "circle");
  EXPECT_EQ(figure.cols, 1600);
  EXPECT_EQ(figure.rows, 1200);
  EXPECT_EQ(figure.type(), CV_8UC3);
  EXPECT_GT(dark_pixels(figure), 20000);
  // The estimate color (blue) is present: the aligned estimate was drawn.
  cv::Mat blue;
  cv::inRange(figure, cv::Scalar(150, 60, 0), cv::Scalar(255, 160, 80), blue);
  EXPECT_GT(cv::countNonZero(blue), 2000);
  const cv::Mat alone = render_trajectory_plot(est, "estimate only");
  EXPECT_EQ(alone.cols, 1600);
  EXPECT_EQ(alone.rows, 800);
  EXPECT_GT(dark_pixels(alone), 10000);
  EXPECT_GT(dark_pixels(render_trajectory_plot({}, "empty")), 1000);  // axes and title only
  EXPECT_THROW(write_png(figure, "/nonexistent_dir/x.png"), std::runtime_error);

  // Two estimates side by side: the first in blue, the second in orange.
  auto other = gt;
  for (std::size_t i = 0; i < other.size(); ++i)
    other[i].p_w_b.y() -= 0.002 * static_cast<double>(i);
  const EvalResult r2 = evaluate(gt, other, EvalOptions{});
  const cv::Mat both = render_comparison_plot({r, r2}, {"1: drift in x", "2: drift in y"}, "two");
  EXPECT_EQ(both.cols, 1600);
  EXPECT_EQ(both.rows, 1200);
  cv::Mat orange;
  cv::inRange(both, cv::Scalar(0, 100, 190), cv::Scalar(60, 180, 255), orange);
  cv::inRange(both, cv::Scalar(150, 60, 0), cv::Scalar(255, 160, 80), blue);
  EXPECT_GT(cv::countNonZero(orange), 2000);
  EXPECT_GT(cv::countNonZero(blue), 2000);
  cv::inRange(figure, cv::Scalar(0, 100, 190), cv::Scalar(60, 180, 255), orange);
  EXPECT_LT(cv::countNonZero(orange), 50);  // the single-estimate figure has no orange
  EXPECT_THROW(render_comparison_plot({r, r2}, {"one label"}, "x"), std::invalid_argument);

  // The table's first line names the shared segments, or says they differ.
  EvalOptions half;
  half.rpe_lengths_m = {0.5, 1.0};
  EvalOptions two;
  two.rpe_lengths_m = {2.0};
  const std::string same =
      format_comparison({evaluate(gt, est, half), evaluate(gt, other, half)}, {"a", "b"});
  EXPECT_EQ(same.substr(0, same.find('\n')),
            "comparison   posyaw alignment; drift over the segments of 0.5, 1 m; RPE over 1 s");
  const std::string differ =
      format_comparison({evaluate(gt, est, half), evaluate(gt, other, two)}, {"a", "b"});
  EXPECT_EQ(differ.substr(0, differ.find('\n')),
            "comparison   posyaw alignment; drift over each estimate's own segments; RPE over 1 s");
}

}  // namespace
}  // namespace vins::app
