// The simulator's world: a closed, textured, axis-aligned room (seen from inside) with boxes and
// pillars (seen from outside), and exact ray intersection with it.
//
// Surfaces: object o (0 = room, 1.. = obstacles) has six faces, surface index
// 6 * o + 2 * axis + side (axis 0 x, 1 y, 2 z; side 0 = the face at min[axis], 1 = at max[axis]).
// Each surface carries a seeded procedural texture: value noise plus rectangles, discs and small
// checkerboards at 0.5, 0.2, 0.08 and 0.03 m, pre-blurred by 0.7 texel and stored as a mip
// pyramid (cv::pyrDown), so a renderer can sample it without aliasing.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "datasets/sim_options.h"

namespace vins::datasets {

/// An axis-aligned box of the scene.
struct SceneObject {
  /// What the box is.
  enum class Kind { kRoom, kBox, kPillar };
  Kind kind = Kind::kBox;                         ///< room (seen from inside) or obstacle
  Eigen::Vector3d min = Eigen::Vector3d::Zero();  ///< lower corner in world [m]
  Eigen::Vector3d max = Eigen::Vector3d::Zero();  ///< upper corner in world [m]
};

/// The texture of one face: texel (col, row) = (x, y) sits at world coordinates
/// (origin_u + x * texel_m, origin_v + y * texel_m) along (axis_u, axis_v).
struct SurfaceTexture {
  int axis = 0;                 ///< world axis of the face normal
  int side = 0;                 ///< 0: face at min[axis], 1: face at max[axis]
  int axis_u = 1;               ///< world axis along texture columns
  int axis_v = 2;               ///< world axis along texture rows
  double origin_u = 0.0;        ///< world coordinate of texel column 0 along axis_u [m]
  double origin_v = 0.0;        ///< world coordinate of texel row 0 along axis_v [m]
  double texel_m = 0.005;       ///< level-0 texel size [m]
  bool low_texture = false;     ///< faint texture only
  std::vector<cv::Mat> levels;  ///< CV_8UC1 mip pyramid; level l texel i ~ level-0 coordinate i 2^l

  /// Trilinear sample at level-0 texel coordinates (x, y) and level of detail lod >= 0 [gray].
  float sample(double x, double y, double lod) const;
};

/// A ray-scene intersection.
struct SceneHit {
  double distance = 0.0;                               ///< along the (unit) ray [m]
  Eigen::Vector3d p_w = Eigen::Vector3d::Zero();       ///< hit point in world [m]
  Eigen::Vector3d normal_w = Eigen::Vector3d::Zero();  ///< unit normal facing the ray origin
  int object = 0;                                      ///< index into SimScene::objects()
  int surface = 0;                                     ///< index into SimScene::surfaces()
};

/// Room, obstacles and textures. Immutable after construction.
class SimScene {
 public:
  /// Sizes the room around `positions` (the camera and body positions of the whole sequence)
  /// with the margins of `options`, places up to num_boxes boxes and num_pillars pillars at least
  /// min_clearance_m + 0.1 m from every position, and generates the seeded textures.
  SimScene(const std::vector<Eigen::Vector3d>& positions, const SimOptions& options);

  /// Explicit geometry: `room` and `obstacles` (kind kBox or kPillar); textures from options.
  SimScene(const Eigen::AlignedBox3d& room, const std::vector<SceneObject>& obstacles,
           const SimOptions& options);

  /// objects()[0] is the room, then the obstacles.
  const std::vector<SceneObject>& objects() const { return objects_; }
  /// Inner bounds of the room [m].
  Eigen::AlignedBox3d room() const;
  /// Textures, indexed by surface (6 per object).
  const std::vector<SurfaceTexture>& surfaces() const { return surfaces_; }

  /// First surface hit by the ray origin + s dir (s > 0, dir need not be unit); nullopt if the
  /// origin is outside the room or inside an obstacle.
  std::optional<SceneHit> intersect(const Eigen::Vector3d& origin_w,
                                    const Eigen::Vector3d& dir_w) const;

  /// Distance from p to the nearest surface [m]; negative if p is outside the free space.
  double distance_to_surfaces(const Eigen::Vector3d& p_w) const;

  /// Noise-free gray value of the surface at a hit point, sampled at level of detail lod.
  float shade(const SceneHit& hit, double lod = 0.0) const;

  /// Boxes/pillars asked for but not placed (no room for them with the clearance).
  int obstacles_not_placed() const { return not_placed_; }

 private:
  void make_textures(const SimOptions& options);

  std::vector<SceneObject> objects_;
  std::vector<SurfaceTexture> surfaces_;
  int not_placed_ = 0;
};

}  // namespace vins::datasets
