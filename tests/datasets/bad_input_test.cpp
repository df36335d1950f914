// Table-driven suite of malformed EuRoC datasets: each case gets its own exact one-line message
// and error kind (= exit code of `vins run`), and none crashes. Documented in
// datasets/BAD_INPUT.md.
//
// Each case copies a small valid dataset (4 PNGs at the calibrated 752x480, 41 IMU rows,
// 10 ground-truth rows, the real sensor.yaml files) into a fresh temp dir, breaks one thing
// and opens it (or loads one image). With VINS_BAD_INPUT_TABLE=FILE set, the suite also
// writes the markdown rows of the table in datasets/BAD_INPUT.md to FILE.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <ostream>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "datasets/euroc_fixture.h"
#include "datasets/euroc_reader.h"
#include "datasets/input_error.h"
#include "datasets/png_test_writer.h"

namespace vins::datasets {
namespace {

namespace fs = std::filesystem;
using testing::read_lines;
using testing::read_text;
using testing::SmallDataset;
using testing::TempDir;
using testing::write_lines;
using testing::write_text;

/// Timestamp of image k / IMU sample i of the small dataset, as text.
std::string image_t(int k) {
  return std::to_string(SmallDataset::kT0 + k * SmallDataset::kImagePeriod);
}
std::string imu_t(int i) {
  return std::to_string(SmallDataset::kT0 + i * SmallDataset::kImuPeriod);
}

void replace_text(const fs::path& p, const std::string& from, const std::string& to) {
  std::string text = read_text(p);
  const std::size_t at = text.find(from);
  if (at == std::string::npos)
    throw std::logic_error("test setup: '" + from + "' not in " + p.string());
  text.replace(at, from.size(), to);
  write_text(p, text);
}

/// Splits a csv line at commas (no trimming).
std::vector<std::string> fields_of(const std::string& line) {
  std::vector<std::string> f;
  std::size_t start = 0;
  for (std::size_t comma; (comma = line.find(',', start)) != std::string::npos; start = comma + 1) {
    f.push_back(line.substr(start, comma - start));
  }
  f.push_back(line.substr(start));
  return f;
}

std::string join(const std::vector<std::string>& f) {
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
  return s;
}

/// Applies `edit` to the fields of 1-based line `line` of a csv file.
void edit_fields(const fs::path& p, int line,
                 const std::function<void(std::vector<std::string>&)>& edit) {
  std::vector<std::string> lines = read_lines(p);
  std::vector<std::string> f = fields_of(lines.at(static_cast<std::size_t>(line - 1)));
  edit(f);
  lines[static_cast<std::size_t>(line - 1)] = join(f);
  write_lines(p, lines);
}

void set_field(const fs::path& p, int line, std::size_t col, const std::string& value) {
  edit_fields(p, line, [&](std::vector<std::string>& f) { f.at(col) = value; });
}

/// The rows of the 8-bit gray png at p, unfiltered (filter byte 0 each).
std::string gray_rows(const fs::path& p) {
  const cv::Mat img = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
  std::string rows;
  for (int y = 0; y < img.rows; ++y) {
    rows += '\0';
    rows.append(reinterpret_cast<const char*>(img.ptr(y)), static_cast<std::size_t>(img.cols));
  }
  return rows;
}

void swap_lines(const fs::path& p, int a, int b) {
  std::vector<std::string> lines = read_lines(p);
  std::swap(lines.at(static_cast<std::size_t>(a - 1)), lines.at(static_cast<std::size_t>(b - 1)));
  write_lines(p, lines);
}

struct BadCase {
  BadCase(std::string name_, std::string description_,
          std::function<void(const std::filesystem::path&)> mutate_, InputErrorKind kind_,
          std::string message_, int load_index_ = -1, std::string open_arg_ = "")
      : name(std::move(name_)),
        description(std::move(description_)),
        mutate(std::move(mutate_)),
        kind(kind_),
        message(std::move(message_)),
        load_index(load_index_),
        open_arg(std::move(open_arg_)) {}

