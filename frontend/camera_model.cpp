#include "frontend/camera_model.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace vins::frontend {
namespace {

constexpr int kMaxNewtonIterations = 30;
constexpr double kNewtonStepTolerance = 1e-15;  // on the normalized plane / in radians

/// Radial-tangential distortion of a normalized point; optional 2x2 Jacobian d(xd)/d(x).
Eigen::Vector2d radtan_distort(const Eigen::Vector4d& d, const Eigen::Vector2d& p,
                               Eigen::Matrix2d* J) {
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3];
  const double x = p.x(), y = p.y();
  const double xx = x * x, yy = y * y, xy = x * y;
  const double r2 = xx + yy;
  const double radial = 1.0 + r2 * (k1 + k2 * r2);
  if (J != nullptr) {
    const double dradial_dr2 = k1 + 2.0 * k2 * r2;  // d(radial)/d(r2)
    (*J)(0, 0) = radial + 2.0 * xx * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
    (*J)(0, 1) = 2.0 * xy * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    (*J)(1, 0) = (*J)(0, 1);
    (*J)(1, 1) = radial + 2.0 * yy * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return {x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * xx),
          y * radial + p1 * (r2 + 2.0 * yy) + 2.0 * p2 * xy};
}

/// Inverts radtan_distort by Newton's method from p = pd. Returns false if not converged or
/// if the solution sits where the distortion folds over (non-positive Jacobian determinant).
/// A step that would raise the residual above 1e-10 (a strong distortion far from the axis,
/// where the full step overshoots onto another branch) is halved until it does not.
bool radtan_undistort(const Eigen::Vector4d& d, const Eigen::Vector2d& pd, Eigen::Vector2d* p) {
  constexpr double kBacktrackResidual = 1e-10;  // on the normalized plane
  constexpr int kMaxHalvings = 40;
  Eigen::Vector2d x = pd;
  Eigen::Matrix2d J;
  Eigen::Vector2d r = radtan_distort(d, x, &J) - pd;
  for (int it = 0; it < kMaxNewtonIterations; ++it) {
    const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
    if (!(std::abs(det) > 1e-300)) break;
    Eigen::Vector2d step((J(1, 1) * r.x() - J(0, 1) * r.y()) / det,
                         (-J(1, 0) * r.x() + J(0, 0) * r.y()) / det);
    // The residual and Jacobian where the step lands, which the next iteration starts from.
    Eigen::Matrix2d J_next;
    Eigen::Vector2d r_next = radtan_distort(d, x - step, &J_next) - pd;
    for (int h = 0; h < kMaxHalvings; ++h) {
      if (!(r_next.norm() > kBacktrackResidual && r_next.norm() > r.norm())) break;
      step *= 0.5;
      r_next = radtan_distort(d, x - step, &J_next) - pd;
    }
    x -= step;
    r = r_next;
    J = J_next;
    if (step.squaredNorm() < kNewtonStepTolerance * kNewtonStepTolerance) {
      *p = x;
      return J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0) > 0.0 && std::isfinite(x.x()) &&
             std::isfinite(x.y());
    }
  }
  *p = x;
  return false;
}

/// Whether the undistorted point m lies on the distortion's first sheet: the Jacobian's
/// determinant stays positive along the segment from the axis to m (32 samples). A polynomial
/// that folds back and rises again maps far points onto radii that nearer ones also reach.
bool radtan_on_first_sheet(const Eigen::Vector4d& d, const Eigen::Vector2d& m) {
  constexpr int kSamples = 32;
  Eigen::Matrix2d J;
  for (int i = 1; i <= kSamples; ++i) {
    radtan_distort(d, m * (static_cast<double>(i) / kSamples), &J);
    if (!(J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0) > 0.0)) return false;
  }
  return true;
}

/// theta_d(theta) of the equidistant model; optional derivative d(theta_d)/d(theta).
double equidistant_theta_d(const Eigen::Vector4d& k, double theta, double* dtheta_d) {
  const double t2 = theta * theta;
  const double poly = 1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3])));
  if (dtheta_d != nullptr) {
    *dtheta_d = 1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])));
  }
  return theta * poly;
}

/// The end of the equidistant model's first increasing branch: the first angle in (0, pi] where
/// d(theta_d)/d(theta) stops being positive (pi if it never does), found by a scan and bisection.
/// Beyond it the image radius folds back; only rays before it are seen.
double equidistant_branch_end(const Eigen::Vector4d& k) {
  constexpr int kSteps = 4096;
  const auto rising = [&k](double theta) {
    double deriv = 0.0;
    equidistant_theta_d(k, theta, &deriv);
    return deriv > 0.0;
  };
  double good = 0.0;
  for (int i = 1; i <= kSteps; ++i) {
    const double theta = M_PI * i / kSteps;
    if (rising(theta)) {
      good = theta;
      continue;
    }
    double bad = theta;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (good + bad);
      (rising(mid) ? good : bad) = mid;
    }
    return good;
  }
  return M_PI;
}

