// Importing Basalt calibrations (calibration.json): every camera type vins-drt has, the
// extrinsic as the camera pose in the IMU frame, the densities, every key converted or
// reported, one-line errors.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "config/config.h"
#include "config/config_import.h"
#include "config/import_test_util.h"

namespace {

using vins::config::import_basalt_config;
using vins::config::ImportedConfig;

/// The layout of Basalt's TUM VI double sphere calibration (data/tumvi_512_ds_calib.json in its
/// repository), with its values, two cameras, and its vignette shortened.
constexpr const char* kTumviDs = R"({
    "value0": {
        "T_imu_cam": [
            {
                "px": 0.04548094812071685,
                "py": -0.07145370002838907,
                "pz": -0.046315428444919249,
                "qx": -0.013392900690257393,
                "qy": -0.6945866755293793,
                "qz": 0.7192437840259219,
                "qw": 0.007639340823570553
            },
            {
                "px": -0.05546984222234079,
                "py": -0.06999334244486549,
                "pz": -0.049092582974927929,
                "qx": -0.01340980138125811,
                "qy": -0.7115668842588793,
                "qz": 0.7024477338114514,
                "qw": 0.007741299385907546
            }
        ],
        "intrinsics": [
            {
                "camera_type": "ds",
                "intrinsics": {
                    "fx": 158.28600034966977,
                    "fy": 158.2743455478755,
                    "cx": 254.96116578191653,
                    "cy": 256.8894394501779,
                    "xi": -0.17213086034353243,
                    "alpha": 0.5931177593944744
                }
            },
            {
                "camera_type": "ds",
                "intrinsics": {
                    "fx": 157.91830144176309,
                    "fy": 157.8901286125632,
                    "cx": 252.56547609702953,
                    "cy": 255.02489416194656,
                    "xi": -0.17114780716007858,
                    "alpha": 0.5925543396658507
                }
            }
        ],
        "resolution": [
            [
                512,
                512
            ],
            [
                512,
                512
            ]
        ],
        "calib_accel_bias": [-0.0011791549110128743, -0.007714616665106584, 0.00006733124206236036,
                             0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "calib_gyro_bias": [-0.00007403817898158015, 0.0000024090695654577384,
                            -0.00001847724206614636, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "imu_update_rate": 200.0,
        "accel_noise_std": 0.016,
        "gyro_noise_std": 0.000282,
        "accel_bias_std": 0.001,
        "gyro_bias_std": 0.0001,
        "T_mocap_world": {"px": 0.0, "py": 0.0, "pz": 0.0, "qx": 0.0, "qy": 0.0, "qz": 0.0, "qw": 1.0},
        "T_imu_marker": {"px": 0.0, "py": 0.0, "pz": 0.0, "qx": 0.0, "qy": 0.0, "qz": 0.0, "qw": 1.0},
        "mocap_time_offset_ns": 0,
        "mocap_to_imu_offset_ns": 0,
        "cam_time_offset_ns": 0,
        "vignette": [
            {"value0": 0, "value1": 10000000000, "value2": [[0.9899372881888493], [1.0], [0.01]]},
            {"value0": 0, "value1": 10000000000, "value2": [[0.9982144512705363], [1.0], [0.01]]}
        ]
    }
}
)";

class BasaltImportTest : public vins::test::ImportTest {
 protected:
  ImportedConfig import(const std::string& json) const {
    return import_basalt_config(write("calibration.json", json));
  }
  std::string error_of(const std::string& json) const {
    return ImportTest::error_of([&] { import(json); });
  }
};

TEST_F(BasaltImportTest, TheFirstCameraAndTheImuAreConvertedKeyByKey) {
  const ImportedConfig imported = import(kTumviDs);
  EXPECT_EQ(imported.format, "Basalt");
  const vins::config::Config& c = imported.config;
  EXPECT_EQ(c.camera.projection, vins::frontend::ProjectionModel::kDoubleSphere);
  EXPECT_EQ(c.camera.xi, -0.17213086034353243);
  EXPECT_EQ(c.camera.alpha, 0.5931177593944744);
  EXPECT_EQ(c.camera.intrinsics, Eigen::Vector4d(158.28600034966977, 158.2743455478755,
                                                 254.96116578191653, 256.8894394501779));
  EXPECT_EQ(c.camera.width, 512);
  EXPECT_EQ(c.camera.height, 512);
  // T_imu_cam is the camera pose in the IMU frame: vins-drt's T_b_c as it stands.
  const Eigen::Quaterniond q(0.007639340823570553, -0.013392900690257393, -0.6945866755293793,
                             0.7192437840259219);
  EXPECT_LT((c.T_b_c.linear() - q.normalized().toRotationMatrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(c.T_b_c.translation(),
            Eigen::Vector3d(0.04548094812071685, -0.07145370002838907, -0.046315428444919249));
  EXPECT_EQ(c.imu.acc_n, 0.016);
  EXPECT_EQ(c.imu.gyr_n, 0.000282);
  EXPECT_EQ(c.imu.acc_w, 0.001);
  EXPECT_EQ(c.imu.gyr_w, 0.0001);
  EXPECT_EQ(c.estimator.calibration.time_offset_s, 0.0);
  EXPECT_EQ(
      imported.report,
      std::vector<std::string>({
          "value0.intrinsics.0.camera_type = ds -> camera.model (the double sphere)",
          "value0.intrinsics.0.intrinsics = [158.28600034966976, 158.2743455478755, "
          "254.96116578191652, 256.8894394501779] -> camera.intrinsics (fx, fy, cx, cy)",
          "value0.intrinsics.0.intrinsics.xi = -0.17213086034353242 -> camera.xi",
          "value0.intrinsics.0.intrinsics.alpha = 0.5931177593944744 -> camera.alpha",
          "value0.intrinsics.1: not converted (another camera; vins-drt is monocular and uses the "
          "first)",
          "value0.resolution = [512, 512] -> camera.width (the first camera's, and camera.height)",
          "value0.T_imu_cam.0 = px, py, pz, qx, qy, qz, qw -> camera.T_b_c (the camera pose in the "
          "IMU frame, as vins-drt's T_b_c)",
          "value0.T_imu_cam.1: not converted (another camera; vins-drt is monocular and uses the "
          "first)",
          "value0.accel_noise_std = 0.016 -> imu.acc_n (a continuous-time density, as vins-drt "
          "reads it)",
          "value0.gyro_noise_std = 0.000282 -> imu.gyr_n (a continuous-time density, as vins-drt "
          "reads it)",
          "value0.accel_bias_std = 0.001 -> imu.acc_w (a continuous-time density, as vins-drt "
          "reads it)",
          "value0.gyro_bias_std = 1e-4 -> imu.gyr_w (a continuous-time density, as vins-drt reads "
          "it)",
          "value0.cam_time_offset_ns = 0 -> calibration.time_offset_s (0 s; the same sign: t_imu "
          "= t_cam + offset)",
          "value0.calib_accel_bias: not converted (a static IMU calibration (biases, scale, "
          "misalignment); vins-drt takes the readings as calibrated and estimates the biases "
          "online)",
          "value0.calib_gyro_bias: not converted (a static IMU calibration (biases, scale, "
          "misalignment); vins-drt takes the readings as calibrated and estimates the biases "
          "online)",
          "value0.imu_update_rate: not converted (vins-drt integrates at the samples' own times)",
          "value0.T_mocap_world: not converted (motion capture alignment; vins eval aligns the "
          "trajectories)",
          "value0.T_imu_marker: not converted (motion capture alignment; vins eval aligns the "
          "trajectories)",
          "value0.mocap_time_offset_ns: not converted (motion capture alignment; vins eval aligns "
          "the trajectories)",
          "value0.mocap_to_imu_offset_ns: not converted (motion capture alignment; vins eval "
          "aligns the trajectories)",
          "value0.vignette: not converted (photometric calibration; the tracker does not correct "
          "vignetting)",
          "imu.g_norm = 9.81 (not in Basalt's files: vins-drt's default; set the local gravity)",
      }));
  // The written config is one vins run reads, with the same camera, extrinsic and IMU.
  const std::string text = vins::config::to_yaml(imported.config, imported.yaml);
  const vins::config::Config loaded = vins::config::load_config(write("ours.yaml", text));
  EXPECT_EQ(vins::config::to_yaml(loaded), vins::config::to_yaml(imported.config));
}

TEST_F(BasaltImportTest, EveryCameraTypeVinsDrtHas) {
  // The first camera's entry ("camera_type" to the end of its intrinsics) replaced by `block`.
  const auto with_camera = [&](const std::string& block) {
    std::string json = kTumviDs;
    const std::size_t from = json.find("\"camera_type\"");
    json.replace(from, json.find('}', from) + 1 - from, block);
    return json;
  };
  // kb4 (a T265's, with per-axis densities and a time offset): pinhole with equidistant
  // distortion.
  std::string kb4 = with_camera(R"("camera_type": "kb4",
                "intrinsics": {"fx": 286.6, "fy": 286.5, "cx": 422.3, "cy": 395.2,
                               "k1": -0.0068, "k2": 0.045, "k3": -0.0435, "k4": 0.0084})");
  kb4 = edited(kb4, R"("accel_noise_std": 0.016)",
               R"("accel_noise_std": [0.00818, 0.00818, 0.00818])");
  kb4 = edited(kb4, R"("gyro_noise_std": 0.000282)",
               R"("gyro_noise_std": [0.00226, 0.00231, 0.00226])");
  kb4 = edited(kb4, R"("cam_time_offset_ns": 0)", R"("cam_time_offset_ns": 2124029)");
  const ImportedConfig t265 = import(kb4);
  EXPECT_EQ(t265.config.camera.projection, vins::frontend::ProjectionModel::kPinhole);
  EXPECT_EQ(t265.config.camera.distortion_model, vins::frontend::DistortionModel::kEquidistant);
  EXPECT_EQ(t265.config.camera.distortion, Eigen::Vector4d(-0.0068, 0.045, -0.0435, 0.0084));
  EXPECT_EQ(t265.config.imu.acc_n, 0.00818);
  EXPECT_EQ(t265.config.imu.gyr_n, 0.00231);
  EXPECT_TRUE(reports(t265,
                      "value0.gyro_noise_std = 0.00231 -> imu.gyr_n (the largest of the three "
                      "axes' continuous-time densities: vins-drt has one per sensor)"));
  EXPECT_EQ(t265.config.estimator.calibration.time_offset_s, 0.002124029);
  // Basalt's unified camera (ucm) is the unified model in alpha form: eucm with beta = 1.
  const ImportedConfig unified = import(with_camera(
      R"("camera_type": "ucm",
                "intrinsics": {"fx": 190.0, "fy": 190.0, "cx": 254.0, "cy": 256.0, "alpha": 0.6})"));
  EXPECT_EQ(unified.config.camera.projection, vins::frontend::ProjectionModel::kEucm);
  EXPECT_EQ(unified.config.camera.alpha, 0.6);
  EXPECT_EQ(unified.config.camera.beta, 1.0);
  const ImportedConfig eucm = import(with_camera(
      R"("camera_type": "eucm",
                "intrinsics": {"fx": 190.0, "fy": 190.0, "cx": 254.0, "cy": 256.0, "alpha": 0.6,
                               "beta": 1.1})"));
  EXPECT_EQ(eucm.config.camera.beta, 1.1);
  const ImportedConfig pinhole = import(with_camera(
      R"("camera_type": "pinhole",
                "intrinsics": {"fx": 190.0, "fy": 190.0, "cx": 254.0, "cy": 256.0})"));
  EXPECT_EQ(pinhole.config.camera.distortion, Eigen::Vector4d::Zero());
  // fov: pinhole with the one-coefficient fov distortion.
  const ImportedConfig fov = import(with_camera(
      R"("camera_type": "fov",
                "intrinsics": {"fx": 190.0, "fy": 190.5, "cx": 255.0, "cy": 256.5, "w": 0.95})"));
  EXPECT_EQ(fov.config.camera.projection, vins::frontend::ProjectionModel::kPinhole);
  EXPECT_EQ(fov.config.camera.distortion_model, vins::frontend::DistortionModel::kFov);
  EXPECT_EQ(fov.config.camera.distortion, Eigen::Vector4d(0.95, 0.0, 0.0, 0.0));
  EXPECT_TRUE(reports(fov, "value0.intrinsics.0.intrinsics.w = [0.95] -> camera.distortion (w)"));
  // Each written config reads back as vins run reads it.
  for (const ImportedConfig* i : {&t265, &unified, &eucm, &pinhole, &fov}) {
    const std::string text = vins::config::to_yaml(i->config, i->yaml);
    EXPECT_EQ(vins::config::to_yaml(vins::config::load_config(write("c.yaml", text))),
              vins::config::to_yaml(i->config))
        << text;
  }
}

TEST_F(BasaltImportTest, EachProblemIsOneLineNamingFileKeyAndLine) {
  EXPECT_EQ(error_of(R"({"value1": {}})"), "DIR/calibration.json: value0: missing required key");
  EXPECT_EQ(
      error_of(edited(kTumviDs, R"("camera_type": "ds")", R"("camera_type": "pinhole-radtan8")")),
      "DIR/calibration.json: value0.intrinsics.0.camera_type (line 25): 'pinhole-radtan8' "
      "is not supported: vins-drt reads Basalt's pinhole, ds, eucm, ucm, kb4 and fov "
      "cameras");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("xi": -0.17213086034353243,)", "")),
            "DIR/calibration.json: value0.intrinsics.0.intrinsics.xi: missing required key");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("alpha": 0.5931177593944744)", R"("alpha": 1.5931)")),
            "DIR/calibration.json: value0.intrinsics.0.intrinsics.alpha (line 32): must be in [0, "
            "1] (as camera.alpha)");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("xi": -0.17213086034353243,)",
                            R"("xi": -0.17213086034353243, "k1": 0.1,)")),
            "DIR/calibration.json: value0.intrinsics.0.intrinsics.k1 (line 31): is not a "
            "parameter of a ds camera");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("qw": 0.007639340823570553)", R"("qw": 0.5)")),
            "DIR/calibration.json: value0.T_imu_cam.0.qw (line 11): qx, qy, qz, qw must be a "
            "unit quaternion (norm 1.1180078892708143)");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("accel_noise_std": 0.016)",
                            R"("accel_noise_std": [0.016, 0.016])")),
            "DIR/calibration.json: value0.accel_noise_std (line 62): expected a list of 3 numbers");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("accel_noise_std": 0.016)",
                            R"("accel_noise_std": [-0.016, 0.02, 0.016])")),
            "DIR/calibration.json: value0.accel_noise_std (line 62): each axis' density must be > "
            "0");
  // Shapes: value0 and each entry are maps, one entry per camera in each list, no stray keys.
  EXPECT_EQ(error_of(R"({"value0": 5})"),
            "DIR/calibration.json: value0 (line 1): expected a map (Basalt's calibration under "
            "value0)");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("intrinsics": {
                    "fx": 158.28600034966977,
                    "fy": 158.2743455478755,
                    "cx": 254.96116578191653,
                    "cy": 256.8894394501779,
                    "xi": -0.17213086034353243,
                    "alpha": 0.5931177593944744
                })",
                            R"("intrinsics": [158.28600034966977])")),
            "DIR/calibration.json: value0.intrinsics.0.intrinsics (line 26): expected a map of "
            "the ds camera's parameters");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("resolution": [
            [
                512,
                512
            ],)",
                            R"("resolution": [)")),
            "DIR/calibration.json: value0.resolution (line 47): has 1 entries for 2 cameras in "
            "value0.intrinsics");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("px": 0.04548094812071685,)",
                            R"("px": 0.04548094812071685, "pw": 7,)")),
            "DIR/calibration.json: value0.T_imu_cam.0.pw (line 5): is not a key of a pose (px, "
            "py, pz, qx, qy, qz, qw)");
  EXPECT_EQ(
      error_of(edited(kTumviDs, R"("camera_type": "ds",)", R"("camera_type": "ds", "foo": 1,)")),
      "DIR/calibration.json: value0.intrinsics.0.foo (line 25): is not a key of a camera's "
      "entry (camera_type, intrinsics)");
  // A map's error is at its first line.
  EXPECT_EQ(error_of(edited(kTumviDs, R"("px": 0.04548094812071685)", R"("px": 500)")),
            "DIR/calibration.json: value0.T_imu_cam.0 (line 5): the translation is 500 m from the "
            "body frame (at most 100 m)");
  EXPECT_EQ(error_of(edited(kTumviDs, R"("gyro_noise_std": 0.000282)", R"("gyro_noise_std": 0)")),
            "DIR/calibration.json: value0.gyro_noise_std (line 63): must be in (0, 10] (as "
            "imu.gyr_n)");
}

}  // namespace
