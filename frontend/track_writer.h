// Writes tracker output so a user can check it: a csv of all observations and, optionally,
// one overlay PNG per image with the tracks drawn over it.
#pragma once

#include <cstdint>
#include <deque>
#include <fstream>
#include <map>
#include <string>

#include <opencv2/core.hpp>

#include "frontend/frame_features.h"

namespace vins::frontend {

/// Streams FrameFeatures to `t_ns,id,u,v,x_norm,y_norm` csv lines (flushed per image) and,
/// when an overlay folder is given, to `<overlay_dir>/<t_ns>.png` images.
class TrackWriter {
 public:
  /// Creates (truncates) csv_path and writes the header; creates overlay_dir if non-empty.
  /// usable: the tracker's mask of usable pixels (empty: none), shaded in the overlays where it
  /// is 0. Throws std::runtime_error naming the path if either cannot be created.
  explicit TrackWriter(const std::string& csv_path, const std::string& overlay_dir = "",
                       const cv::Mat& usable = cv::Mat());

  /// Appends one image's features; image (8-bit gray or BGR) is needed only for overlays.
  /// Throws std::runtime_error naming the file on a write failure.
  void write(const FrameFeatures& frame, const cv::Mat& image = cv::Mat());

  /// Images written so far.
  std::size_t frames_written() const { return frames_; }

 private:
  std::string csv_path_;
  std::string overlay_dir_;
  cv::Mat usable_;
  std::ofstream csv_;
  std::map<std::uint64_t, std::deque<cv::Point2f>> tails_;  // recent positions per id
  std::size_t frames_ = 0;
};

/// BGR image of gray with each feature drawn as a dot colored by track length (blue = new,
/// red = 20 images or more), a tail through its last positions and, if label_ids, its id.
/// Pixels where `usable` (empty, or the image's size) is 0 are tinted purple: what a tracker
/// mask hides.
cv::Mat draw_tracks(const cv::Mat& gray, const FrameFeatures& frame,
                    const std::map<std::uint64_t, std::deque<cv::Point2f>>& tails = {},
                    bool label_ids = false, const cv::Mat& usable = cv::Mat());

}  // namespace vins::frontend
