// Camera models: round trips, Jacobians, agreement with OpenCV and the EuRoC sensor.yaml.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/core.hpp>

#include "frontend/camera_model.h"

namespace vins::frontend {
namespace {

const std::string kSensorYaml =
    std::string(VINS_SHARED_DATA_DIR) + "/euroc_v101_static_clip/mav0/cam0/sensor.yaml";

CameraCalibration euroc_calibration() { return CameraCalibration{}; }

/// A TUM-VI-like 512x512 fisheye (Kalibr equidistant), corners beyond 90 deg off axis.
CameraCalibration wide_fisheye_calibration() {
  CameraCalibration c;
  c.width = 512;
  c.height = 512;
  c.intrinsics << 190.978, 190.973, 254.932, 256.897;
  c.distortion_model = DistortionModel::kEquidistant;
  c.distortion << 0.0034823894, 0.0007150348, -0.0020532361, 0.0002029367;
  return c;
}

/// A moderate fisheye on the EuRoC image size (every ray < 90 deg).
CameraCalibration moderate_fisheye_calibration() {
  CameraCalibration c;
  c.intrinsics << 360.0, 361.0, 370.0, 245.0;
  c.distortion_model = DistortionModel::kEquidistant;
  c.distortion << -0.012, 0.025, -0.017, 0.004;
  return c;
}

/// A unified-model (omni / MEI) camera on the EuRoC image size, 100 deg across.
CameraCalibration omni_calibration() {
  CameraCalibration c;
  c.projection = ProjectionModel::kOmni;
  c.xi = 1.0;
  c.intrinsics << 830.0, 828.0, 370.0, 245.0;
  c.distortion << -0.05, 0.01, 1e-4, -1e-4;
  return c;
}

/// A double sphere camera with TUM-VI-like parameters (512x512, about 195 deg across).
CameraCalibration double_sphere_calibration() {
  CameraCalibration c;
  c.width = 512;
  c.height = 512;
  c.projection = ProjectionModel::kDoubleSphere;
  c.xi = -0.18;
  c.alpha = 0.59;
  c.intrinsics << 158.3, 158.2, 254.3, 256.4;
  c.distortion.setZero();
  return c;
}

/// An extended unified camera on the EuRoC image size, beta != 1.
CameraCalibration eucm_calibration() {
  CameraCalibration c;
  c.projection = ProjectionModel::kEucm;
  c.alpha = 0.63;
  c.beta = 1.1;
  c.intrinsics << 420.0, 419.0, 370.0, 245.0;
  c.distortion.setZero();
  return c;
}

/// A fov (Devernay-Faugeras) camera on the EuRoC image size, about 100 deg across.
CameraCalibration fov_calibration() {
  CameraCalibration c;
  c.intrinsics << 430.0, 429.0, 370.0, 245.0;
  c.distortion_model = DistortionModel::kFov;
  c.distortion << 0.92, 0.0, 0.0, 0.0;
  return c;
}

/// A wide fov camera (512x512, as Basalt's fov calibrates fisheyes): corners beyond 90 deg.
CameraCalibration wide_fov_calibration() {
  CameraCalibration c;
  c.width = 512;
  c.height = 512;
  c.intrinsics << 190.0, 190.5, 255.0, 256.5;
  c.distortion_model = DistortionModel::kFov;
  c.distortion << 0.95, 0.0, 0.0, 0.0;
  return c;
}

/// The omni camera with zero distortion that an extended unified camera with beta = 1 is:
/// xi = alpha / (1 - alpha), focal lengths / (1 - alpha).
CameraCalibration omni_of_unit_beta_eucm(const CameraCalibration& eucm) {
  CameraCalibration c = eucm;
  c.projection = ProjectionModel::kOmni;
  c.xi = eucm.alpha / (1.0 - eucm.alpha);
  c.alpha = 0.0;
  c.beta = 1.0;
  c.intrinsics.head<2>() /= 1.0 - eucm.alpha;
  return c;
}

CameraCalibration read_sensor_yaml(const std::string& path) {
  cv::FileStorage fs(path, cv::FileStorage::READ);
  if (!fs.isOpened()) throw std::runtime_error("cannot open " + path);
  std::vector<int> resolution;
  std::vector<double> intrinsics, distortion;
  std::string model;
  fs["resolution"] >> resolution;
  fs["intrinsics"] >> intrinsics;
  fs["distortion_coefficients"] >> distortion;
  fs["distortion_model"] >> model;
  if (resolution.size() != 2 || intrinsics.size() != 4 || distortion.size() != 4) {
    throw std::runtime_error("unexpected sensor.yaml layout in " + path);
  }
  CameraCalibration c;
  c.width = resolution[0];
  c.height = resolution[1];
  c.intrinsics << intrinsics[0], intrinsics[1], intrinsics[2], intrinsics[3];
  c.distortion << distortion[0], distortion[1], distortion[2], distortion[3];
  c.distortion_model = parse_distortion_model(model);
  return c;
}

cv::Mat camera_matrix(const CameraCalibration& c) {
  return (cv::Mat_<double>(3, 3) << c.intrinsics[0], 0, c.intrinsics[2], 0, c.intrinsics[1],
          c.intrinsics[3], 0, 0, 1);
}

cv::Mat dist_coeffs(const CameraCalibration& c) {
  return (cv::Mat_<double>(1, 4) << c.distortion[0], c.distortion[1], c.distortion[2],
          c.distortion[3]);
}

/// Max |project(lift(uv)) - uv| over a 2 px grid covering the whole image including borders.
double max_round_trip_error(const CameraModel& cam, bool via_bearing) {
  const CameraCalibration& c = cam.calibration();
  double worst = 0.0;
  for (double v = 0.0; v <= c.height - 1.0;
       v += (v + 2.0 > c.height - 1.0 && v < c.height - 1.0) ? (c.height - 1.0 - v) : 2.0) {
    for (double u = 0.0; u <= c.width - 1.0;
         u += (u + 2.0 > c.width - 1.0 && u < c.width - 1.0) ? (c.width - 1.0 - u) : 2.0) {
      const Eigen::Vector2d uv(u, v);
      Eigen::Vector3d p;
      if (via_bearing) {
        p = 3.0 * cam.lift_bearing(uv);
      } else {
        const Eigen::Vector2d xy = cam.lift(uv);
        p = Eigen::Vector3d(xy.x(), xy.y(), 1.0) * 2.5;
      }
      worst = std::max(worst, (cam.project(p) - uv).norm());
    }
  }
  return worst;
}

TEST(CameraModel, RadialTangentialRoundTripWholeImage) {
  const auto cam = make_camera(euroc_calibration());
  EXPECT_LT(max_round_trip_error(*cam, false), 1e-6);
  EXPECT_LT(max_round_trip_error(*cam, true), 1e-6);
}

TEST(CameraModel, EquidistantRoundTripWholeImage) {
  const auto cam = make_camera(moderate_fisheye_calibration());
  EXPECT_LT(max_round_trip_error(*cam, false), 1e-6);
  EXPECT_LT(max_round_trip_error(*cam, true), 1e-6);
}

TEST(CameraModel, OmniRoundTripWholeImage) {
  const auto cam = make_camera(omni_calibration());
  EXPECT_LT(max_round_trip_error(*cam, false), 1e-6);
  EXPECT_LT(max_round_trip_error(*cam, true), 1e-6);
  EXPECT_NEAR(cam->lift_bearing(Eigen::Vector2d(0.0, 0.0)).norm(), 1.0, 1e-12);
}

TEST(CameraModel, OmniBeyondXiOneHasAnImageCircle) {
  // A camodocal MEI calibration of a wide lens (xi near 2, as LVI-SAM publishes one): the image
  // corners lie outside the model's circle r^2 < 1 / (xi^2 - 1) and have no ray. That is not a
  // distortion that folds: the calibration is valid, those pixels lift to NaN.
  CameraCalibration c;
  c.width = 720;
  c.height = 540;
  c.projection = ProjectionModel::kOmni;
  c.xi = 1.9927;
  c.intrinsics << 669.9, 669.1, 360.0, 270.0;
  c.distortion << -0.0399, 0.1516, 0.0, 0.0;
  EXPECT_EQ(c.validate(), std::vector<std::string>());
  const auto cam = make_camera(c);
  EXPECT_FALSE(cam->lift_bearing(Eigen::Vector2d(0.0, 0.0)).allFinite());
  EXPECT_FALSE(cam->lift(Eigen::Vector2d(0.0, 0.0)).allFinite());
  const Eigen::Vector2d centre(400.0, 300.0);
  EXPECT_LT((cam->project(3.0 * cam->lift_bearing(centre)) - centre).norm(), 1e-9);
  // Rays with s_z <= -1 / xi fold onto the front branch: not seen.
  EXPECT_FALSE(cam->project(Eigen::Vector3d(0.0, 0.0, -1.0)).allFinite());
  EXPECT_FALSE(cam->project(Eigen::Vector3d(0.2, 0.0, -1.0)).allFinite());
  EXPECT_TRUE(cam->project(Eigen::Vector3d(1.0, 0.0, -0.3)).allFinite());  // s_z -0.29 > -0.50
}

TEST(CameraModel, OmniWithXiZeroIsThePinhole) {
  CameraCalibration c = omni_calibration();
  c.xi = 0.0;
  CameraCalibration pinhole = c;
  pinhole.projection = ProjectionModel::kPinhole;
  const auto omni = make_camera(c);
  const auto plain = make_camera(pinhole);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-1, 0.5, 3)}) {
    EXPECT_LT((omni->project(p) - plain->project(p)).norm(), 1e-9);
  }
  EXPECT_LT((omni->lift(Eigen::Vector2d(100, 50)) - plain->lift(Eigen::Vector2d(100, 50))).norm(),
            1e-12);
}

