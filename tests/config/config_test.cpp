#include <gtest/gtest.h>
#include <algorithm>

#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "config/config.h"
#include "config/config_error.h"
#include "frontend/camera_model.h"

namespace {

namespace fs = std::filesystem;
using vins::config::Config;
using vins::config::ConfigError;
using vins::config::load_config;

const std::string kSource = VINS_SOURCE_DIR;

constexpr const char* kMinimal =
    "camera: from_dataset\n"
    "imu:\n"
    "  acc_n: 0.01\n"
    "  gyr_n: 0.001\n"
    "  acc_w: 0.001\n"
    "  gyr_w: 1.0e-5\n";

class ConfigFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() /
        ("vins_config_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& text) {
    const std::string path = (dir_ / "c.yaml").string();
    std::ofstream(path) << text;
    return path;
  }
  /// The message of the ConfigError that loading `text` throws ("" if none).
  std::string error_of(const std::string& text, const std::vector<std::string>& sets = {}) {
    const std::string path = write(text);
    try {
      load_config(path, sets);
    } catch (const ConfigError& e) {
      std::string msg = e.what();
      const std::string prefix = path + ": ";
      if (msg.rfind(prefix, 0) == 0) msg = "FILE: " + msg.substr(prefix.size());
      return msg;
    }
    return "";
  }
  fs::path dir_;
};

TEST(ShippedConfigs, EurocLoadsWithItsCalibration) {
  const Config c = load_config(kSource + "/config/euroc/euroc_mono_imu.yaml");
  EXPECT_EQ(c.camera_source, vins::config::CameraSource::kConfig);
  EXPECT_EQ(c.camera.width, 752);
  EXPECT_EQ(c.camera.height, 480);
  EXPECT_DOUBLE_EQ(c.camera.intrinsics[0], 458.654);
  EXPECT_DOUBLE_EQ(c.camera.distortion[0], -0.28340811);
  EXPECT_DOUBLE_EQ(c.T_b_c.translation().x(), -0.0216401454975);
  EXPECT_NEAR(c.T_b_c.linear()(0, 1), -0.999880929698, 1e-9);
  EXPECT_EQ(c.initializer.method, vins::initial::InitMethod::kDrtTight);
  EXPECT_EQ(c.tracker.max_features, 150);
}

TEST(ShippedConfigs, EverySimConfigLoads) {
  int count = 0;
  for (const auto& entry : fs::directory_iterator(kSource + "/config/sim")) {
    if (entry.path().extension() != ".yaml") continue;
    EXPECT_NO_THROW(load_config(entry.path().string())) << entry.path();
    ++count;
  }
  EXPECT_GE(count, 1);
}

TEST(ShippedConfigs, EffectiveConfigRoundTrips) {
  const Config a = load_config(kSource + "/config/euroc/euroc_mono_imu.yaml",
                               {"tracker.max_features=200", "initializer.method=sfm"});
  EXPECT_EQ(a.tracker.max_features, 200);
  const std::string text = vins::config::to_yaml(a);
  const fs::path path = fs::temp_directory_path() / "vins_config_roundtrip.yaml";
  std::ofstream(path) << text;
  const Config b = load_config(path.string());
  fs::remove(path);
  EXPECT_EQ(vins::config::to_yaml(b), text);
  EXPECT_EQ(b.tracker.max_features, 200);
  EXPECT_EQ(b.initializer.method, vins::initial::InitMethod::kSfm);
  EXPECT_TRUE(b.T_b_c.isApprox(a.T_b_c, 1e-15));
  EXPECT_EQ(b.imu.acc_n, a.imu.acc_n);
}

