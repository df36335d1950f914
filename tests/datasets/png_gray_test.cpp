// The fast 8-bit grayscale PNG decoder: pixel for pixel cv::imread on every filter type, on the
// real EuRoC images and on `vins sim`-style files, and a decline (false) for everything else.
#include "datasets/png_gray.h"

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "datasets/euroc_fixture.h"
#include "datasets/euroc_reader.h"
#include "datasets/png_test_writer.h"

namespace vins::datasets {
namespace {

namespace fs = std::filesystem;
using testing::chunk;
using testing::deflate;
using testing::ihdr;
using testing::kPngSignature;
using testing::real_clip;
using testing::TempDir;
using testing::write_text;

int paeth_reference(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  if (pb <= pc) return b;
  return c;
}

/// The filtered scanlines of img (one filter byte per row, filters[y % size]).
std::string filtered(const cv::Mat& img, const std::vector<int>& filters) {
  std::string raw;
  for (int y = 0; y < img.rows; ++y) {
    const int f = filters[static_cast<std::size_t>(y) % filters.size()];
    raw += static_cast<char>(f);
    for (int x = 0; x < img.cols; ++x) {
      const int v = img.at<uchar>(y, x);
      const int a = x > 0 ? img.at<uchar>(y, x - 1) : 0;
      const int b = y > 0 ? img.at<uchar>(y - 1, x) : 0;
      const int c = x > 0 && y > 0 ? img.at<uchar>(y - 1, x - 1) : 0;
      const int pred = f == 0   ? 0
                       : f == 1 ? a
                       : f == 2 ? b
                       : f == 3 ? (a + b) / 2
                                : paeth_reference(a, b, c);
      raw += static_cast<char>((v - pred) & 0xff);
    }
  }
  return raw;
}

/// A grayscale PNG of img with the given row filters, its zlib stream split into idat_parts
/// IDAT chunks, and `extra` chunks before the first IDAT.
std::string gray_png(const cv::Mat& img, const std::vector<int>& filters, int level = 6,
                     int idat_parts = 1, const std::string& extra = "") {
  const std::string z = deflate(filtered(img, filters), level);
  std::string png = kPngSignature + ihdr(img.cols, img.rows) + extra;
  const std::size_t part = z.size() / static_cast<std::size_t>(idat_parts) + 1;
  for (std::size_t pos = 0; pos < z.size(); pos += part) png += chunk("IDAT", z.substr(pos, part));
  return png + chunk("IEND", "");
}

cv::Mat random_image(int width, int height, int seed) {
  cv::Mat img(height, width, CV_8UC1);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  // Smooth patches as well, so the predictors pick each of a, b and c.
  cv::Mat ramp(height, width, CV_8UC1);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      ramp.at<uchar>(y, x) = static_cast<uchar>((3 * x + 5 * y) & 0xff);
  if (width >= 2)
    ramp(cv::Rect(0, 0, width / 2, height)).copyTo(img(cv::Rect(0, 0, width / 2, height)));
  return img;
}

/// Decodes the bytes with the fast decoder (writing them to a file first); *damage gets the
/// decoder's damage() when given.
bool decode_bytes(const std::string& bytes, cv::Mat* out, std::string* damage = nullptr) {
  TempDir dir("png");
  const fs::path p = dir.path() / "image.png";
  write_text(p, bytes);
  GrayPngDecoder decoder;
  const bool ok = decoder.decode(p.string(), out);
  if (damage) *damage = decoder.damage();
  return ok;
}

void expect_same(const cv::Mat& a, const cv::Mat& b) {
  ASSERT_EQ(a.type(), CV_8UC1);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
}

TEST(GrayPng, EveryFilterTypeAndWidthDecodesToTheImageAndToWhatOpenCvReads) {
  TempDir dir("png_filters");
  // Filter sequences: each type alone, runs of Paeth longer and shorter than the 4-row group,
  // and a mix like the EuRoC images' (Paeth and Average).
  const std::vector<std::vector<int>> sequences = {
      {0}, {1}, {2}, {3}, {4}, {4, 4, 4, 4, 4, 3}, {4, 4, 1}, {4, 3, 4, 4, 4, 4, 2, 0}};
  for (const int width : {1, 2, 3, 5, 17, 752}) {
    for (const int height : {1, 3, 9}) {
      const cv::Mat img = random_image(width, height, width * 31 + height);
      for (const std::vector<int>& filters : sequences) {
        const std::string png = gray_png(img, filters, 6, 1 + width % 3);
        const fs::path p = dir.path() / "f.png";
        write_text(p, png);
        cv::Mat fast;
        GrayPngDecoder decoder;
        ASSERT_TRUE(decoder.decode(p.string(), &fast)) << width << "x" << height;
        SCOPED_TRACE(std::to_string(width) + "x" + std::to_string(height) + " filter " +
                     std::to_string(filters.front()));
        expect_same(fast, img);
        expect_same(fast, cv::imread(p.string(), cv::IMREAD_GRAYSCALE));
      }
    }
  }
}

TEST(GrayPng, RealEurocImagesAndOpenCvWrittenFilesMatchImread) {
  GrayPngDecoder decoder;  // one decoder for all: its buffers are reused
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(real_clip() / "mav0/cam0/data")) {
    if (checked == 5) break;
    cv::Mat fast;
    ASSERT_TRUE(decoder.decode(entry.path().string(), &fast)) << entry.path();
    expect_same(fast, cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE));
    ++checked;
  }
  EXPECT_EQ(checked, 5);

