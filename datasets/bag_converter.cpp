#include "datasets/bag_converter.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "datasets/euroc_writer.h"
#include "datasets/input_error.h"
#include "datasets/ros_message.h"
#include "datasets/trajectory_io.h"

namespace vins::datasets {

namespace {

namespace fs = std::filesystem;

bool is_image_type(const std::string& type) {
  const std::string t = ros1_type_name(type);
  return t == "sensor_msgs/Image" || t == "sensor_msgs/CompressedImage";
}

bool is_imu_type(const std::string& type) { return ros1_type_name(type) == "sensor_msgs/Imu"; }

/// The topic to convert: `wanted`, which must have one of the types `accepts` takes, or the
/// bag's only topic of such a type.
std::string choose_topic(const RosRecording& bag, const std::vector<RosTopic>& topics,
                         const std::string& wanted, const std::string& what,
                         const std::function<bool(const std::string&)>& accepts) {
  std::set<std::string> candidates;
  std::string all;
  for (const RosTopic& c : topics) {
    if (accepts(c.type)) candidates.insert(c.name);
  }
  for (const std::string& topic : candidates) all += (all.empty() ? "" : ", ") + topic;
  if (all.empty()) all = "none";
  if (!wanted.empty()) {
    if (candidates.count(wanted)) return wanted;
    for (const RosTopic& c : topics) {
      if (c.name == wanted) {
        throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                         "topic " + wanted + " is " + c.type + ", not " +
                             (what == "pose" ? "a " : "an ") + what + " topic (the bag's " + what +
                             " topics: " + all + ")");
      }
    }
    throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                     "no topic " + wanted + " (the bag's " + what + " topics: " + all + ")");
  }
  if (candidates.size() != 1) {
    throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                     candidates.empty()
                         ? "the bag has no " + what + " topic"
                         : "the bag has several " + what + " topics (" + all + "): choose one" +
                               (what == "IMU" ? " (or an accelerometer and a gyroscope topic, for "
                                                "an IMU published as two)"
                                              : ""));
  }
  return *candidates.begin();
}

/// The median spacing of sorted stamps as a rate [Hz].
double rate_hz(std::vector<std::int64_t> stamps) {
  std::vector<std::int64_t> dt;
  for (std::size_t i = 1; i < stamps.size(); ++i) dt.push_back(stamps[i] - stamps[i - 1]);
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  return 1e9 / static_cast<double>(dt[dt.size() / 2]);
}

/// The gyroscope samples (sorted) with the acceleration (sorted) interpolated linearly at their
/// stamps, those before the first or after the last acceleration left out (counted in
/// *outside). An acceleration gap over ten median spacings throws: the samples in it would be
/// invented.
std::vector<factors::ImuSample> interpolate_acceleration(
    const std::string& bag, const std::string& accel_topic,
    const std::vector<factors::ImuSample>& accel, double accel_rate_hz,
    const std::vector<factors::ImuSample>& gyro, std::size_t* outside) {
  const double max_gap_s = 10.0 / accel_rate_hz;
  std::vector<factors::ImuSample> out;
  std::size_t j = 0;  // accel[j].t_ns <= t <= accel[j + 1].t_ns
  for (factors::ImuSample s : gyro) {
    if (s.t_ns < accel.front().t_ns || s.t_ns > accel.back().t_ns) {
      ++*outside;
      continue;
    }
    while (j + 2 < accel.size() && accel[j + 1].t_ns < s.t_ns) ++j;
    const factors::ImuSample& a = accel[j];
    const factors::ImuSample& b = accel[j + 1];
    const double gap_s = static_cast<double>(b.t_ns - a.t_ns) * 1e-9;
    if (gap_s > max_gap_s) {
      char why[200];
      std::snprintf(why, sizeof(why),
                    "has no sample for %.3f s after %.9f s (its median spacing is %.4f s): the "
                    "acceleration cannot be interpolated there",
                    gap_s, static_cast<double>(a.t_ns) * 1e-9, 1.0 / accel_rate_hz);
      throw InputError(InputErrorKind::kImuGap, bag, 0,
                       "accelerometer topic " + accel_topic + " " + why);
    }
    const double w = static_cast<double>(s.t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    s.acc = (1.0 - w) * a.acc + w * b.acc;
    out.push_back(s);
  }
  return out;
}

/// The folder a conversion writes into, OUTPUT/bag-to-euroc.partial: its mav0/ and
/// groundtruth.tum are moved into OUTPUT when the conversion succeeds, and it is removed when the
/// conversion fails, so that OUTPUT never holds a half-converted dataset (nor, after a failed
/// conversion into a folder of stale files, a mix). One left by a killed conversion is removed.
class PartialOutput {
 public:
  explicit PartialOutput(const fs::path& output) : output_(output), dir_(output / kName) {
    std::error_code ec;
    if (fs::exists(output, ec) && !fs::is_directory(output, ec)) {
      throw InputError(InputErrorKind::kMissingPath, output.string(), 0, "not a folder");
    }
    for (const char* name : {"mav0", "groundtruth.tum"}) {
      // symlink_status: a dangling link is there too (the final move would fail on it).
      if (fs::exists(fs::symlink_status(output / name, ec))) {
        throw InputError(InputErrorKind::kMissingPath, (output / name).string(), 0,
                         "already exists: bag-to-euroc writes a new dataset (give another "
                         "--output, or remove it)");
      }
    }
    // The folders this conversion creates, outermost first, to remove again if it fails.
    for (fs::path p = output; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
      created_.insert(created_.begin(), p);
      if (p == p.parent_path()) break;
    }
    fs::remove_all(dir_, ec);
    if (ec) {
      throw InputError(InputErrorKind::kMissingPath, dir_.string(), 0,
                       "cannot remove what an earlier conversion left: " + ec.message());
    }
    for (const fs::path& d : {dir_ / "mav0" / "cam0" / "data", dir_ / "mav0" / "imu0"}) {
      fs::create_directories(d, ec);
      if (ec) {
        throw InputError(InputErrorKind::kMissingPath, d.string(), 0,
                         "cannot create the folder: " + ec.message());
      }
    }
  }
  PartialOutput(const PartialOutput&) = delete;
  PartialOutput& operator=(const PartialOutput&) = delete;
  ~PartialOutput() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
    if (committed_) return;
    for (auto p = created_.rbegin(); p != created_.rend(); ++p) fs::remove(*p, ec);  // if empty
  }

  const fs::path& dir() const { return dir_; }

  /// Moves what was written into OUTPUT.
  void commit() {
    committed_ = true;
    for (const char* name : {"mav0", "groundtruth.tum"}) {
      std::error_code ec;
      if (!fs::exists(dir_ / name, ec)) continue;
      fs::rename(dir_ / name, output_ / name, ec);
      if (ec) {
        throw InputError(
            InputErrorKind::kMissingPath, (output_ / name).string(), 0,
            "cannot move the converted " + std::string(name) + " there: " + ec.message());
      }
    }
  }

 private:
  static constexpr const char* kName = "bag-to-euroc.partial";
  fs::path output_, dir_;
  std::vector<fs::path> created_;
  bool committed_ = false;
};

}  // namespace

