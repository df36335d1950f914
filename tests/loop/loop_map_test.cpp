// The map file of loop/loop_map.h: a round trip keeps every value bit for bit, and each kind of
// damage is refused with its own one-line message naming the file (and the keyframe).
#include "loop/loop_map.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "datasets/input_error.h"

namespace vins::loop {
namespace {

namespace fs = std::filesystem;

std::vector<MapKeyframe> sample_map() {
  std::vector<MapKeyframe> out;
  for (int k = 0; k < 3; ++k) {
    MapKeyframe m;
    m.t_ns = 1'400'000'000'000'000'000LL + k * 50'000'000LL;
    m.T_w_b.linear() =
        Eigen::AngleAxisd(0.3 * k + 0.1, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    m.T_w_b.translation() = Eigen::Vector3d(0.1 * k, -1.0 / 3.0, 2.0 + k);
    m.T_b_c.linear() = Eigen::AngleAxisd(1.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    m.T_b_c.translation() = Eigen::Vector3d(-0.02, 0.07, 0.01);
    m.descriptors = cv::Mat(k + 2, 32, CV_8UC1);
    for (int r = 0; r < m.descriptors.rows; ++r) {
      for (int c = 0; c < 32; ++c)
        m.descriptors.at<unsigned char>(r, c) = static_cast<unsigned char>(7 * r + 13 * c + k);
      m.xy.emplace_back(0.01 * r - 0.3, 1e-7 * r);
    }
    out.push_back(m);
  }
  return out;
}

/// body with its FNV-1a checksum appended, as write_map seals a map: a damaged body that still
/// passes the checksum, to reach the structural checks behind it.
std::string sealed(const std::string& body) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : body) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  std::string out = body;
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((h >> (8 * i)) & 0xff));
  return out;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// The error read_map gives for a file holding these bytes, with its exit code.
std::pair<std::string, int> error_of(const fs::path& p, const std::string& bytes) {
  write_bytes(p, bytes);
  try {
    read_map(p.string());
  } catch (const datasets::InputError& e) {
    return {e.what(), e.exit_code()};
  }
  return {"no error", 0};
}

class LoopMapFile : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder per test and process: CTest runs the tests of this file side by side.
    dir_ = fs::temp_directory_path() /
           ("vins_loop_map_test_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(LoopMapFile, ARoundTripKeepsEveryValue) {
  const std::vector<MapKeyframe> map = sample_map();
  write_map((dir_ / "m.bin").string(), map);
  const std::vector<MapKeyframe> back = read_map((dir_ / "m.bin").string());
  ASSERT_EQ(back.size(), map.size());
  for (std::size_t k = 0; k < map.size(); ++k) {
    EXPECT_EQ(back[k].t_ns, map[k].t_ns);
    EXPECT_EQ(back[k].T_w_b.translation(), map[k].T_w_b.translation());
    EXPECT_LT((back[k].T_w_b.linear() - map[k].T_w_b.linear()).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((back[k].T_b_c.matrix() - map[k].T_b_c.matrix()).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_EQ(back[k].xy, map[k].xy);
    ASSERT_EQ(back[k].descriptors.rows, map[k].descriptors.rows);
    EXPECT_EQ(cv::norm(back[k].descriptors, map[k].descriptors, cv::NORM_INF), 0.0);
  }
  // 13 + 4 + 8 header bytes; per keyframe 8 + 56 + 56 + 4, and 48 per corner (2 + 3 + 4); the
  // 8-byte checksum.
  EXPECT_EQ(read_bytes(dir_ / "m.bin").size(), 25u + 3u * 124u + 9u * 48u + 8u);
  // A map of no keyframe (a run that never initialized saves one) reads back as such.
  write_map((dir_ / "empty.bin").string(), {});
  EXPECT_EQ(read_bytes(dir_ / "empty.bin").size(), 33u);
  EXPECT_TRUE(read_map((dir_ / "empty.bin").string()).empty());
}

TEST_F(LoopMapFile, EachDamageHasItsMessage) {
  write_map((dir_ / "m.bin").string(), sample_map());
  const std::string good = read_bytes(dir_ / "m.bin");
  ASSERT_EQ(sealed(good.substr(0, good.size() - 8)), good);
  const std::string body = good.substr(0, good.size() - 8);
  const std::string f = (dir_ / "bad.bin").string();
  const auto with = [&](std::size_t at, const std::string& bytes) {
    std::string b = body;
    b.replace(at, bytes.size(), bytes);
    return b;
  };
  const std::string checksum =
      f + ": its checksum does not match its content (a truncated or altered file)";
  const std::string nan_bits = [] {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::string s(8, '\0');
    std::memcpy(s.data(), &nan, 8);
    return s;
  }();
  // The first keyframe starts at 25; its T_w_b x at 33, its qw at 81, its corner count at 145,
  // its first corner's x at 149.
  const std::vector<std::pair<std::string, std::pair<std::string, int>>> cases = {
      {"", {f + ": not a vins-drt map (vins run --save-map writes them)", 11}},
      {"vins-drt map?" + good.substr(13),
       {f + ": not a vins-drt map (vins run --save-map writes them)", 11}},
      {with(13, std::string("\x02\0\0\0", 4)),
       {f + ": map version 2, this build reads version 1", 11}},
      // Truncated, extended, or one bit of a descriptor flipped: the checksum.
      {good.substr(0, 20), {checksum, 11}},
      {good.substr(0, good.size() - 5), {checksum, 11}},
      {good + "xy", {checksum, 11}},
      {with(200, std::string(1, static_cast<char>(body[200] ^ 0x10))) + good.substr(body.size()),
       {checksum, 11}},
      // Damage behind a right checksum (a writer's bug): the structure's own checks.
      {sealed(good.substr(0, 20)), {f + ": truncated (the file ends inside it)", 11}},
      {sealed(body.substr(0, body.size() - 5)),
       {f + ": keyframe 2: truncated (the file ends inside it)", 11}},
      {sealed(body + "xy"), {f + ": 2 bytes after the last keyframe (a damaged file)", 11}},
      {sealed(with(33, nan_bits)), {f + ": keyframe 0: T_w_b is not finite", 12}},
      {sealed(with(81, std::string(8, '\0'))),
       {f + ": keyframe 0: T_w_b has a rotation quaternion of norm " +
            std::to_string(std::sqrt(
                1.0 - std::pow(Eigen::Quaterniond(sample_map()[0].T_w_b.linear()).w(), 2))),
        11}},
      {sealed(with(145, std::string("\xff\xff\x01\0", 4))),
       {f + ": keyframe 0: 131071 corners, more than 100000 (a damaged file)", 11}},
      {sealed(with(149, nan_bits)), {f + ": keyframe 0: corner 0 is not finite", 12}},
  };
  for (const auto& [bytes, expected] : cases) EXPECT_EQ(error_of(f, bytes), expected);
  try {
    read_map(dir_.string());
    ADD_FAILURE() << "no error";
  } catch (const datasets::InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir_.string() + ": not a file");
    EXPECT_EQ(e.exit_code(), 10);
  }
  try {
    read_map((dir_ / "none.bin").string());
    ADD_FAILURE() << "no error";
  } catch (const datasets::InputError& e) {
    EXPECT_EQ(std::string(e.what()), (dir_ / "none.bin").string() + ": file does not exist");
    EXPECT_EQ(e.exit_code(), 10);
  }
  try {
    write_map((dir_ / "no_such_folder" / "m.bin").string(), sample_map());
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir_ / "no_such_folder" / "m.bin").string() + ": cannot write");
  }
}

}  // namespace
}  // namespace vins::loop
