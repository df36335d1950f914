// EuRoC reader on the real V1_01 clip, its tolerance of real-world mess, and the csv helpers.
#include "datasets/euroc_reader.h"

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "datasets/csv.h"
#include "datasets/euroc_fixture.h"
#include "datasets/input_error.h"
#include "datasets/sensor_yaml.h"

namespace vins::datasets {
namespace {

namespace fs = std::filesystem;
using testing::read_lines;
using testing::read_text;
using testing::real_clip;
using testing::SmallDataset;
using testing::TempDir;
using testing::write_lines;
using testing::write_text;

constexpr std::int64_t kFirstImage = 1403715273262142976;
constexpr std::int64_t kLastImage = 1403715277962142976;
constexpr std::int64_t kFirstImu = 1403715273262142976;
constexpr std::int64_t kLastImu = 1403715418857143040;

TEST(EurocReader, RealClipCountsAndTimestamps) {
  const EurocDataset ds = EurocDataset::open(real_clip().string());
  ASSERT_EQ(ds.images().size(), 95u);
  ASSERT_EQ(ds.imu().size(), 29120u);
  EXPECT_EQ(ds.images().front().t_ns, kFirstImage);
  EXPECT_EQ(ds.images().back().t_ns, kLastImage);
  EXPECT_EQ(ds.images()[1].t_ns, 1403715273312143104);
  EXPECT_EQ(ds.imu().front().t_ns, kFirstImu);
  EXPECT_EQ(ds.imu()[1].t_ns, 1403715273267142912);
  EXPECT_EQ(ds.imu().back().t_ns, kLastImu);
  EXPECT_EQ(fs::path(ds.images().front().path),
            real_clip() / "mav0/cam0/data/1403715273262142976.png");
  EXPECT_EQ(ds.root(), real_clip().string());
  EXPECT_EQ(ds.mav0_dir(), (real_clip() / "mav0").string());
  EXPECT_FALSE(ds.ground_truth().has_value());

  // First and last IMU rows exactly as written in the csv.
  const factors::ImuSample& first = ds.imu().front();
  EXPECT_EQ(first.gyr.x(), -0.0020943951023931952);
  EXPECT_EQ(first.gyr.y(), 0.017453292519943295);
  EXPECT_EQ(first.gyr.z(), 0.07749261878854824);
  EXPECT_EQ(first.acc.x(), 9.0874956666666655);
  EXPECT_EQ(first.acc.y(), 0.13075533333333333);
  EXPECT_EQ(first.acc.z(), -3.6938381666666662);
  const factors::ImuSample& last = ds.imu().back();
  EXPECT_EQ(last.gyr.x(), -0.00069813170079773186);
  EXPECT_EQ(last.acc.z(), -3.2035056666666666);

  for (std::size_t i = 1; i < ds.imu().size(); ++i) {
    ASSERT_GT(ds.imu()[i].t_ns, ds.imu()[i - 1].t_ns);
  }
  EXPECT_EQ(ds.report().images_before_imu, 0);
  EXPECT_EQ(ds.report().images_after_imu, 0);
  EXPECT_EQ(ds.report().imu_gaps, 0);
  EXPECT_NEAR(ds.report().longest_imu_gap_s, 0.005, 1e-6);
}

TEST(EurocReader, RealClipCalibrationExactlyAsInYaml) {
  const EurocDataset ds = EurocDataset::open(real_clip().string());
  const CameraSensor& cam = ds.camera();
  EXPECT_EQ(cam.calib.width, 752);
  EXPECT_EQ(cam.calib.height, 480);
  EXPECT_EQ(cam.calib.intrinsics[0], 458.654);
  EXPECT_EQ(cam.calib.intrinsics[1], 457.296);
  EXPECT_EQ(cam.calib.intrinsics[2], 367.215);
  EXPECT_EQ(cam.calib.intrinsics[3], 248.375);
  EXPECT_EQ(cam.calib.distortion_model, frontend::DistortionModel::kRadialTangential);
  EXPECT_EQ(cam.calib.distortion[0], -0.28340811);
  EXPECT_EQ(cam.calib.distortion[1], 0.07395907);
  EXPECT_EQ(cam.calib.distortion[2], 0.00019359);
  EXPECT_EQ(cam.calib.distortion[3], 1.76187114e-05);
  EXPECT_EQ(cam.rate_hz, 20.0);

  const double T_BS[16] = {0.0148655429818,
                           -0.999880929698,
                           0.00414029679422,
                           -0.0216401454975,
                           0.999557249008,
                           0.0149672133247,
                           0.025715529948,
                           -0.064676986768,
                           -0.0257744366974,
                           0.00375618835797,
                           0.999660727178,
                           0.00981073058949,
                           0.0,
                           0.0,
                           0.0,
                           1.0};
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      EXPECT_EQ(cam.T_BS_file(r, c), T_BS[4 * r + c]) << r << "," << c;
      // The re-orthonormalized pose differs from the file by far less than its 12 digits.
      EXPECT_NEAR(cam.T_b_c.matrix()(r, c), T_BS[4 * r + c], 1e-9) << r << "," << c;
    }
  }
  // Translation is taken verbatim.
  EXPECT_EQ(cam.T_b_c.translation().x(), -0.0216401454975);
  EXPECT_EQ(cam.T_b_c.translation().y(), -0.064676986768);
  EXPECT_EQ(cam.T_b_c.translation().z(), 0.00981073058949);
  const Eigen::Matrix3d R = cam.T_b_c.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-14);

  const ImuSensor& imu = ds.imu_sensor();
  EXPECT_EQ(imu.noise.gyr_n, 1.6968e-04);
  EXPECT_EQ(imu.noise.gyr_w, 1.9393e-05);
  EXPECT_EQ(imu.noise.acc_n, 2.0000e-3);
  EXPECT_EQ(imu.noise.acc_w, 3.0000e-3);
  EXPECT_EQ(imu.rate_hz, 200.0);
  EXPECT_TRUE(imu.T_BS_file.isIdentity(0.0));
  EXPECT_TRUE(imu.T_b_s.matrix().isIdentity(0.0));
}

