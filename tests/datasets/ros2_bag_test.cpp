// ROS 2 bags to EuRoC folders: a simulated sequence written as an MCAP file (uncompressed, zstd
// and lz4 chunks), a SQLite database (plain and zstd messages) or a split rosbag2 folder converts
// to the very files its ROS 1 bag gives; CDR and XCDR2 decode alike; a stopped recording is read
// up to its cut; one-line errors for damaged or unusable files.
#include <gtest/gtest.h>

#include <bzlib.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "datasets/bag_converter.h"
#include "datasets/bag_fixture.h"
#include "datasets/bag_test_writer.h"
#include "datasets/decompress.h"
#include "datasets/euroc_fixture.h"
#include "datasets/input_error.h"
#include "datasets/ros2_test_writer.h"
#include "datasets/ros_message.h"
#include "datasets/trajectory_io.h"

namespace vins::datasets {
namespace {

using testing::TempDir;
using vins::test::Bytes;
using vins::test::McapTestWriter;
using vins::test::SqliteTestWriter;

/// Image i of the sequence as a sensor_msgs/msg/Image (mono8) at its stamp.
Bytes image_message(const Sequence& s, std::size_t i) {
  const auto& image = s.data.images()[i];
  return vins::test::cdr_image(cv::imread(image.path, cv::IMREAD_GRAYSCALE), "mono8", image.t_ns);
}

/// The sequence as an MCAP file: /cam0/image_raw (sensor_msgs/msg/Image, mono8) and /imu0, in
/// receive order; messages from `first` on (in that order) up to `last`; `more` adds to the
/// file before it is finished.
Bytes mcap_of(const Sequence& s, McapTestWriter writer = McapTestWriter(), bool summary = true,
              std::size_t first = 0, std::size_t last = SIZE_MAX,
              const std::function<void(McapTestWriter&)>& more = nullptr) {
  const std::uint16_t cam = writer.channel("/cam0/image_raw", "sensor_msgs/msg/Image");
  const std::uint16_t imu = writer.channel("/imu0", "sensor_msgs/msg/Imu");
  std::size_t n = 0;
  in_receive_order(
      s,
      [&](std::size_t i, std::int64_t receive_ns) {
        if (n++ < first || n > last) return;
        writer.message(cam, receive_ns, image_message(s, i));
      },
      [&](std::size_t k, std::int64_t receive_ns) {
        if (n++ < first || n > last) return;
        writer.message(imu, receive_ns, vins::test::cdr_imu(s.data.imu()[k]));
      });
  if (more) more(writer);
  return writer.finish(summary);
}

std::vector<SqliteTestWriter::Message> messages_of(const Sequence& s) {
  std::vector<SqliteTestWriter::Message> out;
  in_receive_order(
      s,
      [&](std::size_t i, std::int64_t receive_ns) {
        out.push_back({0, receive_ns, image_message(s, i)});
      },
      [&](std::size_t k, std::int64_t receive_ns) {
        out.push_back({1, receive_ns, vins::test::cdr_imu(s.data.imu()[k])});
      });
  return out;
}

const std::vector<std::pair<std::string, std::string>> kTopics = {
    {"/cam0/image_raw", "sensor_msgs/msg/Image"}, {"/imu0", "sensor_msgs/msg/Imu"}};

/// Every file a conversion wrote, by its path under the folder, with its bytes.
std::map<std::string, std::string> files_of(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    std::string text = testing::read_text(entry.path());
    // sensor.yaml names its source bag and topic in its comment line.
    if (entry.path().filename() == "sensor.yaml") {
      const auto at = text.find("\ncomment: ");
      text.erase(at, text.find('\n', at + 1) - at);
    }
    out[fs::relative(entry.path(), dir).string()] = text;
  }
  return out;
}

/// The files of `a` missing from `b` or different in it, and those `b` has in addition.
std::string differences(const std::map<std::string, std::string>& a,
                        const std::map<std::string, std::string>& b) {
  std::string out;
  for (const auto& [name, text] : a) {
    const auto other = b.find(name);
    if (other == b.end() || other->second != text) out += name + " ";
  }
  for (const auto& [name, text] : b) {
    if (!a.count(name)) out += "+" + name + " ";
  }
  return out;
}

/// The ROS 1 bag's conversion of the sequence, the reference every ROS 2 form must match.
std::map<std::string, std::string> ros1_reference(const Sequence& s, const fs::path& dir) {
  vins::test::BagTestWriter writer;
  const std::uint32_t cam = writer.connection("/cam0/image_raw", "sensor_msgs/Image");
  const std::uint32_t imu = writer.connection("/imu0", "sensor_msgs/Imu");
  in_receive_order(
      s,
      [&](std::size_t i, std::int64_t receive_ns) {
        const auto& image = s.data.images()[i];
        writer.message(cam, receive_ns,
                       vins::test::BagTestWriter::image(
                           cv::imread(image.path, cv::IMREAD_GRAYSCALE), "mono8", image.t_ns, 0));
      },
      [&](std::size_t k, std::int64_t receive_ns) {
        writer.message(imu, receive_ns, vins::test::BagTestWriter::imu(s.data.imu()[k], 0));
      });
  vins::test::BagTestWriter::save((dir / "ros1.bag").string(), writer.finish());
  convert_bag_to_euroc(options_for(s, dir / "ros1.bag", dir / "ros1"));
  return files_of(dir / "ros1");
}

TEST(Ros2Bag, McapFilesConvertToTheFilesTheirRos1BagGives) {
  TempDir dir("ros2_mcap");
  const Sequence s(dir.path() / "sim");
  const auto reference = ros1_reference(s, dir.path());
  ASSERT_EQ(reference.size(), s.data.images().size() + 4);  // the PNGs, 2 csv, 2 sensor.yaml
  struct Case {
    std::string name, compression;
    bool summary;
  };
  for (const Case& c : {Case{"plain", "", true}, Case{"zstd", "zstd", true},
                        Case{"lz4", "lz4", true}, Case{"no_summary", "zstd", false}}) {
    const fs::path file = dir.path() / (c.name + ".mcap");
    vins::test::BagTestWriter::save(file.string(),
                                    mcap_of(s, McapTestWriter(c.compression), c.summary));
    const BagConversion r = convert_bag_to_euroc(options_for(s, file, dir.path() / c.name));
    EXPECT_EQ(r.image_type, "sensor_msgs/msg/Image") << c.name;
    EXPECT_EQ(r.imu_type, "sensor_msgs/msg/Imu") << c.name;
    EXPECT_EQ(r.images, s.data.images().size()) << c.name;
    EXPECT_EQ(r.imu_samples, s.data.imu().size()) << c.name;
    EXPECT_EQ(r.reordered, 0u);
    EXPECT_FALSE(r.cut_at);
    EXPECT_EQ(differences(files_of(dir.path() / c.name), reference), "") << c.name;
  }
  EXPECT_LT(fs::file_size(dir.path() / "zstd.mcap"), fs::file_size(dir.path() / "plain.mcap"));
  EXPECT_LT(fs::file_size(dir.path() / "lz4.mcap"), fs::file_size(dir.path() / "plain.mcap"));
}

TEST(Ros2Bag, SqliteDatabasesAndSplitFoldersConvertAlike) {
  TempDir dir("ros2_sqlite");
  const Sequence s(dir.path() / "sim");
  const auto reference = ros1_reference(s, dir.path());
  for (const bool zstd : {false, true}) {
    const std::string name = zstd ? "zstd_messages" : "plain";
    const fs::path db = dir.path() / (name + ".db3");
    SqliteTestWriter::write(db.string(), kTopics, messages_of(s), zstd);
    const BagConversion r = convert_bag_to_euroc(options_for(s, db, dir.path() / name));
    EXPECT_EQ(r.images, s.data.images().size()) << name;
    EXPECT_EQ(differences(files_of(dir.path() / name), reference), "") << name;
  }
  // A rosbag2 folder split into files bag_9 and bag_10: read in that order (not by name).
  const fs::path bag = dir.path() / "split";
  fs::create_directories(bag);
  std::ofstream(bag / "metadata.yaml") << "rosbag2_bagfile_information:\n  version: 5\n";
  // A hidden file (macOS's resource forks) is not a part of the bag.
  vins::test::BagTestWriter::save((bag / "._bag_9.mcap").string(), Bytes{'x'});
  const std::size_t n = s.data.images().size() + s.data.imu().size();
  vins::test::BagTestWriter::save((bag / "bag_9.mcap").string(),
                                  mcap_of(s, McapTestWriter("zstd"), true, 0, n / 2));
  vins::test::BagTestWriter::save((bag / "bag_10.mcap").string(),
                                  mcap_of(s, McapTestWriter("zstd"), true, n / 2));
  const BagConversion r = convert_bag_to_euroc(options_for(s, bag, dir.path() / "from_split"));
  EXPECT_EQ(r.images, s.data.images().size());
  EXPECT_EQ(r.imu_samples, s.data.imu().size());
  EXPECT_EQ(r.reordered, 0u);
  EXPECT_EQ(differences(files_of(dir.path() / "from_split"), reference), "");
}

TEST(Ros2Bag, CdrAndXcdr2MessagesDecodeAlike) {
  factors::ImuSample sample;
  sample.t_ns = 1403715273262142976;
  sample.gyr = Eigen::Vector3d(-0.0991, 0.1382, 0.0084);
  sample.acc = Eigen::Vector3d(8.1394, -0.4658, -3.1546);
  cv::Mat image(3, 5, CV_8UC1);
  for (int i = 0; i < 15; ++i) image.data[i] = static_cast<std::uint8_t>(17 * i);
  for (const bool xcdr2 : {false, true}) {
    const RosTopic imu_topic{"/imu0", "sensor_msgs/msg/Imu", "cdr"};
    const Bytes imu = vins::test::cdr_imu(sample, xcdr2);
    // The header (stamp, then the frame id "imu4" as 4 + 5 bytes) is 17 bytes: plain CDR pads
    // it to the doubles' 8-byte alignment, XCDR2 to 4.
    EXPECT_EQ(imu.size(), xcdr2 ? 4u + 20u + 8u * 37u : 4u + 24u + 8u * 37u);
    RosMessage m{&imu_topic, 0, imu.data(), imu.size(), "at byte 0"};
    const factors::ImuSample back = decode_imu("f", m);
    EXPECT_EQ(back.t_ns, sample.t_ns);
    EXPECT_EQ(back.gyr, sample.gyr);
    EXPECT_EQ(back.acc, sample.acc);

    const RosTopic image_topic{"/cam0", "sensor_msgs/msg/Image", "cdr"};
    const Bytes bytes = vins::test::cdr_image(image, "mono8", 5000000123, xcdr2);
    const RosMessage mi{&image_topic, 0, bytes.data(), bytes.size(), "at byte 0"};
    std::int64_t stamp = 0;
    const cv::Mat gray = decode_gray_image("f", mi, &stamp);
    EXPECT_EQ(stamp, 5000000123);
    EXPECT_EQ(cv::norm(gray, image, cv::NORM_INF), 0.0);
  }
  const RosTopic png_topic{"/cam0", "sensor_msgs/msg/CompressedImage", "cdr"};
  const Bytes png = vins::test::cdr_compressed_image(image, "png", 7000000001);
  const RosMessage mp{&png_topic, 0, png.data(), png.size(), "at byte 0"};
  std::int64_t stamp = 0;
  EXPECT_EQ(cv::norm(decode_gray_image("f", mp, &stamp), image, cv::NORM_INF), 0.0);
  EXPECT_EQ(stamp, 7000000001);
}

TEST(Decompress, OutputFollowsTheDataNotTheClaims) {
  Bytes data(100000);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(i * i % 251);
  LZ4F_preferences_t prefs{};
  Bytes lz4(LZ4F_compressFrameBound(data.size(), &prefs));
  lz4.resize(LZ4F_compressFrame(lz4.data(), lz4.size(), data.data(), data.size(), &prefs));
  Bytes zst(ZSTD_compressBound(data.size()));
  zst.resize(ZSTD_compress(zst.data(), zst.size(), data.data(), data.size(), 3));
  Bytes bz(data.size() + 1000);
  auto bz_n = static_cast<unsigned int>(bz.size());
  BZ2_bzBuffToBuffCompress(reinterpret_cast<char*>(bz.data()), &bz_n,
                           reinterpret_cast<char*>(data.data()),
                           static_cast<unsigned int>(data.size()), 9, 0, 0);
  bz.resize(bz_n);
  std::vector<std::uint8_t> out;
  EXPECT_EQ(decompress_lz4(lz4.data(), lz4.size(), data.size(), &out), "");
  EXPECT_EQ(out, data);
  EXPECT_EQ(decompress_zstd(zst.data(), zst.size(), data.size(), &out), "");
  EXPECT_EQ(out, data);
  EXPECT_EQ(decompress_zstd(zst.data(), zst.size(), SIZE_MAX, &out), "");
  EXPECT_EQ(out, data);
  EXPECT_EQ(decompress_bz2(bz.data(), bz.size(), data.size(), &out), "");
  EXPECT_EQ(out, data);

  // Data of exactly the decoder's output block (128 KiB): its frame ends as the block fills.
  const Bytes exact(ZSTD_DStreamOutSize(), 7);
  Bytes exact_zst(ZSTD_compressBound(exact.size()));
  exact_zst.resize(
      ZSTD_compress(exact_zst.data(), exact_zst.size(), exact.data(), exact.size(), 3));
  EXPECT_EQ(decompress_zstd(exact_zst.data(), exact_zst.size(), exact.size(), &out), "");
  EXPECT_EQ(out, exact);
  EXPECT_EQ(decompress_zstd(exact_zst.data(), exact_zst.size(), SIZE_MAX, &out), "");
  EXPECT_EQ(out, exact);
  // A zstd frame whose header claims 1 GiB of content for its 4 raw bytes: a claim too, that
  // costs no memory (frame header 0xE0: single segment, 8-byte content size; then one last raw
  // block of 4 bytes).
  const Bytes fake = {0x28, 0xb5, 0x2f, 0xfd, 0xe0, 0, 0,   0,   0x40, 0,
                      0,    0,    0,    0x21, 0,    0, 'a', 'b', 'c',  'd'};
  EXPECT_NE(decompress_zstd(fake.data(), fake.size(), SIZE_MAX, &out), "");
  EXPECT_LT(out.capacity(), std::size_t{8} << 20);

  // A damaged size claim costs no memory: a 1 GiB claim from a few bytes fails at once.
  const std::size_t gib = kMaxUncompressedBytes;
  EXPECT_EQ(decompress_lz4(lz4.data(), 100, gib, &out),
            "claims 1073741824 bytes uncompressed, more than its 100 bytes of LZ4 can hold");
  EXPECT_EQ(decompress_zstd(zst.data(), zst.size(), gib, &out),
            "claims 1073741824 bytes uncompressed, more than its " + std::to_string(zst.size()) +
                " bytes of zstd can hold");
  EXPECT_EQ(decompress_bz2(bz.data(), bz.size(), gib, &out),
            "decompresses to 100000 bytes, not its 1073741824");
  EXPECT_LT(out.capacity(), std::size_t{8} << 20);
  EXPECT_EQ(decompress_lz4(lz4.data(), lz4.size(), data.size() - 1, &out),
            "decompresses to more than its 99999 bytes");

  // Bytes after the data, data cut short.
  Bytes longer = lz4;
  longer.insert(longer.end(), 8, 0x55);
  EXPECT_EQ(decompress_lz4(longer.data(), longer.size(), data.size(), &out),
            "has 8 bytes after its LZ4 frame");
  EXPECT_EQ(decompress_lz4(lz4.data(), lz4.size() - 10, data.size(), &out),
            "does not decompress (LZ4 frame cut short)");
  Bytes bz_longer = bz;
  bz_longer.insert(bz_longer.end(), 3, 0x55);
  EXPECT_EQ(decompress_bz2(bz_longer.data(), bz_longer.size(), data.size(), &out),
            "has 3 bytes after its bz2 stream");
  EXPECT_EQ(decompress_bz2(bz.data(), bz.size() - 10, data.size(), &out),
            "does not decompress to its 100000 bytes (bzip2 error -7)");
  EXPECT_EQ(decompress_zstd(zst.data(), zst.size() - 10, data.size(), &out),
            "does not decompress (zstd frame cut short)");
  Bytes not_lz4 = lz4;
  not_lz4[0] ^= 0xff;
  EXPECT_EQ(decompress_lz4(not_lz4.data(), not_lz4.size(), data.size(), &out),
            "does not decompress (LZ4 frame: ERROR_frameType_unknown)");
}

TEST(RosMessage, BayerAndYuvImagesBecomeGray) {
  const RosTopic topic{"/cam0", "sensor_msgs/msg/Image", "cdr"};
  const auto decode = [&topic](const cv::Mat& raw, const std::string& encoding) {
    const Bytes bytes = vins::test::cdr_image(raw, encoding, 1000000000);
    const RosMessage m{&topic, 0, bytes.data(), bytes.size(), "at byte 0"};
    std::int64_t stamp = 0;
    return decode_gray_image("f", m, &stamp);
  };
  // A uniform colour (R 200, G 100, B 50) seen through each Bayer pattern: inside the image
  // the demosaiced gray is 0.299 R + 0.587 G + 0.114 B = 124.2 only when the pattern is read
  // as the one it is (read with red and blue swapped it would be 96.5).
  const std::map<char, std::uint8_t> colour = {{'r', 200}, {'g', 100}, {'b', 50}};
  for (const std::string pattern : {"rggb", "bggr", "gbrg", "grbg"}) {
    cv::Mat raw(8, 10, CV_8UC1);
    for (int r = 0; r < raw.rows; ++r) {
      for (int c = 0; c < raw.cols; ++c) {
        raw.at<std::uint8_t>(r, c) =
            colour.at(pattern[static_cast<std::size_t>(2 * (r % 2) + c % 2)]);
      }
    }
    const cv::Mat gray = decode(raw, "bayer_" + pattern + "8");
    ASSERT_EQ(gray.type(), CV_8UC1);
    ASSERT_EQ(gray.size(), raw.size());
    for (int r = 2; r < raw.rows - 2; ++r) {
      for (int c = 2; c < raw.cols - 2; ++c) {
        EXPECT_NEAR(gray.at<std::uint8_t>(r, c), 124, 1) << pattern << " " << r << "," << c;
      }
    }
  }
  // YUV 4:2:2: the gray image is the Y bytes, UYVY (ROS's yuv422) or YUYV (yuv422_yuy2).
  cv::Mat y(4, 6, CV_8UC1);
  for (int i = 0; i < 24; ++i) y.data[i] = static_cast<std::uint8_t>(10 * i + 3);
  for (const bool uyvy : {true, false}) {
    cv::Mat packed(4, 6, CV_8UC2);
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 6; ++c) {
        const std::uint8_t chroma = c % 2 == 0 ? 90 : 160;  // U on even pixels, V on odd
        packed.at<cv::Vec2b>(r, c) = uyvy ? cv::Vec2b(chroma, y.at<std::uint8_t>(r, c))
                                          : cv::Vec2b(y.at<std::uint8_t>(r, c), chroma);
      }
    }
    EXPECT_EQ(cv::norm(decode(packed, uyvy ? "yuv422" : "yuv422_yuy2"), y, cv::NORM_INF), 0.0)
        << uyvy;
    // Newer sensor_msgs name them by their fourcc.
    EXPECT_EQ(cv::norm(decode(packed, uyvy ? "uyvy" : "yuyv"), y, cv::NORM_INF), 0.0) << uyvy;
  }
  try {
    decode(cv::Mat(4, 5, CV_8UC2, cv::Scalar(0, 0)), "yuv422");
    ADD_FAILURE() << "an odd width decoded";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "f: sensor_msgs/msg/Image message at byte 0 on /cam0: yuv422 with an odd width (5): "
              "its pixels come in pairs");
  }
}

