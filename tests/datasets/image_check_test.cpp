// The checks of PNG and JPEG files before OpenCV decodes them (datasets/image_check.h), through
// the decoder that makes them (GrayPngDecoder): each damaged file found by fuzzing is one line
// naming the damage, sound files of every kind are left to OpenCV, which then prints nothing,
// and a seeded fuzz of damaged files never lets OpenCV print a line.
#include "datasets/image_check.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/euroc_fixture.h"
#include "datasets/png_gray.h"
#include "datasets/png_test_writer.h"

namespace vins::datasets {
namespace {

namespace fs = std::filesystem;
using testing::chunk;
using testing::deflate;
using testing::ihdr;
using testing::kPngSignature;
using testing::put32;
using testing::TempDir;
using testing::write_text;

struct Verdict {
  bool decoded = false;
  std::string damage;
  ImageFormat format = ImageFormat::kOther;
};

/// What the decoder makes of a file holding `bytes`.
Verdict check(const std::string& bytes) {
  TempDir dir("image_check");
  const fs::path p = dir.path() / "image.png";
  write_text(p, bytes);
  GrayPngDecoder decoder;
  cv::Mat image;
  Verdict v;
  v.decoded = decoder.decode(p.string(), &image);
  v.damage = decoder.damage();
  v.format = decoder.format();
  return v;
}

/// What cv::imread(IMREAD_GRAYSCALE) prints to stderr on a file holding `bytes`; *size gets the
/// size of the image it returns.
std::string opencv_stderr(const std::string& bytes, cv::Size* size) {
  TempDir dir("image_check_cv");
  const fs::path p = dir.path() / "image.png";
  write_text(p, bytes);
  ::testing::internal::CaptureStderr();
  cv::Mat image;
  try {
    image = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception&) {
    image.release();
  }
  *size = image.size();
  return ::testing::internal::GetCapturedStderr();
}

/// Samples per pixel of a PNG colour type.
int channels(int colour) {
  switch (colour) {
    case 2:
      return 3;
    case 4:
      return 2;
    case 6:
      return 4;
    default:
      return 1;
  }
}

/// Unfiltered rows (filter byte 0) of random samples for an image of the given kind: every row
/// of every pass when interlaced. A palette image's indices stay below 2^depth.
std::string raw_rows(std::uint32_t width, std::uint32_t height, int depth, int colour,
                     int interlace, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> passes;  // width, rows
  if (interlace == 0) {
    passes.emplace_back(width, height);
  } else {
    const int adam7[7][4] = {{0, 0, 8, 8}, {4, 0, 8, 8}, {0, 4, 4, 8}, {2, 0, 4, 4},
                             {0, 2, 2, 4}, {1, 0, 2, 2}, {0, 1, 1, 2}};
    for (const auto& a : adam7) {
      const std::uint32_t w =
          width > static_cast<std::uint32_t>(a[0]) ? (width - a[0] + a[2] - 1) / a[2] : 0;
      const std::uint32_t r =
          height > static_cast<std::uint32_t>(a[1]) ? (height - a[1] + a[3] - 1) / a[3] : 0;
      if (w > 0 && r > 0) passes.emplace_back(w, r);
    }
  }
  std::string raw;
  for (const auto& [w, rows] : passes) {
    const std::size_t bytes = (static_cast<std::size_t>(w) * depth * channels(colour) + 7) / 8;
    for (std::uint32_t y = 0; y < rows; ++y) {
      raw += '\0';
      for (std::size_t i = 0; i < bytes; ++i) raw += static_cast<char>(rng() & 0xff);
    }
  }
  return raw;
}

/// A palette of 2^depth colours (at most 256).
std::string palette(int depth) {
  std::string p;
  for (int i = 0; i < (1 << std::min(depth, 8)); ++i) {
    p += static_cast<char>(i);
    p += static_cast<char>(255 - i);
    p += static_cast<char>(i * 7);
  }
  return chunk("PLTE", p);
}

/// A sound PNG of the given kind, 20x6 unless told, with `extra` chunks before the palette.
std::string sound_png(int depth, int colour, int interlace = 0, const std::string& extra = "",
                      std::uint32_t width = 20, std::uint32_t height = 6) {
  return kPngSignature + ihdr(width, height, depth, colour, interlace) + extra +
         (colour == 3 ? palette(depth) : "") +
         chunk("IDAT", deflate(raw_rows(width, height, depth, colour, interlace, 7))) +
         chunk("IEND", "");
}

cv::Mat random_gray(int width, int height, int seed) {
  cv::Mat img(height, width, CV_8UC1);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 0);
  return img;
}

std::string jpeg_of(const cv::Mat& img, const std::vector<int>& params = {}) {
  std::vector<unsigned char> bytes;
  EXPECT_TRUE(cv::imencode(".jpg", img, bytes, params));
  return std::string(bytes.begin(), bytes.end());
}

TEST(ImageCheck, EachDamagedFileIsOneLineNamingTheDamage) {
  const std::string gray_rows = raw_rows(20, 6, 8, 0, 0, 1);
  const std::string rgb_rows = raw_rows(20, 6, 8, 2, 0, 1);
  const std::string idat = chunk("IDAT", deflate(gray_rows));
  const std::string iend = chunk("IEND", "");
  const std::string jpeg = jpeg_of(random_gray(32, 24, 1));
  const auto segment_end = [&](std::size_t marker) {
    return marker + 2 +
           (static_cast<std::size_t>(static_cast<std::uint8_t>(jpeg[marker + 2])) << 8) +
           static_cast<std::uint8_t>(jpeg[marker + 3]);
  };
  const std::size_t sos = jpeg.find("\xff\xda");
  ASSERT_NE(sos, std::string::npos);
  const std::size_t sof = jpeg.find("\xff\xc0");
  ASSERT_NE(sof, std::string::npos);

  const std::string rows = "damaged PNG: its image data does not decode to the ";
  struct Case {
    std::string name;
    std::string bytes;
    std::string message;
  };
  std::vector<Case> cases = {
      // IHDR fields outside PNG's values (libpng: "Invalid IHDR data").
      {"bit depth 7", kPngSignature + ihdr(20, 6, 7, 0) + idat + iend,
       "damaged PNG: its header (IHDR) gives bit depth 7, which colour type 0 (gray) does not have "
       "(1, 2, 4, 8 or 16)"},
      {"colour type 5", kPngSignature + ihdr(20, 6, 8, 5) + idat + iend,
       "damaged PNG: its header (IHDR) gives colour type 5 (PNG has 0, 2, 3, 4 and 6)"},
      {"width 0", kPngSignature + ihdr(0, 6) + idat + iend,
       "damaged PNG: its header (IHDR) gives a width of 0"},
      {"height 2^31", kPngSignature + ihdr(20, 0x80000000U) + idat + iend,
       "damaged PNG: its header (IHDR) gives a height of 2147483648"},
      {"16-bit palette", kPngSignature + ihdr(20, 6, 16, 3) + idat + iend,
       "damaged PNG: its header (IHDR) gives bit depth 16, which colour type 3 (palette) does not "
       "have (1, 2, 4 or 8)"},
      {"interlace method 2", kPngSignature + ihdr(20, 6, 8, 0, 2) + idat + iend,
       "damaged PNG: its header (IHDR) gives interlace method 2 (PNG has 0 and 1)"},
      {"100000x100000", kPngSignature + ihdr(100000, 100000) + idat + iend,
       "PNG of 100000x100000 pixels, larger than vins reads (at most 65536 on a side and 67108864 "
       "in all)"},
      // Chunks out of order, or unknown and critical.
      {"palette without PLTE", kPngSignature + ihdr(20, 6, 8, 3) + idat + iend,
       "damaged PNG: a palette image without a palette (PLTE) before its image data (IDAT)"},
      {"PLTE after IDAT", kPngSignature + ihdr(20, 6, 8, 3) + palette(8) + idat + palette(8) + iend,
       "damaged PNG: a palette (PLTE) at byte " +
           std::to_string(33 + palette(8).size() + idat.size()) + ", after the image data (IDAT)"},
      {"PLTE of 4 bytes", kPngSignature + ihdr(20, 6, 8, 3) + chunk("PLTE", "abcd") + idat + iend,
       "damaged PNG: a palette (PLTE) of 4 bytes (3 bytes a colour, 1 to 256 colours)"},
      {"second IHDR", kPngSignature + ihdr(20, 6) + ihdr(20, 6) + idat + iend,
       "damaged PNG: a second header (IHDR) at byte 33"},
      {"IDAT after tEXt after IDAT",
       kPngSignature + ihdr(20, 6, 8, 2) + chunk("IDAT", deflate(rgb_rows).substr(0, 10)) +
           chunk("tEXt", std::string("a\0b", 3)) + chunk("IDAT", deflate(rgb_rows).substr(10)) +
           iend,
       "damaged PNG: image data (IDAT) at byte 70, after another chunk that followed the image "
       "data"},
      {"unknown critical chunk", kPngSignature + ihdr(20, 6) + chunk("CRIT", "x") + idat + iend,
       "PNG with a critical chunk vins does not know: CRIT at byte 33"},
      {"chunk type not letters",
       kPngSignature + ihdr(20, 6) + chunk(std::string("a\x01zz", 4), "") + idat + iend,
       "damaged PNG: the chunk at byte 33 has the type 61 01 7A 7A, not four letters"},
      // Image data that does not fit the header.
      {"RGB with half its rows",
       kPngSignature + ihdr(20, 6, 8, 2) + chunk("IDAT", deflate(raw_rows(20, 3, 8, 2, 0, 1))) +
           iend,
       rows + "20x6 RGB pixels of its header: it inflates to 183 bytes, not the 366 of its rows"},
      {"interlaced, filter type 7",
       kPngSignature + ihdr(20, 6, 8, 0, 1) + chunk("IDAT", deflate(std::string(132, '\7'))) + iend,
       rows + "20x6 interlaced gray pixels of its header: row 0 of interlace pass 1 has the filter "
              "type 7 (PNG has 0 to 4)"},
      {"gray with twice its data",
       kPngSignature + ihdr(20, 6) + chunk("IDAT", deflate(gray_rows + gray_rows)) + iend,
       rows + "20x6 gray pixels of its header: it inflates to more than the 126 bytes of its rows"},
      {"bytes after the zlib stream",
       kPngSignature + ihdr(20, 6, 8, 2) + chunk("IDAT", deflate(rgb_rows) + "junk") + iend,
       rows + "20x6 RGB pixels of its header: 4 bytes follow the end of its zlib stream"},
      {"zlib stream cut",
       kPngSignature + ihdr(20, 6, 8, 2) +
           chunk("IDAT", deflate(raw_rows(20, 6, 8, 2, 0, 1)).substr(0, 40)) + iend,
       rows + "20x6 RGB pixels of its header: its zlib stream stops after 33 of the 366 bytes of "
              "its rows"},
      // What only libpng finds: an ancillary chunk it warns about.
      {"gAMA of 3 bytes",
       kPngSignature + ihdr(20, 6, 8, 2) + chunk("gAMA", "abc") +
           chunk("IDAT", deflate(raw_rows(20, 6, 8, 2, 0, 1))) + iend,
       "PNG that libpng reads only with a warning (libpng: gAMA: invalid)"},
      // JPEG marker structure.
      {"JPEG of SOI, 97 zero bytes, EOI", "\xff\xd8\xff" + std::string(97, '\0') + "\xff\xd9",
       "damaged JPEG: FF 00 at byte 2, which is no marker"},
      {"JPEG of SOI and EOI", std::string("\xff\xd8\xff\xd9", 4),
       "damaged JPEG: it ends (FF D9) before any image data (SOS)"},
      {"JPEG without SOF", jpeg.substr(0, sof) + jpeg.substr(segment_end(sof)),
       "damaged JPEG: image data (SOS) at byte " + std::to_string(sos - (segment_end(sof) - sof)) +
           " before the frame header (SOF)"},
      {"JPEG scan without data", jpeg.substr(0, segment_end(sos)) + "\xff\xd9",
       "damaged JPEG: the scan at byte " + std::to_string(sos) + " has no data"},
      {"JPEG cut inside its scan", jpeg.substr(0, sos + 100),
       "truncated JPEG: " + std::to_string(sos + 100) + " bytes, without the end marker (FF D9)"},
      {"JPEG with a second SOI", jpeg.substr(0, 2) + jpeg,
       "damaged JPEG: a second start marker (FF D8) at byte 2"},
      // What only libjpeg finds: damaged entropy-coded data.
      {"JPEG with bytes in its scan that end it early",
       jpeg.substr(0, segment_end(sos) + 10) + std::string(40, '\xfe') +
           jpeg.substr(segment_end(sos) + 50),
       "JPEG that libjpeg reads only with a warning (libjpeg: Corrupt JPEG data: 56 extraneous "
       "bytes before marker 0xd9)"},
      {"JPEG whose scan stops early", jpeg.substr(0, segment_end(sos) + 30) + "\xff\xd9",
       "JPEG that libjpeg reads only with a warning (libjpeg: Corrupt JPEG data: premature end of "
       "data segment)"},
  };
  for (const Case& c : cases) {
    const Verdict v = check(c.bytes);
    EXPECT_FALSE(v.decoded) << c.name;
    EXPECT_EQ(v.damage, c.message) << c.name;
    EXPECT_EQ(v.damage.find('\n'), std::string::npos) << c.name;
  }
}

TEST(ImageCheck, FilesOfOtherFormatsAreNamedAsSuchNotChecked) {
  // Found by fuzzing: OpenCV's PGM, Radiance HDR and EXR readers print lines of their own on
  // such files, and its PFM reader takes NaN pixels in. The caller declines them by format().
  std::string pfm = "Pf\n20 6\n-1.0\n";
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < 20 * 6; ++i) pfm.append(reinterpret_cast<const char*>(&nan), 4);
  const std::vector<std::pair<std::string, std::string>> others = {
      {"truncated PGM", "P5\n752 480\n255\n" + std::string(1000, '\0')},
      {"Radiance HDR",
       "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 480 +X 752\n" + std::string(100, '\0')},
      {"EXR", std::string("\x76\x2f\x31\x01\x02\0\0\0", 8) + std::string(100, '\0')},
      {"PFM of NaN", pfm},
      {"text", "hello\n"},
      {"empty", ""},
  };
  for (const auto& [name, bytes] : others) {
    const Verdict v = check(bytes);
    EXPECT_FALSE(v.decoded) << name;
    EXPECT_EQ(v.damage, "") << name;
    EXPECT_EQ(v.format, ImageFormat::kOther) << name;
  }
}