/// Solves theta_d(theta) = theta_d_target for theta in [0, branch_end], the increasing branch
/// (equidistant_branch_end), by Newton's method kept inside a shrinking bracket: a step that
/// would leave it (landing on its ends is allowed: a converged iterate's last step rounds onto
/// them), or that is over half the one before last (Newton zig-zagging across an S-shaped
/// polynomial), bisects instead (Numerical Recipes' rtsafe). False beyond the branch's largest
/// radius.
bool equidistant_theta(const Eigen::Vector4d& k, double theta_d_target, double branch_end,
                       double* theta) {
  if (!(theta_d_target >= 0.0 && theta_d_target <= equidistant_theta_d(k, branch_end, nullptr))) {
    *theta = std::numeric_limits<double>::quiet_NaN();
    return false;
  }
  double lo = 0.0, hi = branch_end;
  double t = std::min(theta_d_target, branch_end);
  double last_step = hi - lo, step_before = last_step;
  // The cap is for the bisections, which gain a bit each.
  constexpr int kMaxIterations = 100;
  for (int it = 0; it < kMaxIterations; ++it) {
    double deriv = 0.0;
    const double r = equidistant_theta_d(k, t, &deriv) - theta_d_target;
    double step = 0.0;
    if (r != 0.0) {
      (r < 0.0 ? lo : hi) = t;
      const double next = t - r / deriv;
      const bool newton = std::abs(deriv) > 1e-300 && next >= lo && next <= hi &&
                          std::abs(r / deriv) <= 0.5 * std::abs(step_before);
      step = newton ? r / deriv : t - 0.5 * (lo + hi);
    }
    step_before = last_step;
    last_step = step;
    t -= step;
    if (std::abs(step) < kNewtonStepTolerance) {
      *theta = t;
      equidistant_theta_d(k, t, &deriv);
      return deriv > 0.0 && t >= 0.0 && t < M_PI;
    }
  }
  *theta = t;
  return false;
}

/// The angular models' image radius r_d (on the distorted normalized plane) of a ray theta off
/// the axis; optional derivative d(r_d)/d(theta).
double angular_radius(const CameraCalibration& c, double theta, double* deriv) {
  if (c.distortion_model == DistortionModel::kFov) {
    const double w = c.distortion[0];
    const double a = 2.0 * std::tan(0.5 * w);
    const double s = std::sin(theta), co = std::cos(theta);
    if (deriv != nullptr) *deriv = a / (w * (co * co + a * a * s * s));
    return std::atan2(a * s, co) / w;
  }
  return equidistant_theta_d(c.distortion, theta, deriv);
}

/// The end of an angular model's increasing branch (pi for fov, equidistant_branch_end for the
/// equidistant model): the largest angle it sees.
double angular_branch_end(const CameraCalibration& c) {
  return c.distortion_model == DistortionModel::kEquidistant ? equidistant_branch_end(c.distortion)
                                                             : M_PI;
}

/// Inverts angular_radius for theta in [0, branch_end] (angular_branch_end); false where no ray
/// has the radius r_d.
bool angular_theta(const CameraCalibration& c, double r_d, double branch_end, double* theta) {
  if (c.distortion_model == DistortionModel::kFov) {
    const double w = c.distortion[0];
    const double phi = w * r_d;
    if (!(phi >= 0.0 && phi < M_PI)) {
      *theta = std::numeric_limits<double>::quiet_NaN();
      return false;
    }
    *theta = std::atan2(std::sin(phi), 2.0 * std::tan(0.5 * w) * std::cos(phi));
    return true;
  }
  return equidistant_theta(c.distortion, r_d, branch_end, theta);
}

/// d(r_d)/d(theta) of an angular model on the axis: the pixels per unit of the normalized plane
/// there (1 for the equidistant model, 2 tan(w / 2) / w for fov).
double angular_axis_slope(const CameraCalibration& c) {
  double slope = 1.0;
  angular_radius(c, 0.0, &slope);
  return slope;
}

/// Pixel -> distorted normalized point.
Eigen::Vector2d pixel_to_distorted(const Eigen::Vector4d& in, const Eigen::Vector2d& uv) {
  return {(uv.x() - in[2]) / in[0], (uv.y() - in[3]) / in[1]};
}

