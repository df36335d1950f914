#include "config/config_import.h"

#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <utility>

#include "config/config_error.h"
#include "config/import_builder.h"
#include "config/yaml_source.h"

namespace vins::config {

namespace {

/// VINS-Mono's FOCAL_LENGTH: its keyframe_parallax and F_threshold are in pixels of a virtual
/// camera with a 460 px focal length.
constexpr double kVinsFocalLength = 460.0;

/// Keys of VINS files that vins-drt has no use for, with the reason.
const std::map<std::string, std::string>& dropped_keys() {
  static const std::string topic = "a ROS topic; vins run reads the EuRoC/ASL folder";
  static const std::string loop =
      "a command-line option: vins run --load-map FILE / --save-map FILE keep the loop-closure "
      "map between runs";
  static const std::string rviz = "no ROS visualization";
  static const std::string second = "a second camera; vins-drt is monocular";
  static const std::map<std::string, std::string> keys = {
      {"imu_topic", topic},
      {"image_topic", topic},
      {"image0_topic", topic},
      {"image1_topic", second},
      {"cam1_calib", second},
      {"body_T_cam1", second},
      {"output_path", "vins run --output DIR"},
      {"camera_name", "a name only"},
      {"show_track", "no display; vins run --save-track-images writes the track overlays"},
      {"load_previous_pose_graph", loop},
      {"fast_relocalization",
       "vins-drt's loops correct trajectory_loop.tum, not the sliding window's own estimate"},
      {"pose_graph_save_path", loop},
      {"save_image", "vins-drt keeps no keyframe images between runs"},
      {"visualize_camera_pose", rviz},
      {"multiple_thread", "vins-drt runs one thread, so that runs are bit-identical"},
      {"max_solver_time",
       "vins-drt bounds each solve by solver.max_iterations, so that runs are bit-identical; "
       "--set solver.max_solver_time_s=S trades that for a time bound"},
  };
  return keys;
}

/// A derived value for the report, to 4 significant digits.
std::string rounded(double value) {
  std::ostringstream s;
  s.precision(4);
  s << value;
  return s.str();
}

enum class VinsFormat { kVinsMono, kVinsFusion };

/// Converts a VINS config file and its camera file (the same file for VINS-Mono).
class Importer {
 public:
  Importer(const YamlFile& main, const YamlFile& camera, VinsFormat format)
      : main_(main),
        camera_(camera),
        format_(format),
        out_(format_ == VinsFormat::kVinsFusion ? "VINS-Fusion" : "VINS-Mono") {}

  ImportedConfig run() {
    if (format_ == VinsFormat::kVinsFusion) check_fusion_layout();
    convert_camera();
    convert_extrinsic();
    convert_time();
    convert_tracker();
    convert_solver();
    convert_imu();
    convert_output();
    for (const auto& [key, why] : dropped_keys()) {
      for (const YamlFile* file : files()) {
        if (file->has(key)) note(*file, key, key + ": not converted (" + why + ")");
      }
    }
    return out_.finish(files());
  }

 private:
  void convert(const YamlFile& file, const std::string& key, const std::string& our_key,
               const std::string& value_text, const std::string& remark = "") {
    out_.convert(file, key, our_key, value_text, remark);
  }
  void note(const YamlFile& file, const std::string& key, const std::string& line) {
    out_.note(file, key, line);
  }
  /// A key the VINS file does not give, set to VINS's own default and reported as `line`.
  void set_default(const std::string& our_key, const std::string& line) {
    out_.set_default(our_key, "not in the VINS file: VINS's default", line);
  }

  void check_fusion_layout() {
    if (main_.has("imu")) {
      if (!main_.flag("imu")) {
        main_.fail("imu", "vision-only (imu: 0) is not supported: vins-drt is visual-inertial");
      }
      note(main_, "imu", "imu = 1: visual-inertial, the only mode");
    }
    if (main_.has("num_of_cam")) {
      const int cams = main_.integer("num_of_cam");
      if (cams != 1) {
        main_.fail("num_of_cam", "expected 1, got " + std::to_string(cams) +
                                     ": vins-drt is monocular (set 1 to use cam0 alone)");
      }
      note(main_, "num_of_cam", "num_of_cam = 1: monocular");
    }
    note(main_, "cam0_calib", "cam0_calib = " + camera_.path() + ": the camera keys below");
  }

