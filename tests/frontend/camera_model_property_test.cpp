// Camera models on random calibrations: every calibration that validate() accepts must lift and
// project back over its whole image, and its projection Jacobian must match numeric differences.
// A property of validate() as much as of the models: what it lets through works.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "frontend/camera_model.h"

namespace vins::frontend {
namespace {

/// A random calibration of the kind `kind` names, plausible but not always valid.
CameraCalibration random_calibration(const std::string& kind, std::mt19937* rng) {
  const auto uniform = [rng](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(*rng);
  };
  CameraCalibration c;
  c.width = static_cast<int>(uniform(64.0, 1280.0));
  c.height = static_cast<int>(uniform(48.0, 1024.0));
  const double f = uniform(0.3, 1.5) * std::max(c.width, c.height);
  c.intrinsics << f * uniform(0.98, 1.02), f * uniform(0.98, 1.02), c.width * uniform(0.45, 0.55),
      c.height * uniform(0.45, 0.55);
  c.distortion.setZero();
  if (kind == "radtan") {
    c.distortion << uniform(-0.8, 0.4), uniform(-0.5, 0.8), uniform(-2e-2, 2e-2),
        uniform(-2e-2, 2e-2);
  } else if (kind == "equidistant") {
    c.distortion_model = DistortionModel::kEquidistant;
    c.intrinsics.head<2>() *= 0.4;
    c.distortion << uniform(-0.3, 0.3), uniform(-0.2, 0.2), uniform(-0.1, 0.1),
        uniform(-0.05, 0.05);
  } else if (kind == "fov") {
    c.distortion_model = DistortionModel::kFov;
    c.intrinsics.head<2>() *= 0.5;
    c.distortion[0] = uniform(0.05, 3.0);
  } else if (kind == "omni") {
    c.projection = ProjectionModel::kOmni;
    c.xi = uniform(0.0, 2.0);
    c.intrinsics.head<2>() *= 1.0 + c.xi;
    c.distortion << uniform(-0.8, 0.4), uniform(-0.5, 0.8), uniform(-2e-2, 2e-2),
        uniform(-2e-2, 2e-2);
  } else if (kind == "ds") {
    c.projection = ProjectionModel::kDoubleSphere;
    c.xi = uniform(-0.5, 1.0);
    c.alpha = uniform(0.0, 1.0);
    c.intrinsics.head<2>() *= 0.5;
  } else if (kind == "eucm") {
    c.projection = ProjectionModel::kEucm;
    c.alpha = uniform(0.0, 1.0);
    c.beta = uniform(0.3, 3.0);
    c.intrinsics.head<2>() *= 0.5;
  }
  return c;
}

struct Property {
  int valid = 0;                ///< calibrations validate() accepted
  double worst_px = 0.0;        ///< largest |project(lift_bearing(uv)) - uv| over them
  double worst_plane = 0.0;     ///< the same through lift() where it is finite
  double worst_jacobian = 0.0;  ///< largest relative Jacobian error
  std::string worst_case;       ///< the calibration and pixel of worst_px
};

Property check(const std::string& kind, int trials, std::uint32_t seed) {
  std::mt19937 rng(seed);
  Property out;
  for (int trial = 0; trial < trials; ++trial) {
    const CameraCalibration c = random_calibration(kind, &rng);
    if (!c.validate().empty()) continue;
    ++out.valid;
    const auto cam = make_camera(c);
    // A 24 x 24 grid over the image, borders included.
    for (int i = 0; i <= 23; ++i) {
      for (int j = 0; j <= 23; ++j) {
        const Eigen::Vector2d uv((c.width - 1.0) * i / 23.0, (c.height - 1.0) * j / 23.0);
        const Eigen::Vector3d f = cam->lift_bearing(uv);
        if (!f.allFinite()) continue;  // outside an image circle
        const double e = (cam->project(2.0 * f) - uv).norm();
        if (e > out.worst_px) {
          out.worst_px = e;
          char text[512];
          std::snprintf(
              text, sizeof(text),
              "%dx%d, intrinsics %.17g %.17g %.17g %.17g, distortion %.17g %.17g %.17g %.17g, "
              "xi %.17g alpha %.17g beta %.17g, pixel %.17g %.17g",
              c.width, c.height, c.intrinsics[0], c.intrinsics[1], c.intrinsics[2], c.intrinsics[3],
              c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3], c.xi, c.alpha,
              c.beta, uv.x(), uv.y());
          out.worst_case = text;
        }
        const Eigen::Vector2d xy = cam->lift(uv);
        if (xy.allFinite()) {
          out.worst_plane = std::max(
              out.worst_plane, (cam->project(Eigen::Vector3d(xy.x(), xy.y(), 1.0)) - uv).norm());
        }
        // The Jacobian at the pixel's ray, 3 m out.
        const Eigen::Vector3d p = 3.0 * f;
        Eigen::Matrix<double, 2, 3> J;
        cam->project(p, &J);
        Eigen::Matrix<double, 2, 3> Jn;
        const double h = 1e-6;
        bool finite = true;
        for (int k = 0; k < 3; ++k) {
          Eigen::Vector3d dp = Eigen::Vector3d::Zero();
          dp[k] = h;
          Jn.col(k) = (cam->project(p + dp) - cam->project(p - dp)) / (2.0 * h);
          finite = finite && Jn.col(k).allFinite();
        }
        if (!finite) continue;  // at the edge of the seen cone a step leaves it
        out.worst_jacobian =
            std::max(out.worst_jacobian, (J - Jn).norm() / std::max(1.0, Jn.norm()));
      }
    }
  }
  std::printf(
      "%-11s %3d of %d random calibrations valid: round trip %.1e px (bearing), %.1e px "
      "(plane), Jacobian %.1e\n",
      kind.c_str(), out.valid, trials, out.worst_px, out.worst_plane, out.worst_jacobian);
  return out;
}

TEST(CameraModelProperty, EveryValidCalibrationRoundTripsWithItsJacobian) {
  for (const std::string kind : {"radtan", "equidistant", "fov", "omni", "ds", "eucm"}) {
    const Property p = check(kind, 3000, 23);
    EXPECT_GE(p.valid, 1000) << kind;  // enough of them accepted for the property to mean much
    EXPECT_LT(p.worst_px, 1e-6) << kind << ": " << p.worst_case;
    EXPECT_LT(p.worst_plane, 1e-6) << kind;
    EXPECT_LT(p.worst_jacobian, 1e-4) << kind;
  }
}

}  // namespace
}  // namespace vins::frontend
