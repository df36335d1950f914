// Kalibr calibration files (camchain-imucam and the IMU yaml; OpenVINS's kalibr_imucam_chain /
// kalibr_imu_chain) as a vins-drt config: config_import.h.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "config/config_error.h"
#include "config/config_import.h"
#include "config/import_builder.h"
#include "config/yaml_source.h"

namespace vins::config {

namespace {

/// Per-camera keys vins-drt has no use for, with the reason.
const std::map<std::string, std::string>& dropped_camera_keys() {
  static const std::map<std::string, std::string> keys = {
      {"rostopic", "a ROS topic; vins run reads the EuRoC/ASL folder"},
      {"cam_overlaps", "for multi-camera rigs"},
      {"T_cn_cnm1", "camera-to-camera, for multi-camera rigs"},
  };
  return keys;
}

/// IMU keys vins-drt has no use for, with the reason.
const std::map<std::string, std::string>& dropped_imu_keys() {
  static const std::string intrinsics =
      "an IMU intrinsic model; vins-drt takes the readings as calibrated";
  static const std::map<std::string, std::string> keys = {
      {"rostopic", "a ROS topic; vins run reads the EuRoC/ASL folder"},
      {"update_rate", "vins-drt integrates at the samples' own times"},
      {"model", intrinsics},
      {"Tw", intrinsics},
      {"Ta", intrinsics},
      {"Tg", intrinsics},
      {"R_IMUtoGYRO", intrinsics},
      {"R_IMUtoACC", intrinsics},
  };
  return keys;
}

class KalibrImporter {
 public:
  KalibrImporter(const YamlFile& camchain, const YamlFile& imu)
      : camchain_(camchain), imu_(imu), out_("Kalibr") {}

  ImportedConfig run() {
    if (!camchain_.has("cam0")) throw ConfigError(camchain_.path(), "cam0", "missing required key");
    convert_camera();
    for (const std::string& key : camchain_.top_keys()) {
      if (key != "cam0") {
        out_.note(camchain_, key,
                  key + ": not converted (another camera; vins-drt is monocular and uses cam0)");
      }
    }
    convert_imu();
    out_.set_default("imu.g_norm", "not in Kalibr's files: vins-drt's default",
                     "imu.g_norm = " + shortest_text(out_.config().imu.g_norm) +
                         " (not in Kalibr's files: vins-drt's default; set the local gravity)");
    return out_.finish({&camchain_, &imu_});
  }

