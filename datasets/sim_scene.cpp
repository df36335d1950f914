#include "datasets/sim_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "datasets/sim_random.h"

namespace vins::datasets {

namespace {

/// Largest texture side [texels]; bigger faces get coarser texels.
constexpr int kMaxTextureSide = 8192;
/// Extra distance kept between obstacles and the trajectory beyond min_clearance_m [m].
constexpr double kPlacementSafety = 0.1;
/// Placement attempts per obstacle.
constexpr int kPlacementAttempts = 200;

double point_box_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                          const Eigen::Vector3d& hi) {
  const Eigen::Vector3d d = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
  return d.norm();
}

bool boxes_overlap(const SceneObject& a, const SceneObject& b, double gap) {
  for (int i = 0; i < 3; ++i) {
    if (a.max[i] + gap <= b.min[i] || b.max[i] + gap <= a.min[i]) return false;
  }
  return true;
}

/// Adds value noise with lattice cell `cell_texels` and amplitude `amp` to img (CV_32F).
void add_value_noise(cv::Mat& img, double cell_texels, double amp, SimRandom& rng) {
  const int gw = std::max(2, static_cast<int>(std::ceil(img.cols / cell_texels)) + 2);
  const int gh = std::max(2, static_cast<int>(std::ceil(img.rows / cell_texels)) + 2);
  cv::Mat grid(gh, gw, CV_32F);
  for (int r = 0; r < gh; ++r) {
    float* row = grid.ptr<float>(r);
    for (int c = 0; c < gw; ++c) row[c] = static_cast<float>(amp * rng.uniform(-1.0, 1.0));
  }
  cv::Mat up;
  cv::resize(grid, up, img.size(), 0, 0, cv::INTER_CUBIC);
  img += up;
}

/// A procedural texture of w x h texels (texel_m each) rich in corners at several scales.
/// density scales the number of shapes, shade the overall brightness (a fixed light per face).
cv::Mat make_texture(int w, int h, double texel_m, bool low_texture, double contrast,
                     double density, double shade, SimRandom& rng) {
  const double base = rng.uniform(80.0, 170.0);
  cv::Mat img(h, w, CV_32F, cv::Scalar(base));
  const double area_m2 = w * h * texel_m * texel_m;
  if (!low_texture) {
    const double scales_m[] = {0.5, 0.2, 0.08, 0.03};
    const double coverage[] = {0.35, 0.35, 0.35, 0.3};
    for (int s = 0; s < 4; ++s) {
      const double L = scales_m[s] / texel_m;  // shape size [texels]
      if (L < 2.0) continue;
      const int count =
          static_cast<int>(density * area_m2 * coverage[s] / (scales_m[s] * scales_m[s]));
      for (int k = 0; k < count; ++k) {
        const double cx = rng.uniform(0.0, w);
        const double cy = rng.uniform(0.0, h);
        const double gray = rng.uniform(15.0, 240.0);
        const double kind = rng.uniform();
        if (kind < 0.6) {
          const double sx = L * rng.uniform(0.5, 1.5);
          const double sy = L * rng.uniform(0.5, 1.5);
          cv::rectangle(img,
                        cv::Point(static_cast<int>(cx - sx / 2), static_cast<int>(cy - sy / 2)),
                        cv::Point(static_cast<int>(cx + sx / 2), static_cast<int>(cy + sy / 2)),
                        cv::Scalar(gray), cv::FILLED);
        } else if (kind < 0.85) {
          const int radius = std::max(1, static_cast<int>(L * rng.uniform(0.25, 0.6)));
          cv::circle(img, cv::Point(static_cast<int>(cx), static_cast<int>(cy)), radius,
                     cv::Scalar(gray), cv::FILLED, cv::LINE_8);
        } else {
          const int n = 2 + rng.index(3);
          const int sq = std::max(1, static_cast<int>(L / n));
          const double other =
              gray > 128.0 ? gray - rng.uniform(80.0, 140.0) : gray + rng.uniform(80.0, 140.0);
          const int x0 = static_cast<int>(cx) - n * sq / 2;
          const int y0 = static_cast<int>(cy) - n * sq / 2;
          for (int a = 0; a < n; ++a) {
            for (int b = 0; b < n; ++b) {
              cv::rectangle(img, cv::Point(x0 + a * sq, y0 + b * sq),
                            cv::Point(x0 + (a + 1) * sq - 1, y0 + (b + 1) * sq - 1),
                            cv::Scalar((a + b) % 2 ? gray : other), cv::FILLED);
            }
          }
        }
      }
    }
    add_value_noise(img, 1.0 / texel_m, 22.0, rng);
    add_value_noise(img, 0.3 / texel_m, 14.0, rng);
    add_value_noise(img, 0.08 / texel_m, 8.0, rng);
  } else {
    add_value_noise(img, 0.3 / texel_m, 3.0, rng);
    add_value_noise(img, 0.08 / texel_m, 2.0, rng);
  }
  img = ((img - base) * contrast + base) * shade;
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7, 0.7, cv::BORDER_REPLICATE);
  cv::Mat out;
  img.convertTo(out, CV_8U);  // rounds and saturates
  return out;
}

}  // namespace