TEST(CameraModel, OmniMatchesOpenCvOmnidir) {
  // cv::omnidir (opencv_contrib's ccalib) implements the same unified model.
  const CameraCalibration c = omni_calibration();
  const auto cam = make_camera(c);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> xy(-1.0, 1.0), z(0.5, 6.0);
  std::vector<cv::Vec3d> points;
  for (int i = 0; i < 200; ++i) {
    const double d = z(rng);
    points.emplace_back(xy(rng) * d, xy(rng) * d, d);
  }
  const cv::Matx33d K(c.intrinsics[0], 0.0, c.intrinsics[2], 0.0, c.intrinsics[1], c.intrinsics[3],
                      0.0, 0.0, 1.0);
  const cv::Vec4d D(c.distortion[0], c.distortion[1], c.distortion[2], c.distortion[3]);
  std::vector<cv::Vec2d> expected;
  cv::omnidir::projectPoints(points, expected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, c.xi, D);
  double worst = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d uv =
        cam->project(Eigen::Vector3d(points[i][0], points[i][1], points[i][2]));
    worst = std::max(worst, (uv - Eigen::Vector2d(expected[i][0], expected[i][1])).norm());
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(CameraModel, WideFisheyeBearingsBeyondNinetyDegrees) {
  const auto cam = make_camera(wide_fisheye_calibration());
  EXPECT_LT(max_round_trip_error(*cam, true), 1e-6);
  // A corner looks backwards (z < 0): not on the normalized plane, lift says so with NaN.
  const Eigen::Vector3d corner = cam->lift_bearing(Eigen::Vector2d(0.0, 0.0));
  EXPECT_LT(corner.z(), 0.0);
  EXPECT_NEAR(corner.norm(), 1.0, 1e-12);
  EXPECT_TRUE(std::isnan(cam->lift(Eigen::Vector2d(0.0, 0.0)).x()));
  // The centre region is fine on the plane.
  const Eigen::Vector2d xy = cam->lift(Eigen::Vector2d(300.0, 200.0));
  EXPECT_LT((cam->project(Eigen::Vector3d(xy.x(), xy.y(), 1.0)) - Eigen::Vector2d(300, 200)).norm(),
            1e-9);
}

TEST(CameraModel, FovRoundTripWholeImage) {
  const auto cam = make_camera(fov_calibration());
  EXPECT_LT(max_round_trip_error(*cam, false), 1e-6);
  EXPECT_LT(max_round_trip_error(*cam, true), 1e-6);
  const auto wide = make_camera(wide_fov_calibration());
  EXPECT_LT(max_round_trip_error(*wide, true), 1e-6);
  // The wide camera's corner looks backwards: a bearing, but no point on the normalized plane.
  const Eigen::Vector3d corner = wide->lift_bearing(Eigen::Vector2d(0.0, 0.0));
  EXPECT_LT(corner.z(), 0.0);
  EXPECT_NEAR(corner.norm(), 1.0, 1e-12);
  EXPECT_TRUE(std::isnan(wide->lift(Eigen::Vector2d(0.0, 0.0)).x()));
  // Radii of pi / w and beyond belong to no ray.
  const double beyond = wide_fov_calibration().intrinsics[0] * M_PI / 0.95;
  EXPECT_TRUE(std::isnan(wide->lift_bearing(Eigen::Vector2d(255.0 + beyond, 256.5)).x()));
}

TEST(CameraModel, FovIsDevernayFaugerasOnTheNormalizedPlane) {
  // Kalibr's pinhole-fov: r_d = atan(2 r tan(w / 2)) / w on the plane, the point scaled by
  // r_d / r. Here written out again, independently of the model's angle form.
  const CameraCalibration c = fov_calibration();
  const auto cam = make_camera(c);
  const double w = c.distortion[0];
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> xy(-1.2, 1.2);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d m(xy(rng), xy(rng));
    const double r = m.norm();
    const double scale = std::atan(2.0 * r * std::tan(0.5 * w)) / (w * r);
    const Eigen::Vector2d expected(c.intrinsics[0] * scale * m.x() + c.intrinsics[2],
                                   c.intrinsics[1] * scale * m.y() + c.intrinsics[3]);
    EXPECT_LT((cam->project(Eigen::Vector3d(m.x(), m.y(), 1.0) * 3.0) - expected).norm(), 1e-9)
        << m.transpose();
  }
  // At the centre a pixel is 2 tan(w / 2) / w units of the plane's fu.
  EXPECT_NEAR(c.image_scale(), 2.0 * std::tan(0.5 * w) / w, 1e-15);
  EXPECT_NEAR(cam->focal_length(), 429.5 * 2.0 * std::tan(0.5 * w) / w, 1e-9);
  EXPECT_TRUE(c.pixels_follow_angle());
  // A small w is the pinhole.
  CameraCalibration small = c;
  small.distortion[0] = 1e-4;
  CameraCalibration pinhole = c;
  pinhole.distortion_model = DistortionModel::kRadialTangential;
  pinhole.distortion.setZero();
  const auto a = make_camera(small);
  const auto b = make_camera(pinhole);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.4, -0.3, 1.0), Eigen::Vector3d(-0.8, 0.5, 2.0),
                                   Eigen::Vector3d(0, 0, 1)}) {
    EXPECT_LT((a->project(p) - b->project(p)).norm(), 1e-5) << p.transpose();
  }
}

