#include "datasets/sensor_yaml.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <Eigen/SVD>
#include <opencv2/core.hpp>

#include "datasets/csv.h"
#include "datasets/input_error.h"

namespace vins::datasets {

int yaml_nesting_overflow_line(const std::string& text) {
  int line = 1;
  int flow = 0;  // open '[' and '{'
  std::size_t i = 0;
  while (i < text.size()) {
    // Start of a line: its indentation and compact "- " items are its block depth.
    int block = 0;
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) {
      ++block;
      ++i;
    }
    while (i + 1 < text.size() && text[i] == '-' && (text[i + 1] == ' ' || text[i + 1] == '\t')) {
      block += 2;
      i += 2;
    }
    // One indentation step is at least one column: a level per column bounds it from above.
    if (block > 2 * kMaxYamlNesting) return line;
    char quote = 0;
    for (; i < text.size() && text[i] != '\n'; ++i) {
      const char c = text[i];
      if (quote != 0) {
        if (c == quote) quote = 0;
        continue;
      }
      if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '#') {
        while (i < text.size() && text[i] != '\n') ++i;
        break;
      } else if (c == '[' || c == '{') {
        if (++flow > kMaxYamlNesting) return line;
      } else if ((c == ']' || c == '}') && flow > 0) {
        --flow;
      }
    }
    if (i < text.size()) ++i;  // the newline
    ++line;
  }
  return 0;
}

namespace {

constexpr double kRotationTolerance = 1e-4;    ///< max |R^T R - I| entry accepted as a rotation
constexpr double kMaxSensorDistanceM = 100.0;  ///< farther from the body, T_BS is a mistake
constexpr double kMinRateHz = 1.0;             ///< sensor rates outside [1, 100000] Hz are typos
constexpr double kMaxRateHz = 100000.0;

std::string format_number(double v) {
  std::ostringstream out;
  out.precision(6);
  out << v;
  return out.str();
}

/// One open sensor.yaml; every failure names the file and (when known) the key.
class SensorFile {
 public:
  explicit SensorFile(const std::string& path) : path_(path) {
    require_regular_file(path);
    std::error_code ec;
    if (std::filesystem::file_size(path, ec) == 0) {
      throw InputError(InputErrorKind::kCalibration, path, 0, "empty file");
    }
    std::string text;
    {
      std::ifstream in(path, std::ios::binary);
      std::ostringstream content;
      content << in.rdbuf();
      text = content.str();
    }
    if (const int line = yaml_nesting_overflow_line(text)) {
      throw InputError(
          InputErrorKind::kCalibration, path, line,
          "malformed YAML: nested deeper than " + std::to_string(kMaxYamlNesting) + " levels");
    }
    // OpenCV's reader does not skip a UTF-8 byte-order mark: it is given the text after it.
    const bool bom = text.rfind("\xEF\xBB\xBF", 0) == 0;
    try {
      if (bom) {
        fs_.open(text.substr(3), cv::FileStorage::READ | cv::FileStorage::MEMORY);
      } else {
        fs_.open(path, cv::FileStorage::READ);
      }
    } catch (const cv::Exception& e) {
      throw_parse_error(e);
    }
    if (!fs_.isOpened()) {
      throw InputError(InputErrorKind::kCalibration, path, 0, "cannot be read as YAML");
    }
    if (!fs_.root().isMap()) {
      throw InputError(InputErrorKind::kCalibration, path, 0,
                       "malformed YAML: expected a mapping of sensor keys");
    }
    // OpenCV keeps both entries of a repeated key and reads the first: say so instead.
    std::vector<std::string> names;
    const cv::FileNode root = fs_.root();
    for (auto it = root.begin(); it != root.end(); ++it) {
      const std::string name = (*it).name();
      if (std::find(names.begin(), names.end(), name) != names.end()) fail(name, "is given twice");
      names.push_back(name);
    }
  }

  [[noreturn]] void fail(const std::string& key, const std::string& message) const {
    throw InputError(InputErrorKind::kCalibration, path_, 0, "key '" + key + "': " + message);
  }

  /// The node under `key`; empty when the key is absent or null.
  cv::FileNode optional(const std::string& key) const {
    cv::FileNode node = fs_[key];
    return node.isNone() ? cv::FileNode() : node;
  }