  std::string name;         ///< gtest name (and table row)
  std::string description;  ///< what is broken, for the docs
  std::function<void(const fs::path& mav0)> mutate;
  InputErrorKind kind;
  std::string
      message;  ///< exact what() (ending in "...": its prefix); "{M}" = <root>/mav0, "{R}" = <root>
  int load_index = -1;   ///< -1: error expected from open(); else from load_image(index)
  std::string open_arg;  ///< path given to open(), relative to the root (default: the root)
};

/// gtest prints a case by its name.
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

const std::string kImuCsv = "imu0/data.csv";
const std::string kCamCsv = "cam0/data.csv";
const std::string kGtCsv = "state_groundtruth_estimate0/data.csv";
const std::string kCamYaml = "cam0/sensor.yaml";
const std::string kImuYaml = "imu0/sensor.yaml";

std::vector<BadCase> bad_cases() {
  using K = InputErrorKind;
  const std::string png1 = image_t(1) + ".png";
  const std::string png2 = image_t(2) + ".png";
  return {
      {"MissingDatasetFolder", "dataset folder does not exist", [](const fs::path&) {},
       K::kMissingPath, "{R}/nonexistent: dataset folder does not exist", -1, "nonexistent"},
      {"DatasetIsAFile", "dataset path is a file", [](const fs::path&) {}, K::kMissingPath,
       "{R}/mav0/cam0/data.csv: not a folder (give the folder containing mav0/)", -1,
       "mav0/cam0/data.csv"},
      {"MissingMav0", "no mav0/ folder", [](const fs::path& m) { fs::remove_all(m); },
       K::kMissingPath, "{R}: no mav0/ folder (expected {R}/mav0)"},
      {"MissingCamCsv", "cam0/data.csv missing", [](const fs::path& m) { fs::remove(m / kCamCsv); },
       K::kMissingPath, "{M}/cam0/data.csv: file does not exist"},
      {"MissingImuCsv", "imu0/data.csv missing", [](const fs::path& m) { fs::remove(m / kImuCsv); },
       K::kMissingPath, "{M}/imu0/data.csv: file does not exist"},
      {"ImuCsvIsAFolder", "imu0/data.csv is a folder",
       [](const fs::path& m) {
         fs::remove(m / kImuCsv);
         fs::create_directory(m / kImuCsv);
       },
       K::kMissingPath, "{M}/imu0/data.csv: not a regular file"},
      {"MissingCamYaml", "cam0/sensor.yaml missing",
       [](const fs::path& m) { fs::remove(m / kCamYaml); }, K::kMissingPath,
       "{M}/cam0/sensor.yaml: file does not exist"},
      {"MissingImuYaml", "imu0/sensor.yaml missing",
       [](const fs::path& m) { fs::remove(m / kImuYaml); }, K::kMissingPath,
       "{M}/imu0/sensor.yaml: file does not exist"},
      {"EmptyImuCsv", "imu0/data.csv has only its header (and blank lines)",
       [](const fs::path& m) {
         write_text(m / kImuCsv, "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n\n\n");
       },
       K::kNoData, "{M}/imu0/data.csv: no data rows"},
      {"EmptyCamCsv", "cam0/data.csv is an empty file",
       [](const fs::path& m) { write_text(m / kCamCsv, ""); }, K::kNoData,
       "{M}/cam0/data.csv: no data rows"},
      {"ImuShortRow", "IMU row with 6 of 7 columns",
       [](const fs::path& m) { edit_fields(m / kImuCsv, 5, [](auto& f) { f.pop_back(); }); },
       K::kMalformedRow, "{M}/imu0/data.csv:5: expected 7 columns, found 6"},
      {"CamExtraColumn", "image row with an extra column",
       [](const fs::path& m) {
         edit_fields(m / kCamCsv, 3, [](auto& f) { f.push_back("extra"); });
       },
       K::kMalformedRow, "{M}/cam0/data.csv:3: expected 2 columns, found 3"},
      {"ImuNonNumeric", "IMU value that is not a number",
       [](const fs::path& m) { set_field(m / kImuCsv, 4, 2, "0.01a74"); }, K::kMalformedRow,
       "{M}/imu0/data.csv:4: column 3 (w_RS_S_y [rad s^-1]): '0.01a74' is not a number"},
      {"CamTimestampNotInteger", "image timestamp in seconds instead of integer ns",
       [](const fs::path& m) { set_field(m / kCamCsv, 2, 0, "1403715273.262142976"); },
       K::kMalformedRow,
       "{M}/cam0/data.csv:2: column 1 (timestamp [ns]): '1403715273.262142976' is not an integer"},
      {"CamEmptyFileName", "image row with an empty file name",
       [](const fs::path& m) { set_field(m / kCamCsv, 5, 1, ""); }, K::kMalformedRow,
       "{M}/cam0/data.csv:5: column 2 (filename): empty file name"},
      {"ImuNaN", "NaN in an IMU value",
       [](const fs::path& m) { set_field(m / kImuCsv, 6, 4, "nan"); }, K::kNonFinite,
       "{M}/imu0/data.csv:6: column 5 (a_RS_S_x [m s^-2]): 'nan' is not finite"},
      {"ImuInf", "-Inf in an IMU value",
       [](const fs::path& m) { set_field(m / kImuCsv, 7, 6, "-inf"); }, K::kNonFinite,
       "{M}/imu0/data.csv:7: column 7 (a_RS_S_z [m s^-2]): '-inf' is not finite"},
      {"ImuOverflow", "IMU value that overflows a double",
       [](const fs::path& m) { set_field(m / kImuCsv, 8, 1, "1e999"); }, K::kNonFinite,
       "{M}/imu0/data.csv:8: column 2 (w_RS_S_x [rad s^-1]): '1e999' overflows a double"},
      {"ImuNulByte", "a NUL byte inside an IMU value (shown as \\x00, the message stays one line)",
       [](const fs::path& m) { set_field(m / kImuCsv, 12, 6, std::string("9.8\0", 4)); },
       K::kMalformedRow,
       "{M}/imu0/data.csv:12: column 7 (a_RS_S_z [m s^-2]): '9.8\\x00' is not a number"},
      {"ImuGyroBeyondRange", "gyroscope value no IMU measures (it would integrate to NaN)",
       [](const fs::path& m) { set_field(m / kImuCsv, 9, 2, "1e300"); }, K::kNonFinite,
       "{M}/imu0/data.csv:9: column 3 (w_RS_S_y [rad s^-1]): 1e300 is beyond any IMU's range "
       "(at most 100 rad/s)"},
      {"ImuAccBeyondRange", "accelerometer value no IMU measures",
       [](const fs::path& m) { set_field(m / kImuCsv, 10, 5, "-5000"); }, K::kNonFinite,
       "{M}/imu0/data.csv:10: column 6 (a_RS_S_y [m s^-2]): -5000 is beyond any IMU's range "
       "(at most 2000 m/s^2)"},
      {"ImuDuplicateTimestamp", "two IMU rows with the same timestamp",
       [](const fs::path& m) { set_field(m / kImuCsv, 11, 0, imu_t(8)); }, K::kTimestampOrder,
       "{M}/imu0/data.csv:11: duplicate timestamp " + imu_t(8) + " (same as line 10)"},
      {"ImuDecreasingTimestamp", "IMU rows out of order",
       [](const fs::path& m) { swap_lines(m / kImuCsv, 20, 21); }, K::kTimestampOrder,
       "{M}/imu0/data.csv:21: timestamp " + imu_t(18) + " is earlier than " + imu_t(19) +
           " on line 20 (timestamps must increase)"},
      {"CamDuplicateTimestamp", "two images with the same timestamp",
       [](const fs::path& m) { set_field(m / kCamCsv, 4, 0, image_t(1)); }, K::kTimestampOrder,
       "{M}/cam0/data.csv:4: duplicate timestamp " + image_t(1) + " (same as line 3)"},
      {"CamDecreasingTimestamp", "image rows out of order",
       [](const fs::path& m) { swap_lines(m / kCamCsv, 3, 4); }, K::kTimestampOrder,
       "{M}/cam0/data.csv:4: timestamp " + image_t(1) + " is earlier than " + image_t(2) +
           " on line 3 (timestamps must increase)"},
      {"ListedImageMissing", "a png listed in cam0/data.csv does not exist",
       [png2](const fs::path& m) { fs::remove(m / "cam0/data" / png2); }, K::kImageUnreadable,
       "{M}/cam0/data.csv:4: listed image {M}/cam0/data/" + png2 + " does not exist"},
      {"CorruptPng", "a truncated png (checked when the image is loaded)",
       [png1](const fs::path& m) { fs::resize_file(m / "cam0/data" / png1, 64); },
       K::kImageUnreadable,
       "{M}/cam0/data/" + png1 +
           ": cannot decode image: truncated PNG: 64 bytes, chunk at byte 33 claims 1608 bytes "
           "of data (listed at {M}/cam0/data.csv:3)",
       1},
      {"DamagedPng", "a png with one byte of its image data changed (checked when loaded)",
       [png1](const fs::path& m) {
         std::fstream f(m / "cam0/data" / png1, std::ios::in | std::ios::out | std::ios::binary);
         f.seekp(50);
         f.put('\x5a');
       },
       K::kImageUnreadable,
       "{M}/cam0/data/" + png1 +
           ": cannot decode image: damaged PNG: the chunk at byte 33 fails its CRC (listed at "
           "{M}/cam0/data.csv:3)",
       1},
      {"TruncatedJpeg", "a JPEG image cut short (checked when loaded; libjpeg decodes it silently)",
       [png1](const fs::path& m) {
         const fs::path file = m / "cam0/data" / png1;
         std::vector<unsigned char> jpeg;
         cv::imencode(".jpg", cv::imread(file.string(), cv::IMREAD_GRAYSCALE), jpeg);
         jpeg.resize(1000);
         std::ofstream(file, std::ios::binary)
             .write(reinterpret_cast<const char*>(jpeg.data()), 1000);
       },
       K::kImageUnreadable,
       "{M}/cam0/data/" + png1 +
           ": cannot decode image: truncated JPEG: 1000 bytes, without the end marker (FF D9) "
           "(listed at {M}/cam0/data.csv:3)",
       1},
      {"NotAPng", "a text file named .png (checked when loaded)",
       [](const fs::path& m) { write_text(m / "cam0/data" / (image_t(0) + ".png"), "hello\n"); },
       K::kImageUnreadable,
       "{M}/cam0/data/" + image_t(0) +
           ".png: cannot decode image: not a PNG or JPEG image (listed at {M}/cam0/data.csv:2)",
       0},
      {"PfmNamedPng",
       "a PFM image of NaN pixels named .png (OpenCV would decode it; other formats print lines "
       "of their own)",
       [png2](const fs::path& m) {
         std::string pfm = "Pf\n752 480\n-1.0\n";
         const float nan = std::numeric_limits<float>::quiet_NaN();
         for (int i = 0; i < 752 * 480; ++i) pfm.append(reinterpret_cast<const char*>(&nan), 4);
         write_text(m / "cam0/data" / png2, pfm);
       },
       K::kImageUnreadable,
       "{M}/cam0/data/" + png2 +
           ": cannot decode image: not a PNG or JPEG image (listed at {M}/cam0/data.csv:4)",
       2},
      {"PngTwiceItsData", "an 8-bit gray png with twice its image data (libpng warns and uses it)",
       [png1](const fs::path& m) {
         const std::string rows = gray_rows(m / "cam0/data" / png1);
         write_text(m / "cam0/data" / png1,
                    testing::kPngSignature + testing::ihdr(752, 480) +
                        testing::chunk("IDAT", testing::deflate(rows + rows)) +
                        testing::chunk("IEND", ""));
       },
       K::kImageUnreadable,
       "{M}/cam0/data/" + png1 +
           ": cannot decode image: damaged PNG: its image data does not decode to the 752x480 "
           "gray pixels of its header: it inflates to more than the 361440 bytes of its rows "
           "(listed at {M}/cam0/data.csv:3)",
       1},
      {"PaletteWithoutPalette", "a palette png without its palette (PLTE chunk)",
       [png1](const fs::path& m) {
         const std::string rows = gray_rows(m / "cam0/data" / png1);
         write_text(m / "cam0/data" / png1, testing::kPngSignature + testing::ihdr(752, 480, 8, 3) +
                                                testing::chunk("IDAT", testing::deflate(rows)) +
                                                testing::chunk("IEND", ""));
       },
       K::kImageUnreadable,
       "{M}/cam0/data/" + png1 +
           ": cannot decode image: damaged PNG: a palette image without a palette (PLTE) before "
           "its image data (IDAT) (listed at {M}/cam0/data.csv:3)",
       1},
      {"PngHeaderHuge", "a png whose header claims 100000x100000 pixels",
       [png1](const fs::path& m) {
         const std::string rows = gray_rows(m / "cam0/data" / png1);
         write_text(m / "cam0/data" / png1, testing::kPngSignature + testing::ihdr(100000, 100000) +
                                                testing::chunk("IDAT", testing::deflate(rows)) +
                                                testing::chunk("IEND", ""));
       },
       K::kImageUnreadable,
       "{M}/cam0/data/" + png1 +
           ": cannot decode image: PNG of 100000x100000 pixels, larger than vins reads (at most "
           "65536 on a side and 67108864 in all) (listed at {M}/cam0/data.csv:3)",
       1},
      {"JpegScanCut", "a JPEG whose image data stops early, then ends (libjpeg warns)",
       [png1](const fs::path& m) {
         const fs::path file = m / "cam0/data" / png1;
         std::vector<unsigned char> jpeg;
         cv::imencode(".jpg", cv::imread(file.string(), cv::IMREAD_GRAYSCALE), jpeg);
         std::string bytes(jpeg.begin(), jpeg.end());
         bytes = bytes.substr(0, bytes.find("\xff\xda") + 200) + "\xff\xd9";
         write_text(file, bytes);
       },
       K::kImageUnreadable,
       "{M}/cam0/data/" + png1 +
           ": cannot decode image: JPEG that libjpeg reads only with a warning (libjpeg: Corrupt "
           "JPEG data: premature end of data segment) (listed at {M}/cam0/data.csv:3)",
       1},
      {"WrongImageSize", "a 640x480 image where the calibration says 752x480",
       [png2](const fs::path& m) {
         cv::imwrite((m / "cam0/data" / png2).string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(9)));
       },
       K::kImageSize,
       "{M}/cam0/data/" + png2 +
           ": image is 640x480 but {M}/cam0/sensor.yaml resolution is 752x480",
       2},
      {"MalformedCamYaml", "cam0/sensor.yaml with an unclosed list",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "248.375] #fu, fv, cu, cv", "248.375 #fu, fv, cu, cv");
       },
       K::kCalibration, "{M}/cam0/sensor.yaml:20: malformed YAML: Incorrect indentation"},
      {"EmptyImuYaml", "imu0/sensor.yaml is an empty file",
       [](const fs::path& m) { write_text(m / kImuYaml, ""); }, K::kCalibration,
       "{M}/imu0/sensor.yaml: empty file"},
      {"YamlNotAMapping", "imu0/sensor.yaml holds a list, not keys",
       [](const fs::path& m) { write_text(m / kImuYaml, "%YAML:1.0\n- 1\n- 2\n"); },
       K::kCalibration, "{M}/imu0/sensor.yaml: malformed YAML: expected a mapping of sensor keys"},
      {"TbsNotARotation", "cam0 T_BS rotation block not orthonormal",
       [](const fs::path& m) { replace_text(m / kCamYaml, "0.999557249008", "0.899557249008"); },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'T_BS': the 3x3 block is not a rotation (max |R^T R - I| = "
       "0.189911, det = 0.900044)"},
      {"TbsWrongCount", "cam0 T_BS with 15 numbers",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "0.0, 0.0, 0.0, 1.0]", "0.0, 0.0, 0.0]");
       },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'T_BS.data': expected 16 numbers (row-major 4x4), found 15"},
      {"TbsBadLastRow", "imu0 T_BS last row not [0, 0, 0, 1]",
       [](const fs::path& m) {
         replace_text(m / kImuYaml, "0.0, 0.0, 0.0, 1.0]", "0.0, 0.0, 0.5, 1.0]");
       },
       K::kCalibration, "{M}/imu0/sensor.yaml: key 'T_BS': last row must be [0, 0, 0, 1]"},
      {"IntrinsicsWrongCount", "3 intrinsics instead of 4",
       [](const fs::path& m) { replace_text(m / kCamYaml, ", 248.375]", "]"); }, K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'intrinsics': expected 4 numbers (fu, fv, cu, cv), found 3"},
      {"IntrinsicsNegative", "negative focal length",
       [](const fs::path& m) { replace_text(m / kCamYaml, "[458.654", "[-458.654"); },
       K::kCalibration, "{M}/cam0/sensor.yaml: key 'intrinsics': fu must be > 0 (found -458.654)"},
      {"DistortionWrongCount", "5 distortion coefficients",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "1.76187114e-05]", "1.76187114e-05, 0.0]");
       },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'distortion_coefficients': expected 4 numbers, found 5"},
      {"UnknownDistortionModel", "distortion_model: omnidir",
       [](const fs::path& m) { replace_text(m / kCamYaml, "radial-tangential", "omnidir"); },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'distortion_model': 'omnidir' is not supported (use "
       "'radial-tangential', 'equidistant' or 'fov')"},
      {"FovWithFourCoefficients", "distortion_model: fov with the 4 radtan coefficients",
       [](const fs::path& m) { replace_text(m / kCamYaml, "radial-tangential", "fov"); },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'distortion_coefficients': expected 1 number (w), found 4"},
      {"FovWOutOfRange", "distortion_model: fov, w = 3.5",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "radial-tangential", "fov");
         replace_text(m / kCamYaml, "[-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]",
                      "[3.5]");
       },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: invalid camera calibration: distortion w must be in (0, 3] for the "
       "fov model"},
      {"CameraModelUnsupported", "camera_model: fov",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "camera_model: pinhole", "camera_model: fov");
       },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'camera_model': 'fov' is not supported ('pinhole', 'omni', "
       "'ds' or 'eucm')"},
      {"DoubleSphereWithoutItsParameters", "camera_model: ds with the 4 pinhole intrinsics",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "camera_model: pinhole", "camera_model: ds");
       },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'intrinsics': expected 6 numbers (xi, alpha, fu, fv, cu, cv), "
       "found 4"},
      {"EucmWithDistortion", "camera_model: eucm with radial-tangential distortion",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "camera_model: pinhole", "camera_model: eucm");
         replace_text(m / kCamYaml, "intrinsics: [", "intrinsics: [0.6, 1.0, ");
       },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'distortion_model': a eucm camera has no distortion: expected "
       "'none' (found 'radial-tangential')"},
      {"DoubleSphereXiOutOfRange", "camera_model: ds with xi -1",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "camera_model: pinhole", "camera_model: ds");
         replace_text(m / kCamYaml, "intrinsics: [", "intrinsics: [-1, 0.5, ");
       },
       K::kCalibration, "{M}/cam0/sensor.yaml: key 'intrinsics': xi must be in (-1, 1] (found -1)"},
      {"OmniWithoutXi", "camera_model: omni with the 4 pinhole intrinsics",
       [](const fs::path& m) {
         replace_text(m / kCamYaml, "camera_model: pinhole", "camera_model: omni");
       },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'intrinsics': expected 5 numbers (xi, fu, fv, cu, cv), found 4"},
      {"ResolutionZero", "resolution: [752, 0]",
       [](const fs::path& m) { replace_text(m / kCamYaml, "[752, 480]", "[752, 0]"); },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'resolution': height must be a positive integer (found 0)"},
      {"PrincipalPointOutsideImage", "cu = 900 px on a 752 px wide image",
       [](const fs::path& m) { replace_text(m / kCamYaml, "367.215", "900.0"); }, K::kCalibration,
       "{M}/cam0/sensor.yaml: invalid camera calibration: intrinsics cu, cv (the principal point) "
       "must lie inside "
       "the image [px]"},
      {"DistortionNotInvertible", "k1 = -5: distortion folds over inside the image",
       [](const fs::path& m) { replace_text(m / kCamYaml, "-0.28340811", "-5.0"); },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: invalid camera calibration: distortion coefficients are not "
       "invertible over the image (pixel ..."},
      {"ImuMissingNoiseKey", "imu0 without gyroscope_noise_density",
       [](const fs::path& m) {
         replace_text(m / kImuYaml, "gyroscope_noise_density:", "gyro_noise:");
       },
       K::kCalibration, "{M}/imu0/sensor.yaml: missing key 'gyroscope_noise_density'"},
      {"ImuNoiseNotANumber", "accelerometer_noise_density: abc",
       [](const fs::path& m) {
         replace_text(m / kImuYaml, "accelerometer_noise_density: 2.0000e-3",
                      "accelerometer_noise_density: abc");
       },
       K::kCalibration,
       "{M}/imu0/sensor.yaml: key 'accelerometer_noise_density': must be a number"},
      {"ImuRateZero", "imu0 rate_hz: 0",
       [](const fs::path& m) { replace_text(m / kImuYaml, "rate_hz: 200", "rate_hz: 0"); },
       K::kCalibration, "{M}/imu0/sensor.yaml: key 'rate_hz': must be in [1, 100000] Hz (found 0)"},
      {"ListedImageIsAFolder", "an image name that is a folder",
       [](const fs::path& m) {
         fs::remove(m / "cam0/data" / (image_t(2) + ".png"));
         fs::create_directory(m / "cam0/data" / (image_t(2) + ".png"));
       },
       K::kImageUnreadable,
       "{M}/cam0/data.csv:4: listed image {M}/cam0/data/" + image_t(2) +
           ".png is not a regular file"},
      {"CamYamlDuplicateKey", "cam0 sensor.yaml with a second intrinsics line",
       [](const fs::path& m) {
         std::ofstream(m / kCamYaml, std::ios::app) << "intrinsics: [300.0, 300.0, 367.2, 248.4]\n";
       },
       K::kCalibration, "{M}/cam0/sensor.yaml: key 'intrinsics': is given twice"},
      {"ImuRateMismatch", "imu0 rate_hz: 20 for samples 5 ms apart",
       [](const fs::path& m) { replace_text(m / kImuYaml, "rate_hz: 200", "rate_hz: 20"); },
       K::kCalibration,
       "{M}/imu0/sensor.yaml: key 'rate_hz': 20 Hz, but the samples in {M}/imu0/data.csv are a "
       "median 5 ms apart (200 Hz)"},
      {"CameraFarFromTheBody", "cam0 T_BS x translation of 2000 m (mm written as m)",
       [](const fs::path& m) { replace_text(m / kCamYaml, "-0.0216401454975", "-2000.0"); },
       K::kCalibration,
       "{M}/cam0/sensor.yaml: key 'T_BS': the sensor is 2000 m from the body frame (at most 100 "
       "m)"},
      {"SwappedSensorYaml", "imu0's sensor.yaml copied into cam0/",
       [](const fs::path& m) {
         fs::copy_file(m / kImuYaml, m / kCamYaml, fs::copy_options::overwrite_existing);
       },
       K::kCalibration, "{M}/cam0/sensor.yaml: key 'sensor_type': expected 'camera', found 'imu'"},
      {"NoCameraImuOverlap", "IMU recorded 10 s after the last image",
       [](const fs::path& m) {
         std::vector<std::string> lines = read_lines(m / kImuCsv);
         for (std::size_t l = 1; l < lines.size(); ++l) {
           std::vector<std::string> f = fields_of(lines[l]);
           f[0] = std::to_string(std::stoll(f[0]) + 10000000000LL);
           lines[l] = join(f);
         }
         write_lines(m / kImuCsv, lines);
       },
       K::kNoData,
       "{M}/cam0/data.csv: no camera frame within the IMU time span [" +
           std::to_string(SmallDataset::kT0 + 10000000000LL) + ", " +
           std::to_string(SmallDataset::kT0 + 10000000000LL + 40 * SmallDataset::kImuPeriod) +
           "] ns (camera spans [" + image_t(0) + ", " + image_t(3) + "] ns)"},
      {"GroundTruthShortRow", "ground-truth row with 16 of 17 columns",
       [](const fs::path& m) { edit_fields(m / kGtCsv, 3, [](auto& f) { f.pop_back(); }); },
       K::kMalformedRow,
       "{M}/state_groundtruth_estimate0/data.csv:3: expected 17 columns, found 16"},
      {"GroundTruthNaN", "NaN position in the ground truth",
       [](const fs::path& m) { set_field(m / kGtCsv, 4, 1, "NaN"); }, K::kNonFinite,
       "{M}/state_groundtruth_estimate0/data.csv:4: column 2 (p_RS_R_x [m]): 'NaN' is not finite"},
      {"GroundTruthPositionBeyondRange", "ground-truth position of 1e300 m (eval gave garbage)",
       [](const fs::path& m) { set_field(m / kGtCsv, 5, 2, "1e300"); }, K::kNonFinite,
       "{M}/state_groundtruth_estimate0/data.csv:5: column 3 (p_RS_R_y [m]): 1e300 is beyond any "
       "trajectory's extent (at most 1e+08 m)"},
      {"GroundTruthSpeedBeyondRange", "ground-truth velocity of 1e5 m/s",
       [](const fs::path& m) { set_field(m / kGtCsv, 6, 9, "-1e5"); }, K::kNonFinite,
       "{M}/state_groundtruth_estimate0/data.csv:6: column 10 (v_RS_R_y [m s^-1]): -1e5 is beyond "
       "any vehicle's speed (at most 10000 m/s)"},
      {"GroundTruthGyroBiasBeyondRange", "ground-truth gyroscope bias of 1e300 rad/s",
       [](const fs::path& m) { set_field(m / kGtCsv, 6, 11, "1e300"); }, K::kNonFinite,
       "{M}/state_groundtruth_estimate0/data.csv:6: column 12 (b_w_RS_S_x [rad s^-1]): 1e300 is "
       "beyond any gyroscope's bias (at most 10 rad/s)"},
      {"GroundTruthAccelBiasBeyondRange", "ground-truth accelerometer bias of 500 m/s^2",
       [](const fs::path& m) { set_field(m / kGtCsv, 7, 16, "500"); }, K::kNonFinite,
       "{M}/state_groundtruth_estimate0/data.csv:7: column 17 (b_a_RS_S_z [m s^-2]): 500 is beyond "
       "any accelerometer's bias (at most 100 m/s^2)"},
      {"CamYamlNestedTooDeep",
       "cam0/sensor.yaml with a value nested 50000 levels (a stack overflow)",
       [](const fs::path& m) {
         std::ofstream(m / kCamYaml, std::ios::app)
             << "deep: " << std::string(50000, '[') << std::string(50000, ']') << "\n";
       },
       K::kCalibration, "{M}/cam0/sensor.yaml:23: malformed YAML: nested deeper than 64 levels"},
      {"GroundTruthZeroQuaternion", "ground-truth quaternion (0, 0, 0, 0)",
       [](const fs::path& m) {
         edit_fields(m / kGtCsv, 5, [](auto& f) { f[4] = f[5] = f[6] = f[7] = "0"; });
       },
       K::kMalformedRow,
       "{M}/state_groundtruth_estimate0/data.csv:5: quaternion (w, x, y, z) has norm 0.000000, "
       "expected 1"},
      {"GroundTruthEmpty", "ground-truth file with its header only",
       [](const fs::path& m) { write_lines(m / kGtCsv, {"#timestamp"}); }, K::kNoData,
       "{M}/state_groundtruth_estimate0/data.csv: no data rows"},
  };
}

