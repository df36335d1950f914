// ROS 1 bags to EuRoC folders: a simulated sequence written as a bag comes back image for image
// and sample for sample; encodings; topic choice; one-line errors for damaged or unusable bags.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/bag_converter.h"
#include "datasets/bag_fixture.h"
#include "datasets/bag_test_writer.h"
#include "datasets/euroc_fixture.h"
#include "datasets/euroc_reader.h"
#include "datasets/input_error.h"
#include "datasets/rosbag_reader.h"
#include "datasets/simulator.h"

namespace vins::datasets {
namespace {

using testing::TempDir;
using Writer = vins::test::BagTestWriter;

/// The sequence as a bag: images on /cam0/image_raw (mono8 unless told), IMU on /imu0, in
/// receive order.
Writer::Bytes bag_of(const Sequence& s, Writer writer = Writer(),
                     const std::string& encoding = "mono8", bool stopped = false) {
  const std::uint32_t cam = writer.connection(
      "/cam0/image_raw", encoding == "png" ? "sensor_msgs/CompressedImage" : "sensor_msgs/Image");
  const std::uint32_t imu = writer.connection("/imu0", "sensor_msgs/Imu");
  in_receive_order(
      s,
      [&](std::size_t i, std::int64_t receive_ns) {
        const auto& image = s.data.images()[i];
        cv::Mat m = cv::imread(image.path, cv::IMREAD_GRAYSCALE);
        if (encoding == "rgb8") cv::cvtColor(m.clone(), m, cv::COLOR_GRAY2RGB);
        const auto seq = static_cast<std::uint32_t>(i);
        writer.message(cam, receive_ns,
                       encoding == "png" ? Writer::compressed_image(m, "png", image.t_ns, seq)
                                         : Writer::image(m, encoding, image.t_ns, seq));
      },
      [&](std::size_t k, std::int64_t receive_ns) {
        writer.message(imu, receive_ns,
                       Writer::imu(s.data.imu()[k], static_cast<std::uint32_t>(k)));
      });
  return stopped ? writer.recording_stopped() : writer.finish();
}

TEST(RosBag, ASimulatedSequenceComesBackImageForImageAndSampleForSample) {
  TempDir dir("rosbag");
  const Sequence s(dir.path() / "sim");
  Writer::save((dir.path() / "seq.bag").string(), bag_of(s, Writer(150000)));
  const BagConversion r =
      convert_bag_to_euroc(options_for(s, dir.path() / "seq.bag", dir.path() / "out"));
  EXPECT_EQ(r.image_topic, "/cam0/image_raw");
  EXPECT_EQ(r.image_type, "sensor_msgs/Image");
  EXPECT_EQ(r.imu_topic, "/imu0");
  EXPECT_EQ(r.images, s.data.images().size());
  EXPECT_EQ(r.imu_samples, s.data.imu().size());
  EXPECT_NEAR(r.image_rate_hz, 20.0, 1e-9);
  EXPECT_NEAR(r.imu_rate_hz, 200.0, 1e-9);
  EXPECT_EQ(r.reordered, 0u);

  const EurocDataset back = EurocDataset::open((dir.path() / "out").string());
  ASSERT_EQ(back.images().size(), s.data.images().size());
  for (std::size_t i = 0; i < back.images().size(); ++i) {
    ASSERT_EQ(back.images()[i].t_ns, s.data.images()[i].t_ns);
    const cv::Mat a = cv::imread(back.images()[i].path, cv::IMREAD_UNCHANGED);
    const cv::Mat b = cv::imread(s.data.images()[i].path, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(a.type(), CV_8UC1);
    ASSERT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << i;
  }
  ASSERT_EQ(back.imu().size(), s.data.imu().size());
  for (std::size_t i = 0; i < back.imu().size(); ++i) {
    ASSERT_EQ(back.imu()[i].t_ns, s.data.imu()[i].t_ns);
    ASSERT_EQ(back.imu()[i].gyr, s.data.imu()[i].gyr);
    ASSERT_EQ(back.imu()[i].acc, s.data.imu()[i].acc);
  }
  EXPECT_EQ(back.camera().calib.intrinsics, s.camera.intrinsics);
  EXPECT_LT((back.camera().T_b_c.matrix() - s.T_b_c).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(back.imu_sensor().rate_hz, 200.0);
}

TEST(RosBag, Bz2AndLz4ChunksAreRead) {
  TempDir dir("rosbag_bz2");
  const Sequence s(dir.path() / "sim");
  Writer::save((dir.path() / "plain.bag").string(), bag_of(s));
  convert_bag_to_euroc(options_for(s, dir.path() / "plain.bag", dir.path() / "plain"));
  for (const std::string compression : {"bz2", "lz4"}) {
    const fs::path bag = dir.path() / (compression + ".bag");
    Writer::save(bag.string(), bag_of(s, Writer(200000, compression)));
    EXPECT_LT(fs::file_size(bag), fs::file_size(dir.path() / "plain.bag"));
    const BagConversion r = convert_bag_to_euroc(options_for(s, bag, dir.path() / compression));
    EXPECT_EQ(r.images, s.data.images().size());
    EXPECT_EQ(r.imu_samples, s.data.imu().size());
    for (const char* file : {"mav0/imu0/data.csv", "mav0/cam0/data.csv"}) {
      EXPECT_EQ(testing::read_text(dir.path() / compression / file),
                testing::read_text(dir.path() / "plain" / file))
          << compression << " " << file;
    }
    const std::string png = "mav0/cam0/data/" + std::to_string(s.data.images()[5].t_ns) + ".png";
    EXPECT_EQ(testing::read_text(dir.path() / compression / png),
              testing::read_text(dir.path() / "plain" / png));
  }
}

TEST(RosBag, ARecordingStoppedWithItsChunkOpenIsReadWhole) {
  TempDir dir("rosbag_stopped");
  const Sequence s(dir.path() / "sim");
  // One chunk that was never closed: every record after its empty header, at the top level.
  Writer::save((dir.path() / "stopped.bag").string(), bag_of(s, Writer(100000000), "mono8", true));
  const BagConversion r =
      convert_bag_to_euroc(options_for(s, dir.path() / "stopped.bag", dir.path() / "out"));
  EXPECT_EQ(r.images, s.data.images().size());
  EXPECT_EQ(r.imu_samples, s.data.imu().size());
  EXPECT_FALSE(r.cut_at);
}

TEST(RosBag, ColourAndCompressedImagesBecomeGray) {
  TempDir dir("rosbag_encodings");
  const Sequence s(dir.path() / "sim");
  const cv::Mat first = cv::imread(s.data.images().front().path, cv::IMREAD_GRAYSCALE);
  for (const std::string encoding : {"rgb8", "png"}) {
    const fs::path bag = dir.path() / (encoding + ".bag");
    Writer::save(bag.string(), bag_of(s, Writer(), encoding));
    const BagConversion r = convert_bag_to_euroc(options_for(s, bag, dir.path() / encoding));
    EXPECT_EQ(r.image_type,
              encoding == "png" ? "sensor_msgs/CompressedImage" : "sensor_msgs/Image");
    const cv::Mat back = cv::imread((dir.path() / encoding / "mav0/cam0/data" /
                                     (std::to_string(s.data.images().front().t_ns) + ".png"))
                                        .string(),
                                    cv::IMREAD_UNCHANGED);
    ASSERT_EQ(back.type(), CV_8UC1) << encoding;
    // Gray to RGB and back is exact; PNG is lossless.
    EXPECT_EQ(cv::norm(back, first, cv::NORM_INF), 0.0) << encoding;
  }
}

TEST(RosBag, EachProblemIsOneLineNamingTheBag) {
  TempDir dir("rosbag_errors");
  const auto entries_of = [](const fs::path& folder) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(folder)) names.push_back(e.path().filename());
    return names;
  };
  const Sequence s(dir.path() / "sim");
  const fs::path bag = dir.path() / "b.bag";
  const auto save = [&bag](const Writer::Bytes& bytes) { Writer::save(bag.string(), bytes); };
  const BagConversionOptions o = options_for(s, bag, dir.path() / "out");
  const Writer::Bytes good = bag_of(s);

  Writer::Bytes cut(good.begin(), good.begin() + 300000);
  save(cut);
  std::uint64_t index_pos = 0;  // the bag header's index_pos field, at byte 39
  for (int i = 7; i >= 0; --i)
    index_pos = (index_pos << 8) | good[39 + static_cast<std::size_t>(i)];
  EXPECT_GT(index_pos, 300000u);
  EXPECT_EQ(error_of(o, dir.path()), "DIR/b.bag: truncated: its index is at byte " +
                                         std::to_string(index_pos) +
                                         " of a file of 300000 bytes (copy it again)");
  // A recording that was stopped has no index (index_pos 0) and may end in a cut record: what
  // comes before it is converted, and the cut is reported.
  cut =
      Writer::Bytes(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(3 * good.size() / 4));
  std::fill(cut.begin() + 39, cut.begin() + 47, 0);
  save(cut);
  const BagConversion partial = convert_bag_to_euroc(o);
  ASSERT_TRUE(partial.cut_at);
  EXPECT_LT(*partial.cut_at, cut.size());
  EXPECT_GT(partial.images, 10u);
  EXPECT_LT(partial.images, s.data.images().size());
  // A conversion writes a new dataset: it does not mix its files into an existing one.
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/out/mav0: already exists: bag-to-euroc writes a new dataset (give another "
            "--output, or remove it)");
  fs::rename(dir.path() / "out" / "mav0", dir.path() / "other_mav0");
  std::ofstream(dir.path() / "out" / "groundtruth.tum") << "stale\n";
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/out/groundtruth.tum: already exists: bag-to-euroc writes a new dataset (give "
            "another --output, or remove it)");
  fs::remove(dir.path() / "out" / "groundtruth.tum");
  std::ofstream(bag) << "#ROSBAG V1.2\nold";
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.bag: not a version 2.0 bag (re-record or `rosbag fix` it)");
  std::ofstream(bag) << "timestamp,filename\n";
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.bag: not a ROS bag (a ROS 1 .bag, or a ROS 2 bag's .mcap or .db3 file)");
  // What a killed conversion left is removed; so is what a failed one wrote.
  fs::create_directories(dir.path() / "out" / "bag-to-euroc.partial" / "mav0");
  save(bag_of(s, Writer(200000, "zlib")));
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.bag: byte 4109: a chunk compressed with 'zlib': vins reads uncompressed, bz2 "
            "and lz4 chunks");
  EXPECT_EQ(entries_of(dir.path() / "out"), std::vector<std::string>{});
  // The folders a failed conversion created are removed again.
  BagConversionOptions deep = o;
  deep.output_dir = (dir.path() / "new" / "deep").string();
  EXPECT_EQ(error_of(deep, dir.path()).substr(0, 16), "DIR/b.bag: byte ");
  EXPECT_FALSE(fs::exists(dir.path() / "new"));
  // An OUTPUT that is a file; a dangling link where mav0 would go.
  deep.output_dir = bag.string();
  EXPECT_EQ(error_of(deep, dir.path()), "DIR/b.bag: not a folder");
  fs::create_symlink(dir.path() / "nowhere", dir.path() / "out" / "mav0");
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/out/mav0: already exists: bag-to-euroc writes a new dataset (give another "
            "--output, or remove it)");
  fs::remove(dir.path() / "out" / "mav0");
  Writer::Bytes damaged_lz4 = bag_of(s, Writer(200000, "lz4"));
  damaged_lz4[4109 + 200] ^= 0xff;  // inside the first chunk's compressed data
  save(damaged_lz4);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.bag: byte 4109: a lz4 chunk does not decompress (LZ4 frame: "
            "ERROR_contentChecksum_invalid)");
  Writer::Bytes damaged = bag_of(s, Writer(200000, "bz2"));
  damaged[4109 + 200] ^= 0xff;  // inside the first chunk's compressed data
  save(damaged);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.bag: byte 4109: a bz2 chunk does not decompress to its 361748 bytes (bzip2 "
            "error -4)");
  Writer::Bytes late = bag_of(s, Writer(200000, "bz2"));
  late[late.size() / 2] ^= 0xff;  // a chunk after images were written
  save(late);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.bag: byte 3481323: a bz2 chunk does not decompress to its 364672 bytes (bzip2 "
            "error -4)");
  EXPECT_EQ(entries_of(dir.path() / "out"), std::vector<std::string>{});

  // The first chunk's header says it holds 4 GiB uncompressed (its size field is at byte 4149:
  // after the record's length, op and compression=bz2).
  Writer::Bytes huge = bag_of(s, Writer(200000, "bz2"));
  std::fill(huge.begin() + 4149, huge.begin() + 4153, 0xff);
  save(huge);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.bag: byte 4109: a bz2 chunk claims 4294967295 bytes uncompressed (at most "
            "1073741824)");

  save(good);
  BagConversionOptions wrong_topic = o;
  wrong_topic.image_topic = "/cam1/image_raw";
  EXPECT_EQ(error_of(wrong_topic, dir.path()),
            "DIR/b.bag: no topic /cam1/image_raw (the bag's image topics: /cam0/image_raw)");
  wrong_topic.image_topic = "/imu0";
  EXPECT_EQ(error_of(wrong_topic, dir.path()),
            "DIR/b.bag: topic /imu0 is sensor_msgs/Imu, not an image topic (the bag's image "
            "topics: /cam0/image_raw)");
  BagConversionOptions small = o;
  small.camera.width = 640;
  EXPECT_EQ(error_of(small, dir.path()).substr(error_of(small, dir.path()).find("image is")),
            "image is 752x480, the camera 640x480");

  // Two cameras: the topic must be named.
  Writer two;
  const std::uint32_t a = two.connection("/cam0/image_raw", "sensor_msgs/Image");
  const std::uint32_t b = two.connection("/cam1/image_raw", "sensor_msgs/Image");
  const std::uint32_t imu = two.connection("/imu0", "sensor_msgs/Imu");
  const cv::Mat image(480, 752, CV_8UC1, cv::Scalar(90));
  two.message(a, 1000000000, Writer::image(image, "mono8", 1000000000, 0));
  two.message(b, 1000000000, Writer::image(image, "mono16", 1000000000, 0));
  two.message(imu, 1000000000, Writer::imu(s.data.imu()[0], 0));
  save(two.finish());
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.bag: the bag has several image topics (/cam0/image_raw, /cam1/image_raw): "
            "choose one");
  BagConversionOptions cam1 = o;
  cam1.image_topic = "/cam1/image_raw";
  const std::string mono16 = error_of(cam1, dir.path());
  EXPECT_NE(mono16.find("sensor_msgs/Image message at byte "), std::string::npos) << mono16;
  EXPECT_EQ(mono16.substr(mono16.find(" on ")),
            " on /cam1/image_raw: encoding 'mono16' is not supported (mono8, 8UC1, rgb8, bgr8, "
            "rgba8, bgra8, bayer_rggb8, bayer_bggr8, bayer_gbrg8, bayer_grbg8, yuv422 or uyvy, "
            "yuv422_yuy2 or yuyv, or a CompressedImage)");

