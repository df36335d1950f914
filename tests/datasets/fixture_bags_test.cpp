// Bags written by the reference implementations (ROS 1's rosbag library, Foxglove's MCAP and
// CDR libraries; tests/datasets/fixtures/README.md) read back to the values their scripts wrote.
#include <gtest/gtest.h>

#include <string>

#include "datasets/bag_converter.h"
#include "datasets/euroc_fixture.h"
#include "datasets/euroc_reader.h"
#include "datasets/fixture_content.h"
#include "datasets/ros_message.h"

namespace vins::datasets {
namespace {

namespace fixture = vins::test::fixture;

std::string fixture_path(const std::string& name) {
  return std::string(VINS_SOURCE_DIR) + "/tests/datasets/fixtures/" + name;
}

class FixtureBag : public ::testing::TestWithParam<std::string> {};

TEST_P(FixtureBag, HoldsWhatItsWriterWrote) {
  const std::string path = fixture_path(GetParam());
  const std::unique_ptr<RosRecording> bag = open_ros_recording(path);
  const bool ros2 = GetParam().find(".mcap") != std::string::npos;
  int images = 0, samples = 0;
  for (const RosTopic& t : bag->topics()) {
    if (t.name == "/cam0/image_raw") {
      EXPECT_EQ(t.type, ros2 ? "sensor_msgs/msg/Image" : "sensor_msgs/Image");
    } else {
      EXPECT_EQ(t.name, "/imu0");
      EXPECT_EQ(t.type, ros2 ? "sensor_msgs/msg/Imu" : "sensor_msgs/Imu");
    }
    EXPECT_EQ(t.encoding, ros2 ? "cdr" : "ros1");
  }
  EXPECT_EQ(bag->topics().size(), 2u);
  bag->for_each_message([&](const RosMessage& m) {
    if (m.topic->name == "/cam0/image_raw") {
      std::int64_t stamp = 0;
      const cv::Mat gray = decode_gray_image(path, m, &stamp);
      ASSERT_LT(images, fixture::kImages);
      EXPECT_EQ(stamp, fixture::image_stamp(images));
      EXPECT_EQ(m.receive_ns, stamp + fixture::kReceiveDelayNs);
      EXPECT_EQ(cv::norm(gray, fixture::image(images), cv::NORM_INF), 0.0) << images;
      ++images;
    } else {
      const factors::ImuSample s = decode_imu(path, m);
      ASSERT_LT(samples, fixture::kImuSamples);
      EXPECT_EQ(s.t_ns, fixture::imu_stamp(samples));
      EXPECT_EQ(m.receive_ns, s.t_ns + fixture::kReceiveDelayNs);
      EXPECT_EQ(s.gyr, fixture::gyr(samples)) << samples;
      EXPECT_EQ(s.acc, fixture::acc(samples)) << samples;
      ++samples;
    }
  });
  EXPECT_EQ(images, fixture::kImages);
  EXPECT_EQ(samples, fixture::kImuSamples);
  EXPECT_FALSE(bag->cut_at());
}

INSTANTIATE_TEST_SUITE_P(RealWriters, FixtureBag,
                         ::testing::Values("rosbag_plain.bag", "rosbag_bz2.bag", "rosbag_lz4.bag",
                                           "rosbag_stopped.bag", "foxglove_plain.mcap",
                                           "foxglove_zstd.mcap", "foxglove_lz4.mcap",
                                           "foxglove_xcdr2.mcap"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           std::string name = info.param;
                           for (char& c : name) {
                             if (c == '.') c = '_';
                           }
                           return name;
                         });

TEST(FixtureBag, ConvertsToAEurocFolder) {
  testing::TempDir dir("fixture_bags");
  BagConversionOptions o;
  o.bag = fixture_path("foxglove_lz4.mcap");
  o.output_dir = (dir.path() / "out").string();
  o.camera.width = fixture::kWidth;
  o.camera.height = fixture::kHeight;
  o.camera.intrinsics = {20.0, 20.0, 16.0, 12.0};
  const BagConversion r = convert_bag_to_euroc(o);
  EXPECT_EQ(r.images, 4u);
  EXPECT_EQ(r.imu_samples, 20u);
  EXPECT_NEAR(r.image_rate_hz, 20.0, 1e-9);
  EXPECT_NEAR(r.imu_rate_hz, 200.0, 1e-9);
  const EurocDataset back = EurocDataset::open(o.output_dir);
  ASSERT_EQ(back.imu().size(), 20u);
  EXPECT_EQ(back.imu()[7].gyr, fixture::gyr(7));
  EXPECT_EQ(back.imu()[7].acc, fixture::acc(7));
  ASSERT_EQ(back.images().size(), 4u);
  EXPECT_EQ(back.images()[2].t_ns, fixture::image_stamp(2));
}

}  // namespace
}  // namespace vins::datasets