/// Lifts uv to a unit bearing for the distorted models (the angular ones on their increasing
/// branch, up to branch_end); returns false when the inversion fails.
bool lift_bearing_impl(const CameraCalibration& c, double branch_end, const Eigen::Vector2d& uv,
                       Eigen::Vector3d* f) {
  const Eigen::Vector2d pd = pixel_to_distorted(c.intrinsics, uv);
  if (c.projection == ProjectionModel::kOmni) {
    // Undistort, then back onto the unit sphere: s = (e m, e - xi) with
    // e = (xi + sqrt(1 + (1 - xi^2) r^2)) / (1 + r^2), r = |m|.
    Eigen::Vector2d m;
    const bool ok = radtan_undistort(c.distortion, pd, &m);
    const double r2 = m.squaredNorm();
    const double disc = 1.0 + (1.0 - c.xi * c.xi) * r2;
    if (!(disc >= 0.0)) {
      *f = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
      return false;
    }
    const double e = (c.xi + std::sqrt(disc)) / (1.0 + r2);
    *f = Eigen::Vector3d(e * m.x(), e * m.y(), e - c.xi);
    return ok;
  }
  if (c.distortion_model == DistortionModel::kRadialTangential) {
    Eigen::Vector2d xy;
    const bool ok = radtan_undistort(c.distortion, pd, &xy);
    *f = Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
    return ok;
  }
  const double theta_d = pd.norm();
  if (theta_d < 1e-12) {
    *f = Eigen::Vector3d(pd.x(), pd.y(), angular_axis_slope(c)).normalized();
    return true;
  }
  double theta = 0.0;
  const bool ok = angular_theta(c, theta_d, branch_end, &theta);
  const double s = std::sin(theta) / theta_d;
  *f = Eigen::Vector3d(s * pd.x(), s * pd.y(), std::cos(theta));
  return ok;
}

/// Projects the bearing f (any norm; less than 90 deg off axis for radial-tangential).
Eigen::Vector2d project_bearing(const CameraCalibration& c, const Eigen::Vector3d& f) {
  Eigen::Vector2d pd;
  if (c.projection == ProjectionModel::kOmni) {
    const Eigen::Vector3d s = f.normalized();
    pd = radtan_distort(c.distortion, s.head<2>() / (s.z() + c.xi), nullptr);
  } else if (c.distortion_model == DistortionModel::kRadialTangential) {
    pd = radtan_distort(c.distortion, f.head<2>() / f.z(), nullptr);
  } else {
    const double rho = f.head<2>().norm();
    const double theta = std::atan2(rho, f.z());
    pd = rho < 1e-12 * std::abs(f.z())
             ? Eigen::Vector2d(f.head<2>() * (angular_axis_slope(c) / f.z()))
             : Eigen::Vector2d(f.head<2>() * (angular_radius(c, theta, nullptr) / rho));
  }
  return {c.intrinsics[0] * pd.x() + c.intrinsics[2], c.intrinsics[1] * pd.y() + c.intrinsics[3]};
}
/// Double sphere / extended unified: the normalized-plane radius of a unit ray theta off the
/// axis, and the projection's denominator for it (the ray is seen only while it is positive).
struct ClosedFormRadius {
  double r = 0.0;
  double den = 0.0;
};
ClosedFormRadius closed_form_radius(const CameraCalibration& c, double theta) {
  const double s = std::sin(theta), z = std::cos(theta);
  double den = 0.0;
  if (c.projection == ProjectionModel::kDoubleSphere) {
    const double zeta = c.xi + z;  // xi |p| + Z with |p| = 1
    den = c.alpha * std::sqrt(s * s + zeta * zeta) + (1.0 - c.alpha) * zeta;
  } else {
    den = c.alpha * std::sqrt(c.beta * s * s + z * z) + (1.0 - c.alpha) * z;
  }
  return {s / den, den};
}

/// Whether the model still sees the ray theta off the axis: a positive denominator, and a
/// radius that grows with the angle there.
bool closed_form_sees(const CameraCalibration& c, double theta) {
  constexpr double kStep = 1e-7;
  const ClosedFormRadius a = closed_form_radius(c, theta);
  const ClosedFormRadius b = closed_form_radius(c, theta + kStep);
  return a.den > 0.0 && b.den > 0.0 && b.r > a.r;
}

/// The unit ray (in the model's own sphere, before the double sphere's first shift) of a point m
/// on the normalized plane for the unified projection in alpha form with beta (1 for the double
/// sphere's second sphere): m = (X, Y) / (alpha d + (1 - alpha) Z), d = sqrt(beta (X^2 + Y^2) +
/// Z^2). Returns (s m, c) with s = alpha + (1 - alpha) c, on beta s^2 |m|^2 + c^2 = 1, the
/// front solution; NaN where no ray maps to m.
Eigen::Vector3d alpha_unified_lift(const Eigen::Vector2d& m, double alpha, double beta) {
  const double r2 = beta * m.squaredNorm();
  const double disc = 1.0 - (2.0 * alpha - 1.0) * r2;
  if (!(disc >= 0.0)) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const double c =
      (-alpha * (1.0 - alpha) * r2 + std::sqrt(disc)) / (1.0 + (1.0 - alpha) * (1.0 - alpha) * r2);
  const double s = alpha + (1.0 - alpha) * c;
  return {s * m.x(), s * m.y(), c};
}

/// NaN in both outputs (a point or pixel the model does not see).
Eigen::Vector2d unseen(Eigen::Matrix<double, 2, 3>* J) {
  if (J != nullptr) J->setConstant(std::numeric_limits<double>::quiet_NaN());
  return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
}