TEST(CameraModel, ClosedFormModelsRoundTripWholeImage) {
  for (const CameraCalibration& c : {double_sphere_calibration(), eucm_calibration()}) {
    const auto cam = make_camera(c);
    int pixels = 0, seen = 0, beyond_ninety = 0;
    double worst = 0.0;
    for (int v = 0; v < c.height; v += 3) {
      for (int u = 0; u < c.width; u += 3) {
        ++pixels;
        const Eigen::Vector2d uv(u, v);
        const Eigen::Vector3d f = cam->lift_bearing(uv);
        if (!f.allFinite()) continue;  // outside the image circle
        ++seen;
        EXPECT_NEAR(f.norm(), 1.0, 1e-12);
        worst = std::max(worst, (cam->project(2.5 * f) - uv).norm());
        if (f.z() <= 0.0) {
          ++beyond_ninety;
          EXPECT_FALSE(cam->lift(uv).allFinite());
        } else {
          EXPECT_LT((cam->lift(uv) - f.head<2>() / f.z()).norm(), 1e-9);
        }
      }
    }
    EXPECT_LT(worst, 1e-9) << to_string(c.projection);
    // Every pixel has a ray (the image circles lie beyond the corners:
    // ClosedFormModelsSeeTheirCone); the double sphere's corners see beyond 90 deg (TUM VI's
    // 195 deg lens).
    EXPECT_EQ(seen, pixels) << to_string(c.projection);
    if (c.projection == ProjectionModel::kDoubleSphere) {
      EXPECT_GT(beyond_ninety, 1000);
    }
  }
}