/// The valid base dataset, written once and copied for every case.
const fs::path& base_dataset() {
  static const TempDir dir("bad_input_base");
  static const bool written = (testing::write_small_dataset(dir.path()), true);
  (void)written;
  return dir.path();
}

/// Replaces every occurrence of `from` (left to right, never rescanning inserted text).
std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}

std::string expand(const std::string& text, const fs::path& root) {
  return replace_all(replace_all(text, "{M}", (root / "mav0").string()), "{R}", root.string());
}

class BadInput : public ::testing::TestWithParam<BadCase> {};

TEST(BadInputBase, BaseDatasetIsValid) {
  const EurocDataset ds = EurocDataset::open(base_dataset().string());
  EXPECT_EQ(ds.images().size(), static_cast<std::size_t>(SmallDataset::kImages));
  EXPECT_EQ(ds.imu().size(), static_cast<std::size_t>(SmallDataset::kImuRows));
  ASSERT_TRUE(ds.ground_truth().has_value());
  for (std::size_t i = 0; i < ds.images().size(); ++i) EXPECT_EQ(ds.load_image(i).cols, 752);
}

TEST(BadInputBase, ImuGapBeyondTheLimitNamesTheLineAfterIt) {
  TempDir tmp("bad_imu_gap");
  const fs::path root = tmp.path() / "ds";
  fs::copy(base_dataset(), root, fs::copy_options::recursive);
  std::vector<std::string> lines = read_lines(root / "mav0" / kImuCsv);
  lines.erase(lines.begin() + 19, lines.begin() + 35);  // lines 20..35: 16 samples, 85 ms gap
  write_lines(root / "mav0" / kImuCsv, lines);
  const EurocDataset ds = EurocDataset::open(root.string());
  EXPECT_EQ(ds.report().imu_gaps, 1);
  EXPECT_EQ(ds.report().longest_imu_gap_line, 20);
  EXPECT_NO_THROW(ds.check_imu_gaps(0.1));
  EXPECT_NO_THROW(ds.check_imu_gaps(0.0));  // 0: no limit
  try {
    ds.check_imu_gaps(0.05);
    FAIL() << "an 85 ms gap passed a 50 ms limit";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              (root / "mav0" / kImuCsv).string() +
                  ":20: IMU gap of 0.085 s before this sample (imu.max_gap_s is 0.05 s; 1 gap(s) "
                  "longer than 2.5 sample periods in the file)");
    EXPECT_EQ(e.kind(), InputErrorKind::kImuGap);
    EXPECT_EQ(e.exit_code(), 18);
  }
}