/// d(m)/d(p) of m = (X, Y) / w, for a denominator w whose gradient is dw: ([I2 | 0] - m dw^T) / w
/// (the unified, double sphere and extended unified projections).
Eigen::Matrix<double, 2, 3> quotient_jacobian(const Eigen::Vector2d& m, const Eigen::Vector3d& dw,
                                              double w) {
  Eigen::Matrix<double, 2, 3> dm;
  dm << 1.0, 0.0, 0.0, 0.0, 1.0, 0.0;
  return (dm - m * dw.transpose()) / w;
}

/// The normalized-plane point of a bearing in front of the camera; NaN otherwise.
Eigen::Vector2d bearing_to_plane(const Eigen::Vector3d& f) {
  if (!(f.z() > 1e-12 * f.norm())) return unseen(nullptr);
  return f.head<2>() / f.z();
}

void require_valid(const CameraCalibration& calib, ProjectionModel projection,
                   DistortionModel expected) {
  std::vector<std::string> errors = calib.validate();
  if (calib.distortion_model != expected || calib.projection != projection) {
    errors.push_back("camera is " + to_string(calib.projection) + " " +
                     to_string(calib.distortion_model) + ", this camera class implements " +
                     to_string(projection) + " " + to_string(expected));
  }
  if (errors.empty()) return;
  std::ostringstream msg;
  msg << "invalid camera calibration:";
  for (const std::string& e : errors) msg << ' ' << e << ';';
  throw std::invalid_argument(msg.str());
}

}  // namespace

DistortionModel parse_distortion_model(const std::string& name) {
  if (name == "radial-tangential" || name == "radtan" || name == "radial_tangential" ||
      name == "plumb_bob") {
    return DistortionModel::kRadialTangential;
  }
  if (name == "equidistant" || name == "fisheye" || name == "kannala-brandt" ||
      name == "kannala_brandt") {
    return DistortionModel::kEquidistant;
  }
  if (name == "fov") return DistortionModel::kFov;
  throw std::invalid_argument("unknown distortion model '" + name +
                              "' (expected radial-tangential/radtan, "
                              "equidistant/fisheye/kannala-brandt or fov)");
}

bool is_angular(DistortionModel model) {
  return model == DistortionModel::kEquidistant || model == DistortionModel::kFov;
}

bool has_no_distortion(ProjectionModel model) {
  return model == ProjectionModel::kDoubleSphere || model == ProjectionModel::kEucm;
}

std::string to_string(ProjectionModel model) {
  switch (model) {
    case ProjectionModel::kOmni:
      return "omni";
    case ProjectionModel::kDoubleSphere:
      return "ds";
    case ProjectionModel::kEucm:
      return "eucm";
    case ProjectionModel::kPinhole:
      break;
  }
  return "pinhole";
}

std::string to_string(DistortionModel model) {
  switch (model) {
    case DistortionModel::kEquidistant:
      return "equidistant";
    case DistortionModel::kFov:
      return "fov";
    case DistortionModel::kRadialTangential:
      break;
  }
  return "radial-tangential";
}

double CameraCalibration::image_scale() const {
  if (projection == ProjectionModel::kOmni || projection == ProjectionModel::kDoubleSphere) {
    return 1.0 / (1.0 + xi);
  }
  if (projection == ProjectionModel::kPinhole && distortion_model == DistortionModel::kFov &&
      distortion[0] != 0.0) {
    return angular_axis_slope(*this);
  }
  return 1.0;
}