TEST(CameraModel, ClosedFormModelsReduceToTheUnifiedModel) {
  // eucm with beta = 1 is the omni model with xi = alpha / (1 - alpha) and f / (1 - alpha); a
  // double sphere with alpha = 0 is the omni model with its xi; with xi = 0 it is eucm with
  // beta = 1. OmniCamera agrees with OpenCV's omnidir (OmniMatchesOpenCvOmnidir).
  CameraCalibration eucm = eucm_calibration();
  eucm.beta = 1.0;
  CameraCalibration ds_alpha0 = double_sphere_calibration();
  ds_alpha0.xi = 0.6;
  ds_alpha0.alpha = 0.0;
  CameraCalibration omni_xi = ds_alpha0;
  omni_xi.projection = ProjectionModel::kOmni;
  CameraCalibration ds_xi0 = double_sphere_calibration();
  ds_xi0.xi = 0.0;
  CameraCalibration eucm_of_ds = ds_xi0;
  eucm_of_ds.projection = ProjectionModel::kEucm;
  const std::vector<std::pair<CameraCalibration, CameraCalibration>> pairs = {
      {eucm, omni_of_unit_beta_eucm(eucm)}, {ds_alpha0, omni_xi}, {ds_xi0, eucm_of_ds}};
  for (const auto& [a, b] : pairs) {
    const auto ca = make_camera(a);
    const auto cb = make_camera(b);
    for (const Eigen::Vector3d& p :
         {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-1.0, 0.5, 0.4),
          Eigen::Vector3d(2.0, 1.0, -0.3), Eigen::Vector3d(0.0, 0.0, 1.0)}) {
      const Eigen::Vector2d ua = ca->project(p), ub = cb->project(p);
      ASSERT_TRUE(ua.allFinite()) << to_string(a.projection) << " " << p.transpose();
      EXPECT_LT((ua - ub).norm(), 1e-9) << to_string(a.projection) << " " << p.transpose();
      EXPECT_LT((ca->lift_bearing(ua) - cb->lift_bearing(ub)).norm(), 1e-12);
    }
  }
}

