#include "frontend/tracker_options.h"

namespace vins::frontend {

std::vector<std::string> TrackerOptions::validate() const {
  std::vector<std::string> e;
  if (max_features < 1 || max_features > 2000) e.push_back("max_features must be in [1, 2000]");
  if (!(min_distance_px >= 1.0 && min_distance_px <= 200.0))
    e.push_back("min_distance_px must be in [1, 200] px");
  if (!(ransac_threshold_px > 0.0 && ransac_threshold_px <= 20.0))
    e.push_back("ransac_threshold_px must be in (0, 20] px");
  if (!(publish_rate_hz >= 0.0 && publish_rate_hz <= 1000.0))
    e.push_back("publish_rate_hz must be in [0, 1000] Hz");
  if (pyramid_levels < 0 || pyramid_levels > 6) e.push_back("pyramid_levels must be in [0, 6]");
  if (window_px < 5 || window_px > 61 || window_px % 2 == 0)
    e.push_back("window_px must be odd and in [5, 61] px");
  if (coarse_window_px != 0 &&
      (coarse_window_px < 5 || coarse_window_px > window_px || coarse_window_px % 2 == 0))
    e.push_back("coarse_window_px must be 0 or odd and in [5, window_px] px");
  if (!(forward_backward_px >= 0.0 && forward_backward_px <= 10.0))
    e.push_back("forward_backward_px must be in [0, 10] px");
  if (!(corner_quality > 0.0 && corner_quality < 1.0))
    e.push_back("corner_quality must be in (0, 1)");
  if (!(border_px >= 0.0 && border_px <= 100.0)) e.push_back("border_px must be in [0, 100] px");
  if (!(clahe_clip_limit > 0.0 && clahe_clip_limit <= 100.0))
    e.push_back("clahe_clip_limit must be in (0, 100]");
  if (clahe_tiles < 1 || clahe_tiles > 64) e.push_back("clahe_tiles must be in [1, 64]");
  if (lk_max_iterations < 1 || lk_max_iterations > 1000)
    e.push_back("lk_max_iterations must be in [1, 1000]");
  if (refine_window_px < 5 || refine_window_px > 63 || refine_window_px % 2 == 0)
    e.push_back("refine_window_px must be odd and in [5, 63] px");
  if (refine_max_iterations < 1 || refine_max_iterations > 100)
    e.push_back("refine_max_iterations must be in [1, 100]");
  if (!(refine_epsilon_px > 0.0 && refine_epsilon_px <= 1.0))
    e.push_back("refine_epsilon_px must be in (0, 1] px");
  if (!(refine_max_correction_px > 0.0 && refine_max_correction_px <= 10.0))
    e.push_back("refine_max_correction_px must be in (0, 10] px");
  if (!(lk_epsilon_px > 0.0 && lk_epsilon_px <= 1.0))
    e.push_back("lk_epsilon_px must be in (0, 1] px");
  if (!(ransac_confidence > 0.0 && ransac_confidence < 1.0))
    e.push_back("ransac_confidence must be in (0, 1)");
  if (corner_block_px < 3 || corner_block_px > 31 || corner_block_px % 2 == 0)
    e.push_back("corner_block_px must be odd and in [3, 31] px");
  return e;
}

}  // namespace vins::frontend