// Not bad: a sensor.yaml after a UTF-8 byte-order mark, and csv files whose lines end in a lone
// CR (old Mac editors) read as the originals.
TEST(BadInputBase, ByteOrderMarkAndCarriageReturnLinesAreRead) {
  TempDir tmp("bom_cr");
  const fs::path root = tmp.path() / "ds";
  fs::copy(base_dataset(), root, fs::copy_options::recursive);
  const fs::path mav0 = root / "mav0";
  const EurocDataset original = EurocDataset::open(base_dataset().string());
  write_text(mav0 / kCamYaml, "\xEF\xBB\xBF" + read_text(mav0 / kCamYaml));
  write_text(mav0 / kImuCsv, replace_all(read_text(mav0 / kImuCsv), "\n", "\r"));
  const EurocDataset ds = EurocDataset::open(root.string());
  EXPECT_EQ(ds.camera().calib.intrinsics, original.camera().calib.intrinsics);
  EXPECT_EQ(ds.camera().T_b_c.matrix(), original.camera().T_b_c.matrix());
  ASSERT_EQ(ds.imu().size(), original.imu().size());
  EXPECT_EQ(ds.imu().back().t_ns, original.imu().back().t_ns);
  EXPECT_EQ(ds.imu().back().acc, original.imu().back().acc);
}

