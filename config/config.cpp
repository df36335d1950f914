#include "config/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include "config/config_error.h"
#include "config/yaml_source.h"
#include "datasets/input_error.h"

namespace vins::config {

namespace {

namespace fs = std::filesystem;

constexpr const char* kFromDataset = "from_dataset";

/// Binds every config key to its field. The same table drives reading, writing and docs.
class KeyVisitor {
 public:
  virtual ~KeyVisitor() = default;
  virtual void number(const std::string& key, double& value) = 0;
  virtual void integer(const std::string& key, int& value) = 0;
  virtual void boolean(const std::string& key, bool& value) = 0;
  virtual void choice(const std::string& key, int& value,
                      const std::vector<std::string>& names) = 0;
  /// The first `count` entries of a 4-vector (the rest are held as zero).
  virtual void vector4(const std::string& key, Eigen::Vector4d& value, std::size_t count) = 0;
  virtual void pose(const std::string& key, Eigen::Isometry3d& value) = 0;
  virtual void string_list(const std::string& key, std::vector<std::string>& value,
                           const std::vector<std::string>& allowed) = 0;
  /// A file: read relative to the config file's folder (a --set value: to the working
  /// folder), kept absolute; empty: none.
  virtual void file(const std::string& key, std::string& value) = 0;
};

template <class Enum>
void enum_choice(KeyVisitor& v, const std::string& key, Enum& value,
                 const std::vector<std::string>& names) {
  int index = static_cast<int>(value);
  v.choice(key, index, names);
  value = static_cast<Enum>(index);
}

/// The camera section (only when the calibration comes from the config).
void visit_camera(KeyVisitor& v, Config& c) {
  v.integer("camera.width", c.camera.width);
  v.integer("camera.height", c.camera.height);
  enum_choice(v, "camera.model", c.camera.projection, {"pinhole", "omni", "ds", "eucm"});
  v.number("camera.xi", c.camera.xi);
  v.number("camera.alpha", c.camera.alpha);
  v.number("camera.beta", c.camera.beta);
  enum_choice(v, "camera.distortion_model", c.camera.distortion_model,
              {"radial-tangential", "equidistant", "fov"});
  v.vector4("camera.intrinsics", c.camera.intrinsics, 4);
  // The fov model has one coefficient, w.
  v.vector4("camera.distortion", c.camera.distortion,
            c.camera.distortion_model == frontend::DistortionModel::kFov ? 1 : 4);
  v.pose("camera.T_b_c", c.T_b_c);
}

/// Every key except the camera section.
void visit_modules(KeyVisitor& v, Config& c) {
  v.number("imu.acc_n", c.imu.acc_n);
  v.number("imu.gyr_n", c.imu.gyr_n);
  v.number("imu.acc_w", c.imu.acc_w);
  v.number("imu.gyr_w", c.imu.gyr_w);
  v.number("imu.g_norm", c.imu.g_norm);
  v.number("imu.max_gap_s", c.imu_max_gap_s);

  auto& t = c.tracker;
  v.integer("tracker.max_features", t.max_features);
  v.number("tracker.min_distance_px", t.min_distance_px);
  v.number("tracker.ransac_threshold_px", t.ransac_threshold_px);
  v.boolean("tracker.equalize", t.equalize);
  v.number("tracker.publish_rate_hz", t.publish_rate_hz);
  v.integer("tracker.pyramid_levels", t.pyramid_levels);
  v.integer("tracker.window_px", t.window_px);
  v.integer("tracker.coarse_window_px", t.coarse_window_px);
  v.number("tracker.forward_backward_px", t.forward_backward_px);
  v.number("tracker.corner_quality", t.corner_quality);
  v.integer("tracker.corner_block_px", t.corner_block_px);
  v.number("tracker.border_px", t.border_px);
  v.number("tracker.clahe_clip_limit", t.clahe_clip_limit);
  v.integer("tracker.clahe_tiles", t.clahe_tiles);
  v.integer("tracker.lk_max_iterations", t.lk_max_iterations);
  v.number("tracker.lk_epsilon_px", t.lk_epsilon_px);
  v.boolean("tracker.affine_refinement", t.affine_refinement);
  v.integer("tracker.refine_window_px", t.refine_window_px);
  v.boolean("tracker.refine_checkerboard", t.refine_checkerboard);
  v.integer("tracker.refine_max_iterations", t.refine_max_iterations);
  v.number("tracker.refine_epsilon_px", t.refine_epsilon_px);
  v.number("tracker.refine_max_correction_px", t.refine_max_correction_px);
  v.boolean("tracker.refine_drop_failed", t.refine_drop_failed);
  v.number("tracker.ransac_confidence", t.ransac_confidence);
  v.boolean("tracker.gyro_prediction", t.gyro_prediction);
  v.file("tracker.mask", c.tracker_mask.file);
  enum_choice(v, "tracker.mask_ignores", c.tracker_mask.ignores, {"unset", "black", "white"});

  auto& e = c.estimator;
  v.integer("window.window_size", e.window.window_size);
  v.number("window.keyframe_parallax_px", e.window.keyframe_parallax_px);
  v.integer("window.min_tracked_for_keyframe", e.window.min_tracked_for_keyframe);
  v.integer("solver.max_iterations", e.solver.max_iterations);
  v.number("solver.function_tolerance", e.solver.function_tolerance);
  v.number("solver.max_solver_time_s", e.solver.max_solver_time_s);
  int loss = e.solver.robust_loss == "huber" ? 0 : (e.solver.robust_loss == "cauchy" ? 1 : 2);
  v.choice("solver.robust_loss", loss, {"huber", "cauchy", "none"});
  e.solver.robust_loss = loss == 0 ? "huber" : (loss == 1 ? "cauchy" : "none");
  v.number("solver.robust_loss_scale_px", e.solver.robust_loss_scale_px);
  v.number("solver.pixel_sigma", e.solver.pixel_sigma);
  v.number("solver.outlier_reprojection_px", e.solver.outlier_reprojection_px);
  v.number("solver.repropagate_acc_bias_change", e.solver.repropagate_acc_bias_change);
  v.number("solver.repropagate_gyr_bias_change", e.solver.repropagate_gyr_bias_change);
  v.boolean("solver.sparse_schur", e.solver.sparse_schur);
  v.number("solver.init_acc_bias_sigma", e.solver.init_acc_bias_sigma);
  v.integer("triangulation.min_observations", e.triangulation.min_observations);
  v.number("triangulation.min_depth_m", e.triangulation.min_depth_m);
  v.number("triangulation.max_depth_m", e.triangulation.max_depth_m);
  v.number("triangulation.min_ray_angle_deg", e.triangulation.min_ray_angle_deg);
  v.integer("failure.min_tracked_features", e.failure.min_tracked_features);
  v.number("failure.max_feature_starvation_s", e.failure.max_feature_starvation_s);
  v.number("failure.max_acc_bias", e.failure.max_acc_bias);
  v.number("failure.max_gyr_bias", e.failure.max_gyr_bias);
  v.number("failure.max_position_jump_m", e.failure.max_position_jump_m);
  v.number("failure.max_rotation_jump_deg", e.failure.max_rotation_jump_deg);
  v.boolean("failure.continue_after_reset", e.failure.continue_after_reset);
  v.number("failure.max_bridge_s", e.failure.max_bridge_s);
  v.number("failure.max_bridge_velocity_error", e.failure.max_bridge_velocity_error);
  enum_choice(v, "calibration.extrinsic", e.calibration.extrinsic,
              {"fixed", "refine", "calibrate"});
  enum_choice(v, "calibration.time_offset", e.calibration.time_offset, {"fixed", "estimate"});
  v.number("calibration.time_offset_s", e.calibration.time_offset_s);
  v.number("calibration.rolling_shutter_readout_s", e.calibration.rolling_shutter_readout_s);
  v.number("calibration.extrinsic_prior_rotation_deg", e.calibration.extrinsic_prior_rotation_deg);
  v.number("calibration.extrinsic_prior_translation_m",
           e.calibration.extrinsic_prior_translation_m);
  v.number("calibration.extrinsic_first_window_ratio", e.calibration.extrinsic_first_window_ratio);
  v.number("calibration.time_offset_range_s", e.calibration.time_offset_range_s);
  v.number("calibration.time_offset_recut_s", e.calibration.time_offset_recut_s);
  v.number("calibration.time_offset_release_sigma_s", e.calibration.time_offset_release_sigma_s);
  v.number("calibration.uncertainty_interval_s", e.calibration.uncertainty_interval_s);
  v.number("calibration.settle_window_s", e.calibration.settle_window_s);
  v.number("calibration.settle_rotation_deg", e.calibration.settle_rotation_deg);
  v.number("calibration.settle_translation_m", e.calibration.settle_translation_m);
  v.number("calibration.settle_time_offset_s", e.calibration.settle_time_offset_s);
  v.integer("calibration.hand_eye_pair_depth", e.calibration.hand_eye_pair_depth);

  auto& i = c.initializer;
  enum_choice(v, "initializer.method", i.method, {"drt_tight", "drt_loose", "sfm"});
  v.integer("initializer.window_keyframes", i.window_keyframes);
  v.number("initializer.keyframe_interval_s", i.keyframe_interval_s);
  v.integer("initializer.max_window_stride", i.max_window_stride);
  v.number("initializer.min_excitation", i.min_excitation);
  v.integer("initializer.min_features", i.min_features);
  v.number("initializer.max_gravity_error", i.max_gravity_error);
  v.integer("initializer.min_pair_features", i.min_pair_features);
  v.number("initializer.gyro_robust_scale", i.gyro_robust_scale);
  v.integer("initializer.gyro_max_iterations", i.gyro_max_iterations);
  v.number("initializer.max_gyro_bias", i.max_gyro_bias);
  v.number("initializer.min_feature_angle_deg", i.min_feature_angle_deg);
  v.number("initializer.max_speed", i.max_speed);
  v.number("initializer.sfm_min_parallax_deg", i.sfm_min_parallax_deg);
  v.integer("initializer.sfm_min_correspondences", i.sfm_min_correspondences);
  v.integer("initializer.sfm_ba_iterations", i.sfm_ba_iterations);
  v.number("initializer.sfm_ransac_threshold", i.sfm_ransac_threshold);
  v.boolean("initializer.estimate_acc_bias", i.estimate_acc_bias);
  v.number("initializer.acc_bias_prior", i.acc_bias_prior);
  v.boolean("initializer.check_observability", i.check_observability);
  v.number("initializer.acc_bias_bound", i.acc_bias_bound);
  v.number("initializer.max_predicted_scale_error", i.max_predicted_scale_error);
  v.number("initializer.max_predicted_gravity_deg", i.max_predicted_gravity_deg);

  auto& l = c.loop;
  v.boolean("loop.enable", l.enable);
  v.number("loop.min_gap_s", l.min_gap_s);
  v.number("loop.search_radius_m", l.search_radius_m);
  v.number("loop.max_view_angle_deg", l.max_view_angle_deg);
  v.integer("loop.max_candidates", l.max_candidates);
  v.integer("loop.orb_features", l.orb_features);
  v.number("loop.match_radius_px", l.match_radius_px);
  v.integer("loop.max_hamming", l.max_hamming);
  v.number("loop.ratio_test", l.ratio_test);
  v.integer("loop.min_inliers", l.min_inliers);
  v.number("loop.ransac_threshold_px", l.ransac_threshold_px);
  v.number("loop.min_interval_s", l.min_interval_s);
  v.integer("loop.vocabulary_keyframes", l.vocabulary_keyframes);
  v.number("loop.min_appearance_score", l.min_appearance_score);
  v.integer("loop.merge_loops", l.merge_loops);
  v.integer("loop.odometry_neighbors", l.graph.odometry_neighbors);
  v.number("loop.odometry_sigma_m", l.graph.odometry_sigma_m);
  v.number("loop.odometry_sigma_rad", l.graph.odometry_sigma_rad);
  v.number("loop.loop_sigma_m", l.graph.loop_sigma_m);
  v.number("loop.loop_sigma_rad", l.graph.loop_sigma_rad);
  v.number("loop.loop_sigma_per_m", l.graph.loop_sigma_per_m);
  v.number("loop.loop_huber", l.graph.loop_huber);
  v.number("loop.gap_sigma_m", l.graph.gap_sigma_m);
  v.number("loop.gap_sigma_rad", l.graph.gap_sigma_rad);
  v.integer("loop.max_iterations", l.graph.max_iterations);

  std::vector<std::string> formats;
  if (c.output.write_tum) formats.push_back("tum");
  if (c.output.write_csv) formats.push_back("csv");
  v.string_list("output.formats", formats, {"tum", "csv"});
  c.output.write_tum = std::find(formats.begin(), formats.end(), "tum") != formats.end();
  c.output.write_csv = std::find(formats.begin(), formats.end(), "csv") != formats.end();
  v.boolean("output.write_plot", c.output.write_plot);
  v.boolean("output.write_imu_rate", c.output.write_imu_rate);
  v.boolean("output.write_landmarks", c.output.write_landmarks);
  v.boolean("output.write_smoothed", c.output.write_smoothed);
  v.boolean("output.write_covariance", c.output.write_covariance);
}

/// Keys that must be present in every config file (no default fits every rig).
const std::set<std::string>& required_keys() {
  static const std::set<std::string> keys = {"imu.acc_n", "imu.gyr_n", "imu.acc_w", "imu.gyr_w"};
  return keys;
}

/// Reads values from the flattened YAML tree, with strict types.
class Reader : public KeyVisitor {
 public:
  Reader(const std::string& file, std::map<std::string, Leaf>& leaves)
      : file_(file), leaves_(leaves) {}

