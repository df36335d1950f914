// Ray-casting renderer of a SimScene through a calibrated (distorted) camera.
//
// The ray of every pixel (or of every sub-pixel with supersampling) is CameraModel::lift_bearing
// of its centre (OpenCV convention: pixel (u, v) is centred at integer coordinates), computed
// once; so images are distorted exactly as the calibration says and a world point X appears
// where camera.project(T_c_w X) says. Texture lookups are trilinear in the mip pyramid with the
// level chosen from the pixel's footprint on the surface (no aliasing).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "datasets/sim_scene.h"
#include "frontend/camera_model.h"

namespace vins::datasets {

/// Renders gray images of a scene. Holds a reference to the scene: keep it alive.
class SimRenderer {
 public:
  /// Precomputes the ray table of `camera` (supersample x supersample rays per pixel).
  SimRenderer(const SimScene& scene, const frontend::CameraModel& camera, int supersample = 1);

  /// Image width [px].
  int width() const { return width_; }
  /// Image height [px].
  int height() const { return height_; }

  /// Adds weight * noise-free radiance [gray levels] seen from T_w_c (camera pose in world) to
  /// accum (width * height floats, row-major), on the pixel rows [row_begin, row_end) (a rolling
  /// shutter renders each row from its own pose).
  void accumulate(const Eigen::Isometry3d& T_w_c, float weight, float* accum, int row_begin,
                  int row_end) const;
  /// The same on every row.
  void accumulate(const Eigen::Isometry3d& T_w_c, float weight, float* accum) const {
    accumulate(T_w_c, weight, accum, 0, height_);
  }

  /// 8-bit image of accumulated radiance: gain * accum plus Gaussian noise of sigma gray levels
  /// (stream noise_seed; none if sigma = 0), rounded and clamped.
  cv::Mat to_image(const std::vector<float>& accum, double gain, double noise_sigma,
                   std::uint64_t noise_seed) const;

  /// 8-bit image: gain * mean radiance over the poses (motion blur if several), plus Gaussian
  /// noise of sigma gray levels (stream noise_seed; none if sigma = 0), rounded and clamped.
  cv::Mat render(const std::vector<Eigen::Isometry3d>& T_w_c, double gain, double noise_sigma,
                 std::uint64_t noise_seed) const;

  /// Noise-free 8-bit image from one pose.
  cv::Mat render(const Eigen::Isometry3d& T_w_c) const;

 private:
  /// Pixel tiles for culling obstacles: rays of a tile lie within half_angle of axis.
  struct Tile {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    Eigen::Vector3f axis = Eigen::Vector3f::UnitZ();
    float half_angle = 0.0f;
  };

  /// A surface texture in the form the inner loop wants.
  struct FastSurface {
    static constexpr int kMaxLevels = 16;
    const std::uint8_t* data[kMaxLevels] = {};
    int cols[kMaxLevels] = {};
    int rows[kMaxLevels] = {};
    int step[kMaxLevels] = {};
    int top = 0;  // highest level index
    int axis = 0, axis_u = 1, axis_v = 2;
    float origin_u = 0.0f, origin_v = 0.0f, inv_texel = 1.0f;
  };

  float trace(const float* o, const float* d, float spread, const int* candidates,
              int num_candidates, const float* rel_lo, const float* rel_hi) const;

  const SimScene& scene_;
  std::vector<FastSurface> surfaces_;
  int width_ = 0;
  int height_ = 0;
  int ss_ = 1;
  std::vector<float> rays_;    // 3 floats per sub-ray, (y * width + x) * ss^2 + k
  std::vector<float> spread_;  // per pixel: angular spacing of sub-rays [rad]
  std::vector<Tile> tiles_;
  std::vector<float> noise_table_;  // standard normal samples
};

}  // namespace vins::datasets