TEST(ShippedConfigs, DocsListEveryKey) {
  std::ifstream in(kSource + "/config/README.md");
  ASSERT_TRUE(in) << "config/README.md missing";
  const std::string docs((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const auto& key : vins::config::known_keys()) {
    EXPECT_NE(docs.find("`" + key + "`"), std::string::npos) << key << " undocumented";
  }
}

TEST_F(ConfigFileTest, MinimalFileLoadsWithDefaults) {
  EXPECT_EQ(error_of(kMinimal), "");
  const Config c = load_config(write(kMinimal));
  EXPECT_EQ(c.camera_source, vins::config::CameraSource::kDataset);
  EXPECT_EQ(c.estimator.window.window_size, 10);
  EXPECT_DOUBLE_EQ(c.imu.acc_n, 0.01);
}

TEST_F(ConfigFileTest, OpenCvYamlHeaderIsAccepted) {
  EXPECT_EQ(error_of(std::string("%YAML:1.0\n") + kMinimal), "");
}

struct ErrorCase {
  const char* name;
  std::string text;
  std::vector<std::string> sets;
  std::string message;
};

class ConfigErrorTest : public ConfigFileTest, public ::testing::WithParamInterface<ErrorCase> {};

TEST_P(ConfigErrorTest, ExactMessage) {
  EXPECT_EQ(error_of(GetParam().text, GetParam().sets), GetParam().message);
}

const std::string kM = kMinimal;

INSTANTIATE_TEST_SUITE_P(
    Cases, ConfigErrorTest,
    ::testing::Values(
        ErrorCase{"MissingRequiredKey",
                  "camera: from_dataset\nimu:\n  acc_n: 0.1\n",
                  {},
                  "FILE: imu.gyr_n: missing required key"},
        ErrorCase{"MissingCamera",
                  "imu:\n  acc_n: 1\n",
                  {},
                  "FILE: camera: missing required key (a camera section or 'from_dataset')"},
        ErrorCase{"WrongType",
                  kM + "tracker:\n  max_features: many\n",
                  {},
                  "FILE: tracker.max_features (line 8): expected a finite number, got 'many'"},
        ErrorCase{"NotAnInteger",
                  kM + "tracker:\n  max_features: 1.5\n",
                  {},
                  "FILE: tracker.max_features (line 8): expected an integer, got '1.5'"},
        ErrorCase{"OutOfRange",
                  kM + "tracker:\n  max_features: 0\n",
                  {},
                  "FILE: tracker.max_features (line 8): must be in [1, 2000]"},
        ErrorCase{"RefineWindowEven",
                  kM + "tracker:\n  refine_window_px: 20\n",
                  {},
                  "FILE: tracker.refine_window_px (line 8): must be odd and in [5, 63] px"},
        ErrorCase{"UnknownKeyWithHint",
                  kM + "tracker:\n  max_feature: 100\n",
                  {},
                  "FILE: tracker.max_feature (line 8): unknown key (did you mean "
                  "'tracker.max_features'?)"},
        ErrorCase{
            "UnknownSection", kM + "bogus:\n  x: 1\n", {}, "FILE: bogus.x (line 8): unknown key"},
        ErrorCase{"MalformedYaml",
                  kM + "tracker: [1, 2\n",
                  {},
                  "FILE: malformed YAML at line 8: end of sequence flow not found"},
        ErrorCase{"QuotedNumber",
                  kM + "tracker:\n  max_features: \"150\"\n",
                  {},
                  "FILE: tracker.max_features (line 8): expected a number, got the string \"150\""},
        ErrorCase{"QuotedBoolean",
                  kM + "tracker:\n  equalize: 'true'\n",
                  {},
                  "FILE: tracker.equalize (line 8): expected true or false, got the string "
                  "\"true\""},
        ErrorCase{"FormatListedTwice",
                  kM + "output:\n  formats: [tum, tum]\n",
                  {},
                  "FILE: output.formats (line 8): 'tum' is listed twice"},
        ErrorCase{"CameraFarFromTheBody",
                  "camera:\n  intrinsics: [458, 457, 367, 248]\n  distortion: [0, 0, 0, 0]\n"
                  "  T_b_c: [1, 0, 0, 2000, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\nimu:\n"
                  "  acc_n: 0.01\n  gyr_n: 0.001\n  acc_w: 0.001\n  gyr_w: 1.0e-5\n",
                  {},
                  "FILE: camera.T_b_c (line 4): the translation is 2000 m from the body frame (at "
                  "most 100 m)"},
        ErrorCase{"CameraWidthByItsKey",
                  "camera:\n  intrinsics: [458, 457, 367, 248]\n  distortion: [0, 0, 0, 0]\n"
                  "  T_b_c: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n" +
                      kM.substr(kM.find("imu:")),
                  {"camera.width=0"},
                  "--set: camera.width: must be in [1, 100000] px (got 0x480)"},
        ErrorCase{"MaxDepthByItsKey",
                  kM + "triangulation:\n  min_depth_m: 0.5\n",
                  {"triangulation.max_depth_m=0.1"},
                  "--set: triangulation.max_depth_m: must be > triangulation.min_depth_m"},
        ErrorCase{"MinDepthByItsKey",
                  kM + "triangulation:\n  min_depth_m: 0\n",
                  {},
                  "FILE: triangulation.min_depth_m (line 8): must be > 0 m"},
        ErrorCase{"DuplicateKey",
                  kM + "tracker:\n  max_features: 150\n  max_features: 100\n",
                  {},
                  "FILE: tracker.max_features (line 9): duplicate key (first given on line 8)"},
        ErrorCase{"DuplicateSection",
                  kM + "imu:\n  g_norm: 9.8\n",
                  {},
                  "FILE: imu (line 7): duplicate key (first given on line 2)"},
        ErrorCase{"SectionGivenAValue",
                  kM + "window: 5\n",
                  {},
                  "FILE: window (line 7): is a section: expected a map of keys, not a value"},
        ErrorCase{"SecondDocument",
                  kM + "---\ntracker:\n  max_features: 100\n",
                  {},
                  "FILE: more than one YAML document (the second starts at line 8); give one per "
                  "file"},
        ErrorCase{"BadChoice",
                  kM + "initializer:\n  method: magic\n",
                  {},
                  "FILE: initializer.method (line 8): expected one of drt_tight, drt_loose, sfm, "
                  "got 'magic'"},
        ErrorCase{"BadBool",
                  kM + "tracker:\n  equalize: yes please\n",
                  {},
                  "FILE: tracker.equalize (line 8): expected true or false, got 'yes please'"},
        ErrorCase{"NotARotation",
                  "camera:\n  intrinsics: [1, 1, 1, 1]\n  distortion: [0, 0, 0, 0]\n"
                  "  T_b_c: [1, 0, 0, 0,  0, 2, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]\n" +
                      kM.substr(kM.find("imu:")),
                  {},
                  "FILE: camera.T_b_c (line 4): the rotation part is not a rotation "
                  "(|R^T R - I| = 3, det = 2)"},
        ErrorCase{"Reflection",
                  "camera:\n  intrinsics: [1, 1, 1, 1]\n  distortion: [0, 0, 0, 0]\n"
                  "  T_b_c: [-1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]\n" +
                      kM.substr(kM.find("imu:")),
                  {},
                  "FILE: camera.T_b_c (line 4): the rotation part is not a rotation "
                  "(|R^T R - I| = 0, det = -1)"},
        ErrorCase{"WrongListLength",
                  "camera:\n  intrinsics: [1, 1, 1]\n  distortion: [0, 0, 0, 0]\n"
                  "  T_b_c: [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]\n" +
                      kM.substr(kM.find("imu:")),
                  {},
                  "FILE: camera.intrinsics (line 2): expected a list of 4 numbers"},
        ErrorCase{"CameraScalarTypo",
                  "camera: from_datset\n" + kM.substr(kM.find("imu:")),
                  {},
                  "FILE: camera (line 1): expected a camera section or 'from_dataset'"},
        ErrorCase{"NanValue",
                  kM + "tracker:\n  corner_quality: .nan\n",
                  {},
                  "FILE: tracker.corner_quality (line 8): expected a finite number, got '.nan'"},
        ErrorCase{"SetUnknownKey",
                  kM,
                  {"tracker.maxfeatures=3"},
                  "--set: tracker.maxfeatures: unknown key (did you mean "
                  "'tracker.max_features'?)"},
        ErrorCase{"SetWrongType",
                  kM,
                  {"window.window_size=big"},
                  "--set: window.window_size: expected a finite number, got 'big'"},
        ErrorCase{"SetNoEquals",
                  kM,
                  {"window.window_size"},
                  "--set: window.window_size: expected KEY=VALUE"},
        ErrorCase{"SetOutOfRange",
                  kM,
                  {"window.window_size=2"},
                  "--set: window.window_size: must be in [4, 30]"},
        ErrorCase{"TimeOffsetReleaseSigmaOutOfRange",
                  kM,
                  {"calibration.time_offset_release_sigma_s=0"},
                  "--set: calibration.time_offset_release_sigma_s: must be in (0, 0.5] s"},
        ErrorCase{"RollingShutterReadoutOutOfRange",
                  kM,
                  {"calibration.rolling_shutter_readout_s=0.2"},
                  "--set: calibration.rolling_shutter_readout_s: must be in [0, 0.1] s"},
        ErrorCase{"UncertaintyIntervalOutOfRange",
                  kM,
                  {"calibration.uncertainty_interval_s=-1"},
                  "--set: calibration.uncertainty_interval_s: must be in [0, 60] s"},
        ErrorCase{"LoopMinInliersOutOfRange",
                  kM,
                  {"loop.min_inliers=3"},
                  "--set: loop.min_inliers: must be in [6, 1000]"},
        ErrorCase{"LoopSearchRadiusOutOfRange",
                  kM,
                  {"loop.search_radius_m=0"},
                  "--set: loop.search_radius_m: must be in (0, 1000] m"},
        ErrorCase{"LoopVocabularyKeyframesOutOfRange",
                  kM,
                  {"loop.vocabulary_keyframes=3"},
                  "--set: loop.vocabulary_keyframes: must be 0 or in [5, 10000]"},
        ErrorCase{"LoopMinAppearanceScoreOutOfRange",
                  kM,
                  {"loop.min_appearance_score=0"},
                  "--set: loop.min_appearance_score: must be in (0, 1]"},
        ErrorCase{"LoopMergeLoopsOutOfRange",
                  kM,
                  {"loop.merge_loops=0"},
                  "--set: loop.merge_loops: must be in [1, 10]"},
        ErrorCase{"LoopEnableNotABoolean",
                  kM,
                  {"loop.enable=1"},
                  "--set: loop.enable: expected true or false, got '1'"},
        ErrorCase{"OneCameraKeyOverACameraFromTheDataset",
                  kM,
                  {"camera.T_b_c=[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]"},
                  "--set: camera.T_b_c: the config takes its camera from the dataset (camera: "
                  "from_dataset), which one camera key cannot amend: give the whole camera "
                  "section in the config (camera.intrinsics is missing), or change the "
                  "dataset's cam0/sensor.yaml"},
        ErrorCase{"ObservabilityCheckWithTheBiasEstimated",
                  kM,
                  {"initializer.check_observability=true"},
                  "--set: initializer.check_observability: has no effect while drt_tight "
                  "estimates the accelerometer bias (initializer.estimate_acc_bias: true): it "
                  "predicts the error of a bias held at zero; set estimate_acc_bias: false with "
                  "it"},
        ErrorCase{"ObservabilityCheckWithSfm",
                  kM + "initializer:\n  method: sfm\n  check_observability: true\n",
                  {},
                  "FILE: initializer.check_observability (line 9): has no effect with "
                  "initializer.method sfm (it checks a DRT solve)"},
        ErrorCase{"NoFormats",
                  kM + "output:\n  formats: []\n",
                  {},
                  "FILE: output.formats (line 8): must name at least one of tum, csv"}),
    [](const ::testing::TestParamInfo<ErrorCase>& info) { return std::string(info.param.name); });

TEST(ConfigMissingFile, NamesTheFile) {
  try {
    load_config("/nonexistent/dir/c.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/dir/c.yaml: cannot open the config file");
  }
}

TEST(ConfigMissingFile, AFolderIsNamedAsOne) {
  const std::string folder = fs::temp_directory_path().string();
  try {
    load_config(folder);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), folder + ": is a folder, not a config file");
  }
}