  void number(const std::string& key, double& value) override {
    if (const Leaf* leaf = take(key)) value = as_number(*leaf, key);
  }
  void integer(const std::string& key, int& value) override {
    const Leaf* leaf = take(key);
    if (!leaf) return;
    const double d = as_number(*leaf, key);
    if (d != std::floor(d) || std::abs(d) > 1e9) {
      fail(*leaf, key, "expected an integer, got '" + leaf->node.Scalar() + "'");
    }
    value = static_cast<int>(d);
  }
  void boolean(const std::string& key, bool& value) override {
    const Leaf* leaf = take(key);
    if (!leaf) return;
    const std::string s = unquoted(*leaf, key, "true or false");
    if (s == "true") {
      value = true;
    } else if (s == "false") {
      value = false;
    } else {
      fail(*leaf, key, "expected true or false, got '" + s + "'");
    }
  }
  void choice(const std::string& key, int& value, const std::vector<std::string>& names) override {
    const Leaf* leaf = take(key);
    if (!leaf) return;
    const std::string s = scalar(*leaf, key);
    const auto it = std::find(names.begin(), names.end(), s);
    if (it == names.end()) {
      fail(*leaf, key, "expected one of " + join(names) + ", got '" + s + "'");
    }
    value = static_cast<int>(it - names.begin());
  }
  void vector4(const std::string& key, Eigen::Vector4d& value, std::size_t count) override {
    const Leaf* leaf = take(key);
    if (!leaf) return;
    const std::vector<double> v = as_numbers(*leaf, key, count);
    value.setZero();
    for (std::size_t i = 0; i < count; ++i) value[static_cast<int>(i)] = v[i];
  }
  void pose(const std::string& key, Eigen::Isometry3d& value) override {
    const Leaf* leaf = take(key);
    if (!leaf) return;
    const std::vector<double> v = as_numbers(*leaf, key, 16);
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) m(r, c) = v[4 * r + c];
    }
    if (const std::string problem = pose_problem(m); !problem.empty()) fail(*leaf, key, problem);
    value = pose_from_matrix(m);
  }
  void string_list(const std::string& key, std::vector<std::string>& value,
                   const std::vector<std::string>& allowed) override {
    const Leaf* leaf = take(key);
    if (!leaf) return;
    if (!leaf->node.IsSequence()) fail(*leaf, key, "expected a list such as [tum, csv]");
    value.clear();
    for (const auto& item : leaf->node) {
      const std::string s = item.IsScalar() ? item.Scalar() : "";
      if (std::find(allowed.begin(), allowed.end(), s) == allowed.end()) {
        fail(*leaf, key, "unknown entry '" + s + "' (allowed: " + join(allowed) + ")");
      }
      if (std::find(value.begin(), value.end(), s) != value.end()) {
        fail(*leaf, key, "'" + s + "' is listed twice");
      }
      value.push_back(s);
    }
  }
  void file(const std::string& key, std::string& value) override {
    const Leaf* leaf = take(key);
    if (!leaf) return;
    const std::string s = scalar(*leaf, key);
    if (s.empty()) {
      value.clear();
      return;
    }
    std::error_code ec;
    fs::path p(s);
    if (p.is_relative() && leaf->origin != "--set") p = fs::path(leaf->origin).parent_path() / p;
    p = fs::absolute(p, ec).lexically_normal();
    if (!ec && fs::is_directory(p, ec)) fail(*leaf, key, p.string() + " is a folder, not a file");
    if (!ec && fs::exists(p, ec) && !fs::is_regular_file(p, ec))
      fail(*leaf, key, p.string() + " is not a regular file");
    if (ec || !fs::is_regular_file(p, ec)) fail(*leaf, key, "no such file: " + p.string());
    value = p.string();
  }

