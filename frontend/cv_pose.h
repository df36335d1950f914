// OpenCV's camera pose (a Rodrigues vector and a translation, as solvePnP gives and takes:
// x_camera = R x_object + t) to and from Eigen: the one place that converts them.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace vins::frontend {

/// R and t of OpenCV's rvec and tvec; false (outputs untouched) unless both are finite.
bool pose_from_rvec_tvec(const cv::Mat& rvec, const cv::Mat& tvec, Eigen::Matrix3d* R,
                         Eigen::Vector3d* t);

/// rvec and tvec (CV_64F) of R and t, e.g. as solvePnP's starting guess.
void rvec_tvec_from_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, cv::Mat* rvec,
                         cv::Mat* tvec);

}  // namespace vins::frontend