BagConversion convert_bag_to_euroc(const BagConversionOptions& o) {
  const std::unique_ptr<RosRecording> recording = open_ros_recording(o.bag);
  RosRecording& bag = *recording;
  const std::vector<RosTopic> topics = bag.topics();
  BagConversion out;
  out.image_topic = choose_topic(bag, topics, o.image_topic, "image", is_image_type);
  const bool split_imu = !o.accel_topic.empty() || !o.gyro_topic.empty();
  if (split_imu) {
    if (o.accel_topic.empty() || o.gyro_topic.empty() || !o.imu_topic.empty() ||
        o.accel_topic == o.gyro_topic) {
      throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                       "an IMU published apart needs an accelerometer topic and a different "
                       "gyroscope topic, and no IMU topic");
    }
    out.accel_topic = choose_topic(bag, topics, o.accel_topic, "IMU", is_imu_type);
    out.imu_topic = choose_topic(bag, topics, o.gyro_topic, "IMU", is_imu_type);
  } else {
    out.imu_topic = choose_topic(bag, topics, o.imu_topic, "IMU", is_imu_type);
  }
  std::string groundtruth_topic;
  if (!o.groundtruth_topic.empty()) {
    groundtruth_topic = choose_topic(bag, topics, o.groundtruth_topic, "pose", is_pose_type);
  }
  for (const RosTopic& t : topics) {
    if (t.name == out.imu_topic) out.imu_type = t.type;
    if (t.name == groundtruth_topic) out.groundtruth_type = t.type;
  }

  PartialOutput partial(o.output_dir);
  const fs::path mav0 = partial.dir() / "mav0";

  std::map<std::int64_t, std::string> image_at;  // stamp -> where the message is
  std::map<std::int64_t, std::string> imu_at, accel_at, pose_at;
  std::vector<factors::ImuSample> imu, accel;
  std::vector<RosPose> poses;
  std::int64_t last_image = 0, last_imu = 0;
  const auto check_stamp = [&bag](std::int64_t stamp, const RosMessage& m,
                                  const std::map<std::int64_t, std::string>& seen) {
    const std::string where = m.topic->name + " message " + m.where;
    if (stamp == 0) {
      throw InputError(InputErrorKind::kTimestampOrder, bag.path(), 0,
                       where + ": its header stamp is 0 (the driver does not stamp messages)");
    }
    if (const auto first = seen.find(stamp); first != seen.end()) {
      throw InputError(InputErrorKind::kTimestampOrder, bag.path(), 0,
                       where + ": its header stamp " + std::to_string(stamp) +
                           " ns is also the stamp of the message " + first->second);
    }
  };
  bag.for_each_message([&](const RosMessage& m) {
    if (m.topic->name == out.image_topic && is_image_type(m.topic->type)) {
      out.image_type = m.topic->type;
      std::int64_t stamp = 0;
      const cv::Mat gray = decode_gray_image(bag.path(), m, &stamp);
      check_stamp(stamp, m, image_at);
      if (gray.cols != o.camera.width || gray.rows != o.camera.height) {
        throw InputError(InputErrorKind::kImageSize, bag.path(), 0,
                         m.topic->name + " message " + m.where + ": image is " +
                             std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                             ", the camera " + std::to_string(o.camera.width) + "x" +
                             std::to_string(o.camera.height));
      }
      if (stamp < last_image) ++out.reordered;
      last_image = std::max(last_image, stamp);
      image_at[stamp] = m.where;
      write_png((mav0 / "cam0" / "data" / (std::to_string(stamp) + ".png")).string(), gray,
                o.png_compression);
    } else if (m.topic->name == groundtruth_topic && is_pose_type(m.topic->type)) {
      const RosPose pose = decode_pose(bag.path(), m);
      if (!pose.valid) {
        ++out.groundtruth_invalid;
        return;
      }
      check_stamp(pose.t_ns, m, pose_at);
      pose_at[pose.t_ns] = m.where;
      poses.push_back(pose);
    } else if (split_imu && m.topic->name == out.accel_topic && is_imu_type(m.topic->type)) {
      const factors::ImuSample s = decode_imu(bag.path(), m);
      check_stamp(s.t_ns, m, accel_at);
      accel_at[s.t_ns] = m.where;
      accel.push_back(s);
    } else if (m.topic->name == out.imu_topic && is_imu_type(m.topic->type)) {
      const factors::ImuSample s = decode_imu(bag.path(), m);
      check_stamp(s.t_ns, m, imu_at);
      if (s.t_ns < last_imu) ++out.reordered;
      last_imu = std::max(last_imu, s.t_ns);
      imu_at[s.t_ns] = m.where;
      imu.push_back(s);
    }
  });
  out.cut_at = bag.cut_at();
  const auto by_stamp = [](const factors::ImuSample& a, const factors::ImuSample& b) {
    return a.t_ns < b.t_ns;
  };
  std::sort(imu.begin(), imu.end(), by_stamp);
  if (split_imu) {
    if (accel.size() < 2) {
      throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                       "needs at least two acceleration samples (" + out.accel_topic + ": " +
                           std::to_string(accel.size()) + ")");
    }
    std::sort(accel.begin(), accel.end(), by_stamp);
    std::vector<std::int64_t> accel_stamps;
    for (const auto& s : accel) accel_stamps.push_back(s.t_ns);
    out.accel_samples = accel.size();
    out.accel_rate_hz = rate_hz(accel_stamps);
    imu = interpolate_acceleration(bag.path(), out.accel_topic, accel, out.accel_rate_hz, imu,
                                   &out.gyro_outside_accel);
  }
  if (image_at.size() < 2 || imu.size() < 2) {
    throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                     "needs at least two images and two IMU samples (" + out.image_topic + ": " +
                         std::to_string(image_at.size()) + ", " + out.imu_topic + ": " +
                         std::to_string(imu.size()) + ")");
  }
  if (!groundtruth_topic.empty() && poses.size() < 2) {
    throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                     "needs at least two valid poses on " + groundtruth_topic + " (" +
                         std::to_string(poses.size()) + ", and " +
                         std::to_string(out.groundtruth_invalid) + " left out)");
  }
  std::vector<std::int64_t> stamps, imu_stamps;
  for (const auto& [stamp, where] : image_at) stamps.push_back(stamp);
  for (const auto& s : imu) imu_stamps.push_back(s.t_ns);

  out.images = stamps.size();
  out.imu_samples = imu.size();
  out.first_ns = stamps.front();
  out.last_ns = stamps.back();
  out.image_rate_hz = rate_hz(stamps);
  out.imu_rate_hz = rate_hz(imu_stamps);
  write_image_list((mav0 / "cam0" / "data.csv").string(), stamps);
  write_imu_csv((mav0 / "imu0" / "data.csv").string(), imu);
  if (!groundtruth_topic.empty()) {
    std::sort(poses.begin(), poses.end(),
              [](const RosPose& a, const RosPose& b) { return a.t_ns < b.t_ns; });
    TumWriter tum((partial.dir() / "groundtruth.tum").string());
    std::vector<std::int64_t> pose_stamps;
    for (const RosPose& pose : poses) {
      tum.write(pose.t_ns, pose.p, pose.q);
      pose_stamps.push_back(pose.t_ns);
    }
    out.groundtruth_poses = poses.size();
    out.groundtruth_rate_hz = rate_hz(pose_stamps);
  }
  write_camera_sensor_yaml((mav0 / "cam0" / "sensor.yaml").string(), o.camera, o.T_b_c,
                           out.image_rate_hz,
                           "vins bag-to-euroc from " + out.image_topic + " in " + o.bag);
  write_imu_sensor_yaml(
      (mav0 / "imu0" / "sensor.yaml").string(), o.noise, out.imu_rate_hz,
      "vins bag-to-euroc from " + out.imu_topic +
          (split_imu ? " and " + out.accel_topic + " (the acceleration interpolated at its stamps)"
                     : "") +
          " in " + o.bag);
  partial.commit();
  return out;
}

}  // namespace vins::datasets