TEST(CameraModel, ClosedFormModelsSeeTheirCone) {
  // The unified model sees s_z > -min(xi, 1 / xi); eucm with beta = 1 is that model with
  // xi = alpha / (1 - alpha), the double sphere with alpha = 0 that model with its xi.
  for (const double alpha : {0.3, 0.5, 0.63, 0.8}) {
    CameraCalibration c = eucm_calibration();
    c.beta = 1.0;
    c.alpha = alpha;
    const double xi = alpha / (1.0 - alpha);
    EXPECT_NEAR(c.max_ray_angle(), std::acos(-std::min(xi, 1.0 / xi)), 1e-6) << alpha;
  }
  CameraCalibration ds = double_sphere_calibration();
  ds.alpha = 0.0;
  ds.xi = 0.4;
  EXPECT_NEAR(ds.max_ray_angle(), std::acos(-0.4), 1e-6);

  // With xi = 1 the double sphere's shifted centre lies on its first sphere: the seen rays map
  // within radius 1 / alpha on the normalized plane, and the pixels beyond have no ray (the
  // formula's other root would put them on the backward axis).
  CameraCalibration ds_xi1 = double_sphere_calibration();
  ds_xi1.xi = 1.0;
  ds_xi1.alpha = 0.7;
  ds_xi1.intrinsics << 100.0, 100.0, 256.0, 256.0;
  const auto xi1 = make_camera(ds_xi1);
  EXPECT_FALSE(xi1->lift_bearing(Eigen::Vector2d(256.0 + 150.0, 256.0)).allFinite());
  const Eigen::Vector3d near_rim = xi1->lift_bearing(Eigen::Vector2d(256.0 + 140.0, 256.0));
  ASSERT_TRUE(near_rim.allFinite());
  EXPECT_LT((xi1->project(near_rim) - Eigen::Vector2d(256.0 + 140.0, 256.0)).norm(), 1e-9);

  // Just inside the cone a ray projects (onto the image circle's edge); just outside it does not,
  // and the pixels further out than the edge have no ray.
  for (const CameraCalibration& c : {double_sphere_calibration(), eucm_calibration()}) {
    const auto cam = make_camera(c);
    const double theta = c.max_ray_angle();
    EXPECT_GT(theta, M_PI / 2.0) << to_string(c.projection);
    const Eigen::Vector3d inside(std::sin(theta - 1e-4), 0.0, std::cos(theta - 1e-4));
    const Eigen::Vector3d outside(std::sin(theta + 1e-4), 0.0, std::cos(theta + 1e-4));
    const Eigen::Vector2d edge = cam->project(inside);
    ASSERT_TRUE(edge.allFinite()) << to_string(c.projection);
    EXPECT_FALSE(cam->project(outside).allFinite()) << to_string(c.projection);
    EXPECT_LT((cam->lift_bearing(edge) - inside).norm(), 1e-6);
    const Eigen::Vector2d pp(c.intrinsics[2], c.intrinsics[3]);
    EXPECT_FALSE(cam->lift_bearing(pp + 1.01 * (edge - pp)).allFinite()) << to_string(c.projection);
    // The radius grows with the angle up to the edge.
    double last = 0.0;
    for (int i = 1; i <= 100; ++i) {
      const double t = (theta - 1e-4) * i / 100.0;
      const double r = cam->project(Eigen::Vector3d(std::sin(t), 0.0, std::cos(t))).x() - pp.x();
      EXPECT_GT(r, last);
      last = r;
    }
  }
}

/// The 90th percentile and the median of the pixel distance between where two calibrations of one
/// lens put the same rays: each pixel of a grid lifted by `a`, projected by `b` (pixels where
/// either has no ray skipped).
std::pair<double, double> disagreement_px(const CameraModel& a, const CameraModel& b) {
  std::vector<double> d;
  const CameraCalibration& c = a.calibration();
  for (int v = 0; v < c.height; v += 8) {
    for (int u = 0; u < c.width; u += 8) {
      const Eigen::Vector2d uv(u, v);
      const Eigen::Vector2d back = b.project(3.0 * a.lift_bearing(uv));
      if (back.allFinite()) d.push_back((back - uv).norm());
    }
  }
  std::sort(d.begin(), d.end());
  return {d[d.size() * 9 / 10], d[d.size() / 2]};
}

TEST(CameraModel, PublishedDoubleSphereCalibrationsAgreeWithKalibrs) {
  // Basalt publishes double sphere calibrations of EuRoC's and TUM VI's cam0
  // (data/euroc_ds_calib.json, data/tumvi_512_ds_calib.json in its repository); the datasets
  // publish Kalibr's radial-tangential and equidistant ones. Two calibrations of one lens put
  // each ray on nearly the same pixel: the double sphere model as implemented here must agree
  // with the other models to the calibrations' own differences (principal points 1.3 and 0.03 px
  // apart), which a wrong model (xi's sign, the two spheres' order) would exceed many times over
  // towards the borders.
  CameraCalibration euroc_ds;
  euroc_ds.projection = ProjectionModel::kDoubleSphere;
  euroc_ds.xi = -0.2409573942178872;
  euroc_ds.alpha = 0.566996899163044;
  euroc_ds.intrinsics << 349.7560023050409, 348.72454229977037, 365.89440762590149,
      249.32995565708704;
  euroc_ds.distortion.setZero();
  const auto [euroc_p90, euroc_median] =
      disagreement_px(*make_camera(read_sensor_yaml(kSensorYaml)), *make_camera(euroc_ds));
  CameraCalibration tumvi_ds = double_sphere_calibration();
  tumvi_ds.xi = -0.17213086034353243;
  tumvi_ds.alpha = 0.5931177593944744;
  tumvi_ds.intrinsics << 158.28600034966977, 158.2743455478755, 254.96116578191653,
      256.8894394501779;
  const auto [tumvi_p90, tumvi_median] =
      disagreement_px(*make_camera(wide_fisheye_calibration()), *make_camera(tumvi_ds));
  std::printf("EuRoC cam0, Kalibr radtan -> Basalt ds: median %.2f px, 90 %% %.2f px\n",
              euroc_median, euroc_p90);
  std::printf("TUM VI cam0, Kalibr equidistant -> Basalt ds: median %.2f px, 90 %% %.2f px\n",
              tumvi_median, tumvi_p90);
  // Measured 1.64 / 2.10 px and 0.36 / 0.70 px; with xi's sign flipped 92 / 135 px and 53 / 61 px.
  EXPECT_LT(euroc_median, 2.5);
  EXPECT_LT(euroc_p90, 3.5);
  EXPECT_LT(tumvi_median, 0.6);
  EXPECT_LT(tumvi_p90, 1.2);
  for (CameraCalibration wrong : {euroc_ds, tumvi_ds}) {
    wrong.xi = -wrong.xi;
    const CameraCalibration kalibr =
        wrong.width == 512 ? wide_fisheye_calibration() : read_sensor_yaml(kSensorYaml);
    EXPECT_GT(disagreement_px(*make_camera(kalibr), *make_camera(wrong)).second, 30.0);
  }
}