 private:
  const Leaf* take(const std::string& key) {
    const auto it = leaves_.find(key);
    if (it == leaves_.end()) {
      if (required_keys().count(key)) {
        throw ConfigError(file_, key, "missing required key");
      }
      return nullptr;
    }
    taken_.push_back(it->second);
    leaves_.erase(it);
    return &taken_.back();
  }
  [[noreturn]] void fail(const Leaf& leaf, const std::string& key, const std::string& msg) const {
    throw ConfigError(leaf.origin, describe(leaf, key), msg);
  }
  std::string scalar(const Leaf& leaf, const std::string& key) const {
    if (!leaf.node.IsScalar()) fail(leaf, key, "expected a single value");
    return leaf.node.Scalar();
  }
  double parse_number(const Leaf& leaf, const std::string& key, const std::string& s) const {
    std::string why;
    if (const std::optional<double> d = parse_finite_number(s, &why)) return *d;
    fail(leaf, key, why);
  }
  double as_number(const Leaf& leaf, const std::string& key) const {
    return parse_number(leaf, key, unquoted(leaf, key, "a number"));
  }
  /// The scalar of a plain (unquoted) value: "150" in quotes is a string, not a number.
  std::string unquoted(const Leaf& leaf, const std::string& key, const std::string& what) const {
    const std::string s = scalar(leaf, key);
    if (leaf.node.Tag() == "!")
      fail(leaf, key, "expected " + what + ", got the string \"" + s + "\"");
    return s;
  }
  std::vector<double> as_numbers(const Leaf& leaf, const std::string& key, std::size_t n) const {
    if (!leaf.node.IsSequence() || leaf.node.size() != n) {
      fail(leaf, key,
           "expected a list of " + std::to_string(n) + (n == 1 ? " number" : " numbers"));
    }
    std::vector<double> out;
    for (const auto& item : leaf.node) {
      if (!item.IsScalar()) fail(leaf, key, "expected a list of numbers");
      out.push_back(parse_number(leaf, key, item.Scalar()));
    }
    return out;
  }
  static std::string join(const std::vector<std::string>& names) {
    std::string s;
    for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
    return s;
  }