  cv::FileNode require(const std::string& key) const {
    cv::FileNode node = fs_[key];
    if (node.empty() || node.isNone()) {
      throw InputError(InputErrorKind::kCalibration, path_, 0, "missing key '" + key + "'");
    }
    return node;
  }

  /// A finite number (int or real) under `key`.
  double number(const std::string& key) const {
    const cv::FileNode node = require(key);
    if (!node.isInt() && !node.isReal()) fail(key, "must be a number");
    const double v = node.real();
    if (!std::isfinite(v)) fail(key, "must be finite");
    return v;
  }

  double positive(const std::string& key) const {
    const double v = number(key);
    if (!(v > 0.0)) fail(key, "must be > 0 (found " + format_number(v) + ")");
    return v;
  }

  std::string text(const std::string& key) const {
    const cv::FileNode node = require(key);
    if (!node.isString()) fail(key, "must be a string");
    return node.string();
  }

  /// Checks `sensor_type` if present (catches swapped cam0/imu0 files).
  void check_sensor_type(const std::string& expected) const {
    const cv::FileNode node = fs_["sensor_type"];
    if (node.empty() || node.isNone()) return;
    if (!node.isString() || node.string() != expected) {
      fail("sensor_type", "expected '" + expected + "', found " +
                              (node.isString() ? "'" + node.string() + "'"
                                               : std::string(node.isSeq()   ? "a list"
                                                             : node.isMap() ? "a map"
                                                                            : "a number")));
    }
  }

  /// A list of exactly n finite numbers under `key` (`key_label` names it in messages).
  std::vector<double> numbers(const cv::FileNode& node, const std::string& key_label, std::size_t n,
                              const std::string& what) const {
    if (!node.isSeq()) fail(key_label, "expected a list of " + std::to_string(n) + " " + what);
    if (node.size() != n) {
      fail(key_label,
           "expected " + std::to_string(n) + " " + what + ", found " + std::to_string(node.size()));
    }
    std::vector<double> values;
    for (std::size_t i = 0; i < n; ++i) {
      const cv::FileNode item = node[static_cast<int>(i)];
      if (!item.isInt() && !item.isReal()) {
        fail(key_label, "entry " + std::to_string(i + 1) + " is not a number");
      }
      const double v = item.real();
      if (!std::isfinite(v)) fail(key_label, "entry " + std::to_string(i + 1) + " is not finite");
      values.push_back(v);
    }
    return values;
  }

  std::vector<double> numbers(const std::string& key, std::size_t n,
                              const std::string& what) const {
    return numbers(require(key), key, n, what);
  }

