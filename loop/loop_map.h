// A loop-closure map: the keyframes one run kept for place recognition, with their corrected
// poses, saved so that a later run relocalizes in the same place (VINS-Mono's
// pose_graph_save_path / load_previous_pose_graph). `vins run --save-map FILE` writes one,
// `--load-map FILE` reads it.
//
// The file is binary, little-endian whatever the machine:
//   "vins-drt map\n" (13 bytes), u32 version (1), u64 keyframe count, then per keyframe
//   i64 t_ns; f64 x 7 T_w_b (x y z qx qy qz qw); f64 x 7 T_b_c; u32 corner count; per corner
//   f64 x 2 (its normalized-plane coordinates) and its 32-byte ORB descriptor; then u64, the
//   FNV-1a (64-bit) hash of every byte before it, so that a changed bit anywhere is found.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace vins::loop {

/// A keyframe of a map: when it was taken, where it is, and what it looked like.
struct MapKeyframe {
  std::int64_t t_ns = 0;
  Eigen::Isometry3d T_w_b = Eigen::Isometry3d::Identity();  ///< corrected body pose
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();
  cv::Mat descriptors;              ///< CV_8UC1, 32 columns, one row per corner
  std::vector<Eigen::Vector2d> xy;  ///< the corners on the normalized plane
};

inline constexpr std::uint32_t kMapVersion = 1;

/// Writes the keyframes to path, replacing it (none: a map of no keyframe, which reads back as
/// such: a run that never initialized saves one). Throws std::runtime_error "PATH: cannot write"
/// when the file cannot be written.
void write_map(const std::string& path, const std::vector<MapKeyframe>& keyframes);

/// Reads a map. Throws datasets::InputError naming the file (and the keyframe) when it does
/// not exist or cannot be read, is not a map, is of another version, does not match its checksum
/// (truncated or altered), is truncated inside a keyframe or has bytes after its last one, or
/// holds a pose or a corner that is not finite or a rotation that is not a unit quaternion. (Stamps
/// are the runs' own: a map that grew over several runs need not have them in order.)
std::vector<MapKeyframe> read_map(const std::string& path);

}  // namespace vins::loop