// A device or a pipe given as the config would be read forever (/dev/zero grew to gigabytes).
TEST(ConfigMissingFile, ADeviceIsNoConfigFile) {
  try {
    load_config("/dev/zero");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/dev/zero: is not a regular file (a device or a pipe), not a config file");
  }
}

TEST_F(ConfigFileTest, FovDistortionIsOneCoefficient) {
  const std::string imu = std::string(kMinimal).substr(std::string(kMinimal).find("imu:"));
  const std::string fov =
      "camera:\n"
      "  width: 752\n"
      "  height: 480\n"
      "  distortion_model: fov\n"
      "  intrinsics: [430, 429, 370, 245]\n"
      "  distortion: [0.92]\n"
      "  T_b_c: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n" +
      imu;
  const Config c = load_config(write(fov));
  EXPECT_EQ(c.camera.distortion_model, vins::frontend::DistortionModel::kFov);
  EXPECT_EQ(c.camera.distortion, Eigen::Vector4d(0.92, 0.0, 0.0, 0.0));
  // The effective config writes the one coefficient and reads back to the same camera.
  const std::string written = vins::config::to_yaml(c);
  EXPECT_NE(written.find("distortion: [0.92]"), std::string::npos) << written;
  EXPECT_EQ(vins::config::to_yaml(load_config(write(written))), written);

  EXPECT_EQ(error_of(fov, {"camera.distortion=[0.92, 0, 0, 0]"}),
            "--set: camera.distortion: expected a list of 1 number");
  EXPECT_EQ(error_of(fov, {"camera.distortion=[3.5]"}),
            "--set: camera.distortion: w must be in (0, 3] for the fov model");
  EXPECT_EQ(error_of(fov, {"camera.model=omni", "camera.xi=1"}),
            "FILE: camera.distortion_model (line 4): must be radial-tangential for an omni camera");
  // Another model reads the file's one coefficient as a list of the wrong length.
  EXPECT_EQ(error_of(fov, {"camera.distortion_model=radial-tangential"}),
            "FILE: camera.distortion (line 6): expected a list of 4 numbers");
}

