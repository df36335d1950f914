// PNG figures drawn with OpenCV: ground truth vs aligned estimate (top-down x-y, x/y/z over
// time, position error over time), or an estimate alone.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "app/evaluation.h"
#include "factors/nav_state.h"

namespace vins::app {

/// Renders the evaluation figure (1600x1200 BGR): top-down x-y, x/y/z over time, error.
cv::Mat render_eval_plot(const EvalResult& result, const std::string& title);

/// Renders several estimates of one ground truth (1600x1200 BGR): the top-down view and x/y/z
/// over time with the ground truth and each aligned estimate, and each estimate's position and
/// rotation error over time, in one colour per estimate; labels[i] names results[i].
cv::Mat render_comparison_plot(const std::vector<EvalResult>& results,
                               const std::vector<std::string>& labels, const std::string& title);

/// Renders an estimated trajectory without ground truth (top-down x-y, x/y/z over time).
cv::Mat render_trajectory_plot(const std::vector<factors::NavState>& states,
                               const std::string& title);

/// Writes `image` as PNG; throws datasets::InputError kMissingPath naming the path if it cannot.
void write_png(const cv::Mat& image, const std::string& path);

/// Throws datasets::InputError kMissingPath unless `path` ends in .png and its folder exists
/// (checked before the work whose result it would hold).
void check_png_path(const std::string& path);

}  // namespace vins::app