TEST(RosMessage, ACompressedImageCutShortIsAnErrorNotGrey) {
  const RosTopic topic{"/cam0", "sensor_msgs/msg/CompressedImage", "cdr"};
  cv::Mat image(24, 32, CV_8UC1);
  cv::randu(image, 0, 256);
  // The compressed bytes of `format`, the first `keep` of them and then `pad` zero bytes.
  const auto decode = [&](const std::string& format, double keep, std::size_t pad) {
    std::vector<std::uint8_t> encoded;
    cv::imencode("." + format, image, encoded);
    encoded.resize(static_cast<std::size_t>(keep * static_cast<double>(encoded.size())));
    encoded.resize(encoded.size() + pad, 0);
    vins::test::CdrWriter w;
    w.header(1000000000, "cam0");
    w.string(format);
    w.sequence(encoded.data(), encoded.size());
    const Bytes bytes = w.bytes();
    const RosMessage m{&topic, 0, bytes.data(), bytes.size(), "at byte 0"};
    std::int64_t stamp = 0;
    try {
      const cv::Mat gray = decode_gray_image("f", m, &stamp);
      return std::string(gray.size() == image.size() ? "decoded" : "wrong size");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
  };
  EXPECT_EQ(decode("png", 1.0, 0), "decoded");
  EXPECT_EQ(decode("jpg", 1.0, 0), "decoded");
  // Padding after a JPEG's end marker is ignored, as libjpeg ignores it.
  EXPECT_EQ(decode("jpg", 1.0, 16), "decoded");
  std::vector<std::uint8_t> jpg;
  cv::imencode(".jpg", image, jpg);
  const std::size_t half = jpg.size() / 2;
  // OpenCV decodes this JPEG to a full-size image, grey below the cut, without a word.
  EXPECT_EQ(decode("jpg", 0.5, 0),
            "f: sensor_msgs/msg/CompressedImage message at byte 0 on "
            "/cam0: the jpg image: truncated JPEG: " +
                std::to_string(half) + " bytes, without the end marker (FF D9)");
  // An end marker inside a segment before the image data (an EXIF thumbnail's) does not count.
  std::vector<std::uint8_t> thumb = jpg;
  const std::vector<std::uint8_t> app1 = {0xFF, 0xE1, 0x00, 0x08, 'E', 'x', 0xFF, 0xD8, 0xFF, 0xD9};
  thumb.insert(thumb.begin() + 2, app1.begin(), app1.end());
  thumb.resize(thumb.size() / 2);
  vins::test::CdrWriter w;
  w.header(1000000000, "cam0");
  w.string("jpeg");
  w.sequence(thumb.data(), thumb.size());
  const Bytes thumb_bytes = w.bytes();
  const RosMessage thumb_message{&topic, 0, thumb_bytes.data(), thumb_bytes.size(), "at byte 0"};
  std::int64_t stamp = 0;
  try {
    decode_gray_image("f", thumb_message, &stamp);
    ADD_FAILURE() << "a cut JPEG with a thumbnail decoded";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "f: sensor_msgs/msg/CompressedImage message at byte 0 on /cam0: the jpeg image: "
              "truncated JPEG: " +
                  std::to_string(thumb.size()) + " bytes, without the end marker (FF D9)");
  }
  // Cut inside the segments before the image data.
  EXPECT_EQ(decode("jpg", 0.02, 0),
            "f: sensor_msgs/msg/CompressedImage message at byte 0 on /cam0: the jpg image: "
            "truncated JPEG: " +
                std::to_string(static_cast<std::size_t>(0.02 * static_cast<double>(jpg.size()))) +
                " bytes, ending inside a marker segment");
  // libpng would print lines of its own; the PNG's chunks are checked first.
  std::vector<std::uint8_t> png;
  cv::imencode(".png", image, png);
  EXPECT_EQ(decode("png", 0.5, 0),
            "f: sensor_msgs/msg/CompressedImage message at byte 0 on /cam0: the png image: "
            "truncated PNG: " +
                std::to_string(png.size() / 2) + " bytes, chunk at byte 33 claims " +
                std::to_string(png.size() - 57) + " bytes of data");
}