std::vector<std::string> CameraCalibration::validate() const {
  std::vector<std::string> e;
  const std::string size = std::to_string(width) + "x" + std::to_string(height);
  if (width < 1 || width > 100000) {
    e.push_back("width must be in [1, 100000] px (got " + size + ")");
  } else if (height < 1 || height > 100000) {
    e.push_back("height must be in [1, 100000] px (got " + size + ")");
  }
  // Below 1 px the field of view is a hemisphere; far beyond 1e6 px, a microscope.
  if (!(intrinsics[0] >= 1.0 && intrinsics[1] >= 1.0 && intrinsics[0] <= 1e6 &&
        intrinsics[1] <= 1e6)) {
    e.push_back("intrinsics fu, fv must be in [1, 1e6] px");
  }
  if (!(std::isfinite(intrinsics[2]) && std::isfinite(intrinsics[3]) && intrinsics[2] >= 0.0 &&
        intrinsics[2] <= width && intrinsics[3] >= 0.0 && intrinsics[3] <= height)) {
    e.push_back("intrinsics cu, cv (the principal point) must lie inside the image [px]");
  }
  if (!distortion.allFinite()) e.push_back("distortion coefficients must be finite");
  if (projection == ProjectionModel::kOmni) {
    if (!(xi >= 0.0 && xi <= 10.0)) e.push_back("xi must be in [0, 10]");
    if (distortion_model != DistortionModel::kRadialTangential) {
      e.push_back("distortion_model must be radial-tangential for an omni camera");
    }
  } else if (projection == ProjectionModel::kDoubleSphere) {
    if (!(xi > -1.0 && xi <= 1.0)) e.push_back("xi must be in (-1, 1] for a ds camera");
  } else if (xi != 0.0) {
    e.push_back("xi is for omni and ds cameras only (0 otherwise)");
  }
  if (has_no_distortion(projection)) {
    if (!(alpha >= 0.0 && alpha <= 1.0)) e.push_back("alpha must be in [0, 1]");
    // The model has no distortion: it is held as radial-tangential with zero coefficients.
    if (distortion_model != DistortionModel::kRadialTangential) {
      e.push_back("distortion_model must be left out for a " + to_string(projection) +
                  " camera (the model has no distortion)");
    } else if (!distortion.isZero(0.0)) {
      e.push_back("distortion must be [0, 0, 0, 0] for a " + to_string(projection) +
                  " camera (the model has no distortion)");
    }
  } else if (alpha != 0.0) {
    e.push_back("alpha is for ds and eucm cameras only (0 otherwise)");
  }
  if (distortion_model == DistortionModel::kFov && distortion.allFinite()) {
    // Up to 3 rad (172 deg): towards pi the centre's magnification 2 tan(w / 2) / w grows
    // without bound (9.4 at 3 rad), which no lens is calibrated to.
    if (!(distortion[0] > 0.0 && distortion[0] <= 3.0)) {
      e.push_back("distortion w must be in (0, 3] for the fov model");
    } else if (!distortion.tail<3>().isZero(0.0)) {
      e.push_back("distortion must be [w, 0, 0, 0] for the fov model (one coefficient)");
    }
  }
  if (projection == ProjectionModel::kEucm) {
    if (!(beta > 0.0 && beta <= 100.0)) e.push_back("beta must be in (0, 100]");
  } else if (beta != 1.0) {
    e.push_back("beta is for eucm cameras only (1 otherwise)");
  }
  // The double sphere and the extended unified model invert in closed form: no border check
  // (pixels outside their image circle have no ray).
  if (!e.empty() || has_no_distortion(projection)) return e;

  // The distortion must be invertible over the whole image: every border pixel (the
  // extreme radii) must lift and project back to itself, an angular model's on its increasing
  // branch (then every pixel inside is on it too).
  const double branch_end = is_angular(distortion_model) ? angular_branch_end(*this) : M_PI;
  const int samples = 64;
  for (int side = 0; side < 4; ++side) {
    for (int i = 0; i <= samples; ++i) {
      const double s = static_cast<double>(i) / samples;
      const double w = width - 1.0, h = height - 1.0;
      const Eigen::Vector2d uv = side == 0   ? Eigen::Vector2d(s * w, 0.0)
                                 : side == 1 ? Eigen::Vector2d(s * w, h)
                                 : side == 2 ? Eigen::Vector2d(0.0, s * h)
                                             : Eigen::Vector2d(w, s * h);
      Eigen::Vector3d f;
      const bool ok = lift_bearing_impl(*this, branch_end, uv, &f);
      // A radial-tangential distortion (pinhole or omni) must undistort the pixel onto its first
      // sheet; then every pixel inside is on it too.
      bool first_sheet = true;
      if (!is_angular(distortion_model)) {
        Eigen::Vector2d m;
        first_sheet = radtan_undistort(distortion, pixel_to_distorted(intrinsics, uv), &m) &&
                      radtan_on_first_sheet(distortion, m);
      }
      // Outside an omni image circle (xi > 1): no ray, not a distortion that folds.
      if (projection == ProjectionModel::kOmni && !f.allFinite() && first_sheet) continue;
      if (distortion_model == DistortionModel::kFov &&
          !(pixel_to_distorted(intrinsics, uv).norm() * distortion[0] < M_PI)) {
        // Radii of pi / w and beyond belong to no ray.
        std::ostringstream msg;
        msg << "pixel " << uv.x() << ", " << uv.y()
            << " lies beyond the fov model's image circle (radius pi / w on the normalized "
               "plane, "
            << M_PI / distortion[0] * 0.5 * (intrinsics[0] + intrinsics[1]) << " px)";
        e.push_back(msg.str());
        return e;
      }
      if (!ok || !first_sheet || !f.allFinite() || (project_bearing(*this, f) - uv).norm() > 1e-6) {
        std::ostringstream msg;
        msg << "distortion coefficients are not invertible over the image (pixel " << uv.x() << ", "
            << uv.y() << " has no unique undistorted position)";
        e.push_back(msg.str());
        return e;
      }
    }
  }
  return e;
}

