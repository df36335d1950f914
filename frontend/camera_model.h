// Camera models: pixel <-> bearing, with the projection Jacobian.
//
// Conventions (Kalibr / EuRoC sensor.yaml, identical to OpenCV's):
//  - radial-tangential (OpenCV pinhole "plumb bob" with k3 = 0): for x = X/Z, y = Y/Z,
//    r2 = x^2 + y^2, xd = x (1 + k1 r2 + k2 r2^2) + 2 p1 x y + p2 (r2 + 2 x^2),
//    yd = y (1 + k1 r2 + k2 r2^2) + p1 (r2 + 2 y^2) + 2 p2 x y, u = fu xd + cu, v = fv yd + cv.
//  - omni (the unified model of Mei & Rives, Kalibr's omni, camodocal's MEI) with
//    radial-tangential distortion: the point is put on the unit sphere, s = p / |p|, and
//    projected from (0, 0, -xi): (x, y) = (s_x, s_y) / (s_z + xi); then radial-tangential
//    distortion and fu, fv, cu, cv as above. xi = 0 is the pinhole. The model sees the rays
//    with s_z > -min(xi, 1 / xi); for xi > 1, pixels beyond r^2 = 1 / (xi^2 - 1) on the plane
//    (outside the image circle) have no ray.
//  - equidistant / Kannala-Brandt (OpenCV fisheye): theta = atan2(sqrt(X^2 + Y^2), Z),
//    theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//    (xd, yd) = theta_d (X, Y) / sqrt(X^2 + Y^2), u = fu xd + cu, v = fv yd + cv.
//  - fov (Devernay and Faugeras 2001; Kalibr's pinhole-fov, Basalt's fov, PTAM's and DSO's
//    ATAN / FOV camera), one coefficient w: for r = sqrt(x^2 + y^2) on the normalized plane,
//    r_d = atan(2 r tan(w / 2)) / w, (xd, yd) = (x, y) r_d / r. Written in the angle theta off
//    the axis, r_d = atan2(2 tan(w / 2) sin theta, cos theta) / w, which goes on beyond 90 deg
//    (as Basalt's does) up to r_d = pi / w at theta = pi, and inverts in closed form:
//    theta = atan2(sin(w r_d), 2 tan(w / 2) cos(w r_d)).
//  - double sphere (Usenko, Demmel and Cremers 2018; Kalibr's ds), no distortion:
//    d1 = |p|, zeta = xi d1 + Z, d2 = sqrt(X^2 + Y^2 + zeta^2),
//    (u, v) = (fu X, fv Y) / (alpha d2 + (1 - alpha) zeta) + (cu, cv).
//  - extended unified (Khomutenko, Garcia and Martinet 2016; Kalibr's eucm), no distortion:
//    d = sqrt(beta (X^2 + Y^2) + Z^2), (u, v) = (fu X, fv Y) / (alpha d + (1 - alpha) Z) + (cu,
//    cv). Both are inverted in closed form, and see the rays within an angle of the axis where the
//    image radius still grows with the angle (CameraCalibration::max_ray_angle()).
// lift() inverts the radial-tangential and equidistant distortions with Newton iterations to
// ~1e-14 on the normalized plane.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace vins::frontend {

/// Which distortion model a camera uses.
enum class DistortionModel {
  kRadialTangential,  ///< k1, k2, p1, p2
  kEquidistant,       ///< k1, k2, k3, k4 on theta (Kannala-Brandt)
  kFov,               ///< w (Devernay-Faugeras); the other three coefficients are 0
};

/// Whether the model's image radius is a function of the ray's angle off the axis, defined
/// beyond 90 deg (equidistant, fov) rather than a distortion of the normalized plane.
bool is_angular(DistortionModel model);

/// How a camera maps rays to the plane before the distortion.
enum class ProjectionModel {
  kPinhole,       ///< (x, y) = (X, Y) / Z
  kOmni,          ///< the unified model: (x, y) = (s_x, s_y) / (s_z + xi), s = p / |p|
  kDoubleSphere,  ///< the double sphere model (xi, alpha), no distortion
  kEucm,          ///< the extended unified model (alpha, beta), no distortion
};

/// Whether the model has no distortion of its own (double sphere, extended unified): its
/// distortion coefficients must be zero.
bool has_no_distortion(ProjectionModel model);

/// "pinhole", "omni", "ds" or "eucm" (Kalibr's names).
std::string to_string(ProjectionModel model);

/// Parses a Kalibr/config name ("radial-tangential", "radtan", "equidistant", "fisheye",
/// "kannala-brandt", "fov"); throws std::invalid_argument naming the accepted names otherwise.
DistortionModel parse_distortion_model(const std::string& name);