  std::string file_;
  std::map<std::string, Leaf>& leaves_;
  std::vector<Leaf> taken_;
};

/// Writes values in YAML, one block per section.
class Writer : public KeyVisitor {
 public:
  /// Writes only the keys of `keys`, each followed by its comment (when not empty); every key
  /// when `keys` is empty.
  explicit Writer(std::map<std::string, std::string> keys) : keys_(std::move(keys)) {}

  void number(const std::string& key, double& value) override { emit(key, shortest_text(value)); }
  void integer(const std::string& key, int& value) override { emit(key, std::to_string(value)); }
  void boolean(const std::string& key, bool& value) override {
    emit(key, value ? "true" : "false");
  }
  void choice(const std::string& key, int& value, const std::vector<std::string>& names) override {
    emit(key, names.at(static_cast<std::size_t>(value)));
  }
  void vector4(const std::string& key, Eigen::Vector4d& value, std::size_t count) override {
    emit(key, list(value.data(), static_cast<int>(count)));
  }
  void pose(const std::string& key, Eigen::Isometry3d& value) override {
    // One matrix row per line, aligned under the first.
    const Eigen::Matrix4d m = value.matrix();
    const std::string indent(key.size() - key.find('.') + 4, ' ');
    std::string s = "[";
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) s += shortest_text(m(r, c)) + (c < 3 ? ", " : "");
      s += r < 3 ? ",\n" + indent : "]";
    }
    emit(key, s);
  }
  void string_list(const std::string& key, std::vector<std::string>& value,
                   const std::vector<std::string>& /*allowed*/) override {
    std::string s = "[";
    for (std::size_t i = 0; i < value.size(); ++i) s += (i ? ", " : "") + value[i];
    emit(key, s + "]");
  }
  void file(const std::string& key, std::string& value) override {
    // Double-quoted, so that any file name reads back as the same string.
    std::string s;
    for (const char ch : value) {
      if (ch == '"' || ch == '\\') s += '\\';
      s += ch;
    }
    emit(key, "\"" + datasets::printable(s) + "\"");
  }
  void raw(const std::string& line) { out_ << line << '\n'; }
  /// `key` is not written.
  void skip(const std::string& key) { skipped_.insert(key); }
  std::string text() const { return out_.str(); }

 private:
  static std::string list(const double* v, int n) {
    std::string s = "[";
    for (int i = 0; i < n; ++i) s += (i ? ", " : "") + shortest_text(v[i]);
    return s + "]";
  }
  void emit(const std::string& key, const std::string& value) {
    if (skipped_.count(key)) return;
    const auto selected = keys_.find(key);
    if (!keys_.empty() && selected == keys_.end()) return;
    const auto dot = key.find('.');
    const std::string section = key.substr(0, dot);
    if (section != section_) {
      out_ << section << ":\n";
      section_ = section;
    }
    out_ << "  " << key.substr(dot + 1) << ": " << value;
    if (selected != keys_.end() && !selected->second.empty()) out_ << "  # " << selected->second;
    out_ << '\n';
  }
  std::map<std::string, std::string> keys_;
  std::set<std::string> skipped_;
  std::ostringstream out_;
  std::string section_;
};