double CameraCalibration::max_ray_angle() const {
  if (!has_no_distortion(projection)) return M_PI / 2.0;
  // Scan for the first angle the model no longer sees (at pi at the latest: the radius
  // shrinks there), then bisect between it and the one before.
  constexpr int kSteps = 4096;
  double seen = 0.0;
  double not_seen = M_PI;
  for (int i = 1; i <= kSteps; ++i) {
    const double theta = M_PI * i / kSteps;
    if (!closed_form_sees(*this, theta)) {
      not_seen = theta;
      break;
    }
    seen = theta;
  }
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (seen + not_seen);
    (closed_form_sees(*this, mid) ? seen : not_seen) = mid;
  }
  return seen;
}

Eigen::Vector3d CameraModel::lift_bearing(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy = lift(uv);
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
}

void CameraModel::undistort_points(const std::vector<Eigen::Vector2d>& uv,
                                   std::vector<Eigen::Vector2d>* xy) const {
  xy->resize(uv.size());
  for (std::size_t i = 0; i < uv.size(); ++i) (*xy)[i] = lift(uv[i]);
}

Eigen::Vector2d CameraModel::undistort_pixel(const Eigen::Vector2d& uv) const {
  const Eigen::Vector4d& in = calibration().intrinsics;
  const Eigen::Vector2d xy = lift(uv);
  return {in[0] * xy.x() + in[2], in[1] * xy.y() + in[3]};
}

double CameraModel::focal_length() const {
  const Eigen::Vector4d& in = calibration().intrinsics;
  return 0.5 * (in[0] + in[1]) * calibration().image_scale();
}

bool CameraModel::in_image(const Eigen::Vector2d& uv, double border_px) const {
  const CameraCalibration& c = calibration();
  return uv.x() >= border_px && uv.y() >= border_px && uv.x() <= c.width - 1.0 - border_px &&
         uv.y() <= c.height - 1.0 - border_px;
}

RadialTangentialCamera::RadialTangentialCamera(const CameraCalibration& calib) : calib_(calib) {
  require_valid(calib_, ProjectionModel::kPinhole, DistortionModel::kRadialTangential);
}

Eigen::Vector2d RadialTangentialCamera::project(const Eigen::Vector3d& p_c,
                                                Eigen::Matrix<double, 2, 3>* J) const {
  const double inv_z = 1.0 / p_c.z();
  const Eigen::Vector2d xy(p_c.x() * inv_z, p_c.y() * inv_z);
  const Eigen::Vector4d& in = calib_.intrinsics;
  Eigen::Matrix2d Jd;
  const Eigen::Vector2d pd = radtan_distort(calib_.distortion, xy, J != nullptr ? &Jd : nullptr);
  if (J != nullptr) {
    // d(uv)/d(xd) * d(xd)/d(xy) * d(xy)/d(p_c), d(xy)/d(p_c) = [1/z 0 -x/z; 0 1/z -y/z].
    for (int r = 0; r < 2; ++r) {
      const double f = in[r];
      const double a = f * Jd(r, 0) * inv_z;
      const double b = f * Jd(r, 1) * inv_z;
      (*J)(r, 0) = a;
      (*J)(r, 1) = b;
      (*J)(r, 2) = -(a * xy.x() + b * xy.y());
    }
  }
  return {in[0] * pd.x() + in[2], in[1] * pd.y() + in[3]};
}

Eigen::Vector2d RadialTangentialCamera::lift(const Eigen::Vector2d& uv) const {
  Eigen::Vector2d xy;
  radtan_undistort(calib_.distortion, pixel_to_distorted(calib_.intrinsics, uv), &xy);
  return xy;
}

AngularCamera::AngularCamera(const CameraCalibration& calib) : calib_(calib) {
  require_valid(calib_, ProjectionModel::kPinhole,
                is_angular(calib_.distortion_model) ? calib_.distortion_model
                                                    : DistortionModel::kEquidistant);
  axis_slope_ = angular_axis_slope(calib_);
  branch_end_ = angular_branch_end(calib_);
}

