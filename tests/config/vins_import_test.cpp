// Importing VINS-Mono and VINS-Fusion configs: every key converted or reported, the written
// config loads back to the same settings, and each problem is one line naming file, key, line.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <string>
#include <vector>

#include "config/config.h"
#include "config/config_error.h"
#include "config/config_import.h"
#include "config/import_test_util.h"

namespace {

using vins::config::ConfigError;
using vins::config::import_vins_config;
using vins::config::ImportedConfig;

/// A VINS-Mono config for the EuRoC VI-sensor in VINS-Mono's layout (the camera keys inline,
/// the extrinsic as two OpenCV matrices), with the usual ROS, loop-closure and display keys.
constexpr const char* kVinsMono = R"(%YAML:1.0

imu_topic: "/imu0"
image_topic: "/cam0/image_raw"
output_path: "/tmp/vins_output/"

model_type: PINHOLE
camera_name: camera
image_width: 752
image_height: 480
distortion_parameters:
   k1: -2.917e-01
   k2: 8.228e-02
   p1: 5.333e-05
   p2: -1.578e-04
projection_parameters:
   fx: 4.616e+02
   fy: 4.603e+02
   cx: 3.630e+02
   cy: 2.481e+02

estimate_extrinsic: 0
extrinsicRotation: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [0.0148655429818, -0.999880929698, 0.00414029679422,
           0.999557249008, 0.0149672133247, 0.025715529948,
           -0.0257744366974, 0.00375618835797, 0.999660727178]
extrinsicTranslation: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [-0.0216401454975,-0.064676986768, 0.00981073058949]

max_cnt: 150
min_dist: 30
freq: 10
F_threshold: 1.0
show_track: 1
equalize: 1
fisheye: 0

max_solver_time: 0.04
max_num_iterations: 8
keyframe_parallax: 10.0

acc_n: 0.08
gyr_n: 0.004
acc_w: 0.00004
gyr_w: 2.0e-6
g_norm: 9.81007

loop_closure: 1
load_previous_pose_graph: 0
fast_relocalization: 0
pose_graph_save_path: "/tmp/pose_graph/"

estimate_td: 0
td: 0.0

rolling_shutter: 0
rolling_shutter_tr: 0

save_image: 1
visualize_imu_forward: 0
visualize_camera_pose: 1
)";

/// A VINS-Fusion monocular config: the camera in cam0_calib, the extrinsic as body_T_cam0.
constexpr const char* kVinsFusion = R"(%YAML:1.0

imu: 1
num_of_cam: 1
imu_topic: "/imu0"
image0_topic: "/cam0/image_raw"
output_path: "/tmp/out/"
cam0_calib: "cam0_kb.yaml"
image_width: 640
image_height: 480
estimate_extrinsic: 1
body_T_cam0: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [0, 0, 1, 0.05,
          -1, 0, 0, 0.01,
          0, -1, 0, -0.02,
          0, 0, 0, 1]
multiple_thread: 1
max_cnt: 200
min_dist: 25
freq: 0
F_threshold: 1.5
show_track: 0
flow_back: 0
max_solver_time: 0.04
max_num_iterations: 10
keyframe_parallax: 15.0
acc_n: 0.1
gyr_n: 0.01
acc_w: 0.001
gyr_w: 0.0001
g_norm: 9.805
estimate_td: 1
td: -0.005
use_gpu: 0
load_previous_pose_graph: 0
pose_graph_save_path: "/tmp/pose_graph/"
save_image: 0
)";

/// The Kannala-Brandt camera file that kVinsFusion names.
constexpr const char* kKannalaBrandt = R"(%YAML:1.0
---
model_type: KANNALA_BRANDT
camera_name: camera
image_width: 640
image_height: 480
projection_parameters:
   k2: -0.01
   k3: 0.002
   k4: -0.0003
   k5: 0.00004
   mu: 280.5
   mv: 281.25
   u0: 320.5
   v0: 240.25
)";

class VinsImportTest : public vins::test::ImportTest {
 protected:
  /// The ConfigError of importing `text` as v.yaml (the camera file as cam0_kb.yaml).
  std::string error_of(const std::string& text, const std::string& camera = kKannalaBrandt) {
    write("cam0_kb.yaml", camera);
    const std::string path = write("v.yaml", text);
    return ImportTest::error_of([&path] { import_vins_config(path); });
  }
};