// A value nested thousands of levels deep overflowed the parser's stack; more than 64 levels is
// refused before parsing, at the line where it starts.
TEST_F(ConfigFileTest, DoubleSphereAndEucmCamerasNeedTheirParametersAndNoDistortion) {
  const std::string imu = std::string(kMinimal).substr(std::string(kMinimal).find("imu:"));
  const std::string ds =
      "camera:\n"
      "  width: 512\n"
      "  height: 512\n"
      "  model: ds\n"
      "  xi: -0.18\n"
      "  alpha: 0.59\n"
      "  intrinsics: [158.3, 158.2, 254.3, 256.4]\n"
      "  T_b_c: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n" +
      imu;
  const Config c = load_config(write(ds));
  EXPECT_EQ(c.camera.projection, vins::frontend::ProjectionModel::kDoubleSphere);
  EXPECT_EQ(c.camera.xi, -0.18);
  EXPECT_EQ(c.camera.alpha, 0.59);
  EXPECT_EQ(c.camera.distortion, Eigen::Vector4d::Zero());
  // The effective config (config.yaml) reads back to the same camera, and has no distortion
  // keys either.
  const std::string written = vins::config::to_yaml(c);
  EXPECT_EQ(written.find("distortion"), std::string::npos) << written;
  EXPECT_EQ(vins::config::to_yaml(load_config(write(written))), written);

  const auto without = [&](const std::string& line) {
    std::string text = ds;
    text.erase(text.find(line), line.size());
    return text;
  };
  EXPECT_EQ(error_of(without("  alpha: 0.59\n")), "FILE: camera.alpha: missing required key");
  EXPECT_EQ(error_of(without("  xi: -0.18\n")), "FILE: camera.xi: missing required key");
  EXPECT_EQ(error_of(ds, {"camera.xi=1.5"}),
            "--set: camera.xi: must be in (-1, 1] for a ds camera");
  EXPECT_EQ(error_of(ds, {"camera.distortion=[0.1, 0, 0, 0]"}),
            "--set: camera.distortion: must be [0, 0, 0, 0] for a ds camera (the model has no "
            "distortion)");
  EXPECT_EQ(error_of(ds, {"camera.distortion_model=equidistant"}),
            "--set: camera.distortion_model: must be left out for a ds camera (the model has no "
            "distortion)");
  // eucm needs alpha and beta; beta on another model is a mistake.
  std::string eucm = without("  xi: -0.18\n");
  eucm.replace(eucm.find("model: ds"), 9, "model: eucm");
  EXPECT_EQ(error_of(eucm), "FILE: camera.beta: missing required key");
  EXPECT_EQ(error_of(eucm, {"camera.beta=1.1"}), "");
  EXPECT_EQ(error_of(ds, {"camera.beta=1.1"}),
            "--set: camera.beta: is for eucm cameras only (1 otherwise)");
}

