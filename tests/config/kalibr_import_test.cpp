// Importing Kalibr calibrations (camchain-imucam + IMU yaml) and OpenVINS's Kalibr-format files:
// the extrinsic's direction, every key converted or reported, one-line errors.
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "config/config.h"
#include "config/config_error.h"
#include "config/config_import.h"
#include "config/import_test_util.h"

namespace {

using vins::config::ConfigError;
using vins::config::import_kalibr_config;
using vins::config::ImportedConfig;

/// A camera pose in the IMU frame: 90 deg about z, then 10 deg about x, 5 cm off.
Eigen::Isometry3d camera_in_imu() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(0.1745, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.05, -0.02, 0.01);
  return T;
}

/// A 4x4 matrix as Kalibr writes it: one "- [a, b, c, d]" row per line under `name:`.
std::string rows(const std::string& name, const Eigen::Matrix4d& m) {
  std::ostringstream s;
  s.precision(17);
  s << "  " << name << ":\n";
  for (int r = 0; r < 4; ++r) {
    s << "  - [" << m(r, 0) << ", " << m(r, 1) << ", " << m(r, 2) << ", " << m(r, 3) << "]\n";
  }
  return s.str();
}

std::string camchain(const std::string& extrinsic) {
  return "cam0:\n" + extrinsic +
         "  cam_overlaps: [1]\n"
         "  camera_model: pinhole\n"
         "  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n"
         "  distortion_model: radtan\n"
         "  intrinsics: [458.654, 457.296, 367.215, 248.375]\n"
         "  resolution: [752, 480]\n"
         "  rostopic: /cam0/image_raw\n"
         "  timeshift_cam_imu: -0.00812\n"
         "cam1:\n"
         "  camera_model: pinhole\n"
         "  intrinsics: [457.587, 456.134, 379.999, 255.238]\n";
}

/// Kalibr's input IMU yaml: the densities at the top level.
constexpr const char* kImu =
    "#Accelerometers\n"
    "accelerometer_noise_density: 2.0e-3\n"
    "accelerometer_random_walk: 3.0e-3\n"
    "#Gyroscopes\n"
    "gyroscope_noise_density: 1.6968e-04\n"
    "gyroscope_random_walk: 1.9393e-05\n"
    "rostopic: /imu0\n"
    "update_rate: 200.0\n";

/// OpenVINS's kalibr_imu_chain.yaml: the same under imu0, with its frame and intrinsic model.
constexpr const char* kImuChain =
    "imu0:\n"
    "  T_i_b:\n"
    "    - [1.0, 0.0, 0.0, 0.0]\n"
    "    - [0.0, 1.0, 0.0, 0.0]\n"
    "    - [0.0, 0.0, 1.0, 0.0]\n"
    "    - [0.0, 0.0, 0.0, 1.0]\n"
    "  accelerometer_noise_density: 2.0e-3\n"
    "  accelerometer_random_walk: 3.0e-3\n"
    "  gyroscope_noise_density: 1.6968e-04\n"
    "  gyroscope_random_walk: 1.9393e-05\n"
    "  model: calibrated\n"
    "  rostopic: /imu0\n"
    "  time_offset: 0.0\n"
    "  update_rate: 200.0\n";

class KalibrImportTest : public vins::test::ImportTest {
 protected:
  ImportedConfig import(const std::string& cams, const std::string& imu) const {
    return import_kalibr_config(write("camchain.yaml", cams), write("imu.yaml", imu));
  }
  /// The ConfigError of importing these files.
  std::string error_of(const std::string& cams, const std::string& imu = kImu) const {
    return ImportTest::error_of([&] { import(cams, imu); });
  }
};