/// Collects every key name.
class KeyLister : public KeyVisitor {
 public:
  void number(const std::string& k, double&) override { keys.push_back(k); }
  void integer(const std::string& k, int&) override { keys.push_back(k); }
  void boolean(const std::string& k, bool&) override { keys.push_back(k); }
  void choice(const std::string& k, int&, const std::vector<std::string>&) override {
    keys.push_back(k);
  }
  void vector4(const std::string& k, Eigen::Vector4d&, std::size_t) override { keys.push_back(k); }
  void pose(const std::string& k, Eigen::Isometry3d&) override { keys.push_back(k); }
  void string_list(const std::string& k, std::vector<std::string>&,
                   const std::vector<std::string>&) override {
    keys.push_back(k);
  }
  void file(const std::string& k, std::string&) override {
    keys.push_back(k);
    file_keys.insert(k);
  }
  std::vector<std::string> keys;
  std::set<std::string> file_keys;  ///< the keys that name a file
};

/// Levenshtein distance, for "did you mean" hints on unknown keys.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

/// An error about a read value, naming where it came from: its file and line, or --set. A key
/// given nowhere (a default) names the config file.
ConfigError value_error(const std::string& file, const std::map<std::string, Leaf>& given,
                        const std::string& key, const std::string& message) {
  const auto leaf = given.find(key);
  if (leaf == given.end()) return ConfigError(file, key, message);
  return ConfigError(leaf->second.origin, describe(leaf->second, key), message);
}