TEST_F(ConfigFileTest, ANumberBelowADoublesRangeIsNamedAsSuch) {
  const std::string text =
      "camera: from_dataset\nimu:\n  acc_n: 1e-320\n  gyr_n: 0.001\n"
      "  acc_w: 0.001\n  gyr_w: 1.0e-5\n";
  EXPECT_EQ(error_of(text),
            "FILE: imu.acc_n (line 3): '1e-320' is too close to 0 to be held exactly (a double's "
            "smallest normal magnitude is 2.2e-308)");
  EXPECT_EQ(error_of(kMinimal, {"imu.acc_n=1e999"}),
            "--set: imu.acc_n: expected a finite number, got '1e999'");
}

TEST_F(ConfigFileTest, DeepNestingIsRefused) {
  const std::string minimal = kMinimal;  // six lines: the value is on line 7
  EXPECT_EQ(error_of(minimal + "deep: " + std::string(50000, '[') + std::string(50000, ']') + "\n"),
            "FILE: line 7: malformed YAML: nested deeper than 64 levels");
  // 64 levels, and brackets inside quotes or after a comment, pass the check.
  EXPECT_EQ(error_of(minimal + "deep: " + std::string(64, '[') + std::string(64, ']') + "\n")
                .find("nested deeper"),
            std::string::npos);
  const std::string quoted = "note: \"" + std::string(100, '[') + "\"  # " + std::string(100, '{');
  EXPECT_EQ(error_of(minimal + quoted + "\n").find("nested deeper"), std::string::npos);
}

