// One raw image of the real EuRoC static clip (../shared/data), for the frontend tests.
#pragma once

#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>

namespace vins::frontend::testing {

/// cam0 image 1403715273262142976 of euroc_v101_static_clip, 8-bit gray, as stored.
inline cv::Mat real_clip_frame() {
  const std::string path = std::string(VINS_SHARED_DATA_DIR) +
                           "/euroc_v101_static_clip/mav0/cam0/data/1403715273262142976.png";
  cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (gray.empty()) throw std::runtime_error("cannot read " + path);
  return gray;
}

}  // namespace vins::frontend::testing