  TempDir dir("png_cv");
  const cv::Mat img = random_image(752, 480, 7);
  for (const int level : {0, 1, 9}) {
    const fs::path p = dir.path() / ("cv" + std::to_string(level) + ".png");
    ASSERT_TRUE(cv::imwrite(p.string(), img, {cv::IMWRITE_PNG_COMPRESSION, level}));
    cv::Mat fast;
    ASSERT_TRUE(decoder.decode(p.string(), &fast)) << level;
    expect_same(fast, img);
  }
}

TEST(GrayPng, TextChunksAreSkipped) {
  const cv::Mat img = random_image(20, 6, 3);
  cv::Mat fast;
  ASSERT_TRUE(
      decode_bytes(gray_png(img, {4}, 6, 2, chunk("tEXt", std::string("Comment\0x", 9))), &fast));
  expect_same(fast, img);
}

TEST(GrayPng, DeclinesEveryOtherFileLeavingTheOutputUntouched) {
  const cv::Mat img = random_image(20, 6, 5);
  const std::string good = gray_png(img, {4, 1});
  const std::string z = deflate(filtered(img, {4}), 6);
  const std::string tail = chunk("IDAT", z) + chunk("IEND", "");

  std::vector<std::pair<std::string, std::string>> cases;
  cases.emplace_back("not a png", "hello, world\n");
  cases.emplace_back("empty file", "");
  cases.emplace_back("signature only", kPngSignature);
  cases.emplace_back("truncated", good.substr(0, good.size() - 20));
  cases.emplace_back("no IEND", good.substr(0, good.size() - 12));
  std::string bad_crc = good;
  bad_crc[kPngSignature.size() + 20] ^= 0x01;  // inside the IHDR's CRC
  cases.emplace_back("bad IHDR crc", bad_crc);
  std::string bad_data = good;
  bad_data[good.size() - 20] ^= 0x40;  // inside the IDAT payload: its CRC no longer matches
  cases.emplace_back("bad IDAT crc", bad_data);
  cases.emplace_back("16-bit", kPngSignature + ihdr(20, 6, 16, 0) + tail);
  cases.emplace_back("rgb", kPngSignature + ihdr(20, 6, 8, 2) + tail);
  cases.emplace_back("grey + alpha", kPngSignature + ihdr(20, 6, 8, 4) + tail);
  cases.emplace_back("palette", kPngSignature + ihdr(20, 6, 8, 3) + tail);
  cases.emplace_back("interlaced", kPngSignature + ihdr(20, 6, 8, 0, 1) + tail);
  cases.emplace_back("transparency chunk",
                     kPngSignature + ihdr(20, 6) + chunk("tRNS", std::string("\0\7", 2)) + tail);
  cases.emplace_back("gamma chunk", kPngSignature + ihdr(20, 6) +
                                        chunk("gAMA", std::string("\0\0\xb1\x8f", 4)) + tail);
  cases.emplace_back("IDAT before IHDR", kPngSignature + tail);
  cases.emplace_back("too few rows", kPngSignature + ihdr(20, 7) + tail);
  cases.emplace_back("too many rows", kPngSignature + ihdr(20, 5) + tail);
  cases.emplace_back("zero width", kPngSignature + ihdr(0, 6) + tail);
  cases.emplace_back("65536 x 65536 header", kPngSignature + ihdr(65536, 65536) + tail);
  std::string raw = filtered(img, {4});
  raw[0] = 5;  // no such filter type
  cases.emplace_back("filter type 5", kPngSignature + ihdr(20, 6) + chunk("IDAT", deflate(raw, 6)) +
                                          chunk("IEND", ""));
  cases.emplace_back("not zlib", kPngSignature + ihdr(20, 6) +
                                     chunk("IDAT", std::string(200, 'x')) + chunk("IEND", ""));

  // Damaged files, and PNGs of other kinds whose image data does not fit their header, are
  // reported by the decoder (libpng would print lines of its own, or take in the damage with
  // only a warning); sound PNGs of other kinds, and files that are no PNG at all, are left to
  // the caller.
  const std::string rows = "damaged PNG: its image data does not decode to the ";
  const std::map<std::string, std::string> damaged = {
      {"signature only", "truncated PNG: 8 bytes, the file ends inside a chunk header at byte 8"},
      {"truncated", "truncated PNG: 129 bytes, chunk at byte 33 claims 92 bytes of data"},
      {"no IEND", "truncated PNG: 137 bytes, the file ends inside a chunk header at byte 137"},
      {"bad IHDR crc", "damaged PNG: the chunk at byte 8 fails its CRC"},
      {"bad IDAT crc", "damaged PNG: the chunk at byte 33 fails its CRC"},
      {"16-bit",
       rows +
           "20x6 16-bit gray pixels of its header: row 1 has the filter type 212 (PNG has 0 to 4)"},
      {"rgb",
       rows + "20x6 RGB pixels of its header: row 1 has the filter type 182 (PNG has 0 to 4)"},
      {"grey + alpha",
       rows +
           "20x6 gray+alpha pixels of its header: row 1 has the filter type 212 (PNG has 0 to 4)"},
      {"palette",
       "damaged PNG: a palette image without a palette (PLTE) before its image data (IDAT)"},
      {"interlaced", rows + "20x6 interlaced gray pixels of its header: row 0 of interlace pass 4 "
                            "has the filter type 196 (PNG has 0 to 4)"},
      {"IDAT before IHDR", "damaged PNG: the first chunk is IDAT, not IHDR"},
      {"too few rows",
       rows + "20x7 gray pixels of its header: it inflates to 126 bytes, not the 147 of its rows"},
      {"too many rows",
       rows + "20x5 gray pixels of its header: it inflates to more than the 105 bytes of its rows"},
      {"zero width", "damaged PNG: its header (IHDR) gives a width of 0"},
      {"65536 x 65536 header",
       "PNG of 65536x65536 pixels, larger than vins reads (at most 65536 on a side and 67108864 in "
       "all)"},
      {"filter type 5",
       rows + "20x6 gray pixels of its header: row 0 has the filter type 5 (PNG has 0 to 4)"},
      {"not zlib", rows + "20x6 gray pixels of its header: zlib reports 'incorrect header check'"},
  };
  for (const auto& [name, bytes] : cases) {
    cv::Mat out(2, 2, CV_8UC1, cv::Scalar(42));
    std::string damage;
    EXPECT_FALSE(decode_bytes(bytes, &out, &damage)) << name;
    EXPECT_EQ(out.size(), cv::Size(2, 2)) << name;
    EXPECT_EQ(out.at<uchar>(0, 0), 42) << name;
    const auto it = damaged.find(name);
    EXPECT_EQ(damage, it == damaged.end() ? "" : it->second) << name;
  }
  cv::Mat out;
  GrayPngDecoder decoder;
  EXPECT_FALSE(decoder.decode("/nonexistent/vins/image.png", &out));
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(decoder.damage(), "the file cannot be read (No such file or directory)");
  EXPECT_EQ(decoder.format(), ImageFormat::kOther);
  cv::Mat good_out;
  EXPECT_TRUE(decode_bytes(good, &good_out));  // the unmodified file does decode
  expect_same(good_out, img);
}