/// The first of a module's validation errors ("field message") as a key and its message.
std::optional<KeyProblem> module_problem(const std::string& section,
                                         const std::vector<std::string>& errors) {
  if (errors.empty()) return std::nullopt;
  const std::string& msg = errors.front();
  const std::string field = msg.substr(0, msg.find(' '));
  return KeyProblem{section.empty() ? field : section + "." + field, msg.substr(msg.find(' ') + 1)};
}

/// The keys whose value is a file name.
const std::set<std::string>& file_keys() {
  static const std::set<std::string> keys = [] {
    Config c;
    KeyLister lister;
    visit_modules(lister, c);
    return lister.file_keys;
  }();
  return keys;
}

}  // namespace

std::string method_name(initial::InitMethod method) {
  switch (method) {
    case initial::InitMethod::kDrtTight:
      return "drt_tight";
    case initial::InitMethod::kDrtLoose:
      return "drt_loose";
    case initial::InitMethod::kSfm:
      return "sfm";
  }
  return "unknown";
}

std::string mask_ignores_name(MaskIgnores ignores) {
  switch (ignores) {
    case MaskIgnores::kUnset:
      return "unset";
    case MaskIgnores::kBlack:
      return "black";
    case MaskIgnores::kWhite:
      return "white";
  }
  return "unknown";
}

std::vector<std::string> known_keys() {
  Config c;
  KeyLister lister;
  lister.keys.push_back("camera");
  visit_camera(lister, c);
  visit_modules(lister, c);
  return lister.keys;
}