  // Stamps: zero, and two messages with one stamp.
  Writer stamps;
  const std::uint32_t c = stamps.connection("/cam0/image_raw", "sensor_msgs/Image");
  stamps.connection("/imu0", "sensor_msgs/Imu");
  stamps.message(c, 1000000000, Writer::image(image, "mono8", 1000000000, 0));
  stamps.message(c, 1050000000, Writer::image(image, "mono8", 1000000000, 1));
  save(stamps.finish());
  const std::string twice = error_of(o, dir.path());
  EXPECT_EQ(twice.substr(twice.find(": its")),
            ": its header stamp 1000000000 ns is also the stamp of the message at byte 4336");
  // Each message is named by its own byte: the second one is in the next chunk, after the
  // first's 361 kB, the first chunk's index record and the second chunk's header.
  EXPECT_EQ(twice.substr(0, twice.find(": its")),
            "DIR/b.bag: /cam0/image_raw message at byte 365504");
  Writer zero;
  const std::uint32_t z = zero.connection("/cam0/image_raw", "sensor_msgs/Image");
  zero.connection("/imu0", "sensor_msgs/Imu");
  zero.message(z, 1000000000, Writer::image(image, "mono8", 0, 0));
  save(zero.finish());
  const std::string unstamped = error_of(o, dir.path());
  EXPECT_EQ(unstamped.substr(unstamped.find(": its")),
            ": its header stamp is 0 (the driver does not stamp messages)");
}

}  // namespace
}  // namespace vins::datasets