TEST(GrayPng, TheDatasetReadsDeclinedFilesWithOpenCv) {
  // A colour image (declined by the fast decoder) still loads, as OpenCV's grey conversion.
  TempDir dir("png_rgb");
  testing::write_small_dataset(dir.path());
  const fs::path png =
      dir.path() / "mav0/cam0/data" / (std::to_string(testing::SmallDataset::kT0) + ".png");
  cv::Mat colour(480, 752, CV_8UC3, cv::Scalar(10, 120, 250));
  colour(cv::Rect(100, 50, 200, 100)).setTo(cv::Scalar(200, 30, 90));
  ASSERT_TRUE(cv::imwrite(png.string(), colour));
  cv::Mat fast;
  GrayPngDecoder decoder;
  ASSERT_FALSE(decoder.decode(png.string(), &fast));
  const EurocDataset ds = EurocDataset::open(dir.path().string());
  expect_same(ds.load_image(0), cv::imread(png.string(), cv::IMREAD_GRAYSCALE));
  // The others are the fixture's grey ramps, through the fast path.
  const cv::Mat second = ds.load_image(1);
  EXPECT_EQ(second.at<uchar>(10, 20), (10 + 20 + 16) % 256);

  // A 16-bit grey image (TUM-VI's PNGs are) loads as its high byte.
  cv::Mat deep(480, 752, CV_16UC1, cv::Scalar(0x1234));
  deep(cv::Rect(300, 200, 50, 40)).setTo(cv::Scalar(0xfe01));
  ASSERT_TRUE(cv::imwrite(png.string(), deep));
  ASSERT_FALSE(decoder.decode(png.string(), &fast));
  const cv::Mat high = EurocDataset::open(dir.path().string()).load_image(0);
  ASSERT_EQ(high.type(), CV_8UC1);
  EXPECT_EQ(high.at<uchar>(10, 10), 0x12);
  EXPECT_EQ(high.at<uchar>(210, 310), 0xfe);
}

}  // namespace
}  // namespace vins::datasets
