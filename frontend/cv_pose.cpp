#include "frontend/cv_pose.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace vins::frontend {

bool pose_from_rvec_tvec(const cv::Mat& rvec, const cv::Mat& tvec, Eigen::Matrix3d* R,
                         Eigen::Vector3d* t) {
  cv::Mat R_cv;
  cv::Rodrigues(rvec, R_cv);
  Eigen::Matrix3d R_e;
  Eigen::Vector3d t_e;
  cv::cv2eigen(R_cv, R_e);
  cv::cv2eigen(tvec, t_e);
  if (!R_e.allFinite() || !t_e.allFinite()) return false;
  *R = R_e;
  *t = t_e;
  return true;
}

void rvec_tvec_from_pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, cv::Mat* rvec,
                         cv::Mat* tvec) {
  cv::Mat R_cv;
  cv::eigen2cv(R, R_cv);
  cv::Rodrigues(R_cv, *rvec);
  cv::eigen2cv(t, *tvec);
}

}  // namespace vins::frontend