  /// T_BS as a 4x4 {rows, cols, data} matrix, validated as a rigid transform.
  void transform(Eigen::Matrix4d* raw, Eigen::Isometry3d* T) const {
    const cv::FileNode node = require("T_BS");
    if (!node.isMap()) fail("T_BS", "expected a matrix with rows, cols and data");
    for (const char* dim : {"rows", "cols"}) {
      const cv::FileNode d = node[dim];
      if (!d.empty() && !d.isNone() && (!d.isInt() || d.real() != 4.0)) {
        fail(std::string("T_BS.") + dim, "must be 4");
      }
    }
    const cv::FileNode data = node["data"];
    if (data.empty() || data.isNone()) {
      throw InputError(InputErrorKind::kCalibration, path_, 0, "missing key 'T_BS.data'");
    }
    const std::vector<double> v = numbers(data, "T_BS.data", 16, "numbers (row-major 4x4)");
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) (*raw)(r, c) = v[static_cast<std::size_t>(4 * r + c)];
    }
    const Eigen::RowVector4d last = raw->row(3);
    if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
      fail("T_BS", "last row must be [0, 0, 0, 1]");
    }
    const Eigen::Matrix3d R = raw->topLeftCorner<3, 3>();
    const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    const double det = R.determinant();
    if (err > kRotationTolerance || det <= 0.0) {
      fail("T_BS", "the 3x3 block is not a rotation (max |R^T R - I| = " + format_number(err) +
                       ", det = " + format_number(det) + ")");
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    T->setIdentity();
    T->linear() = svd.matrixU() * svd.matrixV().transpose();
    T->translation() = raw->topRightCorner<3, 1>();
    const double distance = T->translation().norm();
    if (!(distance <= kMaxSensorDistanceM)) {
      fail("T_BS", "the sensor is " + format_number(distance) + " m from the body frame (at most " +
                       format_number(kMaxSensorDistanceM) + " m)");
    }
  }

  /// A number under `key` within [lo, hi] (`unit` names it in the message).
  double within(const std::string& key, double lo, double hi, const std::string& unit) const {
    const double v = number(key);
    if (!(v >= lo && v <= hi)) {
      fail(key, "must be in [" + format_number(lo) + ", " + format_number(hi) + "] " + unit +
                    " (found " + format_number(v) + ")");
    }
    return v;
  }

  const std::string& path() const { return path_; }

 private:
  /// Converts an OpenCV parse failure ("FILE(LINE): message" in e.func) to InputError.
  [[noreturn]] void throw_parse_error(const cv::Exception& e) const {
    const std::string& where = e.func;
    const std::string prefix = path_ + "(";
    if (where.rfind(prefix, 0) == 0) {
      const std::size_t close = where.find("): ", prefix.size());
      if (close != std::string::npos) {
        const std::string digits = where.substr(prefix.size(), close - prefix.size());
        const bool all_digits = !digits.empty() && digits.size() < 9 &&
                                digits.find_first_not_of("0123456789") == std::string::npos;
        if (all_digits) {
          throw InputError(InputErrorKind::kCalibration, path_, std::stoi(digits),
                           "malformed YAML: " + where.substr(close + 3));
        }
      }
    }
    std::ifstream in(path_);
    std::string first;
    std::getline(in, first);
    const std::string hint = first.rfind("%YAML", 0) == 0
                                 ? ""
                                 : " (OpenCV's YAML reader needs the '%YAML:1.0' first line "
                                   "that EuRoC's sensor.yaml files have)";
    throw InputError(InputErrorKind::kCalibration, path_, 0, "malformed YAML: " + e.err + hint);
  }

  std::string path_;
  cv::FileStorage fs_;
};

frontend::DistortionModel distortion_model(const SensorFile& file) {
  const std::string name = file.text("distortion_model");
  if (name == "radial-tangential" || name == "radtan") {
    return frontend::DistortionModel::kRadialTangential;
  }
  if (name == "equidistant" || name == "fisheye" || name == "kannala-brandt") {
    return frontend::DistortionModel::kEquidistant;
  }
  if (name == "fov") return frontend::DistortionModel::kFov;
  file.fail("distortion_model",
            "'" + name + "' is not supported (use 'radial-tangential', 'equidistant' or 'fov')");
}

}  // namespace