/// Canonical Kalibr name of a model ("radial-tangential", "equidistant" or "fov").
std::string to_string(DistortionModel model);

/// Intrinsic calibration of one camera (EuRoC sensor.yaml / Kalibr layout).
struct CameraCalibration {
  int width = 752;                                                 ///< image width [px]
  int height = 480;                                                ///< image height [px]
  Eigen::Vector4d intrinsics{458.654, 457.296, 367.215, 248.375};  ///< fu, fv, cu, cv [px]
  DistortionModel distortion_model = DistortionModel::kRadialTangential;
  /// radial-tangential: k1, k2, p1, p2; equidistant: k1, k2, k3, k4; fov: w, 0, 0, 0.
  Eigen::Vector4d distortion{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  ProjectionModel projection = ProjectionModel::kPinhole;
  /// omni: the mirror parameter, in [0, 10]; double sphere: the shift of the second sphere, in
  /// [-1, 1]; 0 for the others.
  double xi = 0.0;
  double alpha = 0.0;  ///< double sphere, extended unified: in [0, 1]; 0 for the others
  double beta = 1.0;   ///< extended unified: in (0, 100]; 1 for the others

  /// Whether pixel distances follow the angle between rays (an equidistant fisheye: r = f theta,
  /// to first order; a fov camera; an omni camera) rather than the normalized plane (a pinhole:
  /// r = f tan theta). The window's parallax is measured the way the image shows it. For fov
  /// the pixels per radian are constant at w = 2 atan(1 / 2) = 0.93 (typical calibrations:
  /// 0.9-1.0); for a small w the camera is close to a pinhole, and angles then measure its
  /// parallax a little differently from its pixels (3x at 60 deg off the axis for w = 0.3).
  bool pixels_follow_angle() const {
    return projection != ProjectionModel::kPinhole || is_angular(distortion_model);
  }

  /// Pixels per unit of the normalized plane at the image centre, times fu or fv: 1 for a
  /// pinhole with radial-tangential or equidistant distortion and an extended unified camera,
  /// 2 tan(w / 2) / w for fov, 1 / (1 + xi) for omni and the double sphere (whose fu, fv count
  /// on the plane of the sphere's projection).
  double image_scale() const;

  /// Double sphere, extended unified: the largest angle between a ray and the optical axis that
  /// the model sees, where the image radius stops growing with the angle or the projection's
  /// denominator reaches 0 (up to pi); pi / 2 for the other models' normalized plane. Found by a
  /// scan and bisection on the model's radius (a few ms).
  double max_ray_angle() const;

  /// Error strings (empty when valid). Besides ranges, checks that the distortion is
  /// invertible over the whole image (lift then project returns every border pixel).
  std::vector<std::string> validate() const;
};

/// A calibrated camera. Implementations are immutable and thread-safe; project() and lift()
/// never allocate.
class CameraModel {
 public:
  virtual ~CameraModel() = default;

  /// Pixel of a 3D point in the camera frame (z > 0). Optional 2x3 Jacobian d(uv)/d(p_c).
  virtual Eigen::Vector2d project(const Eigen::Vector3d& p_c,
                                  Eigen::Matrix<double, 2, 3>* J = nullptr) const = 0;

  /// Undistorted normalized-plane point (x, y) with (x, y, 1) along the ray of pixel uv.
  /// NaN for a fisheye pixel whose ray is 90 deg or more off the axis (use lift_bearing).
  virtual Eigen::Vector2d lift(const Eigen::Vector2d& uv) const = 0;

  /// Unit bearing of pixel uv (also beyond 90 deg for fisheyes; NaN outside an omni model's
  /// image circle).
  virtual Eigen::Vector3d lift_bearing(const Eigen::Vector2d& uv) const;

  /// The calibration this model was built from.
  virtual const CameraCalibration& calibration() const = 0;

  /// Batch lift: xy[i] = lift(uv[i]); xy is resized to uv.size().
  void undistort_points(const std::vector<Eigen::Vector2d>& uv,
                        std::vector<Eigen::Vector2d>* xy) const;

  /// Pixel of the undistorted pinhole camera with the same fu, fv, cu, cv (no distortion).
  Eigen::Vector2d undistort_pixel(const Eigen::Vector2d& uv) const;

  /// Mean focal length (fu + fv) / 2 [px] times CameraCalibration::image_scale(), to convert
  /// pixel thresholds to the normalized plane.
  double focal_length() const;