Eigen::Vector2d AngularCamera::project(const Eigen::Vector3d& p_c,
                                       Eigen::Matrix<double, 2, 3>* J) const {
  const Eigen::Vector4d& in = calib_.intrinsics;
  const double X = p_c.x(), Y = p_c.y(), Z = p_c.z();
  const double rho2 = X * X + Y * Y;
  const double rho = std::sqrt(rho2);
  if (rho < 1e-9 * std::abs(Z)) {
    // On the optical axis the model is a pinhole to first order (r_d / rho -> slope / Z).
    const double fu = in[0] * axis_slope_, fv = in[1] * axis_slope_;
    const double inv_z = 1.0 / Z;
    if (J != nullptr) {
      *J << fu * inv_z, 0.0, -fu * X * inv_z * inv_z, 0.0, fv * inv_z, -fv * Y * inv_z * inv_z;
    }
    return {fu * X * inv_z + in[2], fv * Y * inv_z + in[3]};
  }
  const double theta = std::atan2(rho, Z);
  // Beyond the increasing branch the image radius folds back onto seen rays.
  if (theta > branch_end_) return unseen(J);
  double dthd_dtheta = 0.0;
  const double theta_d = angular_radius(calib_, theta, &dthd_dtheta);
  const double s = theta_d / rho;  // (xd, yd) = s (X, Y)
  if (J != nullptr) {
    // d(theta)/d(X, Y, Z) = (Z X / (rho n2), Z Y / (rho n2), -rho / n2), n2 = rho^2 + Z^2.
    const double n2 = rho2 + Z * Z;
    const double dtheta_dX = Z * X / (rho * n2);
    const double dtheta_dY = Z * Y / (rho * n2);
    const double dtheta_dZ = -rho / n2;
    // ds/dq = (dthd/dtheta * dtheta/dq) / rho - theta_d * drho/dq / rho^2.
    const double inv_rho = 1.0 / rho;
    const double ds_dX =
        dthd_dtheta * dtheta_dX * inv_rho - theta_d * X * inv_rho * inv_rho * inv_rho;
    const double ds_dY =
        dthd_dtheta * dtheta_dY * inv_rho - theta_d * Y * inv_rho * inv_rho * inv_rho;
    const double ds_dZ = dthd_dtheta * dtheta_dZ * inv_rho;
    *J << in[0] * (s + X * ds_dX), in[0] * X * ds_dY, in[0] * X * ds_dZ,  //
        in[1] * Y * ds_dX, in[1] * (s + Y * ds_dY), in[1] * Y * ds_dZ;
  }
  return {in[0] * s * X + in[2], in[1] * s * Y + in[3]};
}