TEST_F(ConfigFileTest, TrackerMaskIsAFileBesideTheConfig) {
  const cv::Mat image(480, 752, CV_8UC1, cv::Scalar(255));
  ASSERT_TRUE(cv::imwrite((dir_ / "mask.png").string(), image));
  const std::string text = kM + "tracker:\n  mask: mask.png\n  mask_ignores: white\n";
  const std::string path = write(text);
  const Config c = load_config(path);
  EXPECT_EQ(c.tracker_mask.file, (dir_ / "mask.png").string());
  EXPECT_EQ(c.tracker_mask.ignores, vins::config::MaskIgnores::kWhite);
  EXPECT_EQ(c.tracker_mask.origin, path);
  EXPECT_EQ(c.tracker_mask.line, 8);

  // The effective config names the file absolutely: it loads the same mask from anywhere.
  const std::string yaml = vins::config::to_yaml(c);
  EXPECT_NE(yaml.find("  mask: \"" + (dir_ / "mask.png").string() + "\"\n"), std::string::npos);
  fs::create_directories(dir_ / "elsewhere");
  const std::string copy = (dir_ / "elsewhere" / "effective.yaml").string();
  std::ofstream(copy) << yaml;
  const Config d = load_config(copy);
  EXPECT_EQ(d.tracker_mask.file, c.tracker_mask.file);
  EXPECT_EQ(vins::config::to_yaml(d), yaml);

  // A --set value is relative to the working folder.
  const fs::path cwd = fs::current_path();
  fs::current_path(dir_);
  const Config e =
      load_config(write(kMinimal), {"tracker.mask=mask.png", "tracker.mask_ignores=black"});
  fs::current_path(cwd);
  EXPECT_EQ(e.tracker_mask.file, (dir_ / "mask.png").string());
  EXPECT_EQ(e.tracker_mask.origin, "--set");
  EXPECT_EQ(e.tracker_mask.line, 0);

  // No mask: none written back, and an empty value is none.
  const Config none = load_config(write(kMinimal));
  EXPECT_TRUE(none.tracker_mask.file.empty());
  EXPECT_NE(vins::config::to_yaml(none).find("  mask: \"\"\n  mask_ignores: unset\n"),
            std::string::npos);
  EXPECT_TRUE(load_config(write(kM + "tracker:\n  mask: \"\"\n")).tracker_mask.file.empty());

  EXPECT_EQ(error_of(kM + "tracker:\n  mask: nothing.png\n  mask_ignores: black\n"),
            "FILE: tracker.mask (line 8): no such file: " + (dir_ / "nothing.png").string());
  EXPECT_EQ(error_of(kM + "tracker:\n  mask: /dev/null\n  mask_ignores: black\n"),
            "FILE: tracker.mask (line 8): /dev/null is not a regular file");
  EXPECT_EQ(error_of(kM + "tracker:\n  mask: mask.png\n"),
            "FILE: tracker.mask_ignores: is required with tracker.mask: black (VINS-Mono's "
            "fisheye mask: black pixels are ignored) or white (OpenVINS's masks: white pixels "
            "are ignored)");
  EXPECT_EQ(error_of(kM, {"tracker.mask_ignores=black"}),
            "--set: tracker.mask_ignores: has no effect without tracker.mask");
  // Without mask_ignores, the error names where the mask was given.
  EXPECT_EQ(error_of(kM, {"tracker.mask=" + (dir_ / "mask.png").string()}),
            "--set: tracker.mask_ignores: is required with tracker.mask: black (VINS-Mono's "
            "fisheye mask: black pixels are ignored) or white (OpenVINS's masks: white pixels "
            "are ignored)");
  fs::create_directories(dir_ / "folder.png");
  EXPECT_EQ(error_of(kM + "tracker:\n  mask: folder.png\n  mask_ignores: black\n"),
            "FILE: tracker.mask (line 8): " + (dir_ / "folder.png").string() +
                " is a folder, not a file");
  // An empty mask turns a config's mask off, mask_ignores with it.
  const Config off = load_config(write(text), {"tracker.mask="});
  EXPECT_TRUE(off.tracker_mask.file.empty());
  EXPECT_EQ(off.tracker_mask.ignores, vins::config::MaskIgnores::kUnset);
  EXPECT_EQ(error_of(kM + "tracker:\n  mask: mask.png\n  mask_ignores: grey\n"),
            "FILE: tracker.mask_ignores (line 9): expected one of unset, black, white, got "
            "'grey'");
}

