#include "datasets/sim_exact_tracks.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace vins::datasets {

SimExactTracks::SimExactTracks(const Simulator& sim, double lost_track_px, double pixel_noise_px)
    : sim_(sim),
      camera_(frontend::make_camera(sim.options().camera)),
      lost_track_px_(lost_track_px),
      pixel_noise_px_(pixel_noise_px),
      noise_(sim.options().seed, kStreamTrackNoise) {
  if (!(pixel_noise_px >= 0.0) || !std::isfinite(pixel_noise_px))
    throw std::invalid_argument("SimExactTracks: pixel_noise_px must be finite and >= 0");
  for (std::size_t i = 0; i < sim.frames().size(); ++i)
    frame_of_stamp_[sim.frames()[i].stamp_ns] = i;
}

frontend::FrameFeatures SimExactTracks::replace(const frontend::FrameFeatures& tracked) {
  const auto frame = frame_of_stamp_.find(tracked.t_ns);
  if (frame == frame_of_stamp_.end()) {
    throw std::invalid_argument("SimExactTracks: no simulated frame has the stamp " +
                                std::to_string(tracked.t_ns));
  }
  const std::size_t i = frame->second;
  frontend::FrameFeatures out;
  out.t_ns = tracked.t_ns;
  for (frontend::FeatureObservation o : tracked.features) {
    auto it = landmark_.find(o.id);
    if (it == landmark_.end()) it = landmark_.emplace(o.id, sim_.landmark_at_pixel(i, o.uv)).first;
    if (!it->second) continue;
    const std::optional<Eigen::Vector2d> uv = sim_.project_visible(i, *it->second);
    if (!uv) continue;
    if ((o.uv - *uv).norm() > lost_track_px_) {
      it->second.reset();
      continue;
    }
    o.uv = *uv;
    if (pixel_noise_px_ > 0.0) {
      const double du = noise_.normal();
      const double dv = noise_.normal();
      o.uv += pixel_noise_px_ * Eigen::Vector2d(du, dv);
    }
    o.xy = camera_->lift(o.uv);
    out.features.push_back(o);
  }
  return out;
}

}  // namespace vins::datasets