TEST(ImageCheck, SoundFilesOfEveryKindAreLeftToOpenCvWhichDecodesThemSilently) {
  std::vector<std::pair<std::string, std::string>> files;
  const std::vector<std::pair<int, std::vector<int>>> depths = {
      {0, {1, 2, 4, 8, 16}}, {2, {8, 16}}, {3, {1, 2, 4, 8}}, {4, {8, 16}}, {6, {8, 16}}};
  for (const auto& [colour, allowed] : depths) {
    for (const int depth : allowed) {
      for (const int interlace : {0, 1}) {
        if (colour == 0 && depth == 8 && interlace == 0) continue;  // the fast decoder's
        files.emplace_back("colour " + std::to_string(colour) + " depth " + std::to_string(depth) +
                               " interlace " + std::to_string(interlace),
                           sound_png(depth, colour, interlace));
      }
    }
  }
  // Widths and heights below Adam7's 8x8 (some passes empty).
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{1, 1}, {3, 2}, {5, 9}}) {
    files.emplace_back("interlaced " + std::to_string(w) + "x" + std::to_string(h),
                       sound_png(8, 0, 1, "", w, h));
  }
  files.emplace_back("8-bit gray with a gAMA chunk",
                     sound_png(8, 0, 0, chunk("gAMA", std::string("\0\0\xb1\x8f", 4))));
  files.emplace_back("RGB with sRGB", sound_png(8, 2, 0, chunk("sRGB", std::string(1, '\0'))));
  files.emplace_back("palette with tRNS",
                     kPngSignature + ihdr(20, 6, 4, 3) + palette(4) + chunk("tRNS", "\x10\x80") +
                         chunk("IDAT", deflate(raw_rows(20, 6, 4, 3, 0, 2))) + chunk("IEND", ""));
  const cv::Mat gray = random_gray(40, 30, 2);
  cv::Mat colour;
  cv::merge(std::vector<cv::Mat>{gray, 255 - gray, gray / 2}, colour);
  std::vector<unsigned char> encoded;
  ASSERT_TRUE(cv::imencode(".png", colour, encoded));
  files.emplace_back("OpenCV's RGB PNG", std::string(encoded.begin(), encoded.end()));
  files.emplace_back("gray JPEG", jpeg_of(gray));
  files.emplace_back("colour JPEG", jpeg_of(colour));
  files.emplace_back("progressive JPEG", jpeg_of(colour, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  files.emplace_back("JPEG with restart markers",
                     jpeg_of(gray, {cv::IMWRITE_JPEG_RST_INTERVAL, 2}));
  files.emplace_back("JPEG with padding after EOI", jpeg_of(gray) + std::string(16, '\0'));

  for (const auto& [name, bytes] : files) {
    const Verdict v = check(bytes);
    EXPECT_FALSE(v.decoded) << name;
    EXPECT_EQ(v.damage, "") << name;
    EXPECT_NE(v.format, ImageFormat::kOther) << name;
    cv::Size size;
    EXPECT_EQ(opencv_stderr(bytes, &size), "") << name;
    EXPECT_FALSE(size.empty()) << name;
  }
}

/// Changes the file as a fuzzer does: a byte changed, inserted or deleted, a cut, a chunk's
/// byte changed with its CRC made right again (so that the damage reaches past the CRC check),
/// an ancillary chunk of random content added.
std::string mutate(const std::string& file, std::mt19937* rng) {
  std::string f = file;
  const auto pick = [&](std::size_t n) {
    return n == 0 ? 0 : std::uniform_int_distribution<std::size_t>(0, n - 1)(*rng);
  };
  const bool png = f.compare(0, 8, kPngSignature) == 0;
  const int kind = static_cast<int>(pick(png ? 6 : 4));
  if (kind == 0 && !f.empty()) {
    f[pick(f.size())] = static_cast<char>(pick(256));
  } else if (kind == 1) {
    f.insert(pick(f.size() + 1), 1, static_cast<char>(pick(256)));
  } else if (kind == 2 && !f.empty()) {
    f.erase(pick(f.size()), 1 + pick(8));
  } else if (kind == 3) {
    f.resize(pick(f.size()));
  } else if (kind == 4 || kind == 5) {
    // The chunks' offsets, then one changed or one added before a random chunk.
    std::vector<std::size_t> starts;
    for (std::size_t pos = 8; pos + 12 <= f.size();) {
      starts.push_back(pos);
      const std::uint32_t length = (static_cast<std::uint8_t>(f[pos]) << 24) |
                                   (static_cast<std::uint8_t>(f[pos + 1]) << 16) |
                                   (static_cast<std::uint8_t>(f[pos + 2]) << 8) |
                                   static_cast<std::uint8_t>(f[pos + 3]);
      pos += 12 + length;
    }
    if (starts.empty()) return f;
    const std::size_t at = starts[pick(starts.size())];
    if (kind == 4) {
      const std::uint32_t length =
          (static_cast<std::uint8_t>(f[at]) << 24) | (static_cast<std::uint8_t>(f[at + 1]) << 16) |
          (static_cast<std::uint8_t>(f[at + 2]) << 8) | static_cast<std::uint8_t>(f[at + 3]);
      if (length > 0 && length <= f.size() - at - 12) {
        std::string data = f.substr(at + 8, length);
        data[pick(length)] = static_cast<char>(pick(256));
        f.replace(at, 12 + length, chunk(f.substr(at + 4, 4), data));
      }
    } else {
      static const std::vector<std::string> kTypes = {
          "gAMA", "sRGB", "cHRM", "iCCP", "tRNS", "bKGD", "sBIT", "pHYs", "tIME", "tEXt",
          "zTXt", "iTXt", "hIST", "sPLT", "eXIf", "oFFs", "sCAL", "pCAL", "vpAg", "acTL"};
      std::string data(pick(40), '\0');
      for (char& c : data) c = static_cast<char>(pick(256));
      if (pick(3) == 0) data = std::string(pick(9), '\0');  // short, often all zero
      f.insert(std::min(std::max<std::size_t>(at, 33), f.size()),
               chunk(kTypes[pick(kTypes.size())], data));
    }
  }
  return f;
}

TEST(ImageCheck, SeededFuzzOfPngAndJpegFilesLetsNoLineOfOpenCvThrough) {
  const cv::Mat gray = random_gray(24, 16, 3);
  cv::Mat colour;
  cv::merge(std::vector<cv::Mat>{gray, 255 - gray, gray / 2}, colour);
  const std::vector<std::string> seeds = {
      sound_png(8, 2, 1),
      sound_png(4, 3),
      sound_png(16, 0),
      sound_png(8, 6, 0, chunk("gAMA", std::string("\0\0\xb1\x8f", 4))),
      sound_png(8, 0, 0, chunk("tEXt", std::string("key\0value", 9))),
      jpeg_of(gray),
      jpeg_of(colour, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}),
      jpeg_of(gray, {cv::IMWRITE_JPEG_RST_INTERVAL, 1}),
  };
  std::mt19937 rng(20261225);
  int passed = 0;
  int declined = 0;
  for (int i = 0; i < 6000; ++i) {
    std::string file = seeds[static_cast<std::size_t>(i) % seeds.size()];
    const int rounds = 1 + static_cast<int>(rng() % 3);
    for (int r = 0; r < rounds; ++r) file = mutate(file, &rng);
    const Verdict v = check(file);
    if (v.decoded) continue;
    EXPECT_EQ(v.damage.find('\n'), std::string::npos) << v.damage;
    if (!v.damage.empty() || v.format == ImageFormat::kOther) {
      ++declined;
      continue;
    }
    ++passed;
    cv::Size size;
    const std::string printed = opencv_stderr(file, &size);
    EXPECT_EQ(printed, "") << "mutation " << i;
    EXPECT_FALSE(size.empty()) << "mutation " << i;
  }
  // Both outcomes occur often: the fuzz reaches OpenCV (about 300 times).
  EXPECT_GT(passed, 200);
  EXPECT_GT(declined, 4000);
}

}  // namespace
}  // namespace vins::datasets
