#include "frontend/track_writer.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>
#include <stdexcept>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace vins::frontend {
namespace {

constexpr std::size_t kTailLength = 10;    // positions kept per track for the overlay
constexpr double kLongTrackImages = 20.0;  // track length drawn fully red

}  // namespace

TrackWriter::TrackWriter(const std::string& csv_path, const std::string& overlay_dir,
                         const cv::Mat& usable)
    : csv_path_(csv_path), overlay_dir_(overlay_dir), usable_(usable.clone()) {
  csv_.open(csv_path, std::ios::out | std::ios::trunc);
  if (!csv_) throw std::runtime_error(csv_path + ": cannot create the tracks csv");
  csv_ << "t_ns,id,u,v,x_norm,y_norm\n";
  csv_.flush();
  if (!overlay_dir_.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(overlay_dir_, ec);
    if (ec || !std::filesystem::is_directory(overlay_dir_)) {
      throw std::runtime_error(overlay_dir_ + ": cannot create the track overlay folder");
    }
  }
}

void TrackWriter::write(const FrameFeatures& frame, const cv::Mat& image) {
  char line[160];
  for (const FeatureObservation& f : frame.features) {
    std::snprintf(line, sizeof(line), "%lld,%llu,%.4f,%.4f,%.9f,%.9f\n",
                  static_cast<long long>(frame.t_ns), static_cast<unsigned long long>(f.id),
                  f.uv.x(), f.uv.y(), f.xy.x(), f.xy.y());
    csv_ << line;
  }
  csv_.flush();
  if (!csv_) throw std::runtime_error(csv_path_ + ": write failed");

  std::set<std::uint64_t> present;
  for (const FeatureObservation& f : frame.features) {
    present.insert(f.id);
    std::deque<cv::Point2f>& tail = tails_[f.id];
    tail.emplace_back(static_cast<float>(f.uv.x()), static_cast<float>(f.uv.y()));
    while (tail.size() > kTailLength) tail.pop_front();
  }
  for (auto it = tails_.begin(); it != tails_.end();) {
    it = present.count(it->first) ? std::next(it) : tails_.erase(it);
  }

  if (!overlay_dir_.empty()) {
    if (image.empty()) {
      throw std::runtime_error(overlay_dir_ + ": overlays requested but no image was given");
    }
    const std::string path =
        (std::filesystem::path(overlay_dir_) / (std::to_string(frame.t_ns) + ".png")).string();
    if (!cv::imwrite(path, draw_tracks(image, frame, tails_, false, usable_))) {
      throw std::runtime_error(path + ": cannot write the overlay image");
    }
  }
  ++frames_;
}

cv::Mat draw_tracks(const cv::Mat& gray, const FrameFeatures& frame,
                    const std::map<std::uint64_t, std::deque<cv::Point2f>>& tails, bool label_ids,
                    const cv::Mat& usable) {
  cv::Mat bgr;
  if (gray.channels() == 1) {
    cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = gray.clone();
  }
  if (!usable.empty() && usable.size() == bgr.size() && usable.type() == CV_8UC1) {
    const cv::Scalar purple(160, 0, 160);  // BGR, half-blended over the masked pixels
    cv::Mat tinted;
    cv::addWeighted(bgr, 0.5, cv::Mat(bgr.size(), CV_8UC3, purple), 0.5, 0.0, tinted);
    tinted.copyTo(bgr, usable == 0);
  }
  for (const FeatureObservation& f : frame.features) {
    const double a = std::min(1.0, (f.track_length - 1) / kLongTrackImages);
    const cv::Scalar color(255.0 * (1.0 - a), 0.0, 255.0 * a);  // BGR: blue -> red
    const auto tail = tails.find(f.id);
    if (tail != tails.end()) {
      for (std::size_t k = 1; k < tail->second.size(); ++k) {
        cv::line(bgr, tail->second[k - 1], tail->second[k], cv::Scalar(0, 255, 0), 1, cv::LINE_AA);
      }
    }
    const cv::Point2f p(static_cast<float>(f.uv.x()), static_cast<float>(f.uv.y()));
    cv::circle(bgr, p, 2, color, cv::FILLED, cv::LINE_AA);
    if (label_ids) {
      cv::putText(bgr, std::to_string(f.id), p + cv::Point2f(3.0F, -3.0F), cv::FONT_HERSHEY_PLAIN,
                  0.7, cv::Scalar(0, 255, 255), 1);
    }
  }
  return bgr;
}

}  // namespace vins::frontend