TEST(Ros2Bag, AnImuPublishedAsTwoTopicsIsMerged) {
  TempDir dir("ros2_split_imu");
  const Sequence s(dir.path() / "sim");
  // As a RealSense publishes it: the gyroscope at 200 Hz, the accelerometer at 100 Hz (every
  // other sample, from the second on), each a sensor_msgs/msg/Imu with the other half zero.
  const auto& samples = s.data.imu();
  McapTestWriter writer("zstd");
  const std::uint16_t cam =
      writer.channel("/camera/infra1/image_rect_raw", "sensor_msgs/msg/Image");
  const std::uint16_t gyro = writer.channel("/camera/gyro/sample", "sensor_msgs/msg/Imu");
  const std::uint16_t accel = writer.channel("/camera/accel/sample", "sensor_msgs/msg/Imu");
  in_receive_order(
      s,
      [&](std::size_t i, std::int64_t receive_ns) {
        writer.message(cam, receive_ns, image_message(s, i));
      },
      [&](std::size_t k, std::int64_t receive_ns) {
        factors::ImuSample g = samples[k], a = samples[k];
        g.acc.setZero();
        a.gyr.setZero();
        writer.message(gyro, receive_ns, vins::test::cdr_imu(g));
        if (k % 2 == 1) writer.message(accel, receive_ns + 1000, vins::test::cdr_imu(a));
      });
  const fs::path file = dir.path() / "realsense.mcap";
  vins::test::BagTestWriter::save(file.string(), writer.finish());

  BagConversionOptions o = options_for(s, file, dir.path() / "out");
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/realsense.mcap: the bag has several IMU topics (/camera/accel/sample, "
            "/camera/gyro/sample): choose one (or an accelerometer and a gyroscope topic, for an "
            "IMU published as two)");
  o.accel_topic = "/camera/accel/sample";
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/realsense.mcap: an IMU published apart needs an accelerometer topic and a "
            "different gyroscope topic, and no IMU topic");
  o.gyro_topic = "/camera/gyro/sample";
  const BagConversion r = convert_bag_to_euroc(o);
  EXPECT_EQ(r.imu_topic, "/camera/gyro/sample");
  EXPECT_EQ(r.accel_topic, "/camera/accel/sample");
  EXPECT_EQ(r.accel_samples, samples.size() / 2);
  EXPECT_NEAR(r.accel_rate_hz, 100.0, 1e-9);
  // The gyroscope samples before the first acceleration (sample 0) and after the last (an odd
  // index) are left out.
  const std::size_t last_accel = samples.size() % 2 == 0 ? samples.size() - 1 : samples.size() - 2;
  EXPECT_EQ(r.gyro_outside_accel, 1 + (samples.size() - 1 - last_accel));
  EXPECT_EQ(r.imu_samples, last_accel);
  EXPECT_NEAR(r.imu_rate_hz, 200.0, 1e-9);

  const EurocDataset back = EurocDataset::open((dir.path() / "out").string());
  ASSERT_EQ(back.imu().size(), last_accel);
  for (std::size_t i = 0; i < back.imu().size(); ++i) {
    const std::size_t k = i + 1;
    ASSERT_EQ(back.imu()[i].t_ns, samples[k].t_ns);
    ASSERT_EQ(back.imu()[i].gyr, samples[k].gyr);
    // Where an acceleration was published it is kept; between two it is their midpoint.
    const Eigen::Vector3d expected =
        k % 2 == 1 ? samples[k].acc
                   : Eigen::Vector3d(0.5 * (samples[k - 1].acc + samples[k + 1].acc));
    ASSERT_LT((back.imu()[i].acc - expected).norm(), 1e-12) << k;
  }

  // An accelerometer that stops for a while: its gap is not filled in.
  McapTestWriter gap_writer;
  gap_writer.channel("/cam0", "sensor_msgs/msg/Image");
  const std::uint16_t g2 = gap_writer.channel("/gyro", "sensor_msgs/msg/Imu");
  const std::uint16_t a2 = gap_writer.channel("/accel", "sensor_msgs/msg/Imu");
  for (std::size_t k = 0; k < 100; ++k) {
    gap_writer.message(g2, samples[k].t_ns, vins::test::cdr_imu(samples[k]));
    if (k % 2 == 1 && (k < 40 || k > 70)) {
      gap_writer.message(a2, samples[k].t_ns, vins::test::cdr_imu(samples[k]));
    }
  }
  vins::test::BagTestWriter::save(file.string(), gap_writer.finish());
  BagConversionOptions gap = options_for(s, file, dir.path() / "gap");
  gap.image_topic = "/cam0";
  gap.accel_topic = "/accel";
  gap.gyro_topic = "/gyro";
  char expected[300];
  std::snprintf(expected, sizeof(expected),
                "DIR/realsense.mcap: accelerometer topic /accel has no sample for 0.160 s after "
                "%.9f s (its median spacing is 0.0100 s): the acceleration cannot be interpolated "
                "there",
                static_cast<double>(samples[39].t_ns) * 1e-9);
  EXPECT_EQ(error_of(gap, dir.path()), expected);
}