TEST_F(ConfigFileTest, TrackerMaskPixels) {
  // Gray levels 128 and above are white.
  cv::Mat image(480, 752, CV_8UC1, cv::Scalar(0));
  image.colRange(376, 752).setTo(255);
  image.at<std::uint8_t>(0, 0) = 128;
  image.at<std::uint8_t>(0, 751) = 127;
  const std::string file = (dir_ / "mask.png").string();
  ASSERT_TRUE(cv::imwrite(file, image));
  const std::string config = write(kM + "tracker:\n  mask: mask.png\n  mask_ignores: black\n");
  Config c = load_config(config);
  cv::Mat usable = vins::config::tracker_usable_pixels(c, 752, 480);
  ASSERT_EQ(usable.type(), CV_8UC1);
  EXPECT_EQ(usable.at<std::uint8_t>(0, 0), 255);
  EXPECT_EQ(usable.at<std::uint8_t>(0, 751), 0);
  EXPECT_EQ(usable.at<std::uint8_t>(100, 100), 0);
  EXPECT_EQ(usable.at<std::uint8_t>(100, 600), 255);
  EXPECT_EQ(cv::countNonZero(usable), 376 * 480);  // one pixel gained and one lost
  c.tracker_mask.ignores = vins::config::MaskIgnores::kWhite;
  usable = vins::config::tracker_usable_pixels(c, 752, 480);
  EXPECT_EQ(usable.at<std::uint8_t>(0, 0), 0);
  EXPECT_EQ(usable.at<std::uint8_t>(0, 751), 255);
  EXPECT_EQ(usable.at<std::uint8_t>(100, 100), 255);
  EXPECT_EQ(usable.at<std::uint8_t>(100, 600), 0);

  // A gray mask saved as RGB is read as gray.
  cv::Mat rgb;
  cv::merge(std::vector<cv::Mat>{image, image, image}, rgb);
  ASSERT_TRUE(cv::imwrite(file, rgb));
  EXPECT_EQ(cv::countNonZero(vins::config::tracker_usable_pixels(c, 752, 480)), 376 * 480);

  Config no_mask = load_config(write(kMinimal));
  EXPECT_TRUE(vins::config::tracker_usable_pixels(no_mask, 752, 480).empty());

  const std::string where = config + ": tracker.mask (line 8): " + file + ": ";
  const auto error_for = [&](const cv::Mat& written, int width, int height) -> std::string {
    if (!written.empty()) {
      EXPECT_TRUE(cv::imwrite(file, written));
    }
    try {
      vins::config::tracker_usable_pixels(c, width, height);
    } catch (const ConfigError& e) {
      const std::string msg = e.what();
      return msg.rfind(where, 0) == 0 ? msg.substr(where.size()) : msg;
    }
    return "";
  };
  EXPECT_EQ(error_for(image, 640, 480), "is 752x480 px but the camera is 640x480 px");
  rgb.at<cv::Vec3b>(5, 5) = cv::Vec3b(0, 0, 255);
  EXPECT_EQ(error_for(rgb, 752, 480), "is in colour: expected a black and white image");
  cv::Mat rgba(480, 752, CV_8UC4, cv::Scalar(255, 255, 255, 255));
  EXPECT_EQ(error_for(rgba, 752, 480), "has an alpha channel: save the mask as a gray image");
  cv::Mat deep(480, 752, CV_16UC1, cv::Scalar(1000));
  EXPECT_EQ(error_for(deep, 752, 480), "is a 16-bit image: expected 8-bit");
  c.tracker_mask.ignores = vins::config::MaskIgnores::kBlack;
  EXPECT_EQ(error_for(cv::Mat(480, 752, CV_8UC1, cv::Scalar(127)), 752, 480),
            "leaves no pixel to track: every pixel is black (below 128) and tracker.mask_ignores "
            "is black; a mask of 0 and 1 must be scaled to 0 and 255");
  EXPECT_EQ(error_for(cv::Mat(480, 752, CV_8UC1, cv::Scalar(128)), 752, 480),
            "hides no pixel: every pixel is white (128 or above) and tracker.mask_ignores is "
            "black");
  c.tracker_mask.ignores = vins::config::MaskIgnores::kWhite;
  cv::Mat zero_one(480, 752, CV_8UC1, cv::Scalar(0));
  zero_one.rowRange(400, 480).setTo(1);  // a boolean mask saved as it is
  EXPECT_EQ(error_for(zero_one, 752, 480),
            "hides no pixel: every pixel is black (below 128) and tracker.mask_ignores is white; "
            "a mask of 0 and 1 must be scaled to 0 and 255");
  EXPECT_EQ(error_for(cv::Mat(480, 752, CV_8UC1, cv::Scalar(255)), 752, 480),
            "leaves no pixel to track: every pixel is white (128 or above) and "
            "tracker.mask_ignores is white");
  std::ofstream(file) << "not an image\n";
  EXPECT_EQ(error_for(cv::Mat(), 752, 480), "not an image OpenCV can read (PNG, JPEG, BMP, ...)");
  // A PNG cut short is named by the image checks, before libpng prints its own lines.
  ASSERT_TRUE(cv::imwrite(file, cv::Mat(480, 752, CV_8UC3, cv::Scalar(255, 255, 255))));
  fs::resize_file(file, fs::file_size(file) / 2);
  const std::string cut = error_for(cv::Mat(), 752, 480);
  EXPECT_EQ(cut.rfind("cannot be read: truncated PNG: ", 0), 0u) << cut;
  EXPECT_EQ(cut.find('\n'), std::string::npos);
}