CameraSensor read_camera_sensor(const std::string& path) {
  const SensorFile file(path);
  file.check_sensor_type("camera");
  CameraSensor sensor;
  file.transform(&sensor.T_BS_file, &sensor.T_b_c);
  sensor.rate_hz = file.within("rate_hz", kMinRateHz, kMaxRateHz, "Hz");

  const std::vector<double> res = file.numbers("resolution", 2, "integers (width, height)");
  for (std::size_t i = 0; i < 2; ++i) {
    if (res[i] != std::floor(res[i]) || res[i] < 1.0 || res[i] > 100000.0) {
      file.fail("resolution", std::string(i == 0 ? "width" : "height") +
                                  " must be a positive integer (found " + format_number(res[i]) +
                                  ")");
    }
  }
  sensor.calib.width = static_cast<int>(res[0]);
  sensor.calib.height = static_cast<int>(res[1]);

  const std::string camera_model = file.text("camera_model");
  if (camera_model != "pinhole" && camera_model != "omni" && camera_model != "ds" &&
      camera_model != "eucm") {
    file.fail("camera_model",
              "'" + camera_model + "' is not supported ('pinhole', 'omni', 'ds' or 'eucm')");
  }
  // Kalibr's intrinsics lead with the model's own parameters: omni [xi, fu, fv, cu, cv], ds
  // [xi, alpha, fu, fv, cu, cv], eucm [alpha, beta, fu, fv, cu, cv].
  const std::size_t lead = camera_model == "pinhole" ? 0 : camera_model == "omni" ? 1 : 2;
  const std::string lead_names = camera_model == "omni"   ? "xi, "
                                 : camera_model == "ds"   ? "xi, alpha, "
                                 : camera_model == "eucm" ? "alpha, beta, "
                                                          : "";
  const std::vector<double> k =
      file.numbers("intrinsics", 4 + lead, "numbers (" + lead_names + "fu, fv, cu, cv)");
  const char* names[] = {"fu", "fv", "cu", "cv"};
  for (std::size_t i = 0; i < 4; ++i) {
    const double v = k[i + lead];
    if (!(v > 0.0)) {
      file.fail("intrinsics",
                std::string(names[i]) + " must be > 0 (found " + format_number(v) + ")");
    }
    sensor.calib.intrinsics[static_cast<int>(i)] = v;
  }
  const auto check_range = [&](double v, bool ok, const std::string& what) {
    if (!ok) file.fail("intrinsics", what + " (found " + format_number(v) + ")");
  };
  if (camera_model == "omni") {
    check_range(k[0], k[0] >= 0.0 && k[0] <= 10.0, "xi must be in [0, 10]");
    sensor.calib.projection = frontend::ProjectionModel::kOmni;
    sensor.calib.xi = k[0];
  } else if (camera_model == "ds") {
    check_range(k[0], k[0] > -1.0 && k[0] <= 1.0, "xi must be in (-1, 1]");
    check_range(k[1], k[1] >= 0.0 && k[1] <= 1.0, "alpha must be in [0, 1]");
    sensor.calib.projection = frontend::ProjectionModel::kDoubleSphere;
    sensor.calib.xi = k[0];
    sensor.calib.alpha = k[1];
  } else if (camera_model == "eucm") {
    check_range(k[0], k[0] >= 0.0 && k[0] <= 1.0, "alpha must be in [0, 1]");
    check_range(k[1], k[1] > 0.0 && k[1] <= 100.0, "beta must be in (0, 100]");
    sensor.calib.projection = frontend::ProjectionModel::kEucm;
    sensor.calib.alpha = k[0];
    sensor.calib.beta = k[1];
  }
  if (frontend::has_no_distortion(sensor.calib.projection)) {
    // Kalibr's "none": no coefficients (an empty list, or no key).
    const std::string dm = file.text("distortion_model");
    if (dm != "none") {
      file.fail("distortion_model", "a " + camera_model + " camera has no distortion: expected " +
                                        "'none' (found '" + dm + "')");
    }
    const cv::FileNode coefficients = file.optional("distortion_coefficients");
    if (!coefficients.empty() && !(coefficients.isSeq() && coefficients.size() == 0)) {
      file.fail("distortion_coefficients",
                "a " + camera_model + " camera has no distortion: expected [] or no key");
    }
    sensor.calib.distortion.setZero();
  } else {
    sensor.calib.distortion_model = distortion_model(file);
    // The fov model has one coefficient, w.
    const bool fov = sensor.calib.distortion_model == frontend::DistortionModel::kFov;
    const std::vector<double> d =
        file.numbers("distortion_coefficients", fov ? 1 : 4, fov ? "number (w)" : "numbers");
    sensor.calib.distortion.setZero();
    for (std::size_t i = 0; i < d.size(); ++i) {
      sensor.calib.distortion[static_cast<int>(i)] = d[i];
    }
  }
  // The camera model's own checks (principal point inside the image, invertible distortion).
  const std::vector<std::string> errors = sensor.calib.validate();
  if (!errors.empty()) {
    std::string joined;
    for (const std::string& e : errors) joined += (joined.empty() ? "" : "; ") + e;
    throw InputError(InputErrorKind::kCalibration, path, 0,
                     "invalid camera calibration: " + joined);
  }
  return sensor;
}

ImuSensor read_imu_sensor(const std::string& path) {
  const SensorFile file(path);
  file.check_sensor_type("imu");
  ImuSensor sensor;
  file.transform(&sensor.T_BS_file, &sensor.T_b_s);
  sensor.rate_hz = file.within("rate_hz", kMinRateHz, kMaxRateHz, "Hz");
  sensor.noise.gyr_n = file.positive("gyroscope_noise_density");
  sensor.noise.gyr_w = file.positive("gyroscope_random_walk");
  sensor.noise.acc_n = file.positive("accelerometer_noise_density");
  sensor.noise.acc_w = file.positive("accelerometer_random_walk");
  return sensor;
}

}  // namespace vins::datasets