TEST(Ros2Bag, APoseTopicBecomesGroundTruthForEval) {
  TempDir dir("ros2_groundtruth");
  const Sequence s(dir.path() / "sim");
  ASSERT_TRUE(s.data.ground_truth());
  const auto& gt = *s.data.ground_truth();
  // A motion-capture topic at the ground truth's rate, next to the camera and the IMU, and a
  // pose of a tracker that lost the body, at a stamp of its own.
  const Bytes bag = mcap_of(s, McapTestWriter("zstd"), true, 0, SIZE_MAX, [&](McapTestWriter& w) {
    const std::uint16_t mocap = w.channel("/vicon/body", "geometry_msgs/msg/PoseStamped");
    for (const factors::NavState& state : gt) {
      w.message(mocap, state.t_ns + 3000000,
                vins::test::cdr_pose("PoseStamped", state.t_ns, state.p_w_b, state.q_w_b));
    }
    w.message(mocap, gt.back().t_ns + 4000000,
              vins::test::cdr_pose("PoseStamped", gt.back().t_ns + 1000000, gt.back().p_w_b,
                                   Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0)));
  });
  const fs::path file = dir.path() / "mocap.mcap";
  vins::test::BagTestWriter::save(file.string(), bag);
  BagConversionOptions o = options_for(s, file, dir.path() / "out");
  o.groundtruth_topic = "/imu0";
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/mocap.mcap: topic /imu0 is sensor_msgs/msg/Imu, not a pose topic (the bag's "
            "pose topics: /vicon/body)");
  o.groundtruth_topic = "/vicon/body";
  const BagConversion r = convert_bag_to_euroc(o);
  EXPECT_EQ(r.groundtruth_type, "geometry_msgs/msg/PoseStamped");
  EXPECT_EQ(r.groundtruth_poses, gt.size());
  EXPECT_EQ(r.groundtruth_invalid, 1u);
  // The converted folder evaluates against those poses (it has no EuRoC ground truth).
  const EurocDataset converted = EurocDataset::open((dir.path() / "out").string());
  EXPECT_FALSE(converted.ground_truth());
  ASSERT_TRUE(converted.reference_poses());
  EXPECT_EQ(converted.reference_poses()->size(), gt.size());
  EXPECT_EQ(converted.reference_path(), (dir.path() / "out" / "groundtruth.tum").string());
  EXPECT_EQ(s.data.reference_path(),
            (dir.path() / "sim" / "mav0" / "state_groundtruth_estimate0" / "data.csv").string());
  const TrajectoryFile back = read_trajectory((dir.path() / "out" / "groundtruth.tum").string());
  ASSERT_EQ(back.states.size(), gt.size());
  for (std::size_t i = 0; i < gt.size(); ++i) {
    ASSERT_EQ(back.states[i].t_ns, gt[i].t_ns);
    ASSERT_LT((back.states[i].p_w_b - gt[i].p_w_b).norm(), 1e-8) << i;  // TUM's printed digits
    ASSERT_LT(back.states[i].q_w_b.angularDistance(gt[i].q_w_b), 1e-8) << i;
  }

  // The other pose types decode alike; an orientation that is no rotation is an error.
  const Eigen::Vector3d p(1.5, -2.25, 0.75);
  const Eigen::Quaterniond q = Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized();
  for (const std::string type :
       {"PoseStamped", "PoseWithCovarianceStamped", "TransformStamped", "Odometry"}) {
    const RosTopic topic{
        "/pose", (type == "Odometry" ? "nav_msgs/msg/" : "geometry_msgs/msg/") + type, "cdr"};
    EXPECT_TRUE(is_pose_type(topic.type)) << type;
    const Bytes bytes = vins::test::cdr_pose(type, 7000000000, p, q);
    const RosPose pose =
        decode_pose("f", RosMessage{&topic, 0, bytes.data(), bytes.size(), "at byte 0"});
    EXPECT_EQ(pose.t_ns, 7000000000) << type;
    EXPECT_EQ(pose.p, p) << type;
    EXPECT_LT(pose.q.angularDistance(q), 1e-15) << type;
  }
  // What a tracker publishes when it has lost the body: left out, not an error.
  const RosTopic topic{"/pose", "geometry_msgs/msg/PoseStamped", "cdr"};
  const Bytes zero =
      vins::test::cdr_pose("PoseStamped", 7000000000, p, Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0));
  EXPECT_FALSE(
      decode_pose("f", RosMessage{&topic, 0, zero.data(), zero.size(), "at byte 0"}).valid);
  const Bytes lost =
      vins::test::cdr_pose("PoseStamped", 7000000000, Eigen::Vector3d(std::nan(""), 0.0, 0.0), q);
  EXPECT_FALSE(
      decode_pose("f", RosMessage{&topic, 0, lost.data(), lost.size(), "at byte 0"}).valid);
}