 private:
  void convert_camera() {
    Config& c = out_.config();
    const std::string model = camchain_.scalar("cam0.camera_model");
    if (model != "pinhole" && model != "omni" && model != "ds" && model != "eucm") {
      camchain_.fail("cam0.camera_model",
                     "expected pinhole, omni, ds or eucm, got '" + model + "'");
    }
    // Kalibr's intrinsics lead with the model's own parameters: omni [xi, fu, fv, pu, pv], ds
    // [xi, alpha, fu, fv, pu, pv], eucm [alpha, beta, fu, fv, pu, pv].
    const std::size_t first = model == "pinhole" ? 0 : model == "omni" ? 1 : 2;
    const std::vector<double> k = camchain_.numbers("cam0.intrinsics", 4 + first);
    c.camera.intrinsics = Eigen::Vector4d(k[first], k[first + 1], k[first + 2], k[first + 3]);
    if (model == "omni") {
      c.camera.projection = frontend::ProjectionModel::kOmni;
      c.camera.xi = k[0];
      out_.convert(camchain_, "cam0.camera_model", "camera.model", model, "the unified model");
      out_.convert(camchain_, "cam0.intrinsics", "camera.xi", shortest_text(c.camera.xi),
                   "its first value");
    } else if (model == "ds") {
      c.camera.projection = frontend::ProjectionModel::kDoubleSphere;
      c.camera.xi = k[0];
      c.camera.alpha = k[1];
      out_.convert(camchain_, "cam0.camera_model", "camera.model", model, "the double sphere");
      out_.convert(camchain_, "cam0.intrinsics", "camera.xi", shortest_text(c.camera.xi),
                   "its first value");
      out_.convert(camchain_, "cam0.intrinsics", "camera.alpha", shortest_text(c.camera.alpha),
                   "its second value");
    } else if (model == "eucm") {
      c.camera.projection = frontend::ProjectionModel::kEucm;
      c.camera.alpha = k[0];
      c.camera.beta = k[1];
      out_.convert(camchain_, "cam0.camera_model", "camera.model", model,
                   "the extended unified model");
      out_.convert(camchain_, "cam0.intrinsics", "camera.alpha", shortest_text(c.camera.alpha),
                   "its first value");
      out_.convert(camchain_, "cam0.intrinsics", "camera.beta", shortest_text(c.camera.beta),
                   "its second value");
    } else {
      out_.note(camchain_, "cam0", "cam0.camera_model = pinhole");
    }
    out_.convert(camchain_, "cam0.intrinsics", "camera.intrinsics", list_text(c.camera.intrinsics),
                 "fu, fv, pu, pv");

    const std::string distortion = camchain_.scalar("cam0.distortion_model");
    if (frontend::has_no_distortion(c.camera.projection)) {
      // ds-none and eucm-none are the only combinations Kalibr calibrates.
      if (distortion != "none") {
        camchain_.fail(
            "cam0.distortion_model",
            model + " cameras have no distortion: expected none, got '" + distortion + "'");
      }
      c.camera.distortion.setZero();
      out_.note(camchain_, "cam0",
                "cam0.distortion_model = none (a " + model + " camera has no distortion)");
      if (camchain_.has("cam0.distortion_coeffs")) {
        out_.note(camchain_, "cam0",
                  "cam0.distortion_coeffs: not converted (distortion_model none: zero)");
      }
    } else {
      if (distortion == "radtan" || distortion == "none") {
        c.camera.distortion_model = frontend::DistortionModel::kRadialTangential;
      } else if (distortion == "equidistant") {
        c.camera.distortion_model = frontend::DistortionModel::kEquidistant;
      } else if (distortion == "fov") {
        if (c.camera.projection != frontend::ProjectionModel::kPinhole) {
          camchain_.fail("cam0.distortion_model",
                         "fov distortion is for pinhole cameras, not " + model);
        }
        c.camera.distortion_model = frontend::DistortionModel::kFov;
      } else {
        camchain_.fail("cam0.distortion_model",
                       "expected radtan, equidistant, fov or none, got '" + distortion + "'");
      }
      out_.convert(camchain_, "cam0.distortion_model", "camera.distortion_model", distortion,
                   distortion == "none" || distortion == "radtan"
                       ? "radial-tangential"
                       : frontend::to_string(c.camera.distortion_model));
      if (distortion == "none") {
        c.camera.distortion.setZero();
        if (camchain_.has("cam0.distortion_coeffs")) {
          out_.note(camchain_, "cam0",
                    "cam0.distortion_coeffs: not converted (distortion_model none: zero)");
        }
        out_.write_key("camera.distortion", "distortion_model none");
      } else if (c.camera.distortion_model == frontend::DistortionModel::kFov) {
        const std::vector<double> d = camchain_.numbers("cam0.distortion_coeffs", 1);
        c.camera.distortion = Eigen::Vector4d(d[0], 0.0, 0.0, 0.0);
        out_.convert(camchain_, "cam0.distortion_coeffs", "camera.distortion",
                     "[" + shortest_text(d[0]) + "]", "w");
      } else {
        const std::vector<double> d = camchain_.numbers("cam0.distortion_coeffs", 4);
        c.camera.distortion = Eigen::Vector4d(d[0], d[1], d[2], d[3]);
        out_.convert(camchain_, "cam0.distortion_coeffs", "camera.distortion",
                     list_text(c.camera.distortion));
      }
    }

    const std::vector<double> size = camchain_.numbers("cam0.resolution", 2);
    for (int i = 0; i < 2; ++i) {
      if (size[i] != std::floor(size[i]) || std::abs(size[i]) > 1e9) {
        camchain_.fail("cam0.resolution", "expected two integers [width, height]");
      }
    }
    c.camera.width = static_cast<int>(size[0]);
    c.camera.height = static_cast<int>(size[1]);
    out_.convert(
        camchain_, "cam0.resolution", "camera.width",
        "[" + std::to_string(c.camera.width) + ", " + std::to_string(c.camera.height) + "]",
        "and camera.height");
    out_.register_source("camera.height", camchain_, "cam0.resolution");

    convert_extrinsic();

    auto& calib = c.estimator.calibration;
    if (camchain_.has("cam0.timeshift_cam_imu")) {
      calib.time_offset_s = camchain_.number("cam0.timeshift_cam_imu");
      out_.convert(camchain_, "cam0.timeshift_cam_imu", "calibration.time_offset_s",
                   shortest_text(calib.time_offset_s), "same sign: t_imu = t_cam + shift");
    } else {
      out_.set_default("calibration.time_offset_s", "no timeshift_cam_imu: 0",
                       "calibration.time_offset_s = 0 (cam0 has no timeshift_cam_imu)");
    }

    for (const std::string& key : camchain_.children("cam0")) {
      const std::string dotted = "cam0." + key;
      const auto dropped = dropped_camera_keys().find(key);
      if (dropped != dropped_camera_keys().end()) {
        out_.note(camchain_, "cam0", dotted + ": not converted (" + dropped->second + ")");
      } else if (!known_camera_key(key)) {
        out_.note(camchain_, "cam0",
                  dotted + ": not recognized, not converted (" + camchain_.where(dotted) + ")");
      }
    }
  }

