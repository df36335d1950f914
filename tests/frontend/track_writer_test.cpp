// TrackWriter: csv content, per-image flushing, overlay images, clear errors.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "frontend/track_writer.h"

namespace vins::frontend {
namespace {

namespace fs = std::filesystem;

FrameFeatures make_frame(std::int64_t t_ns, int n, int length) {
  FrameFeatures f;
  f.t_ns = t_ns;
  for (int i = 0; i < n; ++i) {
    FeatureObservation o;
    o.id = 10 + i;
    o.uv = Eigen::Vector2d(100.0 + 30.0 * i + 0.25 * length, 200.5);
    o.xy = Eigen::Vector2d(-0.123456789 + i, 0.5);
    o.track_length = length;
    f.features.push_back(o);
  }
  return f;
}

std::vector<std::string> read_lines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("vins_track_writer_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(TrackWriter, CsvIsWrittenAndFlushedPerImage) {
  const fs::path dir = temp_dir("csv");
  TrackWriter writer((dir / "tracks.csv").string());
  EXPECT_EQ(read_lines(dir / "tracks.csv"), std::vector<std::string>{"t_ns,id,u,v,x_norm,y_norm"});
  writer.write(make_frame(1403715273262142976LL, 3, 1));
  std::vector<std::string> lines = read_lines(dir / "tracks.csv");  // writer still open
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[1], "1403715273262142976,10,100.2500,200.5000,-0.123456789,0.500000000");
  EXPECT_EQ(lines[3], "1403715273262142976,12,160.2500,200.5000,1.876543211,0.500000000");
  writer.write(make_frame(1403715273312143104LL, 2, 2));
  writer.write(FrameFeatures{});  // an image without features adds no line
  lines = read_lines(dir / "tracks.csv");
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[5].substr(0, 23), "1403715273312143104,11,");
  EXPECT_EQ(writer.frames_written(), 3u);
  fs::remove_all(dir);
}

TEST(TrackWriter, OverlayImagesPerFrame) {
  const fs::path dir = temp_dir("overlay");
  TrackWriter writer((dir / "tracks.csv").string(), (dir / "tracks").string());
  const cv::Mat gray(480, 752, CV_8UC1, cv::Scalar(90));
  writer.write(make_frame(5, 4, 1), gray);
  writer.write(make_frame(7, 4, 30), gray);
  for (const char* name : {"5.png", "7.png"}) {
    const cv::Mat img = cv::imread((dir / "tracks" / name).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty()) << name;
    EXPECT_EQ(img.cols, 752);
    EXPECT_EQ(img.rows, 480);
    EXPECT_EQ(img.channels(), 3);
  }
  // New tracks are blue, long ones red, and the background is untouched.
  const cv::Mat first = cv::imread((dir / "tracks" / "5.png").string());
  const cv::Mat second = cv::imread((dir / "tracks" / "7.png").string());
  const cv::Vec3b blue = first.at<cv::Vec3b>(200, 100);  // feature 10 at (100.25, 200.5)
  const cv::Vec3b red = second.at<cv::Vec3b>(200, 107);  // at (107.5, 200.5)
  EXPECT_GT(blue[0], 150);
  EXPECT_LT(blue[2], 100);
  EXPECT_GT(red[2], 150);
  EXPECT_LT(red[0], 100);
  EXPECT_EQ(first.at<cv::Vec3b>(10, 10), cv::Vec3b(90, 90, 90));
  EXPECT_THROW(writer.write(make_frame(9, 1, 1)), std::runtime_error);  // no image
  fs::remove_all(dir);
}

TEST(TrackWriter, OverlaysShadeWhatTheMaskHides) {
  const fs::path dir = temp_dir("mask");
  cv::Mat usable(480, 752, CV_8UC1, cv::Scalar(255));
  usable.rowRange(400, 480).setTo(0);
  TrackWriter writer((dir / "tracks.csv").string(), (dir / "tracks").string(), usable);
  writer.write(make_frame(5, 2, 1), cv::Mat(480, 752, CV_8UC1, cv::Scalar(90)));
  const cv::Mat img = cv::imread((dir / "tracks" / "5.png").string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.at<cv::Vec3b>(399, 10), cv::Vec3b(90, 90, 90));
  EXPECT_EQ(img.at<cv::Vec3b>(400, 10), cv::Vec3b(125, 45, 125));  // (90 + 160) / 2, 90 / 2
  EXPECT_EQ(img.at<cv::Vec3b>(479, 751), cv::Vec3b(125, 45, 125));
  fs::remove_all(dir);
}

TEST(TrackWriter, UnwritablePathsAreClearErrors) {
  const fs::path dir = temp_dir("errors");
  try {
    TrackWriter w((dir / "no" / "such" / "dir" / "tracks.csv").string());
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("tracks.csv"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "file").put('x');
  EXPECT_THROW(TrackWriter((dir / "t.csv").string(), (dir / "file" / "sub").string()),
               std::runtime_error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace vins::frontend