TEST(Ros2Bag, AStoppedMcapRecordingIsReadUpToItsCut) {
  TempDir dir("ros2_stopped");
  const Sequence s(dir.path() / "sim");
  // A recorder killed while writing: no Data End, summary or footer, the last chunk cut.
  const Bytes whole = mcap_of(s, McapTestWriter("lz4", 200000));
  const Bytes cut(whole.begin(), whole.begin() + static_cast<std::ptrdiff_t>(whole.size() * 3 / 4));
  const fs::path file = dir.path() / "stopped.mcap";
  vins::test::BagTestWriter::save(file.string(), cut);
  const BagConversion r = convert_bag_to_euroc(options_for(s, file, dir.path() / "out"));
  ASSERT_TRUE(r.cut_at);
  EXPECT_LT(*r.cut_at, cut.size());
  EXPECT_GT(r.images, 10u);
  EXPECT_LT(r.images, s.data.images().size());
  // Every message before the cut chunk is converted: the output is the start of the whole's.
  vins::test::BagTestWriter::save((dir.path() / "whole.mcap").string(), whole);
  convert_bag_to_euroc(options_for(s, dir.path() / "whole.mcap", dir.path() / "whole"));
  for (const char* csv : {"mav0/imu0/data.csv", "mav0/cam0/data.csv"}) {
    const std::string part = testing::read_text(dir.path() / "out" / csv);
    const std::string all = testing::read_text(dir.path() / "whole" / csv);
    EXPECT_EQ(all.substr(0, part.size()), part) << csv;
    EXPECT_LT(part.size(), all.size()) << csv;
  }
}