TEST(CameraModel, LiftOfPrincipalPointIsTheAxis) {
  for (const CameraCalibration& c :
       {euroc_calibration(), moderate_fisheye_calibration(), omni_calibration(),
        double_sphere_calibration(), eucm_calibration(), fov_calibration()}) {
    const auto cam = make_camera(c);
    const Eigen::Vector2d pp(c.intrinsics[2], c.intrinsics[3]);
    EXPECT_LT(cam->lift(pp).norm(), 1e-12);
    EXPECT_LT((cam->lift_bearing(pp) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
    EXPECT_LT((cam->project(Eigen::Vector3d(0, 0, 4.0)) - pp).norm(), 1e-12);
  }
}

void check_jacobian(const CameraModel& cam, std::mt19937* rng) {
  std::uniform_real_distribution<double> xy(-0.6, 0.6), z(0.3, 8.0);
  for (int trial = 0; trial < 200; ++trial) {
    const double depth = z(*rng);
    Eigen::Vector3d p(xy(*rng) * depth, xy(*rng) * depth, depth);
    if (trial == 0) p << 0.0, 0.0, 2.0;       // on the axis
    if (trial == 1) p << 1e-12, -1e-12, 1.0;  // next to the axis
    Eigen::Matrix<double, 2, 3> J;
    cam.project(p, &J);
    Eigen::Matrix<double, 2, 3> Jn;
    const double h = 1e-6 * std::max(1.0, p.norm());
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[k] = h;
      Jn.col(k) = (cam.project(p + dp) - cam.project(p - dp)) / (2.0 * h);
    }
    EXPECT_LT((J - Jn).norm(), 1e-5 * std::max(1.0, Jn.norm())) << "p = " << p.transpose();
  }
}

TEST(CameraModel, ProjectionJacobianMatchesNumeric) {
  std::mt19937 rng(7);
  check_jacobian(*make_camera(euroc_calibration()), &rng);
  check_jacobian(*make_camera(moderate_fisheye_calibration()), &rng);
  check_jacobian(*make_camera(wide_fisheye_calibration()), &rng);
  check_jacobian(*make_camera(omni_calibration()), &rng);
  check_jacobian(*make_camera(double_sphere_calibration()), &rng);
  check_jacobian(*make_camera(eucm_calibration()), &rng);
  check_jacobian(*make_camera(fov_calibration()), &rng);
  check_jacobian(*make_camera(wide_fov_calibration()), &rng);
}

TEST(CameraModel, ProjectMatchesOpenCv) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(-0.5, 0.5), z(0.5, 5.0);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < 100; ++i) {
    const double d = z(rng);
    pts.emplace_back(xy(rng) * d, xy(rng) * d, d);
  }
  const cv::Mat zero = cv::Mat::zeros(3, 1, CV_64F);
  for (const CameraCalibration& c : {euroc_calibration(), moderate_fisheye_calibration()}) {
    const auto cam = make_camera(c);
    std::vector<cv::Point2d> ref;
    if (c.distortion_model == DistortionModel::kRadialTangential) {
      cv::projectPoints(pts, zero, zero, camera_matrix(c), dist_coeffs(c), ref);
    } else {
      cv::fisheye::projectPoints(pts, ref, zero, zero, camera_matrix(c), dist_coeffs(c));
    }
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector2d uv = cam->project(Eigen::Vector3d(pts[i].x, pts[i].y, pts[i].z));
      EXPECT_NEAR(uv.x(), ref[i].x, 1e-9);
      EXPECT_NEAR(uv.y(), ref[i].y, 1e-9);
    }
  }
}