TEST(BadInputBase, AtLeastTwentyDistinctCases) {
  const std::vector<BadCase> cases = bad_cases();
  EXPECT_GE(cases.size(), 20u);
  std::vector<std::string> messages;
  for (const BadCase& c : cases) {
    for (const std::string& m : messages) EXPECT_NE(m, c.message) << c.name;
    messages.push_back(c.message);
  }
}

TEST_P(BadInput, ExactMessageAndKind) {
  const BadCase& c = GetParam();
  TempDir tmp("bad_" + c.name);
  const fs::path root = tmp.path() / "ds";
  fs::copy(base_dataset(), root, fs::copy_options::recursive);
  c.mutate(root / "mav0");
  const std::string arg = c.open_arg.empty() ? root.string() : (root / c.open_arg).string();
  const std::string expected = expand(c.message, root);
  try {
    const EurocDataset ds = EurocDataset::open(arg);
    ASSERT_GE(c.load_index, 0) << "open() accepted the dataset; expected: " << expected;
    ds.load_image(static_cast<std::size_t>(c.load_index));
    FAIL() << "load_image accepted the image; expected: " << expected;
  } catch (const InputError& e) {
    const std::string what = e.what();
    const std::string dots = "...";
    if (expected.size() > dots.size() && expected.compare(expected.size() - 3, 3, dots) == 0) {
      // The rest of the message comes from another module (frontend/); pin the distinctive part.
      EXPECT_EQ(what.substr(0, expected.size() - 3), expected.substr(0, expected.size() - 3));
    } else {
      EXPECT_EQ(what, expected);
    }
    EXPECT_EQ(e.kind(), c.kind);
    EXPECT_EQ(e.exit_code(), static_cast<int>(c.kind));
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "not one line";
  }
  if (const char* table = std::getenv("VINS_BAD_INPUT_TABLE")) {
    std::ofstream out(table, std::ios::app);
    const std::string shown =
        replace_all(replace_all(replace_all(c.message, "|", "\\|"), "{M}", "D/mav0"), "{R}", "D");
    out << "| " << c.name << " | " << c.description << " | "
        << (c.load_index >= 0 ? "load" : "open") << " | `" << shown << "` | "
        << static_cast<int>(c.kind) << " |\n";
  }
}

