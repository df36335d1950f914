// What `vins run` makes of loop closure (`loop.enable`): trajectory_loop.tum, each pose as
// written to trajectory.tum moved by the pose graph's correction at that moment (flushed per
// row), keyframes_loop.tum, every keyframe after the last graph solve (written at the end),
// and summary.json's `loop`; with --load-map / --save-map, the map it starts from and the one
// it leaves.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "app/json.h"
#include "datasets/trajectory_io.h"
#include "estimator/final_poses.h"
#include "factors/nav_state.h"
#include "frontend/camera_model.h"
#include "frontend/frame_features.h"
#include "loop/loop_closer.h"

namespace vins::app {

class LoopOutput {
 public:
  /// map: the keyframes of a loaded map (none: start empty); save_map: where finish() writes
  /// the map (empty: nowhere).
  LoopOutput(const loop::LoopOptions& options, std::shared_ptr<const frontend::CameraModel> camera,
             const std::filesystem::path& out_dir, const std::vector<loop::MapKeyframe>& map = {},
             std::string save_map = {});

  /// A frame given to the estimator: its image and tracks.
  void add_image(std::int64_t image_t_ns, const cv::Mat& gray,
                 const frontend::FrameFeatures& features);

  /// The final poses a frame handed over: keyframes become graph nodes (and loop queries).
  void add_final_poses(const std::vector<estimator::FinalPose>& poses,
                       const Eigen::Isometry3d& T_b_c);

  /// A row of trajectory.tum: written corrected to trajectory_loop.tum.
  void write_pose(const factors::NavState& state);

  /// A reset: continued (the IMU carried the pose across it), the next keyframe is tied to the
  /// ones before loosely; otherwise the odometry's frame changed and the next keyframe starts a
  /// new segment of the graph.
  void reset(bool continued) {
    if (continued) {
      closer_.bridge();
    } else {
      closer_.new_segment();
    }
  }

  /// Writes keyframes_loop.tum and the map to save (at the end, an interruption, or when bad
  /// input stops the run).
  void finish();

  const std::vector<factors::NavState>& poses() const { return poses_; }
  std::vector<factors::NavState> keyframe_poses() const;

  /// summary.json's `loop`: keyframes, candidates matched, loops and each loop's figures.
  JsonValue json() const;

 private:
  loop::LoopCloser closer_;
  std::filesystem::path keyframes_path_;
  std::string save_map_;
  int map_keyframes_saved_ = -1;  ///< -1: not saved
  datasets::TumWriter tum_;
  std::vector<factors::NavState> poses_;
};

}  // namespace vins::app