TEST(CameraModel, EurocSensorYamlAgreesWithOpenCvUndistortPoints) {
  const CameraCalibration c = read_sensor_yaml(kSensorYaml);
  EXPECT_EQ(c.width, 752);
  EXPECT_EQ(c.height, 480);
  EXPECT_EQ(c.distortion_model, DistortionModel::kRadialTangential);
  EXPECT_DOUBLE_EQ(c.intrinsics[0], 458.654);
  EXPECT_DOUBLE_EQ(c.distortion[3], 1.76187114e-05);
  EXPECT_TRUE(c.validate().empty());
  const auto cam = make_camera(c);

  std::vector<cv::Point2d> pix;
  for (int v = 0; v < c.height; v += 8) {
    for (int u = 0; u < c.width; u += 8) pix.emplace_back(u, v);
  }
  pix.emplace_back(c.width - 1, c.height - 1);
  std::vector<cv::Point2d> ref;
  cv::undistortPoints(pix, ref, camera_matrix(c), dist_coeffs(c), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT, 500, 0.0));
  std::vector<Eigen::Vector2d> uv, xy;
  for (const cv::Point2d& p : pix) uv.emplace_back(p.x, p.y);
  cam->undistort_points(uv, &xy);
  ASSERT_EQ(xy.size(), uv.size());
  for (std::size_t i = 0; i < pix.size(); ++i) {
    EXPECT_NEAR(xy[i].x(), ref[i].x, 1e-4) << "pixel " << pix[i];
    EXPECT_NEAR(xy[i].y(), ref[i].y, 1e-4) << "pixel " << pix[i];
    EXPECT_EQ(xy[i], cam->lift(uv[i]));
  }
  // undistort_pixel is the pinhole pixel of the same ray.
  const Eigen::Vector2d up = cam->undistort_pixel(Eigen::Vector2d(10.0, 20.0));
  const Eigen::Vector2d n = cam->lift(Eigen::Vector2d(10.0, 20.0));
  EXPECT_NEAR(up.x(), c.intrinsics[0] * n.x() + c.intrinsics[2], 1e-9);
  EXPECT_NEAR(up.y(), c.intrinsics[1] * n.y() + c.intrinsics[3], 1e-9);
}

TEST(CameraModel, FisheyeAgreesWithOpenCvUndistortPoints) {
  const CameraCalibration c = moderate_fisheye_calibration();
  const auto cam = make_camera(c);
  std::vector<cv::Point2d> pix;
  for (int v = 0; v < c.height; v += 16) {
    for (int u = 0; u < c.width; u += 16) pix.emplace_back(u, v);
  }
  std::vector<cv::Point2d> ref;
  cv::fisheye::undistortPoints(
      pix, ref, camera_matrix(c), dist_coeffs(c), cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-14));
  for (std::size_t i = 0; i < pix.size(); ++i) {
    const Eigen::Vector2d xy = cam->lift(Eigen::Vector2d(pix[i].x, pix[i].y));
    EXPECT_NEAR(xy.x(), ref[i].x, 1e-6) << "pixel " << pix[i];
    EXPECT_NEAR(xy.y(), ref[i].y, 1e-6) << "pixel " << pix[i];
  }
}