TEST(Ros2Bag, TheSummaryNamesTheTopicsAndMayLackTheSchemas) {
  TempDir dir("ros2_summary");
  const Sequence s(dir.path() / "sim");
  const fs::path file = dir.path() / "b.mcap";
  // The topics come from the summary alone: with the first chunk damaged, they are listed, and
  // reading the messages then fails at the chunk.
  Bytes damaged = mcap_of(s);
  damaged[42 + 400] ^= 0xff;
  vins::test::BagTestWriter::save(file.string(), damaged);
  const std::unique_ptr<RosRecording> bag = open_ros_recording(file.string());
  ASSERT_EQ(bag->topics().size(), 2u);
  EXPECT_EQ(bag->topics()[0].type, "sensor_msgs/msg/Image");
  EXPECT_THROW(bag->for_each_message([](const RosMessage&) {}), InputError);

  // A summary with the channels but not their schemas (mcap's noRepeatedSchemas): the topics
  // are taken from the data section.
  McapTestWriter writer("zstd");
  writer.summary_schemas = false;
  vins::test::BagTestWriter::save(file.string(), mcap_of(s, writer));
  const auto reference = ros1_reference(s, dir.path());
  const BagConversion r = convert_bag_to_euroc(options_for(s, file, dir.path() / "out"));
  EXPECT_EQ(r.image_type, "sensor_msgs/msg/Image");
  EXPECT_EQ(differences(files_of(dir.path() / "out"), reference), "");

  // Messages compressed one by one (rosbag2's compression_mode message in an MCAP file).
  McapTestWriter per_message;
  per_message.zstd_messages = true;
  vins::test::BagTestWriter::save(file.string(), mcap_of(s, per_message));
  convert_bag_to_euroc(options_for(s, file, dir.path() / "per_message"));
  EXPECT_EQ(differences(files_of(dir.path() / "per_message"), reference), "");
}

