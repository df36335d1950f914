#include "datasets/euroc_reader.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "datasets/csv.h"
#include "datasets/input_error.h"
#include "datasets/trajectory_io.h"

namespace vins::datasets {

namespace fs = std::filesystem;

namespace {

constexpr double kGapFactor = 2.5;  ///< a gap is longer than this many nominal periods
// Beyond every MEMS IMU's range (gyroscopes measure up to about 70 rad/s, accelerometers up to
// about 200 g). A value past these is a corrupted row; integrated, it would only produce NaN.
constexpr double kMaxGyroRadS = 100.0;
constexpr double kMaxAccMS2 = 2000.0;
constexpr double kRateMismatch = 1.5;  ///< median period vs 1 / rate_hz: allowed factor
/// The camera's rate is checked from this many image intervals on (the IMU's from 2: its files
/// have thousands of samples, and tests' a few dozen).
constexpr std::size_t kMinCameraRateIntervals = 10;

/// Throws kCalibration at sensor_yaml unless the median of spacing [ns] is within kRateMismatch
/// of 1 / rate_hz: the gap counts measure against the nominal rate, so it must be the data's.
/// Fewer than min_intervals spacings are not checked (a few frames with one dropped have a
/// median of two periods). `data` names them ("the samples in FILE").
void check_nominal_rate(std::vector<std::int64_t> spacing, double rate_hz, const std::string& data,
                        const std::string& sensor_yaml, std::size_t min_intervals) {
  if (spacing.size() < min_intervals) return;
  std::nth_element(spacing.begin(),
                   spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2),
                   spacing.end());
  const double median_ns = static_cast<double>(spacing[spacing.size() / 2]);
  const double period_ns = 1e9 / rate_hz;
  if (median_ns > kRateMismatch * period_ns || median_ns < period_ns / kRateMismatch) {
    std::ostringstream text;
    text << "key 'rate_hz': " << rate_hz << " Hz, but " << data << " are a median "
         << median_ns * 1e-6 << " ms apart (" << 1e9 / median_ns << " Hz)";
    throw InputError(InputErrorKind::kCalibration, sensor_yaml, 0, text.str());
  }
}

/// Throws kTimestampOrder unless t is after the previous timestamp (prev_line > 0 if any).
void check_order(const CsvTable& table, const CsvRow& row, std::int64_t t, std::int64_t prev_t,
                 int prev_line) {
  if (prev_line == 0 || t > prev_t) return;
  if (t == prev_t) {
    throw InputError(InputErrorKind::kTimestampOrder, table.path, row.line,
                     "duplicate timestamp " + std::to_string(t) + " (same as line " +
                         std::to_string(prev_line) + ")");
  }
  throw InputError(InputErrorKind::kTimestampOrder, table.path, row.line,
                   "timestamp " + std::to_string(t) + " is earlier than " + std::to_string(prev_t) +
                       " on line " + std::to_string(prev_line) + " (timestamps must increase)");
}

CsvTable read_nonempty(const std::string& path) {
  CsvTable table = read_table(path);
  if (table.rows.empty()) {
    throw InputError(InputErrorKind::kNoData, path, 0, "no data rows");
  }
  return table;
}

/// IMU samples and the csv line of each.
void read_imu_csv(const std::string& path, std::vector<factors::ImuSample>* samples,
                  std::vector<int>* lines) {
  const CsvTable table = read_nonempty(path);
  samples->reserve(table.rows.size());
  lines->reserve(table.rows.size());
  int prev_line = 0;
  for (const CsvRow& row : table.rows) {
    expect_columns(table, row, 7);
    factors::ImuSample s;
    s.t_ns = parse_int64(table, row, 0);
    for (int i = 0; i < 3; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      s.gyr[i] = parse_bounded(table, row, 1 + k, kMaxGyroRadS, "rad/s", "any IMU's range");
      s.acc[i] = parse_bounded(table, row, 4 + k, kMaxAccMS2, "m/s^2", "any IMU's range");
    }
    check_order(table, row, s.t_ns, samples->empty() ? 0 : samples->back().t_ns, prev_line);
    prev_line = row.line;
    samples->push_back(s);
    lines->push_back(row.line);
  }
}

std::vector<factors::NavState> read_groundtruth_csv(const std::string& path) {
  const CsvTable table = read_nonempty(path);
  std::vector<factors::NavState> states;
  states.reserve(table.rows.size());
  int prev_line = 0;
  for (const CsvRow& row : table.rows) {
    expect_columns(table, row, 17);
    double v[17];
    factors::NavState s;
    s.t_ns = parse_int64(table, row, 0);
    for (std::size_t i = 1; i < 17; ++i) v[i] = parse_pose_field(table, row, i);
    s.p_w_b = Eigen::Vector3d(v[1], v[2], v[3]);
    Eigen::Quaterniond q(v[4], v[5], v[6], v[7]);
    const double norm = q.norm();
    if (std::abs(norm - 1.0) > 1e-2) {
      throw InputError(InputErrorKind::kMalformedRow, table.path, row.line,
                       "quaternion (w, x, y, z) has norm " + std::to_string(norm) + ", expected 1");
    }
    s.q_w_b = q.normalized();
    s.v_w_b = Eigen::Vector3d(v[8], v[9], v[10]);
    s.bg = Eigen::Vector3d(v[11], v[12], v[13]);
    s.ba = Eigen::Vector3d(v[14], v[15], v[16]);
    check_order(table, row, s.t_ns, states.empty() ? 0 : states.back().t_ns, prev_line);
    prev_line = row.line;
    states.push_back(s);
  }
  return states;
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

EurocDataset EurocDataset::open(const std::string& dir,
                                const std::optional<SensorFallback>& fallback) {
  // Trailing separators only are removed: ".." is left alone (it may follow a symlink).
  std::string trimmed = dir;
  while (trimmed.size() > 1 && trimmed.back() == '/') trimmed.pop_back();
  const fs::path given(trimmed);
  std::error_code ec;
  if (!fs::exists(given, ec)) {
    throw InputError(InputErrorKind::kMissingPath, dir, 0, "dataset folder does not exist");
  }
  const std::string convert =
      "convert it first with `vins bag-to-euroc --bag " + dir + " --config CONFIG --output DIR`";
  if (!is_dir(given)) {
    const std::string ext = given.extension().string();
    throw InputError(InputErrorKind::kMissingPath, dir, 0,
                     ext == ".bag" || ext == ".mcap" || ext == ".db3"
                         ? "a ROS bag, not a EuRoC/ASL folder: " + convert
                         : "not a folder (give the folder containing mav0/)");
  }
  EurocDataset ds;
  fs::path mav0;
  if (is_dir(given / "mav0")) {
    mav0 = given / "mav0";
    ds.root_ = given.string();
  } else if (is_dir(given / "cam0") || is_dir(given / "imu0")) {
    mav0 = given;
    ds.root_ = given.has_parent_path() ? given.parent_path().string() : std::string(".");
  } else if (fs::exists(given / "metadata.yaml", ec)) {
    throw InputError(InputErrorKind::kMissingPath, dir, 0,
                     "a ROS 2 bag, not a EuRoC/ASL folder: " + convert);
  } else {
    throw InputError(InputErrorKind::kMissingPath, dir, 0,
                     "no mav0/ folder (expected " + (given / "mav0").string() + ")");
  }
  ds.mav0_ = mav0.string();
  const fs::path cam0 = mav0 / "cam0";
  const fs::path imu0 = mav0 / "imu0";

  const fs::path imu_yaml = imu0 / "sensor.yaml";
  const bool imu_substituted = fallback && !fs::exists(imu_yaml, ec);
  if (!imu_substituted) ds.imu_sensor_ = read_imu_sensor(imu_yaml.string());
  ds.cam_yaml_ = (cam0 / "sensor.yaml").string();
  const bool camera_substituted = fallback && !fs::exists(ds.cam_yaml_, ec);
  if (camera_substituted) {
    ds.camera_.calib = fallback->calib;
    ds.camera_.T_b_c = fallback->T_b_c;
    ds.camera_size_source_ = fallback->source + " camera.width/height are";
    ds.substituted_.push_back(ds.cam_yaml_);
  } else {
    ds.camera_ = read_camera_sensor(ds.cam_yaml_);
    // Camera in the IMU frame: T_s_c = T_b_s^-1 T_b_c (the identity change for EuRoC).
    ds.camera_.T_b_c = ds.imu_sensor_.T_b_s.inverse() * ds.camera_.T_b_c;
    ds.camera_size_source_ = ds.cam_yaml_ + " resolution is";
  }

  ds.imu_csv_ = (imu0 / "data.csv").string();
  read_imu_csv(ds.imu_csv_, &ds.imu_, &ds.imu_lines_);
  std::vector<std::int64_t> dt(ds.imu_.size() - 1);  // read_nonempty: at least one sample
  for (std::size_t i = 1; i < ds.imu_.size(); ++i)
    dt[i - 1] = ds.imu_[i].t_ns - ds.imu_[i - 1].t_ns;
  if (imu_substituted) {
    // Without a nominal rate the samples' own median spacing is it.
    std::vector<std::int64_t> sorted = dt;
    if (sorted.empty()) sorted.push_back(0);
    std::nth_element(sorted.begin(),
                     sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const std::int64_t median = sorted[sorted.size() / 2];
    if (median <= 0) {
      throw InputError(
          InputErrorKind::kNoData, ds.imu_csv_, 0,
          "too few samples to measure the IMU rate (" + imu_yaml.string() + " is missing)");
    }
    ds.imu_sensor_.rate_hz = 1e9 / static_cast<double>(median);
    ds.substituted_.push_back(imu_yaml.string());
  }
  const double period_ns = 1e9 / ds.imu_sensor_.rate_hz;
  for (std::size_t i = 1; i < ds.imu_.size(); ++i) {
    const double dt_ns = static_cast<double>(dt[i - 1]);
    if (dt_ns > kGapFactor * period_ns) ++ds.report_.imu_gaps;
    if (dt_ns * 1e-9 > ds.report_.longest_imu_gap_s) {
      ds.report_.longest_imu_gap_s = dt_ns * 1e-9;
      ds.report_.longest_imu_gap_line = ds.imu_lines_[i];
    }
  }
  check_nominal_rate(dt, ds.imu_sensor_.rate_hz, "the samples in " + ds.imu_csv_,
                     (imu0 / "sensor.yaml").string(), 2);

  ds.cam_csv_ = (cam0 / "data.csv").string();
  const CsvTable cam_table = read_nonempty(ds.cam_csv_);
  const fs::path image_dir = cam0 / "data";
  int prev_line = 0;
  for (const CsvRow& row : cam_table.rows) {
    expect_columns(cam_table, row, 2);
    ImageEntry entry;
    entry.t_ns = parse_int64(cam_table, row, 0);
    const std::string& name = row.fields[1];
    if (name.empty()) {
      throw InputError(InputErrorKind::kMalformedRow, cam_table.path, row.line,
                       cam_table.column_name(1) + ": empty file name");
    }
    check_order(cam_table, row, entry.t_ns, ds.images_.empty() ? 0 : ds.images_.back().t_ns,
                prev_line);
    entry.path = (image_dir / name).string();
    if (!is_file(entry.path)) {
      std::error_code exists_ec;
      const bool exists = fs::exists(entry.path, exists_ec);
      throw InputError(
          InputErrorKind::kImageUnreadable, cam_table.path, row.line,
          "listed image " + entry.path + (exists ? " is not a regular file" : " does not exist"));
    }
    prev_line = row.line;
    ds.images_.push_back(std::move(entry));
    ds.image_lines_.push_back(row.line);
  }
  if (camera_substituted) {
    // Without a nominal rate the images' own median spacing is it.
    std::vector<std::int64_t> spacing;
    for (std::size_t i = 1; i < ds.images_.size(); ++i)
      spacing.push_back(ds.images_[i].t_ns - ds.images_[i - 1].t_ns);
    ds.camera_.rate_hz = 20.0;  // one image: no gap to find
    if (!spacing.empty()) {
      std::nth_element(spacing.begin(),
                       spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2),
                       spacing.end());
      ds.camera_.rate_hz = 1e9 / static_cast<double>(spacing[spacing.size() / 2]);
    }
  } else {
    std::vector<std::int64_t> spacing;
    for (std::size_t i = 1; i < ds.images_.size(); ++i)
      spacing.push_back(ds.images_[i].t_ns - ds.images_[i - 1].t_ns);
    check_nominal_rate(spacing, ds.camera_.rate_hz, "the images in " + ds.cam_csv_,
                       (cam0 / "sensor.yaml").string(), kMinCameraRateIntervals);
  }
  for (std::size_t i = 1; i < ds.images_.size(); ++i) {
    const double dt_ns = static_cast<double>(ds.images_[i].t_ns - ds.images_[i - 1].t_ns);
    if (dt_ns > kGapFactor * 1e9 / ds.camera_.rate_hz) ++ds.report_.camera_gaps;
    if (dt_ns * 1e-9 > ds.report_.longest_camera_gap_s) {
      ds.report_.longest_camera_gap_s = dt_ns * 1e-9;
      ds.report_.longest_camera_gap_line = ds.image_lines_[i];
    }
  }

  const fs::path gt = mav0 / "state_groundtruth_estimate0" / "data.csv";
  if (fs::exists(gt, ec)) {
    ds.ground_truth_ = read_groundtruth_csv(gt.string());
    ds.reference_path_ = gt.string();
  } else if (const fs::path mocap = mav0 / "mocap0" / "data.csv"; fs::exists(mocap, ec)) {
    // TUM VI's ground truth: the IMU's poses from its motion capture (ns, p, q w x y z).
    ds.reference_poses_ = read_euroc_state_csv_file(mocap.string()).states;
    ds.reference_path_ = mocap.string();
  } else if (const fs::path tum = fs::path(ds.root_) / "groundtruth.tum"; fs::exists(tum, ec)) {
    TrajectoryFile file = read_tum(tum.string());
    ds.reference_poses_ = std::move(file.states);
    ds.reference_path_ = tum.string();
  }

  const std::int64_t imu_begin = ds.imu_.front().t_ns;
  const std::int64_t imu_end = ds.imu_.back().t_ns;
  for (const ImageEntry& image : ds.images_) {
    if (image.t_ns < imu_begin) ++ds.report_.images_before_imu;
    if (image.t_ns > imu_end) ++ds.report_.images_after_imu;
  }
  const int outside = ds.report_.images_before_imu + ds.report_.images_after_imu;
  if (outside == static_cast<int>(ds.images_.size())) {
    throw InputError(InputErrorKind::kNoData, ds.cam_csv_, 0,
                     "no camera frame within the IMU time span [" + std::to_string(imu_begin) +
                         ", " + std::to_string(imu_end) + "] ns (camera spans [" +
                         std::to_string(ds.images_.front().t_ns) + ", " +
                         std::to_string(ds.images_.back().t_ns) + "] ns)");
  }
  return ds;
}

void EurocDataset::check_imu_gaps(double max_gap_s) const {
  if (!(max_gap_s > 0.0) || !(report_.longest_imu_gap_s > max_gap_s)) return;
  std::ostringstream text;
  text << "IMU gap of " << report_.longest_imu_gap_s << " s before this sample (imu.max_gap_s is "
       << max_gap_s << " s; " << report_.imu_gaps << " gap(s) longer than " << kGapFactor
       << " sample periods in the file)";
  throw InputError(InputErrorKind::kImuGap, imu_csv_, report_.longest_imu_gap_line, text.str());
}

cv::Mat EurocDataset::load_image(std::size_t index) const {
  if (index >= images_.size()) {
    throw std::out_of_range("EurocDataset::load_image: index " + std::to_string(index) +
                            " >= " + std::to_string(images_.size()));
  }
  const std::string& path = images_[index].path;
  const std::string listed =
      " (listed at " + cam_csv_ + ":" + std::to_string(image_lines_[index]) + ")";
  if (!is_file(path)) {
    throw InputError(InputErrorKind::kImageUnreadable, path, 0, "image does not exist" + listed);
  }
  cv::Mat image;
  try {
    if (!png_.decode(path, &image)) {
      if (!png_.damage().empty()) {
        throw InputError(InputErrorKind::kImageUnreadable, path, 0,
                         "cannot decode image: " + png_.damage() + listed);
      }
      // Only checked PNG and JPEG files reach OpenCV: its other decoders print lines of their
      // own on damaged files, or take in damaged data (a PFM file of NaN pixels).
      if (png_.format() == ImageFormat::kOther) {
        throw InputError(InputErrorKind::kImageUnreadable, path, 0,
                         "cannot decode image: not a PNG or JPEG image" + listed);
      }
      image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    }
  } catch (const cv::Exception& e) {
    throw InputError(InputErrorKind::kImageUnreadable, path, 0,
                     "cannot decode image: " + e.err + listed);
  }
  if (image.empty()) {
    throw InputError(InputErrorKind::kImageUnreadable, path, 0, "cannot decode image" + listed);
  }
  const frontend::CameraCalibration& calib = camera_.calib;
  if (image.cols != calib.width || image.rows != calib.height) {
    throw InputError(InputErrorKind::kImageSize, path, 0,
                     "image is " + size_text(image.cols, image.rows) + " but " +
                         camera_size_source_ + " " + size_text(calib.width, calib.height));
  }
  return image;
}

}  // namespace vins::datasets