TEST_F(ConfigFileTest, TrackerMaskFileNamesAreTakenAsTypedAndWrittenBackExactly) {
  const cv::Mat image(480, 752, CV_8UC1, cv::Scalar(255));
  for (const std::string name :
       {"hash #1.png", "colon: x.png", "*star.png", " lead.png", "quote\"s.png", "back\\slash.png",
        "new\nline.png", "tab\t.png", "null", "~", "caf\xc3\xa9.png"}) {
    const std::string file = (dir_ / name).string();
    ASSERT_TRUE(cv::imwrite(file + ".png", image)) << name;
    fs::rename(file + ".png", file);
    // --set takes the name as typed.
    const Config c =
        load_config(write(kMinimal), {"tracker.mask=" + file, "tracker.mask_ignores=black"});
    EXPECT_EQ(c.tracker_mask.file, file) << name;
    // The effective config reads back to the same name.
    const std::string yaml = vins::config::to_yaml(c);
    const std::string copy = (dir_ / "effective.yaml").string();
    std::ofstream(copy) << yaml;
    EXPECT_EQ(load_config(copy).tracker_mask.file, file) << name << "\n" << yaml;
  }
  // Quoted, a --set value is read as YAML.
  const std::string hash = (dir_ / "hash #1.png").string();
  EXPECT_EQ(
      load_config(write(kMinimal), {"tracker.mask=\"" + hash + "\"", "tracker.mask_ignores=black"})
          .tracker_mask.file,
      hash);
}

}  // namespace