  /// True when uv lies inside the image shrunk by border_px on each side.
  bool in_image(const Eigen::Vector2d& uv, double border_px = 0.0) const;
};

/// Pinhole with radial-tangential distortion (k1, k2, p1, p2).
class RadialTangentialCamera final : public CameraModel {
 public:
  /// Throws std::invalid_argument if calib is invalid or not radial-tangential.
  explicit RadialTangentialCamera(const CameraCalibration& calib);
  Eigen::Vector2d project(const Eigen::Vector3d& p_c,
                          Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  Eigen::Vector2d lift(const Eigen::Vector2d& uv) const override;
  const CameraCalibration& calibration() const override { return calib_; }

 private:
  CameraCalibration calib_;
};

/// A pinhole whose image radius is a function of the ray's angle theta off the axis: the
/// equidistant / Kannala-Brandt fisheye (k1..k4 on theta) or the fov model (w).
class AngularCamera final : public CameraModel {
 public:
  /// Throws std::invalid_argument if calib is invalid or not pinhole with equidistant or fov
  /// distortion.
  explicit AngularCamera(const CameraCalibration& calib);
  /// NaN for a point beyond the angle where the image radius stops growing (an equidistant
  /// polynomial that folds back inside pi).
  Eigen::Vector2d project(const Eigen::Vector3d& p_c,
                          Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  /// NaN beyond 90 deg off the axis (use lift_bearing).
  Eigen::Vector2d lift(const Eigen::Vector2d& uv) const override;
  Eigen::Vector3d lift_bearing(const Eigen::Vector2d& uv) const override;
  const CameraCalibration& calibration() const override { return calib_; }

 private:
  CameraCalibration calib_;
  double axis_slope_ = 1.0;  ///< d(r_d)/d(theta) on the axis
  /// The largest angle seen: where the image radius stops growing (pi for fov and for the
  /// usual equidistant calibrations).
  double branch_end_ = 0.0;
};

/// The unified omnidirectional model (Mei & Rives) with radial-tangential distortion.
class OmniCamera final : public CameraModel {
 public:
  /// Throws std::invalid_argument if calib is invalid or not omni with radial-tangential.
  explicit OmniCamera(const CameraCalibration& calib);
  /// NaN for a point the model cannot see (s_z + xi <= 0).
  Eigen::Vector2d project(const Eigen::Vector3d& p_c,
                          Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  /// NaN for a pixel whose ray is 90 deg or more off the axis (use lift_bearing).
  Eigen::Vector2d lift(const Eigen::Vector2d& uv) const override;
  Eigen::Vector3d lift_bearing(const Eigen::Vector2d& uv) const override;
  const CameraCalibration& calibration() const override { return calib_; }

 private:
  CameraCalibration calib_;
};

/// The models inverted in closed form, without distortion (double sphere, extended unified):
/// the calibration, the cos of the seen cone's half angle, and lift() through lift_bearing().
class ClosedFormCamera : public CameraModel {
 public:
  /// NaN for a pixel whose ray is 90 deg or more off the axis (use lift_bearing).
  Eigen::Vector2d lift(const Eigen::Vector2d& uv) const override;
  const CameraCalibration& calibration() const override { return calib_; }

 protected:
  /// Throws std::invalid_argument if calib is invalid or not of `projection`.
  ClosedFormCamera(const CameraCalibration& calib, ProjectionModel projection);

  CameraCalibration calib_;
  double cos_max_angle_ = -1.0;  ///< cos of calib_.max_ray_angle()
};

/// The double sphere model (Kalibr's ds: intrinsics xi, alpha, fu, fv, cu, cv).
class DoubleSphereCamera final : public ClosedFormCamera {
 public:
  /// Throws std::invalid_argument if calib is invalid or not a double sphere.
  explicit DoubleSphereCamera(const CameraCalibration& calib);
  /// NaN for a point outside the seen cone (CameraCalibration::max_ray_angle()).
  Eigen::Vector2d project(const Eigen::Vector3d& p_c,
                          Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  /// NaN outside the model's image circle.
  Eigen::Vector3d lift_bearing(const Eigen::Vector2d& uv) const override;
};

/// The extended unified model (Kalibr's eucm: intrinsics alpha, beta, fu, fv, cu, cv).
class EucmCamera final : public ClosedFormCamera {
 public:
  /// Throws std::invalid_argument if calib is invalid or not extended unified.
  explicit EucmCamera(const CameraCalibration& calib);
  /// NaN for a point outside the seen cone (CameraCalibration::max_ray_angle()).
  Eigen::Vector2d project(const Eigen::Vector3d& p_c,
                          Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  /// NaN outside the model's image circle.
  Eigen::Vector3d lift_bearing(const Eigen::Vector2d& uv) const override;
};

/// Builds the model named by calib.projection and calib.distortion_model; throws
/// std::invalid_argument if invalid.
std::unique_ptr<CameraModel> make_camera(const CameraCalibration& calib);

}  // namespace vins::frontend