TEST(EurocReader, RealClipImagesStreamAsGray752x480) {
  const EurocDataset ds = EurocDataset::open(real_clip().string());
  for (std::size_t i : {std::size_t{0}, std::size_t{47}, std::size_t{94}}) {
    const cv::Mat image = ds.load_image(i);
    EXPECT_EQ(image.cols, 752);
    EXPECT_EQ(image.rows, 480);
    EXPECT_EQ(image.type(), CV_8UC1);
  }
  EXPECT_THROW(ds.load_image(95), std::out_of_range);
}

TEST(EurocReader, AcceptsMav0FolderAndTrailingSlash) {
  const EurocDataset a = EurocDataset::open(real_clip().string());
  const EurocDataset b = EurocDataset::open((real_clip() / "mav0").string());
  const EurocDataset c = EurocDataset::open(real_clip().string() + "/");
  EXPECT_EQ(b.root(), a.root());
  EXPECT_EQ(c.root(), a.root());
  EXPECT_EQ(b.images().size(), 95u);
  EXPECT_EQ(b.imu().size(), 29120u);
  EXPECT_EQ(b.images().back().path, a.images().back().path);
}

/// A copy of the real clip's text files (images symlinked) with every line ending and the
/// end of file rewritten by `rewrite`.
void copy_clip_text(const fs::path& dst, const std::string& eol, const std::string& tail,
                    bool plain_header) {
  const fs::path src = real_clip() / "mav0";
  fs::create_directories(dst / "mav0/cam0");
  fs::create_directories(dst / "mav0/imu0");
  fs::create_directory_symlink(src / "cam0/data", dst / "mav0/cam0/data");
  for (const char* rel :
       {"cam0/data.csv", "imu0/data.csv", "cam0/sensor.yaml", "imu0/sensor.yaml"}) {
    std::vector<std::string> lines = read_lines(src / rel);
    const bool csv = std::string(rel).find(".csv") != std::string::npos;
    std::string text;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      std::string line = lines[i];
      if (csv && i == 0 && plain_header) {
        // "timestamp [ns] , filename" style: no '#', spaces around commas.
        line = line.substr(1);
        std::string spaced;
        for (char ch : line) spaced += (ch == ',') ? std::string(" , ") : std::string(1, ch);
        line = spaced;
      }
      if (csv && i > 0 && plain_header) line = "  " + line + " ";
      text += line + eol;
    }
    write_text(dst / "mav0" / rel, text + tail);
  }
}