Config load_config(const std::string& path, const std::vector<std::string>& overrides) {
  const YAML::Node root = load_yaml_file(path);
  if (!root.IsMap()) {
    throw ConfigError(path, "", "the top level must be a map of sections");
  }
  std::map<std::string, Leaf> leaves;
  flatten(root, "", path, leaves);
  // A --set of one camera key over `camera: from_dataset` (which it replaces): named when the
  // camera section it leaves lacks keys, as the file does not.
  std::string camera_key_over_dataset;

  for (const auto& item : overrides) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw ConfigError("--set", item, "expected KEY=VALUE");
    }
    const std::string key = item.substr(0, eq);
    const std::string text = item.substr(eq + 1);
    YAML::Node value;
    // A file name is taken as typed ('#', ':', a leading '*' ... are not YAML syntax in it),
    // unless it is quoted.
    const bool quoted = !text.empty() && (text.front() == '"' || text.front() == '\'');
    if (file_keys().count(key) && !quoted) {
      value = YAML::Node(text);
    } else {
      try {
        value = YAML::Load(text);
      } catch (const YAML::Exception& e) {
        throw ConfigError("--set", key, "malformed value: " + e.msg);
      }
    }
    // An override replaces the whole subtree at that key.
    for (auto it = leaves.begin(); it != leaves.end();) {
      const bool inside = it->first == key || it->first.rfind(key + ".", 0) == 0 ||
                          key.rfind(it->first + ".", 0) == 0;
      if (inside && it->first == "camera" && key != "camera") camera_key_over_dataset = key;
      it = inside ? leaves.erase(it) : std::next(it);
    }
    if (value.IsMap()) {
      flatten(value, key, "--set", leaves);
    } else {
      leaves[key] = Leaf{value, 0, "--set"};
    }
  }

  const std::map<std::string, Leaf> given = leaves;  // the readers below consume `leaves`
  Config c;
  c.source_file = path;
  const auto camera = leaves.find("camera");
  if (camera != leaves.end()) {
    if (!camera->second.node.IsScalar() || camera->second.node.Scalar() != kFromDataset) {
      throw ConfigError(camera->second.origin, describe(camera->second, "camera"),
                        std::string("expected a camera section or '") + kFromDataset + "'");
    }
    c.camera_source = CameraSource::kDataset;
    leaves.erase(camera);
  } else {
    const bool has_section = std::any_of(leaves.begin(), leaves.end(), [](const auto& kv) {
      return kv.first.rfind("camera.", 0) == 0;
    });
    if (!has_section) {
      throw ConfigError(
          path, "camera",
          std::string("missing required key (a camera section or '") + kFromDataset + "')");
    }
    Reader camera_reader(path, leaves);
    // The keys a camera model needs: the double sphere and the extended unified model have
    // parameters of their own and no distortion (held as zero). An unknown model name is
    // camera.model's error, below.
    const auto model = leaves.find("camera.model");
    const std::string model_name =
        model != leaves.end() && model->second.node.IsScalar() ? model->second.node.Scalar() : "";
    const bool closed_form = model_name == "ds" || model_name == "eucm";
    std::vector<std::string> required = {"camera.intrinsics"};
    if (model_name.empty() || model_name == "pinhole" || model_name == "omni") {
      required.push_back("camera.distortion");
    }
    required.push_back("camera.T_b_c");
    if (closed_form) {
      c.camera.distortion.setZero();
      required.push_back(model_name == "ds" ? "camera.xi" : "camera.alpha");
      required.push_back(model_name == "ds" ? "camera.alpha" : "camera.beta");
    }
    for (const std::string& key : required) {
      if (leaves.count(key)) continue;
      if (!camera_key_over_dataset.empty()) {
        throw ConfigError("--set", camera_key_over_dataset,
                          std::string("the config takes its camera from the dataset (camera: ") +
                              kFromDataset +
                              "), which one camera key cannot amend: give the whole camera "
                              "section in the config (" +
                              key + " is missing), or change the dataset's cam0/sensor.yaml");
      }
      throw ConfigError(path, key, "missing required key");
    }
    visit_camera(camera_reader, c);
  }
  Reader reader(path, leaves);
  visit_modules(reader, c);

  if (!leaves.empty()) {
    const auto& [key, leaf] = *leaves.begin();
    const std::vector<std::string> known = known_keys();
    if (std::any_of(known.begin(), known.end(),
                    [&key = key](const std::string& k) { return k.rfind(key + ".", 0) == 0; })) {
      throw ConfigError(leaf.origin, describe(leaf, key),
                        "is a section: expected a map of keys, not a value");
    }
    std::string hint;
    std::size_t best = 4;
    for (const std::string& k : known) {
      const std::size_t d = edit_distance(key, k);
      if (d < best) {
        best = d;
        hint = " (did you mean '" + k + "'?)";
      }
    }
    throw ConfigError(leaf.origin, describe(leaf, key), "unknown key" + hint);
  }

  if (const auto mask = given.find("tracker.mask"); mask != given.end()) {
    c.tracker_mask.origin = mask->second.origin;
    c.tracker_mask.line = mask->second.line;
    // An empty mask given is no mask, whatever mask_ignores says: `--set tracker.mask=` turns
    // a config's mask off.
    if (c.tracker_mask.file.empty()) c.tracker_mask.ignores = MaskIgnores::kUnset;
  } else {
    c.tracker_mask.origin = path;
  }
  if (const std::optional<KeyProblem> problem = first_invalid_key(c)) {
    // A missing mask_ignores is the fault of where the mask was given.
    if (problem->key == "tracker.mask_ignores" && given.count(problem->key) == 0) {
      throw ConfigError(c.tracker_mask.origin, problem->key, problem->message);
    }
    throw value_error(path, given, problem->key, problem->message);
  }
  return c;
}