TEST_F(VinsImportTest, VinsMonoEurocConfigIsConvertedKeyByKey) {
  const ImportedConfig imported = import_vins_config(write("euroc.yaml", kVinsMono));
  EXPECT_EQ(imported.format, "VINS-Mono");
  EXPECT_EQ(imported.files, std::vector<std::string>({(dir_ / "euroc.yaml").string()}));
  const vins::config::Config& c = imported.config;
  EXPECT_EQ(c.camera_source, vins::config::CameraSource::kConfig);
  EXPECT_EQ(c.camera.width, 752);
  EXPECT_EQ(c.camera.height, 480);
  EXPECT_EQ(c.camera.distortion_model, vins::frontend::DistortionModel::kRadialTangential);
  EXPECT_EQ(c.camera.intrinsics, Eigen::Vector4d(461.6, 460.3, 363.0, 248.1));
  EXPECT_EQ(c.camera.distortion, Eigen::Vector4d(-0.2917, 0.08228, 5.333e-05, -1.578e-04));
  Eigen::Matrix4d T;
  T << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975, 0.999557249008,
      0.0149672133247, 0.025715529948, -0.064676986768, -0.0257744366974, 0.00375618835797,
      0.999660727178, 0.00981073058949, 0, 0, 0, 1;
  EXPECT_LT((c.T_b_c.matrix() - T).cwiseAbs().maxCoeff(), 1e-11);
  EXPECT_EQ(c.estimator.calibration.extrinsic, vins::estimator::ExtrinsicMode::kFixed);
  EXPECT_EQ(c.estimator.calibration.time_offset, vins::estimator::TimeOffsetMode::kFixed);
  EXPECT_EQ(c.estimator.calibration.time_offset_s, 0.0);
  EXPECT_EQ(c.estimator.calibration.rolling_shutter_readout_s, 0.0);
  EXPECT_EQ(c.tracker.max_features, 150);
  EXPECT_EQ(c.tracker.min_distance_px, 30.0);
  EXPECT_EQ(c.tracker.publish_rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(c.tracker.ransac_threshold_px, 1.0 * 461.6 / 460.0);  // 460 px units too
  EXPECT_TRUE(c.tracker.equalize);
  EXPECT_EQ(c.estimator.solver.max_iterations, 8);
  EXPECT_EQ(c.estimator.solver.max_solver_time_s, 0.0);
  // VINS-Mono's parallax is in pixels at a 460 px focal length; vins-drt's at fx = 461.6 px.
  EXPECT_DOUBLE_EQ(c.estimator.window.keyframe_parallax_px, 10.0 * 461.6 / 460.0);
  EXPECT_EQ(c.imu.acc_n, 0.08);
  EXPECT_EQ(c.imu.gyr_n, 0.004);
  EXPECT_EQ(c.imu.acc_w, 0.00004);
  EXPECT_EQ(c.imu.gyr_w, 2.0e-6);
  EXPECT_EQ(c.imu.g_norm, 9.81007);

  // One report line per key of the file, in file order.
  ASSERT_EQ(imported.report.size(), 38u);
  EXPECT_EQ(imported.report.front(),
            "imu_topic: not converted (a ROS topic; vins run reads the EuRoC/ASL folder)");
  EXPECT_TRUE(reports(imported, "max_cnt = 150 -> tracker.max_features"));
  EXPECT_TRUE(reports(imported,
                      "projection_parameters = [461.6, 460.3, 363, 248.1] -> camera.intrinsics "
                      "(fx, fy, cx, cy)"));
  EXPECT_TRUE(reports(imported, "estimate_extrinsic = 0 -> calibration.extrinsic (fixed)"));
  EXPECT_TRUE(reports(imported,
                      "loop_closure = 1 -> loop.enable (trajectory_loop.tum and "
                      "keyframes_loop.tum: the pose graph's poses)"));
  EXPECT_TRUE(imported.config.loop.enable);
  EXPECT_TRUE(reports(imported,
                      "load_previous_pose_graph: not converted (a command-line option: vins "
                      "run --load-map FILE / --save-map FILE keep the loop-closure map between "
                      "runs)"));
  EXPECT_TRUE(reports(imported,
                      "max_solver_time: not converted (vins-drt bounds each solve by "
                      "solver.max_iterations, so that runs are bit-identical; --set "
                      "solver.max_solver_time_s=S trades that for a time bound)"));
  EXPECT_TRUE(reports(
      imported, "rolling_shutter_tr: not converted (rolling_shutter is not 1: a global shutter)"));
  EXPECT_TRUE(reports(imported,
                      "visualize_imu_forward = 0 -> output.write_imu_rate (frame-rate trajectory "
                      "only)"));
  EXPECT_FALSE(c.output.write_imu_rate);
  EXPECT_EQ(imported.report.back(), "visualize_camera_pose: not converted (no ROS visualization)");
}

TEST_F(VinsImportTest, WrittenConfigLoadsBackToTheImportedSettings) {
  const ImportedConfig imported = import_vins_config(write("euroc.yaml", kVinsMono));
  const std::string text = vins::config::to_yaml(imported.config, imported.yaml);
  EXPECT_NE(text.find("  max_features: 150  # max_cnt\n"), std::string::npos);
  EXPECT_NE(text.find("  acc_n: 0.08  # acc_n\n"), std::string::npos);
  EXPECT_NE(text.find("  T_b_c: [0.0148655429818, -0.999880929698, 0.00414029679422, "
                      "-0.0216401454975,\n          0.999557249008,"),
            std::string::npos);
  EXPECT_EQ(text.find("window_size"), std::string::npos);  // a default: not written
  const vins::config::Config loaded = vins::config::load_config(write("ours.yaml", text));
  EXPECT_EQ(vins::config::to_yaml(loaded), vins::config::to_yaml(imported.config));
}

TEST_F(VinsImportTest, VinsFusionReadsItsKannalaBrandtCameraFile) {
  const std::string camera = write("cam0_kb.yaml", kKannalaBrandt);
  const ImportedConfig imported = import_vins_config(write("fusion.yaml", kVinsFusion));
  EXPECT_EQ(imported.format, "VINS-Fusion");
  EXPECT_EQ(imported.files, std::vector<std::string>({(dir_ / "fusion.yaml").string(), camera}));
  const vins::config::Config& c = imported.config;
  EXPECT_EQ(c.camera.distortion_model, vins::frontend::DistortionModel::kEquidistant);
  EXPECT_EQ(c.camera.intrinsics, Eigen::Vector4d(280.5, 281.25, 320.5, 240.25));
  EXPECT_EQ(c.camera.distortion, Eigen::Vector4d(-0.01, 0.002, -0.0003, 0.00004));
  EXPECT_EQ(c.camera.width, 640);
  Eigen::Matrix4d T;
  T << 0, 0, 1, 0.05, -1, 0, 0, 0.01, 0, -1, 0, -0.02, 0, 0, 0, 1;
  EXPECT_EQ(c.T_b_c.matrix(), T);
  EXPECT_EQ(c.estimator.calibration.extrinsic, vins::estimator::ExtrinsicMode::kRefine);
  EXPECT_EQ(c.estimator.calibration.time_offset, vins::estimator::TimeOffsetMode::kEstimate);
  EXPECT_EQ(c.estimator.calibration.time_offset_s, -0.005);
  EXPECT_EQ(c.tracker.forward_backward_px, 0.0);  // flow_back: 0
  EXPECT_EQ(c.tracker.publish_rate_hz, 0.0);
  EXPECT_DOUBLE_EQ(c.estimator.window.keyframe_parallax_px, 15.0 * 280.5 / 460.0);
  EXPECT_DOUBLE_EQ(c.tracker.ransac_threshold_px, 1.5 * 280.5 / 460.0);
  EXPECT_TRUE(reports(imported, "num_of_cam = 1: monocular"));
  EXPECT_TRUE(reports(imported, "image_width = 640: as in the camera file"));
  EXPECT_TRUE(reports(imported, "use_gpu: not recognized, not converted (use_gpu (line 37))"));
  // The camera file's keys come after the config's.
  const std::vector<std::string> camera_lines(imported.report.end() - 6, imported.report.end());
  EXPECT_EQ(camera_lines,
            std::vector<std::string>(
                {"model_type = KANNALA_BRANDT", "camera_name: not converted (a name only)",
                 "image_width = 640 -> camera.width", "image_height = 480 -> camera.height",
                 "projection_parameters = [280.5, 281.25, 320.5, 240.25] -> camera.intrinsics "
                 "(mu, mv, u0, v0)",
                 "projection_parameters = [-0.01, 0.002, -3e-4, 4e-5] -> camera.distortion (k2, "
                 "k3, k4, k5: equidistant k1..k4)"}));
}

TEST_F(VinsImportTest, MeiCamerasBecomeOmni) {
  // VINS-Fusion's EuRoC configs describe cam0 with camodocal's MEI model.
  const std::string camera = write("cam0_mei.yaml", R"(%YAML:1.0
---
model_type: MEI
camera_name: camera
image_width: 752
image_height: 480
mirror_parameters:
   xi: 1.25
distortion_parameters:
   k1: -0.1
   k2: 0.05
   p1: 2e-4
   p2: -1e-4
projection_parameters:
   gamma1: 1040.5
   gamma2: 1038.25
   u0: 370.5
   v0: 245.25
)");
  const ImportedConfig imported = import_vins_config(
      write("fusion.yaml", edited(edited(kVinsFusion, "cam0_kb.yaml", "cam0_mei.yaml"),
                                  "image_width: 640", "image_width: 752")));
  const vins::config::Config& c = imported.config;
  EXPECT_EQ(c.camera.projection, vins::frontend::ProjectionModel::kOmni);
  EXPECT_EQ(c.camera.xi, 1.25);
  EXPECT_EQ(c.camera.distortion_model, vins::frontend::DistortionModel::kRadialTangential);
  EXPECT_EQ(c.camera.intrinsics, Eigen::Vector4d(1040.5, 1038.25, 370.5, 245.25));
  EXPECT_EQ(c.camera.distortion, Eigen::Vector4d(-0.1, 0.05, 2e-4, -1e-4));
  EXPECT_TRUE(reports(imported, "mirror_parameters.xi = 1.25 -> camera.xi (camera.model omni)"));
  const std::string text = vins::config::to_yaml(imported.config, imported.yaml);
  EXPECT_NE(text.find("  model: omni  # model_type MEI\n  xi: 1.25  # mirror_parameters.xi\n"),
            std::string::npos)
      << text;
  const vins::config::Config loaded = vins::config::load_config(write("ours.yaml", text));
  EXPECT_EQ(vins::config::to_yaml(loaded), vins::config::to_yaml(imported.config));
  (void)camera;
}

TEST_F(VinsImportTest, CalibrationFromScratchStartsFromIdentityAsInVins) {
  std::string text = edited(kVinsMono, "estimate_extrinsic: 0", "estimate_extrinsic: 2");
  const auto from = text.find("extrinsicRotation:");
  text.erase(from, text.find("max_cnt:") - from);
  const ImportedConfig imported = import_vins_config(write("v.yaml", text));
  EXPECT_EQ(imported.config.estimator.calibration.extrinsic,
            vins::estimator::ExtrinsicMode::kCalibrate);
  EXPECT_TRUE(imported.config.T_b_c.isApprox(Eigen::Isometry3d::Identity(), 0.0));
  EXPECT_TRUE(reports(imported,
                      "camera.T_b_c = identity (estimate_extrinsic 2 without an extrinsic: the "
                      "hand-eye calibration starts from identity and zero translation, as in "
                      "VINS)"));
}

TEST_F(VinsImportTest, ImuForwardVisualizationBecomesTheImuRateTrajectory) {
  const ImportedConfig imported = import_vins_config(
      write("v.yaml", edited(kVinsMono, "visualize_imu_forward: 0", "visualize_imu_forward: 1")));
  EXPECT_TRUE(imported.config.output.write_imu_rate);
  EXPECT_TRUE(reports(imported,
                      "visualize_imu_forward = 1 -> output.write_imu_rate (trajectory_imu.tum: the "
                      "estimate at every IMU sample)"));
}

TEST_F(VinsImportTest, RollingShutterReadoutIsTakenWhenTheShutterRolls) {
  const std::string text = edited(edited(kVinsMono, "rolling_shutter: 0", "rolling_shutter: 1"),
                                  "rolling_shutter_tr: 0", "rolling_shutter_tr: 0.033");
  const ImportedConfig imported = import_vins_config(write("v.yaml", text));
  EXPECT_EQ(imported.config.estimator.calibration.rolling_shutter_readout_s, 0.033);
  EXPECT_TRUE(
      reports(imported, "rolling_shutter_tr = 0.033 -> calibration.rolling_shutter_readout_s"));
}

TEST_F(VinsImportTest, TheFisheyeMaskOfTheVinsPackageBecomesTheTrackerMask) {
  // VINS-Mono keeps config/<dataset>/<file>.yaml and config/fisheye_mask.jpg.
  std::filesystem::create_directories(dir_ / "config" / "euroc");
  const std::string file = (dir_ / "config" / "euroc" / "v.yaml").string();
  std::ofstream(file) << kVinsMono;
  ImportedConfig imported = import_vins_config(file);
  EXPECT_TRUE(reports(imported, "fisheye = 0: no mask, as the vins-drt default"));
  std::ofstream(file) << edited(kVinsMono, "fisheye: 0", "fisheye: 1");
  imported = import_vins_config(file);
  EXPECT_TRUE(imported.config.tracker_mask.file.empty());
  EXPECT_TRUE(reports(imported,
                      "fisheye = 1: not converted: VINS-Mono's mask config/fisheye_mask.jpg is "
                      "neither beside this file nor in its parent folder; set tracker.mask to it "
                      "with tracker.mask_ignores: black"));

  const std::string mask = (dir_ / "config" / "fisheye_mask.jpg").string();
  ASSERT_TRUE(cv::imwrite(mask, cv::Mat(480, 752, CV_8UC1, cv::Scalar(255))));
  imported = import_vins_config(file);
  EXPECT_EQ(imported.config.tracker_mask.file, mask);
  EXPECT_EQ(imported.config.tracker_mask.ignores, vins::config::MaskIgnores::kBlack);
  EXPECT_TRUE(reports(imported, "fisheye = 1 -> tracker.mask (VINS-Mono's mask " + mask + ")"));
  const std::string text = vins::config::to_yaml(imported.config, imported.yaml);
  EXPECT_NE(text.find("  mask: \"" + mask +
                      "\"  # fisheye\n  mask_ignores: black  # fisheye = 1: "
                      "VINS-Mono's masks ignore black\n"),
            std::string::npos)
      << text;
  const vins::config::Config loaded = vins::config::load_config(write("ours.yaml", text));
  EXPECT_EQ(loaded.tracker_mask.file, mask);
  EXPECT_EQ(loaded.tracker_mask.ignores, vins::config::MaskIgnores::kBlack);
}

TEST_F(VinsImportTest, EachProblemIsOneLineNamingFileKeyAndLine) {
  const std::string mono = kVinsMono;
  const std::string fusion = kVinsFusion;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {edited(mono, "model_type: PINHOLE", "model_type: SCARAMUZZA"),
       "DIR/v.yaml: model_type (line 7): SCARAMUZZA is not supported: vins-drt has PINHOLE, "
       "KANNALA_BRANDT and MEI cameras; calibrate with one of them"},
      {edited(mono, "model_type: PINHOLE", "model_type: pinhole"),
       "DIR/v.yaml: model_type (line 7): expected PINHOLE, KANNALA_BRANDT or MEI, got 'pinhole'"},
      {edited(mono, "model_type: PINHOLE", "model_type: MEI"),
       "DIR/v.yaml: projection_parameters.gamma1: missing required key"},
      {edited(mono, "   fx: 4.616e+02\n", ""),
       "DIR/v.yaml: projection_parameters.fx: missing required key"},
      {edited(mono, "max_cnt: 150", "max_cnt: many"),
       "DIR/v.yaml: max_cnt (line 36): expected a finite number, got 'many'"},
      {edited(mono, "max_cnt: 150", "max_cnt: 0"),
       "DIR/v.yaml: max_cnt (line 36): must be in [1, 2000] (as tracker.max_features)"},
      {edited(mono, "equalize: 1", "equalize: 2"),
       "DIR/v.yaml: equalize (line 41): expected 0 or 1, got '2'"},
      {edited(mono, "estimate_extrinsic: 0", "estimate_extrinsic: 3"),
       "DIR/v.yaml: estimate_extrinsic (line 22): expected 0, 1 or 2, got 3"},
      {edited(mono, "estimate_extrinsic: 0\n", ""),
       "DIR/v.yaml: estimate_extrinsic: missing required key"},
      {edited(mono, "0.999557249008, 0.0149672133247", "0.9, 0.0149672133247"),
       "DIR/v.yaml: extrinsicRotation (line 23): the rotation part is not a rotation (|R^T R - "
       "I| = 0.189161, det = 0.900487)"},
      {edited(mono, "   rows: 3\n   cols: 1", "   rows: 1\n   cols: 3"),
       "DIR/v.yaml: extrinsicTranslation (line 30): expected a 3x1 matrix, got 1x3"},
      {edited(mono, "acc_n: 0.08\n", ""), "DIR/v.yaml: acc_n: missing required key"},
      {edited(mono, "rolling_shutter: 0\nrolling_shutter_tr: 0\n", "rolling_shutter: 1\n"),
       "DIR/v.yaml: rolling_shutter_tr: missing required key"},
      {mono + "max_cnt: 100\n",
       "DIR/v.yaml: max_cnt (line 68): duplicate key (first given on line 36)"},
      {"%YAML:1.0\nmax_cnt: [150\n",
       "DIR/v.yaml: malformed YAML at line 3: end of sequence flow not found"},
      {"cam0:\n  camera_model: pinhole\n  intrinsics: [458.6, 457.3, 367.2, 248.4]\n",
       "DIR/v.yaml: cam0 (line 1): a Kalibr file, not a VINS config: use --kalibr-camchain and "
       "--kalibr-imu"},
      {"imu0:\n  accelerometer_noise_density: 0.002\n",
       "DIR/v.yaml: imu0 (line 1): a Kalibr file, not a VINS config: use --kalibr-camchain and "
       "--kalibr-imu"},
      {edited(fusion, "num_of_cam: 1", "num_of_cam: 2"),
       "DIR/v.yaml: num_of_cam (line 4): expected 1, got 2: vins-drt is monocular (set 1 to use "
       "cam0 alone)"},
      {edited(fusion, "imu: 1", "imu: 0"),
       "DIR/v.yaml: imu (line 3): vision-only (imu: 0) is not supported: vins-drt is "
       "visual-inertial"},
      {edited(fusion, "cam0_kb.yaml", "cam0_missing.yaml"),
       "DIR/v.yaml: cam0_calib (line 8): the camera file DIR/cam0_missing.yaml does not exist"},
      {edited(fusion, "image_width: 640", "image_width: 752"),
       "DIR/v.yaml: image_width (line 9): 752 differs from the camera file's 640 (image_width "
       "(line 5))"},
  };
  for (const auto& [text, message] : cases) EXPECT_EQ(error_of(text), message);
  EXPECT_EQ(error_of(fusion, edited(kKannalaBrandt, "   mu: 280.5\n", "")),
            "DIR/cam0_kb.yaml: projection_parameters.mu: missing required key");
  EXPECT_EQ(error_of(edited(fusion, "image_height: 480\n", ""),
                     edited(kKannalaBrandt, "image_height: 480", "image_height: 0")),
            "DIR/cam0_kb.yaml: image_height (line 6): must be in [1, 100000] px (got 640x0) (as "
            "camera.height)");
  EXPECT_EQ(error_of(fusion, edited(kKannalaBrandt, "mu: 280.5", "mu: -280.5")),
            "DIR/cam0_kb.yaml: projection_parameters (line 7): fu, fv must be in [1, 1e6] px (as "
            "camera.intrinsics)");
  try {
    import_vins_config((dir_ / "absent.yaml").string());
    ADD_FAILURE() << "no error for a missing file";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir_ / "absent.yaml").string() + ": cannot open the config file");
  }
}

}  // namespace