void expect_same_dataset(const EurocDataset& a, const EurocDataset& b) {
  ASSERT_EQ(a.images().size(), b.images().size());
  for (std::size_t i = 0; i < a.images().size(); ++i) {
    ASSERT_EQ(a.images()[i].t_ns, b.images()[i].t_ns);
    ASSERT_EQ(fs::path(a.images()[i].path).filename(), fs::path(b.images()[i].path).filename());
  }
  ASSERT_EQ(a.imu().size(), b.imu().size());
  for (std::size_t i = 0; i < a.imu().size(); ++i) {
    ASSERT_EQ(a.imu()[i].t_ns, b.imu()[i].t_ns);
    ASSERT_EQ(a.imu()[i].gyr, b.imu()[i].gyr);
    ASSERT_EQ(a.imu()[i].acc, b.imu()[i].acc);
  }
  EXPECT_EQ(a.camera().calib.intrinsics, b.camera().calib.intrinsics);
  EXPECT_EQ(a.camera().calib.distortion, b.camera().calib.distortion);
  EXPECT_EQ(a.camera().T_BS_file, b.camera().T_BS_file);
  EXPECT_EQ(a.imu_sensor().noise.gyr_n, b.imu_sensor().noise.gyr_n);
  EXPECT_EQ(a.imu_sensor().noise.acc_w, b.imu_sensor().noise.acc_w);
}

TEST(EurocReader, CrlfAndTrailingBlankLinesReadIdentically) {
  const EurocDataset reference = EurocDataset::open(real_clip().string());
  TempDir tmp("crlf");
  copy_clip_text(tmp.path(), "\r\n", "\r\n\r\n\n  \n", false);
  ASSERT_NE(read_text(tmp.path() / "mav0/imu0/data.csv").find("\r\n"), std::string::npos);
  const EurocDataset crlf = EurocDataset::open(tmp.path().string());
  expect_same_dataset(reference, crlf);
  EXPECT_EQ(crlf.load_image(0).cols, 752);
}

TEST(EurocReader, HeaderWithoutHashAndExtraSpacesReadIdentically) {
  const EurocDataset reference = EurocDataset::open(real_clip().string());
  TempDir tmp("header");
  copy_clip_text(tmp.path(), "\n", "\n", true);
  ASSERT_EQ(read_lines(tmp.path() / "mav0/cam0/data.csv")[0], "timestamp [ns] , filename");
  expect_same_dataset(reference, EurocDataset::open(tmp.path().string()));
}

TEST(EurocReader, GroundTruthColumnsMapToNavState) {
  TempDir tmp("gt");
  testing::write_small_dataset(tmp.path());
  const EurocDataset ds = EurocDataset::open(tmp.path().string());
  ASSERT_TRUE(ds.ground_truth().has_value());
  const std::vector<factors::NavState>& gt = *ds.ground_truth();
  ASSERT_EQ(gt.size(), static_cast<std::size_t>(SmallDataset::kGroundTruthRows));
  EXPECT_EQ(gt[0].t_ns, SmallDataset::kT0);
  EXPECT_EQ(gt[3].t_ns, SmallDataset::kT0 + 3 * SmallDataset::kImuPeriod);
  EXPECT_EQ(gt[3].p_w_b, Eigen::Vector3d(0.53, 1.996773, 0.971104));
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(0.161996, 0.789985, -0.205376, 0.554528).normalized();
  EXPECT_NEAR(gt[0].q_w_b.w(), q.w(), 1e-15);
  EXPECT_NEAR(gt[0].q_w_b.x(), q.x(), 1e-15);
  EXPECT_NEAR(gt[0].q_w_b.y(), q.y(), 1e-15);
  EXPECT_NEAR(gt[0].q_w_b.z(), q.z(), 1e-15);
  EXPECT_NEAR(gt[0].q_w_b.norm(), 1.0, 1e-15);
  EXPECT_EQ(gt[0].v_w_b, Eigen::Vector3d(-0.002276, -0.009616, -0.005214));
  EXPECT_EQ(gt[0].bg, Eigen::Vector3d(-0.002153, 0.020744, 0.075806));
  EXPECT_EQ(gt[0].ba, Eigen::Vector3d(-0.013337, 0.103464, 0.093086));
}