  static bool known_camera_key(const std::string& key) {
    for (const char* k : {"camera_model", "intrinsics", "distortion_model", "distortion_coeffs",
                          "resolution", "T_cam_imu", "T_imu_cam", "timeshift_cam_imu"}) {
      if (key == k) return true;
    }
    return false;
  }

  /// Kalibr writes T_cam_imu (IMU to camera coordinates); OpenVINS's files T_imu_cam, the
  /// camera pose in the IMU frame, which is vins-drt's T_b_c.
  void convert_extrinsic() {
    const bool kalibr = camchain_.has("cam0.T_cam_imu");
    const bool openvins = camchain_.has("cam0.T_imu_cam");
    if (kalibr && openvins) {
      camchain_.fail("cam0.T_imu_cam", "cam0 gives both T_cam_imu and T_imu_cam; keep one");
    }
    if (!kalibr && !openvins) {
      throw ConfigError(camchain_.path(), "cam0.T_cam_imu", "missing required key");
    }
    const std::string key = kalibr ? "cam0.T_cam_imu" : "cam0.T_imu_cam";
    const Eigen::Matrix4d m = camchain_.row_list(key, 4, 4);
    if (const std::string problem = pose_problem(m); !problem.empty()) camchain_.fail(key, problem);
    const Eigen::Isometry3d T = pose_from_matrix(m);
    out_.config().T_b_c = kalibr ? T.inverse() : T;
    out_.convert(camchain_, key, "camera.T_b_c", "4x4",
                 kalibr ? "inverted: vins-drt's T_b_c is the camera pose in the IMU frame"
                        : "the camera pose in the IMU frame, as vins-drt's T_b_c");
  }

  void convert_imu() {
    // Kalibr's input IMU yaml has the keys at the top level, its output (and OpenVINS's
    // kalibr_imu_chain) under imu0.
    const std::string prefix = imu_.has("imu0") ? "imu0." : "";
    auto& imu = out_.config().imu;
    const std::vector<std::pair<const char*, double*>> densities = {
        {"accelerometer_noise_density", &imu.acc_n},
        {"gyroscope_noise_density", &imu.gyr_n},
        {"accelerometer_random_walk", &imu.acc_w},
        {"gyroscope_random_walk", &imu.gyr_w}};
    const std::map<std::string, std::string> ours = {{"accelerometer_noise_density", "imu.acc_n"},
                                                     {"gyroscope_noise_density", "imu.gyr_n"},
                                                     {"accelerometer_random_walk", "imu.acc_w"},
                                                     {"gyroscope_random_walk", "imu.gyr_w"}};
    for (const auto& [name, value] : densities) {
      *value = imu_.number(prefix + name);
      out_.convert(imu_, prefix + name, ours.at(name), shortest_text(*value),
                   "a continuous-time density, as vins-drt reads it");
    }
    const std::vector<std::string> keys = prefix.empty() ? imu_.top_keys() : imu_.children("imu0");
    for (const std::string& key : keys) {
      const std::string dotted = prefix + key;
      const auto dropped = dropped_imu_keys().find(key);
      if (ours.count(key)) continue;
      if (dropped != dropped_imu_keys().end()) {
        note_imu(dotted, dotted + ": not converted (" + dropped->second + ")");
      } else if (key == "T_i_b") {
        const Eigen::Matrix4d m = imu_.row_list(dotted, 4, 4);
        if (!m.isIdentity(1e-9)) {
          imu_.fail(dotted, "must be the identity: vins-drt's body frame is the IMU frame");
        }
        note_imu(dotted, dotted + " = identity: the body frame is the IMU frame");
      } else if (key == "time_offset") {
        if (imu_.number(dotted) != 0.0) {
          imu_.fail(dotted,
                    "must be 0 for the reference IMU (the camera's offset is "
                    "timeshift_cam_imu)");
        }
        note_imu(dotted, dotted + " = 0: the reference IMU");
      } else {
        note_imu(dotted, dotted + ": not recognized, not converted (" + imu_.where(dotted) + ")");
      }
    }
    for (const std::string& key : imu_.top_keys()) {
      if (!prefix.empty() && key != "imu0" && key.rfind("imu", 0) == 0) {
        out_.note(imu_, key, key + ": not converted (another IMU; vins-drt uses imu0)");
      }
    }
  }

  void note_imu(const std::string& dotted, const std::string& line) {
    out_.note(imu_, dotted.substr(0, dotted.find('.')), line);
  }

  const YamlFile& camchain_;
  const YamlFile& imu_;
  ImportBuilder out_;
};

}  // namespace

ImportedConfig import_kalibr_config(const std::string& camchain, const std::string& imu) {
  const YamlFile camchain_file(camchain);
  const YamlFile imu_file(imu);
  return KalibrImporter(camchain_file, imu_file).run();
}

}  // namespace vins::config