  void convert_camera() {
    Config& c = out_.config();
    const std::string model = camera_.scalar("model_type");
    note(camera_, "model_type", "model_type = " + model);
    /// Where a camodocal model keeps its four intrinsics and four distortion coefficients.
    struct Layout {
      frontend::DistortionModel model;
      const char* intrinsics_section;
      std::array<const char*, 4> intrinsics;
      const char* distortion_section;
      std::array<const char*, 4> distortion;
      const char* distortion_remark;
    };
    // camodocal's KANNALA_BRANDT: theta_d = theta + k2 theta^3 + k3 theta^5 + k4 theta^7
    // + k5 theta^9, u = mu theta_d cos(phi) + u0: Kalibr's equidistant k1..k4.
    static const std::map<std::string, Layout> layouts = {
        {"PINHOLE",
         {frontend::DistortionModel::kRadialTangential,
          "projection_parameters",
          {"fx", "fy", "cx", "cy"},
          "distortion_parameters",
          {"k1", "k2", "p1", "p2"},
          "k1, k2, p1, p2"}},
        {"KANNALA_BRANDT",
         {frontend::DistortionModel::kEquidistant,
          "projection_parameters",
          {"mu", "mv", "u0", "v0"},
          "projection_parameters",
          {"k2", "k3", "k4", "k5"},
          "k2, k3, k4, k5: equidistant k1..k4"}},
        // camodocal's MEI: the unified model, gamma1 / gamma2 being the focal lengths.
        {"MEI",
         {frontend::DistortionModel::kRadialTangential,
          "projection_parameters",
          {"gamma1", "gamma2", "u0", "v0"},
          "distortion_parameters",
          {"k1", "k2", "p1", "p2"},
          "k1, k2, p1, p2"}},
    };
    if (const auto layout = layouts.find(model); layout != layouts.end()) {
      const Layout& l = layout->second;
      c.camera.distortion_model = l.model;
      c.camera.intrinsics = vector4(camera_, l.intrinsics_section, l.intrinsics);
      c.camera.distortion = vector4(camera_, l.distortion_section, l.distortion);
      const std::string names = std::string(l.intrinsics[0]) + ", " + l.intrinsics[1] + ", " +
                                l.intrinsics[2] + ", " + l.intrinsics[3];
      convert(camera_, l.intrinsics_section, "camera.intrinsics", list_text(c.camera.intrinsics),
              names);
      convert(camera_, l.distortion_section, "camera.distortion", list_text(c.camera.distortion),
              l.distortion_remark);
      if (model == "MEI") {
        c.camera.projection = frontend::ProjectionModel::kOmni;
        c.camera.xi = camera_.number("mirror_parameters.xi");
        convert(camera_, "mirror_parameters.xi", "camera.xi", shortest_text(c.camera.xi),
                "camera.model omni");
        out_.write_key("camera.model", "model_type MEI");
      }
    } else if (model == "SCARAMUZZA") {
      camera_.fail("model_type",
                   "SCARAMUZZA is not supported: vins-drt has PINHOLE, KANNALA_BRANDT and MEI "
                   "cameras; calibrate with one of them");
    } else {
      camera_.fail("model_type", "expected PINHOLE, KANNALA_BRANDT or MEI, got '" + model + "'");
    }
    out_.write_key("camera.distortion_model", "model_type");
    c.camera.width = image_size("image_width");
    c.camera.height = image_size("image_height");
  }