TEST(EurocReader, ImuGapIsCountedAndDoesNotThrow) {
  TempDir tmp("gap");
  testing::write_small_dataset(tmp.path());
  const fs::path csv = tmp.path() / "mav0/imu0/data.csv";
  std::vector<std::string> lines = read_lines(csv);
  // Drop 20 consecutive samples (rows 10..29): one gap of 21 periods = 0.105 s.
  lines.erase(lines.begin() + 11, lines.begin() + 31);
  write_lines(csv, lines);
  EurocDataset ds = EurocDataset::open(tmp.path().string());
  EXPECT_EQ(ds.imu().size(), static_cast<std::size_t>(SmallDataset::kImuRows - 20));
  EXPECT_EQ(ds.report().imu_gaps, 1);
  EXPECT_NEAR(ds.report().longest_imu_gap_s, 0.105, 1e-12);
  EXPECT_EQ(ds.images().size(), static_cast<std::size_t>(SmallDataset::kImages));

  // Two shorter gaps: 2 missing samples (3 periods > 2.5) count, 1 missing (2 periods) does not.
  TempDir tmp2("gap2");
  testing::write_small_dataset(tmp2.path());
  const fs::path csv2 = tmp2.path() / "mav0/imu0/data.csv";
  lines = read_lines(csv2);
  lines.erase(lines.begin() + 30, lines.begin() + 32);  // samples 29, 30
  lines.erase(lines.begin() + 10, lines.begin() + 11);  // sample 9
  write_lines(csv2, lines);
  ds = EurocDataset::open(tmp2.path().string());
  EXPECT_EQ(ds.report().imu_gaps, 1);
  EXPECT_NEAR(ds.report().longest_imu_gap_s, 0.015, 1e-12);
}

TEST(EurocReader, CameraGapIsCountedAndDoesNotThrow) {
  TempDir tmp("camgap");
  testing::write_small_dataset(tmp.path());
  EXPECT_EQ(EurocDataset::open(tmp.path().string()).report().camera_gaps, 0);
  const fs::path csv = tmp.path() / "mav0/cam0/data.csv";
  std::vector<std::string> lines = read_lines(csv);
  // Drop images 1 and 2 (csv lines 3, 4): one gap of 3 frame periods (> 2.5) = 0.15 s.
  lines.erase(lines.begin() + 2, lines.begin() + 4);
  write_lines(csv, lines);
  const EurocDataset ds = EurocDataset::open(tmp.path().string());
  EXPECT_EQ(ds.images().size(), 2u);
  EXPECT_EQ(ds.report().camera_gaps, 1);
  EXPECT_NEAR(ds.report().longest_camera_gap_s, 0.15, 1e-12);
  EXPECT_EQ(ds.report().longest_camera_gap_line, 3);  // the frame after the gap

  // One image missing (2 periods) is not a gap; the longest interval is still reported.
  TempDir tmp2("camgap2");
  testing::write_small_dataset(tmp2.path());
  const fs::path csv2 = tmp2.path() / "mav0/cam0/data.csv";
  lines = read_lines(csv2);
  lines.erase(lines.begin() + 2);
  write_lines(csv2, lines);
  const EurocDataset ds2 = EurocDataset::open(tmp2.path().string());
  EXPECT_EQ(ds2.report().camera_gaps, 0);
  EXPECT_NEAR(ds2.report().longest_camera_gap_s, 0.1, 1e-12);
}

// The camera's nominal rate is checked like the IMU's, from 10 image intervals on: rate_hz 200
// for 20 Hz images made every interval a gap.
TEST(EurocReader, CameraRateMustBeTheImagesRate) {
  TempDir tmp("camrate");
  testing::write_small_dataset(tmp.path());
  const fs::path mav0 = tmp.path() / "mav0";
  std::vector<std::string> lines = read_lines(mav0 / "cam0/data.csv");
  const std::string first = lines[1].substr(lines[1].find(',') + 1);
  for (int k = testing::SmallDataset::kImages; k < 12; ++k) {
    const std::int64_t t = testing::SmallDataset::kT0 + k * testing::SmallDataset::kImagePeriod;
    fs::copy_file(mav0 / "cam0/data" / first, mav0 / "cam0/data" / (std::to_string(t) + ".png"));
    lines.push_back(std::to_string(t) + "," + std::to_string(t) + ".png");
  }
  write_lines(mav0 / "cam0/data.csv", lines);
  EXPECT_EQ(EurocDataset::open(tmp.path().string()).images().size(), 12u);
  const std::string yaml = read_text(mav0 / "cam0/sensor.yaml");
  write_text(mav0 / "cam0/sensor.yaml", yaml.substr(0, yaml.find("rate_hz: 20")) + "rate_hz: 200" +
                                            yaml.substr(yaml.find("rate_hz: 20") + 11));
  try {
    EurocDataset::open(tmp.path().string());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              (mav0 / "cam0/sensor.yaml").string() + ": key 'rate_hz': 200 Hz, but the images in " +
                  (mav0 / "cam0/data.csv").string() + " are a median 50 ms apart (20 Hz)");
    EXPECT_EQ(e.kind(), InputErrorKind::kCalibration);
  }
}

