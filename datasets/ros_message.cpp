#include "datasets/ros_message.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/decompress.h"
#include "datasets/input_error.h"
#include "datasets/png_gray.h"

namespace vins::datasets {

namespace {

/// Reads the fields of a serialized message, failing past its end. ROS 1 packs the fields
/// little-endian without padding; ROS 2's CDR starts with a 4-byte encapsulation header and
/// aligns each primitive to its size (at most 8 in plain CDR, 4 in XCDR2) from the end of that
/// header, and its strings count their terminating NUL.
class MessageCursor {
 public:
  MessageCursor(const std::string& path, const RosMessage& m) : path_(path), m_(m) {
    if (m.topic->encoding == "cdr") {
      cdr_ = true;
      need(4);
      const unsigned representation = (static_cast<unsigned>(m.data[0]) << 8) | m.data[1];
      if (representation == 0x0001) {
        max_align_ = 8;
      } else if (representation == 0x0007) {
        max_align_ = 4;
      } else {
        char hex[8];
        std::snprintf(hex, sizeof(hex), "0x%04x", representation);
        fail(std::string("CDR representation ") + hex +
             " is not read (little-endian CDR or XCDR2 is)");
      }
      at_ = origin_ = 4;
    } else if (m.topic->encoding != "ros1") {
      fail("message encoding '" + m.topic->encoding + "' is not read (ros1 or cdr is)");
    }
  }
  std::uint32_t u32() {
    align(4);
    need(4);
    std::uint32_t v = 0;
    std::memcpy(&v, m_.data + at_, 4);  // little-endian hosts only (x86-64, arm64)
    at_ += 4;
    return v;
  }
  std::uint8_t u8() {
    need(1);
    return m_.data[at_++];
  }
  double f64() {
    align(8);
    need(8);
    double v = 0.0;
    std::memcpy(&v, m_.data + at_, 8);
    at_ += 8;
    return v;
  }
  std::string string() {
    const std::uint32_t n = u32();
    need(n);
    std::size_t length = n;
    if (cdr_ && n > 0) {
      if (m_.data[at_ + n - 1] != 0) fail("a string without its terminating NUL");
      --length;
    }
    std::string s(reinterpret_cast<const char*>(m_.data + at_), length);
    at_ += n;
    return s;
  }
  /// A uint8[] field: its length and the bytes in place.
  std::pair<const std::uint8_t*, std::size_t> bytes() {
    const std::uint32_t n = u32();
    need(n);
    const std::uint8_t* p = m_.data + at_;
    at_ += n;
    return {p, n};
  }
  /// std_msgs/Header (ROS 1: seq, stamp, frame_id; ROS 2: stamp, frame_id); returns the stamp
  /// [ns].
  std::int64_t header() {
    if (!cdr_) u32();  // seq
    const std::uint32_t sec = u32();
    const std::uint32_t nsec = u32();
    string();  // frame_id
    if (nsec >= 1000000000u) fail("header stamp nanoseconds " + std::to_string(nsec) + " >= 1e9");
    // ROS 2's seconds are signed.
    if (cdr_ && sec >= 0x80000000u) fail("header stamp before 1970 (negative seconds)");
    return static_cast<std::int64_t>(sec) * 1000000000 + nsec;
  }
  [[noreturn]] void fail(const std::string& why) const {
    throw InputError(
        InputErrorKind::kMalformedRow, path_, 0,
        m_.topic->type + " message " + m_.where + " on " + m_.topic->name + ": " + why);
  }