  /// The image width or height: the camera file's, which a VINS-Fusion config may repeat.
  int image_size(const std::string& key) {
    const YamlFile& file = camera_.has(key) ? camera_ : main_;
    const int size = file.integer(key);
    if (&file != &main_ && main_.has(key)) {
      const int repeated = main_.integer(key);
      if (repeated != size) {
        main_.fail(key, std::to_string(repeated) + " differs from the camera file's " +
                            std::to_string(size) + " (" + camera_.where(key) + ")");
      }
      note(main_, key, key + " = " + std::to_string(repeated) + ": as in the camera file");
    }
    convert(file, key, key == "image_width" ? "camera.width" : "camera.height",
            std::to_string(size));
    return size;
  }

  void convert_extrinsic() {
    auto& calib = out_.config().estimator.calibration;
    const int mode = main_.integer("estimate_extrinsic");
    if (mode < 0 || mode > 2) {
      main_.fail("estimate_extrinsic", "expected 0, 1 or 2, got " + std::to_string(mode));
    }
    calib.extrinsic = mode == 0   ? estimator::ExtrinsicMode::kFixed
                      : mode == 1 ? estimator::ExtrinsicMode::kRefine
                                  : estimator::ExtrinsicMode::kCalibrate;
    convert(main_, "estimate_extrinsic", "calibration.extrinsic", std::to_string(mode),
            mode == 0 ? "fixed" : (mode == 1 ? "refine" : "calibrate"));

    const std::string key =
        format_ == VinsFormat::kVinsFusion ? "body_T_cam0" : "extrinsicRotation";
    const bool given = format_ == VinsFormat::kVinsFusion
                           ? main_.has(key)
                           : main_.has(key) || main_.has("extrinsicTranslation");
    if (!given && mode == 2) {
      set_default("camera.T_b_c",
                  "camera.T_b_c = identity (estimate_extrinsic 2 without an extrinsic: the "
                  "hand-eye calibration starts from identity and zero translation, as in VINS)");
      return;
    }
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    if (format_ == VinsFormat::kVinsFusion) {
      m = main_.opencv_matrix(key, 4, 4);
    } else {
      m.topLeftCorner<3, 3>() = main_.opencv_matrix("extrinsicRotation", 3, 3);
      m.topRightCorner<3, 1>() = main_.opencv_matrix("extrinsicTranslation", 3, 1);
    }
    if (const std::string problem = pose_problem(m); !problem.empty()) {
      // VINS-Mono's two keys: the one holding the part that is wrong.
      const bool translation = problem.rfind("the translation", 0) == 0;
      main_.fail(format_ == VinsFormat::kVinsMono && translation ? "extrinsicTranslation" : key,
                 problem);
    }
    out_.config().T_b_c = pose_from_matrix(m);
    if (format_ == VinsFormat::kVinsFusion) {
      convert(main_, key, "camera.T_b_c", "4x4", "camera pose in the body frame");
    } else {
      convert(main_, "extrinsicRotation", "camera.T_b_c", "3x3", "R_b_c: rotation part");
      convert(main_, "extrinsicTranslation", "camera.T_b_c", "3x1", "t_b_c: translation part");
      out_.write_key("camera.T_b_c", "extrinsicRotation, extrinsicTranslation");
    }
  }

  void convert_time() {
    auto& calib = out_.config().estimator.calibration;
    if (main_.has("estimate_td")) {
      const bool estimate = main_.flag("estimate_td");
      calib.time_offset =
          estimate ? estimator::TimeOffsetMode::kEstimate : estimator::TimeOffsetMode::kFixed;
      convert(main_, "estimate_td", "calibration.time_offset", estimate ? "1" : "0",
              estimate ? "estimate" : "fixed");
    } else {
      set_default("calibration.time_offset",
                  "calibration.time_offset = fixed (no estimate_td, as in VINS)");
    }
    if (main_.has("td")) {
      calib.time_offset_s = main_.number("td");
      convert(main_, "td", "calibration.time_offset_s", shortest_text(calib.time_offset_s),
              "same sign: image stamp + td = IMU time");
    } else {
      set_default("calibration.time_offset_s", "calibration.time_offset_s = 0 (no td, as in VINS)");
    }
    const bool rolling = main_.has("rolling_shutter") && main_.flag("rolling_shutter");
    if (main_.has("rolling_shutter")) {
      note(main_, "rolling_shutter",
           std::string("rolling_shutter = ") + (rolling ? "1" : "0") +
               (rolling ? ": readout from rolling_shutter_tr" : ": a global shutter"));
    }
    if (rolling) {
      calib.rolling_shutter_readout_s = main_.number("rolling_shutter_tr");
      convert(main_, "rolling_shutter_tr", "calibration.rolling_shutter_readout_s",
              shortest_text(calib.rolling_shutter_readout_s));
    } else {
      calib.rolling_shutter_readout_s = 0.0;
      out_.write_key("calibration.rolling_shutter_readout_s", "global shutter");
      if (main_.has("rolling_shutter_tr")) {
        note(main_, "rolling_shutter_tr",
             "rolling_shutter_tr: not converted (rolling_shutter is not 1: a global shutter)");
      }
    }
  }