TEST(CameraModel, ValidateRejectsBadCalibrations) {
  CameraCalibration c;
  c.intrinsics[0] = -1.0;
  EXPECT_FALSE(c.validate().empty());
  EXPECT_THROW(make_camera(c), std::invalid_argument);

  c = CameraCalibration{};
  c.width = 0;
  EXPECT_FALSE(c.validate().empty());

  c = CameraCalibration{};
  c.intrinsics[2] = 2000.0;
  EXPECT_FALSE(c.validate().empty());

  c = CameraCalibration{};
  c.distortion[0] = std::nan("");
  EXPECT_FALSE(c.validate().empty());

  // Strong barrel distortion folds over inside the image: not invertible.
  c = CameraCalibration{};
  c.distortion << -1.5, 0.0, 0.0, 0.0;
  const std::vector<std::string> e = c.validate();
  ASSERT_FALSE(e.empty());
  EXPECT_NE(e[0].find("not invertible"), std::string::npos) << e[0];

  // Asking a model class for the other model's calibration is an error.
  EXPECT_THROW(AngularCamera{CameraCalibration{}}, std::invalid_argument);
  EXPECT_THROW(RadialTangentialCamera{moderate_fisheye_calibration()}, std::invalid_argument);
  EXPECT_THROW(RadialTangentialCamera{omni_calibration()}, std::invalid_argument);
  EXPECT_THROW(OmniCamera{CameraCalibration{}}, std::invalid_argument);

  // Omni: xi in [0, 10], radial-tangential only; xi on a pinhole is a mistake.
  c = omni_calibration();
  c.xi = -0.5;
  EXPECT_EQ(c.validate(), std::vector<std::string>({"xi must be in [0, 10]"}));
  c = omni_calibration();
  c.distortion_model = DistortionModel::kEquidistant;
  EXPECT_EQ(c.validate(), std::vector<std::string>(
                              {"distortion_model must be radial-tangential for an omni camera"}));
  c = CameraCalibration{};
  c.xi = 1.0;
  EXPECT_EQ(c.validate(),
            std::vector<std::string>({"xi is for omni and ds cameras only (0 otherwise)"}));

  // Double sphere and extended unified: their parameters' ranges, no distortion of their own,
  // and their parameters on another model are a mistake.
  c = double_sphere_calibration();
  c.xi = -1.0;
  EXPECT_EQ(c.validate(), std::vector<std::string>({"xi must be in (-1, 1] for a ds camera"}));
  c = double_sphere_calibration();
  c.alpha = 1.2;
  EXPECT_EQ(c.validate(), std::vector<std::string>({"alpha must be in [0, 1]"}));
  c = double_sphere_calibration();
  c.distortion[0] = 0.01;
  EXPECT_EQ(c.validate(), std::vector<std::string>({"distortion must be [0, 0, 0, 0] for a ds "
                                                    "camera (the model has no distortion)"}));
  c = eucm_calibration();
  c.distortion_model = DistortionModel::kEquidistant;
  EXPECT_EQ(c.validate(), std::vector<std::string>({"distortion_model must be left out for a eucm "
                                                    "camera (the model has no distortion)"}));
  c = eucm_calibration();
  c.beta = 0.0;
  EXPECT_EQ(c.validate(), std::vector<std::string>({"beta must be in (0, 100]"}));
  c = eucm_calibration();
  c.xi = 0.5;
  EXPECT_EQ(c.validate(),
            std::vector<std::string>({"xi is for omni and ds cameras only (0 otherwise)"}));
  c = double_sphere_calibration();
  c.beta = 2.0;
  EXPECT_EQ(c.validate(),
            std::vector<std::string>({"beta is for eucm cameras only (1 otherwise)"}));
  c = omni_calibration();
  c.alpha = 0.5;
  EXPECT_EQ(c.validate(),
            std::vector<std::string>({"alpha is for ds and eucm cameras only (0 otherwise)"}));
  EXPECT_THROW(DoubleSphereCamera{eucm_calibration()}, std::invalid_argument);
  EXPECT_THROW(EucmCamera{double_sphere_calibration()}, std::invalid_argument);
  EXPECT_EQ(to_string(ProjectionModel::kDoubleSphere), "ds");
  EXPECT_EQ(to_string(ProjectionModel::kEucm), "eucm");

  // fov: w in (0, 3], one coefficient, pinhole only.
  for (const double w : {0.0, -0.5, 3.01, M_PI, 3.5}) {
    c = fov_calibration();
    c.distortion[0] = w;
    EXPECT_EQ(c.validate(),
              std::vector<std::string>({"distortion w must be in (0, 3] for the fov model"}))
        << w;
  }
  c = fov_calibration();
  c.distortion[0] = 3.0;
  c.intrinsics.head<2>() *= 1.2;  // the image circle (pi / w) then covers the corners
  EXPECT_EQ(c.validate(), std::vector<std::string>());
  // The wide camera's corners with w = 3: beyond the image circle, pi / w on the plane.
  c = wide_fov_calibration();
  c.distortion[0] = 3.0;
  EXPECT_EQ(c.validate(), std::vector<std::string>({"pixel 0, 0 lies beyond the fov model's image "
                                                    "circle (radius pi / w on the normalized "
                                                    "plane, 199.229 px)"}));
  c = fov_calibration();
  c.distortion[1] = 0.01;
  EXPECT_EQ(c.validate(), std::vector<std::string>({"distortion must be [w, 0, 0, 0] for the fov "
                                                    "model (one coefficient)"}));
  c = omni_calibration();
  c.distortion_model = DistortionModel::kFov;
  c.distortion << 0.9, 0.0, 0.0, 0.0;
  EXPECT_EQ(c.validate(), std::vector<std::string>(
                              {"distortion_model must be radial-tangential for an omni camera"}));
  EXPECT_THROW(RadialTangentialCamera{fov_calibration()}, std::invalid_argument);
  EXPECT_NO_THROW(AngularCamera{fov_calibration()});
}

TEST(CameraModel, ParseDistortionModelNames) {
  EXPECT_EQ(parse_distortion_model("radial-tangential"), DistortionModel::kRadialTangential);
  EXPECT_EQ(parse_distortion_model("radtan"), DistortionModel::kRadialTangential);
  EXPECT_EQ(parse_distortion_model("equidistant"), DistortionModel::kEquidistant);
  EXPECT_EQ(parse_distortion_model("fisheye"), DistortionModel::kEquidistant);
  EXPECT_EQ(parse_distortion_model("fov"), DistortionModel::kFov);
  EXPECT_THROW(parse_distortion_model("omni"), std::invalid_argument);
  EXPECT_EQ(to_string(DistortionModel::kEquidistant), "equidistant");
  EXPECT_EQ(to_string(DistortionModel::kFov), "fov");
  EXPECT_FALSE(is_angular(DistortionModel::kRadialTangential));
  EXPECT_TRUE(is_angular(DistortionModel::kEquidistant));
  EXPECT_TRUE(is_angular(DistortionModel::kFov));
}

}  // namespace
}  // namespace vins::frontend