/// Seeded random damage to the text files: open() either succeeds or throws InputError.
TEST(BadInputFuzz, RandomDamageNeverCrashes) {
  TempDir tmp("bad_fuzz");
  const fs::path root = tmp.path() / "ds";
  fs::copy(base_dataset(), root, fs::copy_options::recursive);
  const fs::path mav0 = root / "mav0";
  const std::vector<fs::path> files = {mav0 / kImuCsv, mav0 / kCamCsv, mav0 / kGtCsv,
                                       mav0 / kCamYaml, mav0 / kImuYaml};
  std::vector<std::string> originals;
  for (const fs::path& f : files) originals.push_back(read_text(f));
  const std::string alphabet = "0123456789,.-+eE#: \t\r\n[]{}'\"%naifx";
  std::mt19937 rng(20240601);
  int accepted = 0;
  int rejected = 0;
  for (int iter = 0; iter < 400; ++iter) {
    const std::size_t which = rng() % files.size();
    std::string text = originals[which];
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int e = 0; e < edits && !text.empty(); ++e) {
      const std::size_t at = rng() % text.size();
      switch (rng() % 4) {
        case 0:
          text[at] = alphabet[rng() % alphabet.size()];
          break;
        case 1:
          text.erase(at, 1 + rng() % 8);
          break;
        case 2:
          text.insert(at, 1, alphabet[rng() % alphabet.size()]);
          break;
        default:
          text.resize(at);
          break;
      }
    }
    write_text(files[which], text);
    try {
      const EurocDataset ds = EurocDataset::open(root.string());
      ++accepted;
    } catch (const InputError& e) {
      ++rejected;
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "iteration " << iter << ": not an InputError: " << e.what();
    }
    write_text(files[which], originals[which]);
  }
  EXPECT_GT(rejected, 100);
  EXPECT_GT(accepted, 0);
}

INSTANTIATE_TEST_SUITE_P(Cases, BadInput, ::testing::ValuesIn(bad_cases()),
                         [](const ::testing::TestParamInfo<BadCase>& info) {
                           return info.param.name;
                         });

}  // namespace
}  // namespace vins::datasets