TEST(EurocReader, ImagesOutsideImuSpanAreCounted) {
  TempDir tmp("span");
  testing::write_small_dataset(tmp.path());
  const fs::path csv = tmp.path() / "mav0/imu0/data.csv";
  std::vector<std::string> lines = read_lines(csv);
  // Keep IMU samples 5..25 (t0 + 25 ms .. t0 + 125 ms): image 0 is before, image 3 after.
  std::vector<std::string> kept = {lines[0]};
  kept.insert(kept.end(), lines.begin() + 6, lines.begin() + 27);
  write_lines(csv, kept);
  const EurocDataset ds = EurocDataset::open(tmp.path().string());
  EXPECT_EQ(ds.report().images_before_imu, 1);
  EXPECT_EQ(ds.report().images_after_imu, 1);
  EXPECT_EQ(ds.report().imu_gaps, 0);
  EXPECT_EQ(ds.images().size(), 4u);
}

TEST(EurocReader, SensorYamlReadersStandAlone) {
  const CameraSensor cam = read_camera_sensor((real_clip() / "mav0/cam0/sensor.yaml").string());
  EXPECT_EQ(cam.calib.intrinsics[0], 458.654);
  const ImuSensor imu = read_imu_sensor((real_clip() / "mav0/imu0/sensor.yaml").string());
  EXPECT_EQ(imu.noise.gyr_n, 1.6968e-04);
  EXPECT_EQ(imu.noise.g_norm, factors::ImuNoiseOptions{}.g_norm);

  TempDir tmp("yaml");
  std::string text = read_text(real_clip() / "mav0/cam0/sensor.yaml");
  text.replace(text.find("radial-tangential"), 17, "equidistant");
  write_text(tmp.path() / "fisheye.yaml", text);
  EXPECT_EQ(read_camera_sensor((tmp.path() / "fisheye.yaml").string()).calib.distortion_model,
            frontend::DistortionModel::kEquidistant);

  // T_BS written by OpenCV's own writer (!!opencv-matrix with dt) reads the same.
  text = read_text(real_clip() / "mav0/cam0/sensor.yaml");
  text.replace(text.find("T_BS:"), 5, "T_BS: !!opencv-matrix");
  text.replace(text.find("  rows: 4"), 9, "  rows: 4\n  dt: d");
  write_text(tmp.path() / "opencv_matrix.yaml", text);
  const CameraSensor cv_cam = read_camera_sensor((tmp.path() / "opencv_matrix.yaml").string());
  EXPECT_EQ(cv_cam.T_BS_file, cam.T_BS_file);
  EXPECT_TRUE(cv_cam.T_b_c.isApprox(cam.T_b_c, 1e-15));
}

// ---- csv helpers -------------------------------------------------------------------------

TEST(Csv, HeaderCommentsBlankLinesAndCrlf) {
  TempDir tmp("csv");
  const fs::path p = tmp.path() / "t.csv";
  write_text(p, "\xEF\xBB\xBF# a , b\r\n\r\n1, 2.5\r\n# note\r\n  3 ,4  \r\n\r\n\r\n");
  const CsvTable t = read_table(p.string());
  ASSERT_EQ(t.header, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(t.header_line, 1);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0].line, 3);
  EXPECT_EQ(t.rows[1].line, 5);
  EXPECT_EQ(t.rows[1].fields, (std::vector<std::string>{"3", "4"}));
  EXPECT_EQ(parse_double(t, t.rows[0], 1), 2.5);
  EXPECT_EQ(parse_int64(t, t.rows[1], 0), 3);
  EXPECT_EQ(t.column_name(1), "column 2 (b)");
  EXPECT_EQ(t.column_name(5), "column 6");
}

