// Camera models: pixel <-> bearing, with the projection Jacobian.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace vins::frontend {

/// Which distortion model a camera uses.
enum class DistortionModel { kRadialTangential, kEquidistant };

/// Intrinsic calibration of one camera (EuRoC sensor.yaml / Kalibr layout).
struct CameraCalibration {
  int width = 752;                                     ///< image width [px]
  int height = 480;                                    ///< image height [px]
  Eigen::Vector4d intrinsics{458.654, 457.296, 367.215, 248.375};  ///< fu, fv, cu, cv [px]
  DistortionModel distortion_model = DistortionModel::kRadialTangential;
  /// radial-tangential: k1, k2, p1, p2; equidistant: k1, k2, k3, k4.
  Eigen::Vector4d distortion{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};

  /// Error strings (empty when valid).
  std::vector<std::string> validate() const;
};

/// A calibrated camera. Implementations are immutable and thread-safe.
class CameraModel {
 public:
  virtual ~CameraModel() = default;

  /// Pixel of a 3D point in the camera frame (z > 0). Optional 2x3 Jacobian d(uv)/d(p_c).
  virtual Eigen::Vector2d project(const Eigen::Vector3d& p_c,
                                  Eigen::Matrix<double, 2, 3>* J = nullptr) const = 0;

  /// Undistorted normalized-plane point (x, y) with (x, y, 1) along the ray of pixel uv.
  virtual Eigen::Vector2d lift(const Eigen::Vector2d& uv) const = 0;

  /// Unit bearing of pixel uv.
  Eigen::Vector3d lift_bearing(const Eigen::Vector2d& uv) const;

  /// The calibration this model was built from.
  virtual const CameraCalibration& calibration() const = 0;
};

/// Builds the model named by calib.distortion_model; throws std::invalid_argument if invalid.
std::unique_ptr<CameraModel> make_camera(const CameraCalibration& calib);

}  // namespace vins::frontend