float SurfaceTexture::sample(double x, double y, double lod) const {
  const int top = static_cast<int>(levels.size()) - 1;
  lod = std::clamp(lod, 0.0, static_cast<double>(top));
  const int l0 = static_cast<int>(lod);
  const double frac = lod - l0;
  auto bilinear = [&](int l) {
    const cv::Mat& m = levels[l];
    const double s = std::ldexp(1.0, -l);
    double xl = x * s;
    double yl = y * s;
    xl = std::clamp(xl, 0.0, static_cast<double>(m.cols - 1));
    yl = std::clamp(yl, 0.0, static_cast<double>(m.rows - 1));
    const int i = std::min(static_cast<int>(xl), m.cols - 2);
    const int j = std::min(static_cast<int>(yl), m.rows - 2);
    const double fx = xl - i;
    const double fy = yl - j;
    const std::uint8_t* r0 = m.ptr<std::uint8_t>(j);
    const std::uint8_t* r1 = m.ptr<std::uint8_t>(j + 1);
    return (1 - fy) * ((1 - fx) * r0[i] + fx * r0[i + 1]) +
           fy * ((1 - fx) * r1[i] + fx * r1[i + 1]);
  };
  double v = bilinear(l0);
  if (frac > 0.0 && l0 < top) v = (1 - frac) * v + frac * bilinear(l0 + 1);
  return static_cast<float>(v);
}

SimScene::SimScene(const std::vector<Eigen::Vector3d>& positions, const SimOptions& options) {
  if (positions.empty()) throw std::invalid_argument("SimScene: no trajectory positions");
  Eigen::AlignedBox3d extent;
  for (const auto& p : positions) extent.extend(p);
  Eigen::AlignedBox3d room = extent;
  room.min() -= Eigen::Vector3d(options.room_margin_xy_m, options.room_margin_xy_m,
                                options.room_margin_below_m);
  room.max() += Eigen::Vector3d(options.room_margin_xy_m, options.room_margin_xy_m,
                                options.room_margin_above_m);
  objects_.push_back(SceneObject{SceneObject::Kind::kRoom, room.min(), room.max()});

  SimRandom rng(options.seed, kStreamScene);
  const double keep_out = options.min_clearance_m + kPlacementSafety;
  const Eigen::Vector3d lo = room.min();
  const Eigen::Vector3d hi = room.max();
  const double height = hi.z() - lo.z();
  auto try_place = [&](SceneObject::Kind kind) {
    for (int attempt = 0; attempt < kPlacementAttempts; ++attempt) {
      SceneObject o;
      o.kind = kind;
      Eigen::Vector3d size;
      if (kind == SceneObject::Kind::kBox) {
        size = Eigen::Vector3d(rng.uniform(0.3, 1.2), rng.uniform(0.3, 1.2),
                               rng.uniform(0.3, std::min(1.6, 0.6 * height)));
      } else {
        const double side = rng.uniform(0.2, 0.5);
        size = Eigen::Vector3d(side, rng.uniform(0.7, 1.4) * side, height);
      }
      o.min = Eigen::Vector3d(rng.uniform(lo.x(), hi.x() - size.x()),
                              rng.uniform(lo.y(), hi.y() - size.y()), lo.z());
      o.max = o.min + size;
      bool ok = true;
      for (const auto& p : positions) {
        if (point_box_distance(p, o.min, o.max) < keep_out) {
          ok = false;
          break;
        }
      }
      for (std::size_t k = 1; ok && k < objects_.size(); ++k) {
        if (boxes_overlap(o, objects_[k], 0.05)) ok = false;
      }
      if (ok) {
        objects_.push_back(o);
        return;
      }
    }
    ++not_placed_;
  };
  for (int i = 0; i < options.num_pillars; ++i) try_place(SceneObject::Kind::kPillar);
  for (int i = 0; i < options.num_boxes; ++i) try_place(SceneObject::Kind::kBox);
  make_textures(options);
}

SimScene::SimScene(const Eigen::AlignedBox3d& room, const std::vector<SceneObject>& obstacles,
                   const SimOptions& options) {
  objects_.push_back(SceneObject{SceneObject::Kind::kRoom, room.min(), room.max()});
  for (const auto& o : obstacles) {
    if (o.kind == SceneObject::Kind::kRoom) {
      throw std::invalid_argument("SimScene: an obstacle cannot be of kind kRoom");
    }
    objects_.push_back(o);
  }
  make_textures(options);
}

Eigen::AlignedBox3d SimScene::room() const {
  return Eigen::AlignedBox3d(objects_[0].min, objects_[0].max);
}