TEST(Csv, PlainHeaderOnlyWhenNoFieldIsNumeric) {
  TempDir tmp("csv2");
  const fs::path p = tmp.path() / "t.csv";
  write_text(p, "timestamp,x\n1,2\n");
  CsvTable t = read_table(p.string());
  EXPECT_EQ(t.header, (std::vector<std::string>{"timestamp", "x"}));
  EXPECT_EQ(t.rows.size(), 1u);
  // A corrupted first data row is data (and fails to parse), not a silently dropped header.
  write_text(p, "abc,2\n1,2\n");
  t = read_table(p.string());
  EXPECT_TRUE(t.header.empty());
  ASSERT_EQ(t.rows.size(), 2u);
  try {
    parse_int64(t, t.rows[0], 0);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.kind(), InputErrorKind::kMalformedRow);
    EXPECT_EQ(std::string(e.what()), p.string() + ":1: column 1: 'abc' is not an integer");
  }
}

TEST(Csv, WhitespaceDelimiter) {
  TempDir tmp("csv3");
  const fs::path p = tmp.path() / "t.txt";
  write_text(p, "# t x y\n1.5 \t 2   3\n");
  const CsvTable t = read_table(p.string(), CsvDelimiter::kWhitespace);
  ASSERT_EQ(t.rows.size(), 1u);
  EXPECT_EQ(t.rows[0].fields, (std::vector<std::string>{"1.5", "2", "3"}));
  EXPECT_EQ(t.header, (std::vector<std::string>{"t", "x", "y"}));
}

InputErrorKind double_error(const std::string& text) {
  CsvTable t;
  t.path = "f";
  const CsvRow row{7, {text}};
  try {
    parse_double(t, row, 0);
  } catch (const InputError& e) {
    return e.kind();
  }
  return static_cast<InputErrorKind>(0);
}

TEST(Csv, StrictNumbers) {
  CsvTable t;
  t.path = "f";
  EXPECT_EQ(parse_double(t, CsvRow{1, {"+1.5e-3"}}, 0), 1.5e-3);
  EXPECT_EQ(parse_double(t, CsvRow{1, {"-0"}}, 0), 0.0);
  EXPECT_EQ(parse_double(t, CsvRow{1, {"1e-320"}}, 0), 1e-320);
  EXPECT_EQ(parse_int64(t, CsvRow{1, {"-42"}}, 0), -42);
  EXPECT_EQ(parse_int64(t, CsvRow{1, {"9223372036854775807"}}, 0), INT64_MAX);
  for (const char* bad : {"", "1.0.0", "0x10", "1,0", "1e", "abc", "1 2", "++1", "."}) {
    EXPECT_EQ(double_error(bad), InputErrorKind::kMalformedRow) << bad;
  }
  for (const char* nonfinite : {"nan", "NaN", "-nan", "inf", "-Inf", "+INF", "infinity", "1e400"}) {
    EXPECT_EQ(double_error(nonfinite), InputErrorKind::kNonFinite) << nonfinite;
  }
  EXPECT_THROW(parse_int64(t, CsvRow{1, {"9223372036854775808"}}, 0), InputError);
  EXPECT_THROW(parse_int64(t, CsvRow{1, {"1.5"}}, 0), InputError);
  EXPECT_THROW(parse_int64(t, CsvRow{1, {"1e9"}}, 0), InputError);
  try {
    parse_double(t, CsvRow{7, {"inf"}}, 0);
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "f:7: column 1: 'inf' is not finite");
  }
  try {
    expect_columns(t, CsvRow{3, {"1", "2"}}, 3);
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "f:3: expected 3 columns, found 2");
    EXPECT_EQ(e.exit_code(), 11);
  }
}

TEST(Csv, MissingFileAndFolder) {
  TempDir tmp("csv4");
  try {
    read_table((tmp.path() / "none.csv").string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.kind(), InputErrorKind::kMissingPath);
    EXPECT_EQ(std::string(e.what()), (tmp.path() / "none.csv").string() + ": file does not exist");
  }
  try {
    read_table(tmp.path().string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.kind(), InputErrorKind::kMissingPath);
    EXPECT_EQ(std::string(e.what()), tmp.path().string() + ": not a regular file");
  }
}

}  // namespace
}  // namespace vins::datasets