  void convert_tracker() {
    auto& t = out_.config().tracker;
    if (main_.has("max_cnt")) {
      t.max_features = main_.integer("max_cnt");
      convert(main_, "max_cnt", "tracker.max_features", std::to_string(t.max_features));
    }
    optional_number("min_dist", "tracker.min_distance_px", t.min_distance_px);
    optional_number("freq", "tracker.publish_rate_hz", t.publish_rate_hz);
    rescaled("F_threshold", "tracker.ransac_threshold_px", t.ransac_threshold_px);
    if (main_.has("equalize")) {
      t.equalize = main_.flag("equalize");
      convert(main_, "equalize", "tracker.equalize", t.equalize ? "1" : "0");
    }
    if (main_.has("flow_back")) {
      const bool on = main_.flag("flow_back");
      if (!on) t.forward_backward_px = 0.0;
      convert(main_, "flow_back", "tracker.forward_backward_px", on ? "1" : "0",
              on ? "the forward-backward check at its default " +
                       shortest_text(t.forward_backward_px) + " px"
                 : "0: no forward-backward check");
    }
    if (main_.has("fisheye")) convert_fisheye_mask();
  }

  /// fisheye = 1: VINS-Mono masks the image with its package's config/fisheye_mask.jpg (black
  /// pixels ignored), which sits beside the dataset's config folder or in it.
  void convert_fisheye_mask() {
    if (!main_.flag("fisheye")) {
      note(main_, "fisheye", "fisheye = 0: no mask, as the vins-drt default");
      return;
    }
    namespace fs = std::filesystem;
    const fs::path folder = fs::absolute(fs::path(main_.path())).parent_path();
    for (const fs::path& candidate :
         {folder / "fisheye_mask.jpg", folder.parent_path() / "fisheye_mask.jpg"}) {
      std::error_code ec;
      if (!fs::is_regular_file(candidate, ec)) continue;
      TrackerMask& mask = out_.config().tracker_mask;
      mask.file = candidate.lexically_normal().string();
      mask.ignores = MaskIgnores::kBlack;
      convert(main_, "fisheye", "tracker.mask", "1", "VINS-Mono's mask " + mask.file);
      out_.write_key("tracker.mask_ignores", "fisheye = 1: VINS-Mono's masks ignore black");
      return;
    }
    note(main_, "fisheye",
         "fisheye = 1: not converted: VINS-Mono's mask config/fisheye_mask.jpg is neither beside "
         "this file nor in its parent folder; set tracker.mask to it with tracker.mask_ignores: "
         "black");
  }

  void convert_solver() {
    auto& e = out_.config().estimator;
    if (main_.has("max_num_iterations")) {
      e.solver.max_iterations = main_.integer("max_num_iterations");
      convert(main_, "max_num_iterations", "solver.max_iterations",
              std::to_string(e.solver.max_iterations));
    }
    rescaled("keyframe_parallax", "window.keyframe_parallax_px", e.window.keyframe_parallax_px);
  }