 private:
  void align(std::size_t n) {
    if (!cdr_) return;
    const std::size_t a = std::min(n, max_align_);
    at_ = origin_ + (at_ - origin_ + a - 1) / a * a;
  }
  void need(std::size_t n) const {
    if (at_ > m_.size || n > m_.size - at_) {
      fail("shorter than its fields (" + std::to_string(m_.size) + " bytes)");
    }
  }
  const std::string& path_;
  const RosMessage& m_;
  bool cdr_ = false;
  std::size_t max_align_ = 1;
  std::size_t origin_ = 0;
  std::size_t at_ = 0;
};

}  // namespace

std::string ros1_type_name(const std::string& type) {
  const auto at = type.find("/msg/");
  return at == std::string::npos ? type : type.substr(0, at) + type.substr(at + 4);
}

void inflate_message(const std::string& path, RosMessage* m, std::vector<std::uint8_t>* buffer) {
  if (!is_zstd_frame(m->data, m->size)) return;
  const std::string error = decompress_zstd(m->data, m->size, SIZE_MAX, buffer);
  if (!error.empty()) {
    throw InputError(InputErrorKind::kMalformedRow, path, 0,
                     m->topic->name + " message " + m->where + ": compressed with zstd, " + error);
  }
  m->data = buffer->data();
  m->size = buffer->size();
}

bool is_pose_type(const std::string& type) {
  const std::string t = ros1_type_name(type);
  return t == "geometry_msgs/PoseStamped" || t == "geometry_msgs/PoseWithCovarianceStamped" ||
         t == "geometry_msgs/TransformStamped" || t == "nav_msgs/Odometry";
}

RosPose decode_pose(const std::string& path, const RosMessage& message) {
  MessageCursor c(path, message);
  const std::string type = ros1_type_name(message.topic->type);
  RosPose pose;
  pose.t_ns = c.header();
  if (type == "geometry_msgs/TransformStamped" || type == "nav_msgs/Odometry") {
    c.string();  // child_frame_id
  }
  for (int i = 0; i < 3; ++i) pose.p[i] = c.f64();
  double xyzw[4];
  for (double& v : xyzw) v = c.f64();
  const Eigen::Quaterniond q(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
  pose.valid = pose.p.allFinite() && std::isfinite(q.norm()) && std::abs(q.norm() - 1.0) <= 1e-2;
  if (!pose.valid) return pose;
  pose.q = q.normalized();
  return pose;
}

factors::ImuSample decode_imu(const std::string& path, const RosMessage& message) {
  MessageCursor c(path, message);
  factors::ImuSample s;
  s.t_ns = c.header();
  for (int i = 0; i < 4 + 9; ++i) c.f64();  // orientation, its covariance
  for (int i = 0; i < 3; ++i) s.gyr[i] = c.f64();
  for (int i = 0; i < 9; ++i) c.f64();
  for (int i = 0; i < 3; ++i) s.acc[i] = c.f64();
  for (int i = 0; i < 9; ++i) c.f64();
  return s;
}

cv::Mat decode_gray_image(const std::string& path, const RosMessage& message,
                          std::int64_t* stamp_ns) {
  MessageCursor c(path, message);
  *stamp_ns = c.header();
  if (ros1_type_name(message.topic->type) == "sensor_msgs/CompressedImage") {
    const std::string format = c.string();
    const auto [p, n] = c.bytes();
    if (n == 0) c.fail("the " + format + " image is empty");
    cv::Mat gray;
    GrayPngDecoder png;
    if (png.decode(p, n, &gray)) return gray;
    if (!png.damage().empty()) c.fail("the " + format + " image: " + png.damage());
    const cv::Mat encoded(1, static_cast<int>(n), CV_8UC1, const_cast<std::uint8_t*>(p));
    try {
      gray = cv::imdecode(encoded, cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception&) {
      gray.release();  // OpenCV's decoders throw on some damaged data: as undecodable
    }
    if (gray.empty()) c.fail("the " + format + " image does not decode");
    return gray;
  }
  const std::uint32_t height = c.u32();
  const std::uint32_t width = c.u32();
  const std::string encoding = c.string();
  c.u8();  // is_bigendian: irrelevant for 8-bit channels
  const std::uint32_t step = c.u32();
  const auto [p, n] = c.bytes();
  const std::map<std::string, std::pair<int, int>> encodings = {
      // channels, cv::cvtColor code to gray (-1: already gray). OpenCV names a Bayer pattern by
      // the second row's second and third pixels: ROS's rggb is OpenCV's BG. ROS's yuv422 is
      // UYVY and yuv422_yuy2 YUYV, the names newer sensor_msgs give by their fourcc.
      {"mono8", {1, -1}},
      {"8UC1", {1, -1}},
      {"rgb8", {3, cv::COLOR_RGB2GRAY}},
      {"bgr8", {3, cv::COLOR_BGR2GRAY}},
      {"rgba8", {4, cv::COLOR_RGBA2GRAY}},
      {"bgra8", {4, cv::COLOR_BGRA2GRAY}},
      {"bayer_rggb8", {1, cv::COLOR_BayerBG2GRAY}},
      {"bayer_bggr8", {1, cv::COLOR_BayerRG2GRAY}},
      {"bayer_gbrg8", {1, cv::COLOR_BayerGR2GRAY}},
      {"bayer_grbg8", {1, cv::COLOR_BayerGB2GRAY}},
      {"yuv422", {2, cv::COLOR_YUV2GRAY_UYVY}},
      {"uyvy", {2, cv::COLOR_YUV2GRAY_UYVY}},
      {"yuv422_yuy2", {2, cv::COLOR_YUV2GRAY_YUY2}},
      {"yuyv", {2, cv::COLOR_YUV2GRAY_YUY2}}};
  const auto e = encodings.find(encoding);
  if (e == encodings.end()) {
    c.fail("encoding '" + encoding +
           "' is not supported (mono8, 8UC1, rgb8, bgr8, rgba8, bgra8, bayer_rggb8, bayer_bggr8, "
           "bayer_gbrg8, bayer_grbg8, yuv422 or uyvy, yuv422_yuy2 or yuyv, or a CompressedImage)");
  }
  const int channels = e->second.first;
  if (width == 0 || height == 0 || width > 20000 || height > 20000 ||
      step < width * static_cast<std::uint32_t>(channels) ||
      static_cast<std::uint64_t>(step) * height > n) {
    c.fail(std::to_string(width) + "x" + std::to_string(height) + " " + encoding + " with step " +
           std::to_string(step) + " does not fit its " + std::to_string(n) + " bytes of data");
  }
  if (channels == 2 && width % 2 != 0) {
    c.fail(encoding + " with an odd width (" + std::to_string(width) +
           "): its pixels come in pairs");
  }
  const cv::Mat view(static_cast<int>(height), static_cast<int>(width), CV_8UC(channels),
                     const_cast<std::uint8_t*>(p), step);
  cv::Mat gray;
  if (e->second.second < 0) {
    gray = view.clone();
  } else {
    cv::cvtColor(view, gray, e->second.second);
  }
  return gray;
}

}  // namespace vins::datasets