TEST(Ros2Bag, ASplitFolderIsReadInTheOrderItsMetadataLists) {
  TempDir dir("ros2_split");
  const Sequence s(dir.path() / "sim");
  const auto reference = ros1_reference(s, dir.path());
  const fs::path bag = dir.path() / "bag";
  fs::create_directories(bag);
  const std::size_t n = s.data.images().size() + s.data.imu().size();
  const Bytes first = mcap_of(s, McapTestWriter("zstd"), true, 0, n / 2);
  vins::test::BagTestWriter::save((bag / "run_b.mcap").string(), first);
  vins::test::BagTestWriter::save((bag / "run_a.mcap").string(),
                                  mcap_of(s, McapTestWriter("zstd"), true, n / 2));
  // Files the metadata does not list are not read: an old recording, a macOS resource fork.
  vins::test::BagTestWriter::save((bag / "old.mcap").string(), Bytes{'x'});
  vins::test::BagTestWriter::save((bag / "._run_b.mcap").string(), Bytes{'x'});
  std::ofstream(bag / "metadata.yaml") << "rosbag2_bagfile_information:\n"
                                          "  version: 8\n"
                                          "  storage_identifier: mcap\n"
                                          "  relative_file_paths:\n"
                                          "    - bag/run_b.mcap  # before version 4\n"
                                          "    - \"run_a.mcap\"\n"
                                          "  duration:\n"
                                          "    nanoseconds: 1500000000\n";
  const BagConversion r = convert_bag_to_euroc(options_for(s, bag, dir.path() / "out"));
  EXPECT_EQ(r.reordered, 0u);
  EXPECT_EQ(differences(files_of(dir.path() / "out"), reference), "");

  const BagConversionOptions o = options_for(s, bag, dir.path() / "out2");
  // Messages are named by their file.
  vins::test::BagTestWriter::save((bag / "run_a.mcap").string(),
                                  mcap_of(s, McapTestWriter(), true, n / 2 - 1));
  const std::string twice = error_of(o, dir.path());
  EXPECT_EQ(twice.substr(0, twice.find(" at byte")), "DIR/bag: /imu0 message in run_a.mcap");
  EXPECT_NE(twice.find("is also the stamp of the message in run_b.mcap at byte "),
            std::string::npos)
      << twice;
  // A file cut short before the last one: a damaged copy, not a stopped recording.
  vins::test::BagTestWriter::save((bag / "run_b.mcap").string(),
                                  Bytes(first.begin(), first.end() - 2000));
  const std::string cut = error_of(o, dir.path());
  EXPECT_EQ(cut.substr(0, 27), "DIR/bag/run_b.mcap: cut at ");
  EXPECT_EQ(cut.substr(cut.find(", yet")), ", yet later files of the bag follow (a damaged copy?)");
  std::ofstream(bag / "metadata.yaml") << "rosbag2_bagfile_information:\n"
                                          "  relative_file_paths:\n"
                                          "  - run_c.mcap\n";
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/bag/metadata.yaml: lists run_c.mcap, which the folder does not have");
}