Eigen::Vector2d AngularCamera::lift(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d pd = pixel_to_distorted(calib_.intrinsics, uv);
  const double theta_d = pd.norm();
  if (theta_d < 1e-12) return pd / axis_slope_;
  double theta = 0.0;
  angular_theta(calib_, theta_d, branch_end_, &theta);
  if (!(theta < M_PI / 2.0)) {
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  return pd * (std::tan(theta) / theta_d);
}

Eigen::Vector3d AngularCamera::lift_bearing(const Eigen::Vector2d& uv) const {
  Eigen::Vector3d f;
  lift_bearing_impl(calib_, branch_end_, uv, &f);
  return f;
}

OmniCamera::OmniCamera(const CameraCalibration& calib) : calib_(calib) {
  require_valid(calib_, ProjectionModel::kOmni, DistortionModel::kRadialTangential);
}

Eigen::Vector2d OmniCamera::project(const Eigen::Vector3d& p_c,
                                    Eigen::Matrix<double, 2, 3>* J) const {
  // (x, y) = (X, Y) / w with w = Z + xi |p| (the sphere point's projection, scaled by |p|).
  const double xi = calib_.xi;
  const double norm = p_c.norm();
  const double w = p_c.z() + xi * norm;
  // Seen: s_z > -min(xi, 1 / xi). For xi > 1 the rays further back fold onto the front.
  if (!(w > 1e-12 * norm) || (xi > 1.0 && !(p_c.z() * xi > -norm))) return unseen(J);
  const Eigen::Vector2d m = p_c.head<2>() / w;
  const Eigen::Vector4d& in = calib_.intrinsics;
  Eigen::Matrix2d Jd;
  const Eigen::Vector2d pd = radtan_distort(calib_.distortion, m, J != nullptr ? &Jd : nullptr);
  if (J != nullptr) {
    // dw/dp = e_z + xi p / |p|.
    const Eigen::Vector3d dw = Eigen::Vector3d::UnitZ() + (xi / norm) * p_c;
    const Eigen::Matrix2d K = Eigen::Vector2d(in[0], in[1]).asDiagonal();
    *J = K * Jd * quotient_jacobian(m, dw, w);
  }
  return {in[0] * pd.x() + in[2], in[1] * pd.y() + in[3]};
}

Eigen::Vector2d OmniCamera::lift(const Eigen::Vector2d& uv) const {
  return bearing_to_plane(lift_bearing(uv));
}

Eigen::Vector3d OmniCamera::lift_bearing(const Eigen::Vector2d& uv) const {
  Eigen::Vector3d f;
  lift_bearing_impl(calib_, M_PI, uv, &f);
  return f;
}

ClosedFormCamera::ClosedFormCamera(const CameraCalibration& calib, ProjectionModel projection)
    : calib_(calib) {
  require_valid(calib_, projection, DistortionModel::kRadialTangential);
  cos_max_angle_ = std::cos(calib_.max_ray_angle());
}

Eigen::Vector2d ClosedFormCamera::lift(const Eigen::Vector2d& uv) const {
  return bearing_to_plane(lift_bearing(uv));
}

DoubleSphereCamera::DoubleSphereCamera(const CameraCalibration& calib)
    : ClosedFormCamera(calib, ProjectionModel::kDoubleSphere) {}

Eigen::Vector2d DoubleSphereCamera::project(const Eigen::Vector3d& p_c,
                                            Eigen::Matrix<double, 2, 3>* J) const {
  const double xi = calib_.xi, alpha = calib_.alpha;
  const double d1 = p_c.norm();
  if (!(p_c.z() > cos_max_angle_ * d1)) return unseen(J);
  const double zeta = xi * d1 + p_c.z();
  const double d2 = std::sqrt(p_c.head<2>().squaredNorm() + zeta * zeta);
  const double den = alpha * d2 + (1.0 - alpha) * zeta;
  const Eigen::Vector2d m = p_c.head<2>() / den;
  const Eigen::Vector4d& in = calib_.intrinsics;
  if (J != nullptr) {
    // dm/dp = quotient_jacobian(m, dden/dp, den), with
    // dzeta/dp = xi p / d1 + e_z, dd2/dp = ((X, Y, 0) + zeta dzeta/dp) / d2.
    const Eigen::Vector3d dzeta = (xi / d1) * p_c + Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d dd2 = (Eigen::Vector3d(p_c.x(), p_c.y(), 0.0) + zeta * dzeta) / d2;
    const Eigen::Vector3d dden = alpha * dd2 + (1.0 - alpha) * dzeta;
    *J = Eigen::Vector2d(in[0], in[1]).asDiagonal() * quotient_jacobian(m, dden, den);
  }
  return {in[0] * m.x() + in[2], in[1] * m.y() + in[3]};
}

Eigen::Vector3d DoubleSphereCamera::lift_bearing(const Eigen::Vector2d& uv) const {
  // The second sphere's unit ray q, then back through the first shift: the unit point
  // p = t q - xi e_z with t = xi q_z + sqrt(1 + xi^2 (q_z^2 - 1)).
  const Eigen::Vector3d q =
      alpha_unified_lift(pixel_to_distorted(calib_.intrinsics, uv), calib_.alpha, 1.0);
  const double xi = calib_.xi;
  const double disc = 1.0 + xi * xi * (q.z() * q.z() - 1.0);
  if (!(disc >= 0.0)) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const double t = xi * q.z() + std::sqrt(disc);
  // t is the distance from the shifted centre (0, 0, -xi) to the point along q; with xi = 1 the
  // centre lies on the sphere, and a q that no seen ray has (q_z < 0) gives t = 0.
  if (!(t > 1e-12)) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const Eigen::Vector3d f(t * q.x(), t * q.y(), t * q.z() - xi);
  // Beyond the seen cone the formula answers with another branch's ray.
  if (!(f.z() >= cos_max_angle_ - 1e-12)) {
    return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  return f;
}

EucmCamera::EucmCamera(const CameraCalibration& calib)
    : ClosedFormCamera(calib, ProjectionModel::kEucm) {}

Eigen::Vector2d EucmCamera::project(const Eigen::Vector3d& p_c,
                                    Eigen::Matrix<double, 2, 3>* J) const {
  const double alpha = calib_.alpha, beta = calib_.beta;
  if (!(p_c.z() > cos_max_angle_ * p_c.norm())) return unseen(J);
  const double d = std::sqrt(beta * p_c.head<2>().squaredNorm() + p_c.z() * p_c.z());
  const double den = alpha * d + (1.0 - alpha) * p_c.z();
  const Eigen::Vector2d m = p_c.head<2>() / den;
  const Eigen::Vector4d& in = calib_.intrinsics;
  if (J != nullptr) {
    // dm/dp = quotient_jacobian(m, dden/dp, den), dd/dp = (beta X, beta Y, Z) / d.
    const Eigen::Vector3d dd = Eigen::Vector3d(beta * p_c.x(), beta * p_c.y(), p_c.z()) / d;
    const Eigen::Vector3d dden = alpha * dd + (1.0 - alpha) * Eigen::Vector3d::UnitZ();
    *J = Eigen::Vector2d(in[0], in[1]).asDiagonal() * quotient_jacobian(m, dden, den);
  }
  return {in[0] * m.x() + in[2], in[1] * m.y() + in[3]};
}

Eigen::Vector3d EucmCamera::lift_bearing(const Eigen::Vector2d& uv) const {
  const Eigen::Vector3d f =
      alpha_unified_lift(pixel_to_distorted(calib_.intrinsics, uv), calib_.alpha, calib_.beta)
          .normalized();
  if (!(f.z() >= cos_max_angle_ - 1e-12)) {
    return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  return f;
}

std::unique_ptr<CameraModel> make_camera(const CameraCalibration& calib) {
  if (calib.projection == ProjectionModel::kOmni) return std::make_unique<OmniCamera>(calib);
  if (calib.projection == ProjectionModel::kDoubleSphere) {
    return std::make_unique<DoubleSphereCamera>(calib);
  }
  if (calib.projection == ProjectionModel::kEucm) return std::make_unique<EucmCamera>(calib);
  if (is_angular(calib.distortion_model)) return std::make_unique<AngularCamera>(calib);
  return std::make_unique<RadialTangentialCamera>(calib);
}

}  // namespace vins::frontend