TEST_F(KalibrImportTest, KalibrCamchainIsInvertedIntoTheCameraPoseInTheImuFrame) {
  const Eigen::Isometry3d truth = camera_in_imu();
  const ImportedConfig imported =
      import(camchain(rows("T_cam_imu", truth.inverse().matrix())), kImu);
  EXPECT_EQ(imported.format, "Kalibr");
  const vins::config::Config& c = imported.config;
  EXPECT_LT((c.T_b_c.matrix() - truth.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(c.camera.intrinsics, Eigen::Vector4d(458.654, 457.296, 367.215, 248.375));
  EXPECT_EQ(c.camera.distortion,
            Eigen::Vector4d(-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05));
  EXPECT_EQ(c.camera.distortion_model, vins::frontend::DistortionModel::kRadialTangential);
  EXPECT_EQ(c.camera.width, 752);
  EXPECT_EQ(c.camera.height, 480);
  EXPECT_EQ(c.estimator.calibration.time_offset_s, -0.00812);  // t_imu = t_cam + shift
  EXPECT_EQ(c.imu.acc_n, 2.0e-3);
  EXPECT_EQ(c.imu.acc_w, 3.0e-3);
  EXPECT_EQ(c.imu.gyr_n, 1.6968e-04);
  EXPECT_EQ(c.imu.gyr_w, 1.9393e-05);
  EXPECT_EQ(imported.report,
            std::vector<std::string>({
                "cam0.camera_model = pinhole",
                "cam0.intrinsics = [458.654, 457.296, 367.215, 248.375] -> camera.intrinsics (fu, "
                "fv, pu, pv)",
                "cam0.distortion_model = radtan -> camera.distortion_model (radial-tangential)",
                "cam0.distortion_coeffs = [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-5] "
                "-> camera.distortion",
                "cam0.resolution = [752, 480] -> camera.width (and camera.height)",
                "cam0.T_cam_imu = 4x4 -> camera.T_b_c (inverted: vins-drt's T_b_c is the camera "
                "pose in the IMU frame)",
                "cam0.timeshift_cam_imu = -0.00812 -> calibration.time_offset_s (same sign: t_imu "
                "= t_cam + shift)",
                "cam0.cam_overlaps: not converted (for multi-camera rigs)",
                "cam0.rostopic: not converted (a ROS topic; vins run reads the EuRoC/ASL folder)",
                "cam1: not converted (another camera; vins-drt is monocular and uses cam0)",
                "accelerometer_noise_density = 0.002 -> imu.acc_n (a continuous-time density, as "
                "vins-drt reads it)",
                "accelerometer_random_walk = 0.003 -> imu.acc_w (a continuous-time density, as "
                "vins-drt reads it)",
                "gyroscope_noise_density = 0.00016968 -> imu.gyr_n (a continuous-time density, as "
                "vins-drt reads it)",
                "gyroscope_random_walk = 1.9393e-5 -> imu.gyr_w (a continuous-time density, as "
                "vins-drt reads it)",
                "rostopic: not converted (a ROS topic; vins run reads the EuRoC/ASL folder)",
                "update_rate: not converted (vins-drt integrates at the samples' own times)",
                "imu.g_norm = 9.81 (not in Kalibr's files: vins-drt's default; set the local "
                "gravity)",
            }));
  const std::string text = vins::config::to_yaml(imported.config, imported.yaml);
  const vins::config::Config loaded = vins::config::load_config(write("ours.yaml", text));
  EXPECT_EQ(vins::config::to_yaml(loaded), vins::config::to_yaml(imported.config));
}

TEST_F(KalibrImportTest, OpenVinsFilesGiveTheSameConfig) {
  const Eigen::Isometry3d truth = camera_in_imu();
  const ImportedConfig kalibr = import(camchain(rows("T_cam_imu", truth.inverse().matrix())), kImu);
  const ImportedConfig openvins = import(camchain(rows("T_imu_cam", truth.matrix())), kImuChain);
  EXPECT_LT((openvins.config.T_b_c.matrix() - truth.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((openvins.config.T_b_c.matrix() - kalibr.config.T_b_c.matrix()).cwiseAbs().maxCoeff(),
            1e-12);
  EXPECT_EQ(openvins.config.imu.acc_n, kalibr.config.imu.acc_n);
  EXPECT_EQ(openvins.config.imu.gyr_w, kalibr.config.imu.gyr_w);
  EXPECT_TRUE(reports(openvins,
                      "cam0.T_imu_cam = 4x4 -> camera.T_b_c (the camera pose in the IMU frame, as "
                      "vins-drt's T_b_c)"));
  EXPECT_TRUE(reports(openvins, "imu0.T_i_b = identity: the body frame is the IMU frame"));
  EXPECT_TRUE(reports(openvins, "imu0.time_offset = 0: the reference IMU"));
  EXPECT_TRUE(reports(openvins,
                      "imu0.model: not converted (an IMU intrinsic model; vins-drt takes the "
                      "readings as calibrated)"));
  EXPECT_TRUE(reports(openvins,
                      "imu0.accelerometer_noise_density = 0.002 -> imu.acc_n (a continuous-time "
                      "density, as vins-drt reads it)"));
}

TEST_F(KalibrImportTest, OmniCamerasKeepTheirMirrorParameter) {
  std::string cams = camchain(rows("T_imu_cam", camera_in_imu().matrix()));
  cams = edited(edited(cams, "camera_model: pinhole", "camera_model: omni"),
                "intrinsics: [458.654, 457.296, 367.215, 248.375]",
                "intrinsics: [1.25, 1040.5, 1038.25, 370.5, 245.25]");
  const ImportedConfig imported = import(cams, kImu);
  EXPECT_EQ(imported.config.camera.projection, vins::frontend::ProjectionModel::kOmni);
  EXPECT_EQ(imported.config.camera.xi, 1.25);
  EXPECT_EQ(imported.config.camera.intrinsics, Eigen::Vector4d(1040.5, 1038.25, 370.5, 245.25));
  EXPECT_TRUE(reports(imported, "cam0.intrinsics = 1.25 -> camera.xi (its first value)"));
  EXPECT_TRUE(reports(imported, "cam0.camera_model = omni -> camera.model (the unified model)"));
  // omni with equidistant distortion is not a model vins-drt has.
  EXPECT_EQ(error_of(edited(cams, "distortion_model: radtan", "distortion_model: equidistant")),
            "DIR/camchain.yaml: cam0.distortion_model (line 10): must be radial-tangential for an "
            "omni camera (as camera.distortion_model)");
}

TEST_F(KalibrImportTest, DoubleSphereAndEucmCamerasKeepTheirParameters) {
  // Kalibr's ds-none and eucm-none: the model's two parameters lead the intrinsics, and the
  // written config reads back (without distortion keys: the models have none).
  const std::string base = edited(camchain(rows("T_imu_cam", camera_in_imu().matrix())),
                                  "distortion_model: radtan", "distortion_model: none");
  const std::string ds = edited(edited(base, "camera_model: pinhole", "camera_model: ds"),
                                "intrinsics: [458.654, 457.296, 367.215, 248.375]",
                                "intrinsics: [-0.18, 0.59, 300.5, 300.25, 370.5, 245.25]");
  const ImportedConfig imported = import(ds, kImu);
  EXPECT_EQ(imported.config.camera.projection, vins::frontend::ProjectionModel::kDoubleSphere);
  EXPECT_EQ(imported.config.camera.xi, -0.18);
  EXPECT_EQ(imported.config.camera.alpha, 0.59);
  EXPECT_EQ(imported.config.camera.intrinsics, Eigen::Vector4d(300.5, 300.25, 370.5, 245.25));
  EXPECT_EQ(imported.config.camera.distortion, Eigen::Vector4d::Zero());
  EXPECT_TRUE(reports(imported, "cam0.camera_model = ds -> camera.model (the double sphere)"));
  EXPECT_TRUE(reports(imported, "cam0.intrinsics = -0.18 -> camera.xi (its first value)"));
  EXPECT_TRUE(reports(imported, "cam0.intrinsics = 0.59 -> camera.alpha (its second value)"));
  EXPECT_TRUE(reports(imported, "cam0.distortion_model = none (a ds camera has no distortion)"));
  const std::string text = vins::config::to_yaml(imported.config, imported.yaml);
  EXPECT_EQ(text.find("distortion"), std::string::npos) << text;
  const vins::config::Config loaded = vins::config::load_config(write("ds.yaml", text));
  EXPECT_EQ(vins::config::to_yaml(loaded), vins::config::to_yaml(imported.config));

  const std::string eucm = edited(edited(base, "camera_model: pinhole", "camera_model: eucm"),
                                  "intrinsics: [458.654, 457.296, 367.215, 248.375]",
                                  "intrinsics: [0.63, 1.1, 420.5, 419.25, 370.5, 245.25]");
  const ImportedConfig unified = import(eucm, kImu);
  EXPECT_EQ(unified.config.camera.projection, vins::frontend::ProjectionModel::kEucm);
  EXPECT_EQ(unified.config.camera.alpha, 0.63);
  EXPECT_EQ(unified.config.camera.beta, 1.1);
  EXPECT_TRUE(reports(unified, "cam0.intrinsics = 1.1 -> camera.beta (its second value)"));
  const vins::config::Config reread = vins::config::load_config(
      write("eucm.yaml", vins::config::to_yaml(unified.config, unified.yaml)));
  EXPECT_EQ(vins::config::to_yaml(reread), vins::config::to_yaml(unified.config));

  // A distortion Kalibr never pairs with them, and a parameter out of range at its key.
  EXPECT_EQ(error_of(edited(ds, "distortion_model: none", "distortion_model: radtan")),
            "DIR/camchain.yaml: cam0.distortion_model (line 10): ds cameras have no distortion: "
            "expected none, got 'radtan'");
  EXPECT_EQ(error_of(edited(ds, "[-0.18, 0.59,", "[-0.18, 1.59,")),
            "DIR/camchain.yaml: cam0.intrinsics (line 11): must be in [0, 1] (as camera.alpha)");
}

TEST_F(KalibrImportTest, EquidistantAndUndistortedCameras) {
  const std::string base = camchain(rows("T_imu_cam", camera_in_imu().matrix()));
  std::string equi = base;
  equi.replace(equi.find("radtan"), 6, "equidistant");
  EXPECT_EQ(import(equi, kImu).config.camera.distortion_model,
            vins::frontend::DistortionModel::kEquidistant);
  std::string none = base;
  none.replace(none.find("radtan"), 6, "none");
  const ImportedConfig undistorted = import(none, kImu);
  EXPECT_EQ(undistorted.config.camera.distortion, Eigen::Vector4d::Zero());
  EXPECT_TRUE(
      reports(undistorted, "cam0.distortion_coeffs: not converted (distortion_model none: zero)"));
  // pinhole-fov: one coefficient, w.
  std::string fov = edited(base, "distortion_model: radtan", "distortion_model: fov");
  fov = edited(fov, "distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]",
               "distortion_coeffs: [0.921]");
  const ImportedConfig imported = import(fov, kImu);
  EXPECT_EQ(imported.config.camera.distortion_model, vins::frontend::DistortionModel::kFov);
  EXPECT_EQ(imported.config.camera.distortion, Eigen::Vector4d(0.921, 0.0, 0.0, 0.0));
  EXPECT_TRUE(reports(imported, "cam0.distortion_coeffs = [0.921] -> camera.distortion (w)"));
  const std::string text = vins::config::to_yaml(imported.config, imported.yaml);
  EXPECT_NE(text.find("distortion: [0.921]"), std::string::npos) << text;
  EXPECT_EQ(vins::config::to_yaml(vins::config::load_config(write("fov.yaml", text))),
            vins::config::to_yaml(imported.config));
  EXPECT_EQ(error_of(edited(fov, "[0.921]", "[3.2]")),
            "DIR/camchain.yaml: cam0.distortion_coeffs (line 9): w must be in (0, 3] for the fov "
            "model (as camera.distortion)");
}

TEST_F(KalibrImportTest, EachProblemIsOneLineNamingFileKeyAndLine) {
  const Eigen::Isometry3d truth = camera_in_imu();
  const std::string good = camchain(rows("T_cam_imu", truth.inverse().matrix()));

  const std::vector<std::pair<std::string, std::string>> cases = {
      {edited(good, "camera_model: pinhole", "camera_model: kb4"),
       "DIR/camchain.yaml: cam0.camera_model (line 8): expected pinhole, omni, ds or eucm, got "
       "'kb4'"},
      {edited(good, "camera_model: pinhole", "camera_model: ds"),
       "DIR/camchain.yaml: cam0.intrinsics (line 11): expected a list of 6 numbers"},
      {edited(good, "camera_model: pinhole", "camera_model: omni"),
       "DIR/camchain.yaml: cam0.intrinsics (line 11): expected a list of 5 numbers"},
      {edited(good, "distortion_model: radtan", "distortion_model: fov"),
       "DIR/camchain.yaml: cam0.distortion_coeffs (line 9): expected a list of 1 number"},
      {edited(good, "distortion_model: radtan", "distortion_model: kb4"),
       "DIR/camchain.yaml: cam0.distortion_model (line 10): expected radtan, equidistant, fov or "
       "none, got 'kb4'"},
      {edited(good, "resolution: [752, 480]", "resolution: [752.5, 480]"),
       "DIR/camchain.yaml: cam0.resolution (line 12): expected two integers [width, height]"},
      {edited(good, "intrinsics: [458.654, 457.296, 367.215, 248.375]", "intrinsics: [458.654]"),
       "DIR/camchain.yaml: cam0.intrinsics (line 11): expected a list of 4 numbers"},
      {edited(good, "intrinsics: [458.654,", "intrinsics: [-458.654,"),
       "DIR/camchain.yaml: cam0.intrinsics (line 11): fu, fv must be in [1, 1e6] px (as "
       "camera.intrinsics)"},
      {edited(good, "resolution: [752, 480]", "resolution: [752, 0]"),
       "DIR/camchain.yaml: cam0.resolution (line 12): must be in [1, 100000] px (got 752x0) (as "
       "camera.height)"},
      {camchain(""), "DIR/camchain.yaml: cam0.T_cam_imu: missing required key"},
      {camchain(rows("T_cam_imu", truth.inverse().matrix()) + rows("T_imu_cam", truth.matrix())),
       "DIR/camchain.yaml: cam0.T_imu_cam (line 7): cam0 gives both T_cam_imu and T_imu_cam; "
       "keep one"},
      {camchain(rows("T_cam_imu", 2.0 * truth.matrix())),
       "DIR/camchain.yaml: cam0.T_cam_imu (line 2): last row must be [0, 0, 0, 1]"},
      {"cam1:\n  camera_model: pinhole\n", "DIR/camchain.yaml: cam0: missing required key"},
  };
  for (const auto& [cams, message] : cases) EXPECT_EQ(error_of(cams), message);
  EXPECT_EQ(error_of(good, edited(kImu, "gyroscope_random_walk: 1.9393e-05\n", "")),
            "DIR/imu.yaml: gyroscope_random_walk: missing required key");
  EXPECT_EQ(
      error_of(good, edited(kImuChain, "    - [1.0, 0.0, 0.0, 0.0]", "    - [1.0, 0.0, 0.0, 0.1]")),
      "DIR/imu.yaml: imu0.T_i_b (line 2): must be the identity: vins-drt's body frame is "
      "the IMU frame");
  EXPECT_EQ(error_of(good, edited(kImu, "2.0e-3", "-2.0e-3")),
            "DIR/imu.yaml: accelerometer_noise_density (line 2): must be in (0, 10] (as "
            "imu.acc_n)");
}

}  // namespace
