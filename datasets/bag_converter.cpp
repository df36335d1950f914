#include "datasets/bag_converter.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "datasets/euroc_writer.h"
#include "datasets/input_error.h"
#include "datasets/rosbag_reader.h"

namespace vins::datasets {

namespace {

namespace fs = std::filesystem;

bool is_image_type(const std::string& type) {
  return type == "sensor_msgs/Image" || type == "sensor_msgs/CompressedImage";
}

/// The topic to convert: `wanted`, which must have one of the types `accepts` takes, or the
/// bag's only topic of such a type.
std::string choose_topic(const BagReader& bag, const std::string& wanted, const std::string& what,
                         const std::function<bool(const std::string&)>& accepts) {
  std::set<std::string> candidates;
  std::string all;
  for (const auto& [id, c] : bag.connections()) {
    if (accepts(c.type)) candidates.insert(c.topic);
  }
  for (const std::string& topic : candidates) all += (all.empty() ? "" : ", ") + topic;
  if (all.empty()) all = "none";
  if (!wanted.empty()) {
    if (candidates.count(wanted)) return wanted;
    for (const auto& [id, c] : bag.connections()) {
      if (c.topic == wanted) {
        throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                         "topic " + wanted + " is " + c.type + ", not an " + what +
                             " topic (the bag's " + what + " topics: " + all + ")");
      }
    }
    throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                     "no topic " + wanted + " (the bag's " + what + " topics: " + all + ")");
  }
  if (candidates.size() != 1) {
    throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                     candidates.empty()
                         ? "the bag has no " + what + " topic"
                         : "the bag has several " + what + " topics (" + all + "): choose one");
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

}  // namespace

BagConversion convert_bag_to_euroc(const BagConversionOptions& o) {
  BagReader bag(o.bag);
  bag.read_connections();
  BagConversion out;
  out.image_topic = choose_topic(bag, o.image_topic, "image", is_image_type);
  out.imu_topic = choose_topic(bag, o.imu_topic, "IMU",
                               [](const std::string& type) { return type == "sensor_msgs/Imu"; });

  const fs::path mav0 = fs::path(o.output_dir) / "mav0";
  for (const fs::path& dir : {mav0 / "cam0" / "data", mav0 / "imu0"}) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) {
      throw InputError(InputErrorKind::kMissingPath, dir.string(), 0,
                       "cannot create the folder: " + ec.message());
    }
  }

  std::map<std::int64_t, std::uint64_t> image_at;  // stamp -> message offset
  std::map<std::int64_t, std::uint64_t> imu_at;
  std::vector<factors::ImuSample> imu;
  std::int64_t last_image = 0, last_imu = 0;
  const auto check_stamp = [&bag](std::int64_t stamp, const BagMessage& m,
                                  const std::map<std::int64_t, std::uint64_t>& seen) {
    const std::string where = m.connection->topic + " message at byte " + std::to_string(m.offset);
    if (stamp == 0) {
      throw InputError(InputErrorKind::kTimestampOrder, bag.path(), 0,
                       where + ": its header stamp is 0 (the driver does not stamp messages)");
    }
    if (const auto first = seen.find(stamp); first != seen.end()) {
      throw InputError(InputErrorKind::kTimestampOrder, bag.path(), 0,
                       where + ": its header stamp " + std::to_string(stamp) +
                           " ns is also the stamp of the message at byte " +
                           std::to_string(first->second));
    }
  };
  bag.for_each_message([&](const BagMessage& m) {
    if (m.connection->topic == out.image_topic && is_image_type(m.connection->type)) {
      out.image_type = m.connection->type;
      std::int64_t stamp = 0;
      const cv::Mat gray = decode_gray_image(bag, m, &stamp);
      check_stamp(stamp, m, image_at);
      if (gray.cols != o.camera.width || gray.rows != o.camera.height) {
        throw InputError(
            InputErrorKind::kImageSize, bag.path(), 0,
            m.connection->topic + " message at byte " + std::to_string(m.offset) + ": image is " +
                std::to_string(gray.cols) + "x" + std::to_string(gray.rows) + ", the camera " +
                std::to_string(o.camera.width) + "x" + std::to_string(o.camera.height));
      }
      if (stamp < last_image) ++out.reordered;
      last_image = std::max(last_image, stamp);
      image_at[stamp] = m.offset;
      write_png((mav0 / "cam0" / "data" / (std::to_string(stamp) + ".png")).string(), gray,
                o.png_compression);
    } else if (m.connection->topic == out.imu_topic && m.connection->type == "sensor_msgs/Imu") {
      const factors::ImuSample s = decode_imu(bag, m);
      check_stamp(s.t_ns, m, imu_at);
      if (s.t_ns < last_imu) ++out.reordered;
      last_imu = std::max(last_imu, s.t_ns);
      imu_at[s.t_ns] = m.offset;
      imu.push_back(s);
    }
  });
  out.cut_at = bag.cut_at();
  if (image_at.size() < 2 || imu.size() < 2) {
    throw InputError(InputErrorKind::kNoData, bag.path(), 0,
                     "needs at least two images and two IMU samples (" + out.image_topic + ": " +
                         std::to_string(image_at.size()) + ", " + out.imu_topic + ": " +
                         std::to_string(imu.size()) + ")");
  }
  std::sort(imu.begin(), imu.end(), [](const factors::ImuSample& a, const factors::ImuSample& b) {
    return a.t_ns < b.t_ns;
  });
  std::vector<std::int64_t> stamps, imu_stamps;
  for (const auto& [stamp, offset] : image_at) stamps.push_back(stamp);
  for (const auto& s : imu) imu_stamps.push_back(s.t_ns);

  out.images = stamps.size();
  out.imu_samples = imu.size();
  out.first_ns = stamps.front();
  out.last_ns = stamps.back();
  out.image_rate_hz = rate_hz(stamps);
  out.imu_rate_hz = rate_hz(imu_stamps);
  write_image_list((mav0 / "cam0" / "data.csv").string(), stamps);
  write_imu_csv((mav0 / "imu0" / "data.csv").string(), imu);
  write_camera_sensor_yaml((mav0 / "cam0" / "sensor.yaml").string(), o.camera, o.T_b_c,
                           out.image_rate_hz,
                           "vins bag-to-euroc from " + out.image_topic + " in " + o.bag);
  write_imu_sensor_yaml((mav0 / "imu0" / "sensor.yaml").string(), o.noise, out.imu_rate_hz,
                        "vins bag-to-euroc from " + out.imu_topic + " in " + o.bag);
  return out;
}

}  // namespace vins::datasets
