// A Basalt calibration (basalt_calibrate / basalt_calibrate_imu's calibration.json, cereal JSON
// under "value0") as a vins-drt config: config_import.h.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "config/config_error.h"
#include "config/config_import.h"
#include "config/import_builder.h"
#include "config/yaml_source.h"

namespace vins::config {

namespace {

constexpr const char* kRoot = "value0";

/// Keys under value0 vins-drt has no use for, with the reason.
const std::map<std::string, std::string>& dropped_keys() {
  static const std::string mocap = "motion capture alignment; vins eval aligns the trajectories";
  static const std::string imu_model =
      "a static IMU calibration (biases, scale, misalignment); vins-drt takes the readings as "
      "calibrated and estimates the biases online";
  static const std::map<std::string, std::string> keys = {
      {"imu_update_rate", "vins-drt integrates at the samples' own times"},
      {"calib_accel_bias", imu_model},
      {"calib_gyro_bias", imu_model},
      {"vignette", "photometric calibration; the tracker does not correct vignetting"},
      {"T_mocap_world", mocap},
      {"T_imu_marker", mocap},
      {"mocap_time_offset_ns", mocap},
      {"mocap_to_imu_offset_ns", mocap},
  };
  return keys;
}

/// Basalt's intrinsics of each camera type, in the order its files write them.
const std::map<std::string, std::vector<std::string>>& camera_types() {
  static const std::map<std::string, std::vector<std::string>> types = {
      {"pinhole", {"fx", "fy", "cx", "cy"}},
      {"ds", {"fx", "fy", "cx", "cy", "xi", "alpha"}},
      {"eucm", {"fx", "fy", "cx", "cy", "alpha", "beta"}},
      {"ucm", {"fx", "fy", "cx", "cy", "alpha"}},
      {"kb4", {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"}},
      {"fov", {"fx", "fy", "cx", "cy", "w"}},
  };
  return types;
}

class BasaltImporter {
 public:
  explicit BasaltImporter(const YamlFile& file) : file_(file), out_("Basalt") {}

  ImportedConfig run() {
    require_map(kRoot, "a map (Basalt's calibration under value0)");
    const int count = cameras("intrinsics");
    const auto check_count = [&](const std::string& list, std::size_t n) {
      if (n != static_cast<std::size_t>(count)) {
        file_.fail(key_of(list), "has " + std::to_string(n) + " entries for " +
                                     std::to_string(count) + " cameras in value0.intrinsics");
      }
    };
    check_count("T_imu_cam", static_cast<std::size_t>(cameras("T_imu_cam")));
    check_count("resolution", file_.list_size(key_of("resolution")));
    convert_camera(count);
    convert_extrinsic(count);
    convert_imu();
    convert_time_offset();
    for (const std::string& key : file_.children(kRoot)) {
      const std::string dotted = key_of(key);
      const auto dropped = dropped_keys().find(key);
      if (dropped != dropped_keys().end()) {
        note(dotted + ": not converted (" + dropped->second + ")");
      } else if (!known(key)) {
        note(dotted + ": not recognized, not converted (" + file_.where(dotted) + ")");
      }
    }
    out_.set_default("imu.g_norm", "not in Basalt's files: vins-drt's default",
                     "imu.g_norm = " + shortest_text(out_.config().imu.g_norm) +
                         " (not in Basalt's files: vins-drt's default; set the local gravity)");
    return out_.finish({&file_});
  }

 private:
  static std::string key_of(const std::string& key) { return std::string(kRoot) + "." + key; }
  void note(const std::string& line) { out_.note(file_, kRoot, line); }

  static bool known(const std::string& key) {
    for (const char* k :
         {"T_imu_cam", "intrinsics", "resolution", "accel_noise_std", "gyro_noise_std",
          "accel_bias_std", "gyro_bias_std", "cam_time_offset_ns"}) {
      if (key == k) return true;
    }
    return false;
  }

  /// Fails unless `key` is a map: "missing required key", or "expected <what>".
  void require_map(const std::string& key, const std::string& what) const {
    if (!file_.has(key)) throw ConfigError(file_.path(), key, "missing required key");
    if (file_.children(key).empty()) file_.fail(key, "expected " + what);
  }

  /// Fails at the first key of the map `key` that is not one of `allowed`.
  void only_keys(const std::string& key, const std::vector<std::string>& allowed,
                 const std::string& what) const {
    for (const std::string& name : file_.children(key)) {
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
        file_.fail(key + "." + name, "is not a key of " + what);
      }
    }
  }

  /// The entries of a per-camera list (value0.T_imu_cam, value0.intrinsics: one map per camera).
  int cameras(const std::string& list) const {
    const std::vector<std::string> entries = file_.children(key_of(list));
    if (entries.empty() || entries.front() != "0") {
      if (!file_.has(key_of(list)))
        throw ConfigError(file_.path(), key_of(list), "missing required key");
      file_.fail(key_of(list), "expected a list of one map per camera");
    }
    return static_cast<int>(entries.size());
  }

  void note_other_cameras(const std::string& list, int count) {
    for (int i = 1; i < count; ++i) {
      note(key_of(list) + "." + std::to_string(i) +
           ": not converted (another camera; vins-drt is monocular and uses the first)");
    }
  }

  /// `count`: the cameras the file holds (the first is converted).
  void convert_camera(int count) {
    Config& c = out_.config();
    const std::string cam = key_of("intrinsics.0");
    only_keys(cam, {"camera_type", "intrinsics"}, "a camera's entry (camera_type, intrinsics)");
    const std::string type = file_.scalar(cam + ".camera_type");
    const auto names = camera_types().find(type);
    if (names == camera_types().end()) {
      file_.fail(cam + ".camera_type", "'" + type +
                                           "' is not supported: vins-drt reads Basalt's pinhole, "
                                           "ds, eucm, ucm, kb4 and fov cameras");
    }
    require_map(cam + ".intrinsics", "a map of the " + type + " camera's parameters");
    std::map<std::string, double> v;
    for (const std::string& name : names->second) {
      v[name] = file_.number(cam + ".intrinsics." + name);
    }
    for (const std::string& name : file_.children(cam + ".intrinsics")) {
      if (std::find(names->second.begin(), names->second.end(), name) == names->second.end()) {
        file_.fail(cam + ".intrinsics." + name, "is not a parameter of a " + type + " camera");
      }
    }
    frontend::CameraCalibration& k = c.camera;
    k.intrinsics = Eigen::Vector4d(v["fx"], v["fy"], v["cx"], v["cy"]);
    k.distortion.setZero();
    k.distortion_model = frontend::DistortionModel::kRadialTangential;
    std::string remark = "a pinhole without distortion";
    if (type == "ds") {
      k.projection = frontend::ProjectionModel::kDoubleSphere;
      remark = "the double sphere";
    } else if (type == "eucm" || type == "ucm") {
      // Basalt's unified camera (ucm) is the unified model in alpha form: eucm with beta = 1.
      k.projection = frontend::ProjectionModel::kEucm;
      remark = type == "eucm" ? "the extended unified model"
                              : "the unified model in alpha form: eucm with beta = 1";
    } else if (type == "kb4") {
      k.distortion_model = frontend::DistortionModel::kEquidistant;
      remark = "pinhole with Kannala-Brandt (equidistant) distortion";
    } else if (type == "fov") {
      k.distortion_model = frontend::DistortionModel::kFov;
      remark = "pinhole with fov (Devernay-Faugeras) distortion";
    }
    out_.convert(file_, cam + ".camera_type", "camera.model", type, remark);
    if (type == "pinhole") out_.write_key("camera.distortion", "camera_type pinhole: none");
    out_.convert(file_, cam + ".intrinsics", "camera.intrinsics", list_text(k.intrinsics),
                 "fx, fy, cx, cy");
    const auto parameter = [&](const std::string& name, const std::string& our_key, double value,
                               double* field) {
      *field = value;
      out_.convert(file_, cam + ".intrinsics." + name, our_key, shortest_text(value));
    };
    if (type == "ds") {
      parameter("xi", "camera.xi", v["xi"], &k.xi);
      parameter("alpha", "camera.alpha", v["alpha"], &k.alpha);
    } else if (type == "eucm") {
      parameter("alpha", "camera.alpha", v["alpha"], &k.alpha);
      parameter("beta", "camera.beta", v["beta"], &k.beta);
    } else if (type == "ucm") {
      parameter("alpha", "camera.alpha", v["alpha"], &k.alpha);
      k.beta = 1.0;
      out_.write_key("camera.beta", "camera_type ucm: 1");
    } else if (type == "kb4") {
      k.distortion = Eigen::Vector4d(v["k1"], v["k2"], v["k3"], v["k4"]);
      out_.convert(file_, cam + ".intrinsics", "camera.distortion", list_text(k.distortion),
                   "k1, k2, k3, k4");
      out_.write_key("camera.distortion_model", "camera_type kb4");
    } else if (type == "fov") {
      k.distortion[0] = v["w"];
      out_.convert(file_, cam + ".intrinsics.w", "camera.distortion",
                   "[" + shortest_text(k.distortion[0]) + "]", "w");
      out_.write_key("camera.distortion_model", "camera_type fov");
    }
    note_other_cameras("intrinsics", count);

    const std::vector<double> size = file_.numbers_in(key_of("resolution"), 0, 2);
    for (int i = 0; i < 2; ++i) {
      if (size[i] != std::floor(size[i]) || std::abs(size[i]) > 1e9) {
        file_.fail(key_of("resolution"), "expected [width, height] integers for each camera");
      }
    }
    k.width = static_cast<int>(size[0]);
    k.height = static_cast<int>(size[1]);
    out_.convert(file_, key_of("resolution"), "camera.width",
                 "[" + std::to_string(k.width) + ", " + std::to_string(k.height) + "]",
                 "the first camera's, and camera.height");
    out_.register_source("camera.height", file_, key_of("resolution"));
  }

  /// Basalt's T_imu_cam is the camera pose in the IMU frame, vins-drt's T_b_c, as a translation
  /// and a unit quaternion.
  void convert_extrinsic(int count) {
    const std::string key = key_of("T_imu_cam.0");
    only_keys(key, {"px", "py", "pz", "qx", "qy", "qz", "qw"},
              "a pose (px, py, pz, qx, qy, qz, qw)");
    std::map<std::string, double> v;
    for (const char* name : {"px", "py", "pz", "qx", "qy", "qz", "qw"}) {
      v[name] = file_.number(key + "." + name);
    }
    const Eigen::Quaterniond q(v["qw"], v["qx"], v["qy"], v["qz"]);
    // Basalt writes full precision; a hand-written one with 4 digits is still a rotation.
    if (!(std::abs(q.norm() - 1.0) <= 1e-4)) {
      file_.fail(key + ".qw",
                 "qx, qy, qz, qw must be a unit quaternion (norm " + shortest_text(q.norm()) + ")");
    }
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
    m.topRightCorner<3, 1>() = Eigen::Vector3d(v["px"], v["py"], v["pz"]);
    if (const std::string problem = pose_problem(m); !problem.empty()) file_.fail(key, problem);
    out_.config().T_b_c = pose_from_matrix(m);
    out_.convert(file_, key, "camera.T_b_c", "px, py, pz, qx, qy, qz, qw",
                 "the camera pose in the IMU frame, as vins-drt's T_b_c");
    note_other_cameras("T_imu_cam", count);
  }

  /// Basalt's noise and bias standard deviations are continuous-time densities (it scales the
  /// noise by sqrt(imu_update_rate) per sample), one per axis or one for all.
  void convert_imu() {
    auto& imu = out_.config().imu;
    const std::vector<std::pair<std::string, std::pair<std::string, double*>>> densities = {
        {"accel_noise_std", {"imu.acc_n", &imu.acc_n}},
        {"gyro_noise_std", {"imu.gyr_n", &imu.gyr_n}},
        {"accel_bias_std", {"imu.acc_w", &imu.acc_w}},
        {"gyro_bias_std", {"imu.gyr_w", &imu.gyr_w}}};
    for (const auto& [name, target] : densities) {
      const std::string key = key_of(name);
      if (file_.is_list(key)) {
        const std::vector<double> axes = file_.numbers(key, 3);
        for (const double a : axes) {
          if (!(a > 0.0)) file_.fail(key, "each axis' density must be > 0");
        }
        *target.second = *std::max_element(axes.begin(), axes.end());
        const bool same = axes[0] == axes[1] && axes[1] == axes[2];
        out_.convert(file_, key, target.first, shortest_text(*target.second),
                     same ? "a continuous-time density, as vins-drt reads it"
                          : "the largest of the three axes' continuous-time densities: vins-drt "
                            "has one per sensor");
      } else {
        *target.second = file_.number(key);
        out_.convert(file_, key, target.first, shortest_text(*target.second),
                     "a continuous-time density, as vins-drt reads it");
      }
    }
  }

  void convert_time_offset() {
    auto& calib = out_.config().estimator.calibration;
    const std::string key = key_of("cam_time_offset_ns");
    if (file_.has(key)) {
      const double ns = file_.number(key);
      calib.time_offset_s = ns * 1e-9;
      out_.convert(
          file_, key, "calibration.time_offset_s", shortest_text(ns),
          shortest_text(calib.time_offset_s) + " s; the same sign: t_imu = t_cam + offset");
    } else {
      out_.set_default("calibration.time_offset_s", "no cam_time_offset_ns: 0",
                       "calibration.time_offset_s = 0 (the file has no cam_time_offset_ns)");
    }
  }

  const YamlFile& file_;
  ImportBuilder out_;
};

}  // namespace

ImportedConfig import_basalt_config(const std::string& path) {
  const YamlFile file(path, YamlFile::MapLists::kIndexed);
  return BasaltImporter(file).run();
}

}  // namespace vins::config
