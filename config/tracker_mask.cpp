// tracker.mask: the image file of the pixels where no feature is tracked, checked against the
// camera and turned into the tracker's usable pixels.
#include <fstream>
#include <iterator>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "config/config.h"
#include "config/config_error.h"
#include "datasets/image_check.h"

namespace vins::config {
namespace {

/// Gray levels at or above this count as white (JPEG masks are not exactly 0 and 255).
constexpr int kWhiteLevel = 128;
/// A colour image is read as gray when its channels differ by no more than this (a gray
/// mask saved as RGB, JPEG chroma noise).
constexpr int kMaxChannelSpread = 16;

std::string depth_name(int depth) {
  switch (depth) {
    case CV_8S:
      return "8-bit signed";
    case CV_16U:
    case CV_16S:
      return "16-bit";
    case CV_32S:
    case CV_32F:
      return "32-bit";
    case CV_64F:
      return "64-bit";
    default:
      return "depth code " + std::to_string(depth);
  }
}

}  // namespace

cv::Mat tracker_usable_pixels(const Config& config, int width, int height) {
  const TrackerMask& mask = config.tracker_mask;
  if (mask.file.empty()) return cv::Mat();
  const std::string key =
      mask.line > 0 ? "tracker.mask (line " + std::to_string(mask.line) + ")" : "tracker.mask";
  const auto fail = [&mask, &key](const std::string& message) {
    throw ConfigError(mask.origin, key, mask.file + ": " + message);
  };
  // A damaged PNG or JPEG is named before OpenCV's decoders print lines of their own on it.
  {
    std::ifstream in(mask.file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
    const bool png = bytes.rfind("\x89PNG", 0) == 0;
    const bool jpeg = bytes.rfind("\xFF\xD8", 0) == 0;
    const std::string damage = png    ? datasets::png_damage(data, bytes.size())
                               : jpeg ? datasets::jpeg_damage(data, bytes.size())
                                      : std::string();
    if (!damage.empty()) fail("cannot be read: " + damage);
  }
  cv::Mat image;
  try {
    image = cv::imread(mask.file, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) fail("not an image OpenCV can read (PNG, JPEG, BMP, ...)");
  if (image.depth() != CV_8U) fail("is a " + depth_name(image.depth()) + " image: expected 8-bit");
  if (image.channels() == 4) fail("has an alpha channel: save the mask as a gray image");
  if (image.channels() == 3) {
    cv::Mat channels[3];
    cv::split(image, channels);
    cv::Mat spread = cv::max(cv::max(channels[0], channels[1]), channels[2]) -
                     cv::min(cv::min(channels[0], channels[1]), channels[2]);
    double max_spread = 0.0;
    cv::minMaxLoc(spread, nullptr, &max_spread);
    if (max_spread > kMaxChannelSpread) {
      fail("is in colour: expected a black and white image");
    }
    cv::Mat gray;
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
    image = gray;
  } else if (image.channels() != 1) {
    fail("has " + std::to_string(image.channels()) + " channels: expected a gray image");
  }
  if (image.cols != width || image.rows != height) {
    fail("is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
         " px but the camera is " + std::to_string(width) + "x" + std::to_string(height) + " px");
  }
  cv::Mat usable;
  const bool ignore_white = mask.ignores == MaskIgnores::kWhite;
  cv::threshold(image, usable, kWhiteLevel - 1, 255,
                ignore_white ? cv::THRESH_BINARY_INV : cv::THRESH_BINARY);
  // All ignored or none: most likely the other polarity, or a mask of 0 and 1.
  const int used = cv::countNonZero(usable);
  if (used == 0 || used == static_cast<int>(usable.total())) {
    const bool all_white = (used == 0) == ignore_white;
    fail(std::string(used == 0 ? "leaves no pixel to track" : "hides no pixel") +
         ": every pixel is " + (all_white ? "white (128 or above)" : "black (below 128)") +
         " and tracker.mask_ignores is " + (ignore_white ? "white" : "black") +
         (all_white ? "" : "; a mask of 0 and 1 must be scaled to 0 and 255"));
  }
  return usable;
}

}  // namespace vins::config
