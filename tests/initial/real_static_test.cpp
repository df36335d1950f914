// Real data: the EuRoC V1_01 clip where the drone sits still (../shared/data). No method may
// claim a success on it; the DRT excitation check must reject it before solving, even though
// the real gyro bias (~0.08 rad/s) makes the uncorrected gyro drift look like motion.
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "factors/imu_preintegration.h"
#include "frontend/camera_model.h"
#include "frontend/feature_tracker.h"
#include "initial/initializer.h"
#include "synthetic_window.h"

namespace vins::initial {
namespace {

const std::string kClip = std::string(VINS_SHARED_DATA_DIR) + "/euroc_v101_static_clip/mav0";

std::vector<std::vector<double>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> row;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

std::vector<std::pair<std::int64_t, std::string>> read_images() {
  std::ifstream in(kClip + "/cam0/data.csv");
  std::vector<std::pair<std::int64_t, std::string>> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto comma = line.find(',');
    std::string name = line.substr(comma + 1);
    while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
    out.emplace_back(std::stoll(line.substr(0, comma)), kClip + "/cam0/data/" + name);
  }
  return out;
}

TEST(InitializerRealData, StaticClipIsNeverASuccess) {
  const auto images = read_images();
  ASSERT_GE(images.size(), 90u);
  std::vector<factors::ImuSample> imu;
  for (const auto& r : read_csv(kClip + "/imu0/data.csv")) {
    factors::ImuSample s;
    s.t_ns =
        static_cast<std::int64_t>(std::llround(r[0]));  // ~256 ns rounding: irrelevant at 200 Hz
    s.gyr = Eigen::Vector3d(r[1], r[2], r[3]);
    s.acc = Eigen::Vector3d(r[4], r[5], r[6]);
    if (s.t_ns > images.back().first + 1000000000LL) break;
    imu.push_back(s);
  }
  ASSERT_GT(imu.size(), 900u);

  frontend::CameraCalibration calib;  // defaults are EuRoC cam0
  frontend::TrackerOptions topt;
  frontend::FeatureTracker tracker(topt, frontend::make_camera(calib));
  std::vector<frontend::FrameFeatures> frames;
  for (const auto& [t, path] : images) {
    const cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << path;
    frames.push_back(tracker.track(t, gray));
  }

  factors::ImuNoiseOptions noise;
  noise.acc_n = 2.0e-3;
  noise.gyr_n = 1.6968e-4;
  int windows = 0;
  int rejected = 0;
  // Windows every 0.5 s: 10 keyframes, every 4th or 5th frame (~0.22 s).
  for (std::size_t start = 0; start + 9 * 4.4 < frames.size(); start += 10) {
    InitWindow w;
    w.T_b_c = synth::euroc_T_b_c();
    for (int k = 0; k < 10; ++k) {
      const auto& f = frames[start + static_cast<std::size_t>(std::llround(k * 4.4))];
      w.keyframes.push_back({f.t_ns, f.features});
    }
    for (int k = 0; k + 1 < 10; ++k) {
      w.preint.push_back(factors::ImuPreintegration::from_samples(
          imu, w.keyframes[k].t_ns, w.keyframes[k + 1].t_ns, noise, Eigen::Vector3d::Zero(),
          Eigen::Vector3d::Zero()));
    }
    ++windows;
    for (InitMethod m : {InitMethod::kDrtTight, InitMethod::kDrtLoose, InitMethod::kSfm}) {
      InitializerOptions opt;
      opt.method = m;
      const InitResult r = initialize(w, opt);
      EXPECT_FALSE(r.success) << to_string(m) << " window " << windows;
      if (r.reason == InitFailure::kLowExcitation) ++rejected;
      EXPECT_LT(r.diagnostics.excitation, 0.1) << to_string(m);
    }
    EXPECT_GT(window_excitation(w, Eigen::Vector3d::Zero()),
              window_excitation(w, Eigen::Vector3d(-0.002, 0.021, 0.077)));
  }
  EXPECT_GE(windows, 5);
  EXPECT_EQ(rejected, 3 * windows);
}

}  // namespace
}  // namespace vins::initial