void SimScene::make_textures(const SimOptions& options) {
  SimRandom pick(options.seed, kStreamScene + 1000);
  surfaces_.clear();
  for (std::size_t o = 0; o < objects_.size(); ++o) {
    const SceneObject& obj = objects_[o];
    for (int axis = 0; axis < 3; ++axis) {
      for (int side = 0; side < 2; ++side) {
        SurfaceTexture tex;
        tex.axis = axis;
        tex.side = side;
        tex.axis_u = (axis + 1) % 3;
        tex.axis_v = (axis + 2) % 3;
        if (axis == 1) std::swap(tex.axis_u, tex.axis_v);  // walls: rows run along z
        tex.origin_u = obj.min[tex.axis_u];
        tex.origin_v = obj.min[tex.axis_v];
        const double eu = obj.max[tex.axis_u] - obj.min[tex.axis_u];
        const double ev = obj.max[tex.axis_v] - obj.min[tex.axis_v];
        tex.texel_m = std::max(options.texel_size_m,
                               std::max(eu, ev) / static_cast<double>(kMaxTextureSide - 2));
        tex.low_texture = pick.uniform() < options.low_texture_fraction;
        const int w = static_cast<int>(std::ceil(eu / tex.texel_m)) + 2;
        const int h = static_cast<int>(std::ceil(ev / tex.texel_m)) + 2;
        SimRandom rng(options.seed, kStreamTexture + 64 * (o * 6 + axis * 2 + side));
        // Light: floor darker, ceiling brighter, each obstacle its own.
        double shade = axis == 2 ? (side == 0 ? 0.75 : 1.05) : 0.85 + 0.05 * axis + 0.05 * side;
        if (o > 0) shade *= rng.uniform(0.75, 1.1);
        const double density = rng.uniform(0.35, 1.0);
        tex.levels.push_back(make_texture(w, h, tex.texel_m, tex.low_texture,
                                          options.texture_contrast, density, shade, rng));
        while (tex.levels.back().cols >= 8 && tex.levels.back().rows >= 8) {
          cv::Mat down;
          cv::pyrDown(tex.levels.back(), down);
          tex.levels.push_back(down);
        }
        surfaces_.push_back(std::move(tex));
      }
    }
  }
}

std::optional<SceneHit> SimScene::intersect(const Eigen::Vector3d& origin_w,
                                            const Eigen::Vector3d& dir_w) const {
  const double n = dir_w.norm();
  if (!(n > 0.0) || distance_to_surfaces(origin_w) < 0.0) return std::nullopt;
  const Eigen::Vector3d d = dir_w / n;
  const SceneObject& room = objects_[0];
  SceneHit hit;
  hit.distance = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) continue;
    const double bound = d[a] > 0.0 ? room.max[a] : room.min[a];
    const double t = (bound - origin_w[a]) / d[a];
    if (t < hit.distance) {
      hit.distance = t;
      hit.object = 0;
      hit.surface = 2 * a + (d[a] > 0.0 ? 1 : 0);
    }
  }
  for (std::size_t o = 1; o < objects_.size(); ++o) {
    const SceneObject& b = objects_[o];
    double t_near = -std::numeric_limits<double>::infinity();
    double t_far = std::numeric_limits<double>::infinity();
    int axis_near = 0;
    bool miss = false;
    for (int a = 0; a < 3 && !miss; ++a) {
      if (d[a] == 0.0) {
        if (origin_w[a] < b.min[a] || origin_w[a] > b.max[a]) miss = true;
        continue;
      }
      double t1 = (b.min[a] - origin_w[a]) / d[a];
      double t2 = (b.max[a] - origin_w[a]) / d[a];
      if (t1 > t2) std::swap(t1, t2);
      if (t1 > t_near) {
        t_near = t1;
        axis_near = a;
      }
      t_far = std::min(t_far, t2);
    }
    if (miss || t_near > t_far || t_near <= 0.0 || t_near >= hit.distance) continue;
    hit.distance = t_near;
    hit.object = static_cast<int>(o);
    hit.surface = 6 * static_cast<int>(o) + 2 * axis_near + (d[axis_near] > 0.0 ? 0 : 1);
  }
  hit.p_w = origin_w + hit.distance * d;
  const int axis = (hit.surface % 6) / 2;
  hit.normal_w = Eigen::Vector3d::Zero();
  hit.normal_w[axis] = d[axis] > 0.0 ? -1.0 : 1.0;
  return hit;
}

double SimScene::distance_to_surfaces(const Eigen::Vector3d& p_w) const {
  const SceneObject& room = objects_[0];
  double best = std::min((p_w - room.min).minCoeff(), (room.max - p_w).minCoeff());
  for (std::size_t o = 1; o < objects_.size(); ++o) {
    const SceneObject& b = objects_[o];
    const Eigen::Vector3d inside = (p_w - b.min).cwiseMin(b.max - p_w);
    if (inside.minCoeff() > 0.0) return -inside.minCoeff();
    best = std::min(best, point_box_distance(p_w, b.min, b.max));
  }
  return best;
}

float SimScene::shade(const SceneHit& hit, double lod) const {
  const SurfaceTexture& tex = surfaces_[hit.surface];
  const double x = (hit.p_w[tex.axis_u] - tex.origin_u) / tex.texel_m;
  const double y = (hit.p_w[tex.axis_v] - tex.origin_v) / tex.texel_m;
  return tex.sample(x, y, lod);
}

}  // namespace vins::datasets
