#include "loop/loop_options.h"

namespace vins::loop {

std::vector<std::string> LoopOptions::validate() const {
  std::vector<std::string> e;
  if (!(min_gap_s >= 1.0 && min_gap_s <= 3600.0)) e.push_back("min_gap_s must be in [1, 3600] s");
  if (!(search_radius_m > 0.0 && search_radius_m <= 1000.0))
    e.push_back("search_radius_m must be in (0, 1000] m");
  if (!(max_view_angle_deg > 0.0 && max_view_angle_deg <= 180.0))
    e.push_back("max_view_angle_deg must be in (0, 180] deg");
  if (max_candidates < 1 || max_candidates > 50) e.push_back("max_candidates must be in [1, 50]");
  if (orb_features < 50 || orb_features > 5000) e.push_back("orb_features must be in [50, 5000]");
  if (!(match_radius_px >= 1.0 && match_radius_px <= 1000.0))
    e.push_back("match_radius_px must be in [1, 1000] px");
  if (max_hamming < 1 || max_hamming > 256) e.push_back("max_hamming must be in [1, 256]");
  if (!(ratio_test > 0.0 && ratio_test <= 1.0)) e.push_back("ratio_test must be in (0, 1]");
  if (min_inliers < 6 || min_inliers > 1000) e.push_back("min_inliers must be in [6, 1000]");
  if (!(ransac_threshold_px > 0.0 && ransac_threshold_px <= 50.0))
    e.push_back("ransac_threshold_px must be in (0, 50] px");
  if (!(min_interval_s >= 0.0 && min_interval_s <= 3600.0))
    e.push_back("min_interval_s must be in [0, 3600] s");
  if (vocabulary_keyframes != 0 && (vocabulary_keyframes < 5 || vocabulary_keyframes > 10000))
    e.push_back("vocabulary_keyframes must be 0 or in [5, 10000]");
  if (!(min_appearance_score > 0.0 && min_appearance_score <= 1.0))
    e.push_back("min_appearance_score must be in (0, 1]");
  if (merge_loops < 1 || merge_loops > 10) e.push_back("merge_loops must be in [1, 10]");
  if (graph.odometry_neighbors < 1 || graph.odometry_neighbors > 20)
    e.push_back("odometry_neighbors must be in [1, 20]");
  if (!(graph.odometry_sigma_m > 0.0 && graph.odometry_sigma_m <= 10.0))
    e.push_back("odometry_sigma_m must be in (0, 10] m");
  if (!(graph.odometry_sigma_rad > 0.0 && graph.odometry_sigma_rad <= 1.0))
    e.push_back("odometry_sigma_rad must be in (0, 1] rad");
  if (!(graph.loop_sigma_m > 0.0 && graph.loop_sigma_m <= 10.0))
    e.push_back("loop_sigma_m must be in (0, 10] m");
  if (!(graph.loop_sigma_rad > 0.0 && graph.loop_sigma_rad <= 1.0))
    e.push_back("loop_sigma_rad must be in (0, 1] rad");
  if (!(graph.loop_sigma_per_m >= 0.0 && graph.loop_sigma_per_m <= 1.0))
    e.push_back("loop_sigma_per_m must be in [0, 1] m/m");
  if (!(graph.loop_huber > 0.0 && graph.loop_huber <= 100.0))
    e.push_back("loop_huber must be in (0, 100]");
  if (!(graph.gap_sigma_m > 0.0 && graph.gap_sigma_m <= 100.0))
    e.push_back("gap_sigma_m must be in (0, 100] m");
  if (!(graph.gap_sigma_rad > 0.0 && graph.gap_sigma_rad <= 10.0))
    e.push_back("gap_sigma_rad must be in (0, 10] rad");
  if (graph.max_iterations < 1 || graph.max_iterations > 1000)
    e.push_back("max_iterations must be in [1, 1000]");
  return e;
}

}  // namespace vins::loop