TEST(Ros2Bag, EachProblemIsOneLineNamingTheFile) {
  TempDir dir("ros2_errors");
  const Sequence s(dir.path() / "sim");
  const fs::path file = dir.path() / "b.mcap";
  const auto save = [&file](const Bytes& bytes) {
    vins::test::BagTestWriter::save(file.string(), bytes);
  };
  const BagConversionOptions o = options_for(s, file, dir.path() / "out");
  // The first chunk is at byte 42: the magic (8), then the Header record (9 + 4 + 4 + 4 + 13).
  constexpr std::size_t kChunk = 42;
  // In an uncompressed chunk, each record is named by its own byte. McapTestWriter's records:
  // the chunk's start after its prefix and fields (9, 28, the empty compression 4, the records'
  // length 8), a Schema (prefix, id, name, "ros2msg", "# test\n"), a Channel (prefix, id,
  // schema id, topic, encoding, an empty metadata map), a Message (prefix, channel, sequence,
  // two times, data).
  constexpr std::size_t kRecords = kChunk + 9 + 28 + 4 + 8;
  const auto schema_bytes = [](const std::string& type) {
    return 9 + 2 + (4 + type.size()) + (4 + 7) + (4 + 7);
  };
  const auto channel_bytes = [](const std::string& topic, const std::string& encoding) {
    return 9 + 2 + 2 + (4 + topic.size()) + (4 + encoding.size()) + 4;
  };
  const auto message_bytes = [](std::size_t data) { return 9 + 2 + 4 + 8 + 8 + data; };
  // A first IMU message, after its schema and channel.
  const std::size_t first_imu =
      kRecords + schema_bytes("sensor_msgs/msg/Imu") + channel_bytes("/imu0", "cdr");

  EXPECT_EQ(error_of(o, dir.path()), "DIR/b.mcap: no such file or folder");
  std::ofstream(file) << "\x89MCAP1\r\nrest";
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: an MCAP file of major version '1' (vins reads version 0)");
  Bytes zstd_file = {0x28, 0xb5, 0x2f, 0xfd, 0, 0, 0, 0};
  save(zstd_file);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: a zstd-compressed file (rosbag2's compression_mode file): decompress it "
            "first (`zstd -d`)");

  Bytes damaged = mcap_of(s);
  damaged[kChunk + 400] ^= 0xff;  // inside the first chunk's records
  save(damaged);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: byte 42: a chunk whose records fail their CRC (damaged file)");
  // The chunk's records field starts after its prefix (9) and its fields (28, then the
  // compression "zstd" (4 + 4) and the records' length (8)): there, the zstd frame's magic.
  Bytes damaged_zstd = mcap_of(s, McapTestWriter("zstd"));
  damaged_zstd[kChunk + 9 + 28 + 8 + 8] ^= 0xff;
  save(damaged_zstd);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: byte 42: a zstd chunk does not decompress (zstd: Unknown frame "
            "descriptor)");
  save(mcap_of(s, McapTestWriter("brotli")));
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: byte 42: a chunk compressed with 'brotli': vins reads uncompressed, zstd "
            "and lz4 chunks");
  Bytes huge = mcap_of(s, McapTestWriter("zstd"));
  // The chunk's uncompressed_size, after its opcode, length and two timestamps.
  std::fill(huge.begin() + kChunk + 9 + 16, huge.begin() + kChunk + 9 + 24, 0xff);
  save(huge);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: byte 42: a zstd chunk claims 18446744073709551615 bytes uncompressed (at "
            "most 1073741824)");
  Bytes bad_summary = mcap_of(s);
  // The footer's summary_start, 20 bytes of content before the trailing magic.
  std::fill(bad_summary.end() - 8 - 20, bad_summary.end() - 8 - 12, 0xee);
  save(bad_summary);
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: byte " + std::to_string(bad_summary.size() - 8 - 29) +
                ": the footer's summary_start 17216961135462248174 is past the end of the file");

  // Messages the decoder cannot read: another encoding, big-endian CDR.
  McapTestWriter json;
  const std::uint16_t cam = json.channel("/cam0/image_raw", "sensor_msgs/msg/Image");
  const std::uint16_t imu = json.channel("/imu0", "sensor_msgs/msg/Imu", "json");
  const Bytes gray =
      vins::test::cdr_image(cv::Mat(480, 752, CV_8UC1, cv::Scalar(90)), "mono8", 1000000000);
  json.message(cam, 1000000000, gray);
  json.message(imu, 1000000000, Bytes{'{', '}'});
  save(json.finish());
  // The IMU message comes after the image's schema, channel and message, and its own.
  const std::size_t json_imu = kRecords + schema_bytes("sensor_msgs/msg/Image") +
                               channel_bytes("/cam0/image_raw", "cdr") +
                               message_bytes(gray.size()) + schema_bytes("sensor_msgs/msg/Imu") +
                               channel_bytes("/imu0", "json");
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: sensor_msgs/msg/Imu message at byte " + std::to_string(json_imu) +
                " on /imu0: message encoding 'json' is not read (ros1 or cdr is)");
  McapTestWriter big;
  big.channel("/cam0/image_raw", "sensor_msgs/msg/Image");
  const std::uint16_t big_imu = big.channel("/imu0", "sensor_msgs/msg/Imu");
  Bytes big_endian = vins::test::cdr_imu(s.data.imu()[0]);
  big_endian[1] = 0x00;
  big.message(big_imu, 1000000000, big_endian);
  save(big.finish());
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: sensor_msgs/msg/Imu message at byte " + std::to_string(first_imu) +
                " on /imu0: CDR representation 0x0000 is not read (little-endian CDR or XCDR2 "
                "is)");

  // A message shorter than its fields, a string without its NUL.
  for (const bool no_nul : {false, true}) {
    McapTestWriter w;
    w.channel("/cam0/image_raw", "sensor_msgs/msg/Image");
    const std::uint16_t imu_channel = w.channel("/imu0", "sensor_msgs/msg/Imu");
    Bytes bad = vins::test::cdr_imu(s.data.imu()[0]);
    if (no_nul) {
      bad[4 + 8 + 4 + 4] = 'x';  // the frame id "imu4": its NUL after the 4 characters
    } else {
      bad.resize(100);
    }
    w.message(imu_channel, 1000000000, bad);
    save(w.finish());
    EXPECT_EQ(error_of(o, dir.path()), "DIR/b.mcap: sensor_msgs/msg/Imu message at byte " +
                                           std::to_string(first_imu) + " on /imu0: " +
                                           (no_nul ? "a string without its terminating NUL"
                                                   : "shorter than its fields (100 bytes)"));
  }

  // An empty CompressedImage.
  McapTestWriter empty;
  const std::uint16_t compressed =
      empty.channel("/cam0/image_raw", "sensor_msgs/msg/CompressedImage");
  empty.channel("/imu0", "sensor_msgs/msg/Imu");
  vins::test::CdrWriter no_data;
  no_data.header(1000000000, "cam0");
  no_data.string("jpeg");
  no_data.u32(0);
  empty.message(compressed, 1000000000, no_data.bytes());
  save(empty.finish());
  EXPECT_EQ(error_of(o, dir.path()),
            "DIR/b.mcap: sensor_msgs/msg/CompressedImage message at byte " +
                std::to_string(kRecords + schema_bytes("sensor_msgs/msg/CompressedImage") +
                               channel_bytes("/cam0/image_raw", "cdr")) +
                " on /cam0/image_raw: the jpeg image is empty");

  // SQLite: another database, a message on a topic the bag does not have, repeated stamps.
  const fs::path db = dir.path() / "b.db3";
  BagConversionOptions odb = options_for(s, db, dir.path() / "out");
  {
    sqlite3* other = nullptr;
    sqlite3_open(db.string().c_str(), &other);
    sqlite3_exec(other, "CREATE TABLE t(x INTEGER);", nullptr, nullptr, nullptr);
    sqlite3_close(other);
  }
  EXPECT_EQ(error_of(odb, dir.path()),
            "DIR/b.db3: not a rosbag2 database (its topics table: no such table: topics)");
  fs::remove(db);
  std::vector<SqliteTestWriter::Message> messages = messages_of(s);
  messages[3].topic = 5;
  SqliteTestWriter::write(db.string(), kTopics, messages);
  EXPECT_EQ(error_of(odb, dir.path()),
            "DIR/b.db3: message with id 4 is on topic id 6, which the topics table does not have");
  fs::remove(db);
  messages = messages_of(s);
  messages.insert(messages.begin() + 2, messages[1]);
  SqliteTestWriter::write(db.string(), kTopics, messages);
  // messages[1] is the first image (after the IMU sample at its stamp).
  EXPECT_EQ(error_of(odb, dir.path()),
            "DIR/b.db3: /cam0/image_raw message with id 3: its header stamp " +
                std::to_string(s.data.images()[0].t_ns) +
                " ns is also the stamp of the message with id 2");

  // A folder without bag files.
  fs::create_directories(dir.path() / "empty");
  BagConversionOptions folder = options_for(s, dir.path() / "empty", dir.path() / "out");
  EXPECT_EQ(error_of(folder, dir.path()),
            "DIR/empty: a folder without .mcap or .db3 files (not a rosbag2 bag)");
  // A folder of separate bags, without metadata.yaml: not read as one split bag.
  McapTestWriter one;
  one.channel("/imu0", "sensor_msgs/msg/Imu");
  const Bytes bytes = one.finish();
  for (const char* name : {"morning.mcap", "evening.mcap"}) {
    vins::test::BagTestWriter::save((dir.path() / "empty" / name).string(), bytes);
  }
  EXPECT_EQ(error_of(folder, dir.path()),
            "DIR/empty: a folder of 2 bag files (evening.mcap, morning.mcap) without "
            "metadata.yaml, not named as the parts of one split bag (NAME_0.mcap, NAME_1.mcap, "
            "...): give one file as --bag");
  // Parts compressed whole by rosbag2: that is what is said.
  for (const char* name : {"morning.mcap", "evening.mcap"}) fs::remove(dir.path() / "empty" / name);
  for (const char* name : {"run_0.mcap.zstd", "run_1.mcap.zstd"}) {
    vins::test::BagTestWriter::save((dir.path() / "empty" / name).string(),
                                    Bytes{0x28, 0xb5, 0x2f, 0xfd, 0});
  }
  EXPECT_EQ(error_of(folder, dir.path()),
            "DIR/empty/run_0.mcap.zstd: a zstd-compressed file (rosbag2's compression_mode "
            "file): decompress it first (`zstd -d`)");
}

}  // namespace
}  // namespace vins::datasets