  /// A VINS threshold in pixels of its virtual 460 px camera, in the camera's own pixels.
  void rescaled(const std::string& key, const std::string& our_key, double& value) {
    if (!main_.has(key)) return;
    const double vins = main_.number(key);
    // The camera's pixels per unit of the normalized plane (omni: fx / (1 + xi)).
    const double focal = out_.config().camera.intrinsics[0] * out_.config().camera.image_scale();
    value = vins * focal / kVinsFocalLength;
    convert(main_, key, our_key, shortest_text(vins),
            "VINS counts it at a 460 px focal length, vins-drt at the camera's " +
                shortest_text(focal) + " px: " + rounded(value) + " px");
  }

  void convert_imu() {
    auto& imu = out_.config().imu;
    const std::string density = "as a continuous-time density, see config/README.md";
    imu.acc_n = main_.number("acc_n");
    imu.gyr_n = main_.number("gyr_n");
    imu.acc_w = main_.number("acc_w");
    imu.gyr_w = main_.number("gyr_w");
    convert(main_, "acc_n", "imu.acc_n", shortest_text(imu.acc_n), density);
    convert(main_, "gyr_n", "imu.gyr_n", shortest_text(imu.gyr_n), density);
    convert(main_, "acc_w", "imu.acc_w", shortest_text(imu.acc_w), density);
    convert(main_, "gyr_w", "imu.gyr_w", shortest_text(imu.gyr_w), density);
    optional_number("g_norm", "imu.g_norm", imu.g_norm);
  }

  void convert_output() {
    if (main_.has("loop_closure")) {
      auto& loop = out_.config().loop;
      loop.enable = main_.flag("loop_closure");
      convert(main_, "loop_closure", "loop.enable", loop.enable ? "1" : "0",
              loop.enable ? "trajectory_loop.tum and keyframes_loop.tum: the pose graph's poses"
                          : "odometry only");
    }
    if (!main_.has("visualize_imu_forward")) return;
    auto& output = out_.config().output;
    output.write_imu_rate = main_.flag("visualize_imu_forward");
    convert(main_, "visualize_imu_forward", "output.write_imu_rate",
            output.write_imu_rate ? "1" : "0",
            output.write_imu_rate ? "trajectory_imu.tum: the estimate at every IMU sample"
                                  : "frame-rate trajectory only");
  }

  void optional_number(const std::string& key, const std::string& our_key, double& value,
                       const std::string& remark = "") {
    if (!main_.has(key)) return;
    value = main_.number(key);
    convert(main_, key, our_key, shortest_text(value), remark);
  }

  Eigen::Vector4d vector4(const YamlFile& file, const std::string& section,
                          const std::array<const char*, 4>& names) const {
    Eigen::Vector4d v;
    for (int i = 0; i < 4; ++i)
      v[i] = file.number(section + "." + names[static_cast<std::size_t>(i)]);
    return v;
  }

  /// The config file, then the camera file when it is another one.
  std::vector<const YamlFile*> files() const {
    if (&camera_ == &main_) return {&main_};
    return {&main_, &camera_};
  }

  const YamlFile& main_;
  const YamlFile& camera_;
  VinsFormat format_;
  ImportBuilder out_;
};

}  // namespace

ImportedConfig import_vins_config(const std::string& path) {
  const YamlFile main(path);
  for (const char* kalibr_key : {"cam0", "imu0"}) {
    if (!main.has(kalibr_key) || main.has("model_type")) continue;
    main.fail(kalibr_key,
              "a Kalibr file, not a VINS config: use --kalibr-camchain and --kalibr-imu");
  }
  const bool fusion = main.has("cam0_calib") || main.has("body_T_cam0") || main.has("num_of_cam");
  if (!fusion) {
    return Importer(main, main, VinsFormat::kVinsMono).run();
  }
  const std::string calib = main.scalar("cam0_calib");
  const std::filesystem::path camera_path =
      std::filesystem::path(path).parent_path() / std::filesystem::path(calib);
  if (!std::filesystem::exists(camera_path)) {
    main.fail("cam0_calib", "the camera file " + camera_path.string() + " does not exist");
  }
  const YamlFile camera(camera_path.string());
  return Importer(main, camera, VinsFormat::kVinsFusion).run();
}

}  // namespace vins::config
