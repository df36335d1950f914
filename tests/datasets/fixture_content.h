// What the bags of tests/datasets/fixtures/ hold (tests/datasets/fixtures/README.md): the
// formulas their writing scripts use.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace vins::test::fixture {

constexpr std::int64_t kT0 = 1700000000LL * 1000000000LL;
constexpr int kImages = 4;
constexpr int kImuSamples = 20;
constexpr int kWidth = 32;
constexpr int kHeight = 24;
constexpr std::int64_t kReceiveDelayNs = 1000000;

inline std::int64_t image_stamp(int i) { return kT0 + i * 50000000LL; }
inline std::int64_t imu_stamp(int k) { return kT0 + k * 5000000LL - 2500000; }

inline cv::Mat image(int i) {
  cv::Mat m(kHeight, kWidth, CV_8UC1);
  for (int r = 0; r < kHeight; ++r) {
    for (int c = 0; c < kWidth; ++c) m.at<std::uint8_t>(r, c) = (7 * r + 3 * c + 11 * i) % 256;
  }
  return m;
}
inline Eigen::Vector3d gyr(int k) { return {0.001 * k, -0.002 * k, 0.5}; }
inline Eigen::Vector3d acc(int k) { return {9.81, 0.01 * k, -0.1 * k}; }

}  // namespace vins::test::fixture
