// The messages of a ROS recording, whatever its container: a ROS 1 bag (rosbag_reader.h) or a
// ROS 2 bag in MCAP (mcap_reader.h) or SQLite (sqlite_bag_reader.h) storage. This file owns what
// they share: the topic and message a reader hands out, the interface the converter reads them
// through, and the decoding of the three sensor_msgs types a visual-inertial recording has, in
// ROS 1 serialization and in ROS 2's CDR. Every problem is an InputError naming the file and
// where in it the message is.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "factors/imu_types.h"

namespace vins::datasets {

/// A topic with its message type as recorded (sensor_msgs/Imu in ROS 1, sensor_msgs/msg/Imu in
/// ROS 2) and the serialization of its messages: "ros1" or "cdr" (anything else is not decoded).
struct RosTopic {
  std::string name;
  std::string type;
  std::string encoding;
};

/// One message: its topic, the recorder's receive time and the serialized bytes, valid during
/// the visit only.
struct RosMessage {
  const RosTopic* topic = nullptr;
  std::int64_t receive_ns = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  /// Where the message is, to complete "message ...": "at byte N" (of its record, or of its
  /// chunk when that is compressed) or "with id N" (a SQLite row).
  std::string where;
};

/// The type without ROS 2's "/msg/" level: sensor_msgs/msg/Imu -> sensor_msgs/Imu.
std::string ros1_type_name(const std::string& type);

/// A recording read message by message, in file order.
class RosRecording {
 public:
  virtual ~RosRecording() = default;
  /// The file (or bag folder) as the user named it: the start of every error message.
  virtual const std::string& path() const = 0;
  /// Every topic of the recording.
  virtual std::vector<RosTopic> topics() = 0;
  /// Calls `visit` for every message; throws InputError for a damaged record.
  virtual void for_each_message(const std::function<void(const RosMessage&)>& visit) = 0;
  /// After for_each_message on a recording that was stopped while it was written: the byte of
  /// the cut record it ended in (its messages are lost); nullopt when it ended cleanly.
  virtual std::optional<std::uint64_t> cut_at() const { return std::nullopt; }
};

/// The recording at `path`, by its content: a ROS 1 bag, an MCAP file, a rosbag2 SQLite
/// database, or a rosbag2 folder (its .mcap or .db3 files in order). Throws InputError for a
/// missing path or another kind of file.
std::unique_ptr<RosRecording> open_ros_recording(const std::string& path);

/// rosbag2's compression_mode message stores each message as a zstd frame: when `m`'s data is
/// one, it is decompressed into *buffer and `m` points there. Throws InputError naming `path`
/// when the frame does not decompress.
void inflate_message(const std::string& path, RosMessage* m, std::vector<std::uint8_t>* buffer);

/// A pose message's stamp and pose (of its child frame, or of the pose's frame, in its
/// header's frame).
struct RosPose {
  std::int64_t t_ns = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  /// False for what a tracker publishes when it has lost the body: a position not finite, an
  /// orientation whose norm is not 1 (within 1e-2), e.g. all zeros.
  bool valid = true;
};

/// The types decode_pose reads: geometry_msgs PoseStamped, PoseWithCovarianceStamped and
/// TransformStamped, nav_msgs/Odometry (ROS 1 or ROS 2 names).
bool is_pose_type(const std::string& type);

/// A pose message (is_pose_type) at its header stamp; its orientation normalized when valid.
/// Throws InputError for a message too short.
RosPose decode_pose(const std::string& path, const RosMessage& message);

/// sensor_msgs/Imu: angular velocity and linear acceleration at the header stamp. Throws
/// InputError (naming the file and the message) for a message that is too short.
factors::ImuSample decode_imu(const std::string& path, const RosMessage& message);

/// sensor_msgs/Image (mono8, 8UC1, rgb8, bgr8, rgba8, bgra8, the four 8-bit Bayer patterns,
/// yuv422 (UYVY) and yuv422_yuy2) or sensor_msgs/CompressedImage (any format OpenCV decodes)
/// as an 8-bit gray image; *stamp_ns receives the header stamp. Throws InputError for other
/// encodings (16-bit), a truncated or undecodable image.
cv::Mat decode_gray_image(const std::string& path, const RosMessage& message,
                          std::int64_t* stamp_ns);

}  // namespace vins::datasets