std::optional<KeyProblem> first_invalid_key(const Config& c) {
  std::optional<KeyProblem> problem;
  if (c.camera_source == CameraSource::kConfig)
    problem = module_problem("camera", c.camera.validate());
  if (!problem) problem = module_problem("imu", c.imu.validate());
  if (!problem && !(c.imu_max_gap_s >= 0.0 && c.imu_max_gap_s <= 10.0))
    problem = KeyProblem{"imu.max_gap_s", "must be in [0, 10] s (0: no limit)"};
  if (!problem) problem = module_problem("tracker", c.tracker.validate());
  if (!problem && !c.tracker_mask.file.empty() && c.tracker_mask.ignores == MaskIgnores::kUnset) {
    problem = KeyProblem{"tracker.mask_ignores",
                         "is required with tracker.mask: black (VINS-Mono's fisheye mask: black "
                         "pixels are ignored) or white (OpenVINS's masks: white pixels are "
                         "ignored)"};
  }
  if (!problem && c.tracker_mask.file.empty() && c.tracker_mask.ignores != MaskIgnores::kUnset) {
    problem = KeyProblem{"tracker.mask_ignores", "has no effect without tracker.mask"};
  }
  if (!problem) problem = module_problem("initializer", c.initializer.validate());
  // The check predicts the error of an accelerometer bias the DRT solve holds at zero: with
  // the bias estimated, or with sfm, it would do nothing.
  if (!problem && c.initializer.check_observability &&
      !c.initializer.observability_check_applies(c.initializer.method)) {
    problem = KeyProblem{"initializer.check_observability",
                         c.initializer.method == initial::InitMethod::kSfm
                             ? "has no effect with initializer.method sfm (it checks a DRT solve)"
                             : "has no effect while drt_tight estimates the accelerometer bias "
                               "(initializer.estimate_acc_bias: true): it predicts the error of "
                               "a bias held at zero; set estimate_acc_bias: false with it"};
  }
  if (!problem) problem = module_problem("", c.estimator.validate());
  if (!problem) problem = module_problem("loop", c.loop.validate());
  if (!problem && !c.output.write_tum && !c.output.write_csv)
    problem = KeyProblem{"output.formats", "must name at least one of tum, csv"};
  return problem;
}

std::string to_yaml(const Config& config) {
  return to_yaml(config,
                 {{"# Effective configuration of a vins run (every key, defaults included)."}, {}});
}

std::string to_yaml(const Config& config, const YamlSelection& selection) {
  Config c = config;
  Writer w(selection.keys);
  for (const std::string& line : selection.header) w.raw(line);
  if (c.camera_source == CameraSource::kDataset) {
    w.raw(std::string("camera: ") + kFromDataset);
  } else {
    // A model without distortion is written without the distortion keys, as it is given.
    if (frontend::has_no_distortion(c.camera.projection)) {
      w.skip("camera.distortion_model");
      w.skip("camera.distortion");
    }
    visit_camera(w, c);
  }
  visit_modules(w, c);
  return w.text();
}

}  // namespace vins::config
