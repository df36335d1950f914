// What the bag tests share: a short simulated sequence, its messages in the order a recorder
// receives them, conversion options for it, and the message a failing conversion throws.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "datasets/bag_converter.h"
#include "datasets/euroc_reader.h"
#include "datasets/input_error.h"
#include "datasets/simulator.h"

namespace vins::datasets {

namespace fs = std::filesystem;

/// A short simulated sequence (1.5 s: 30 images, 300 IMU samples) and its reader.
struct Sequence {
  explicit Sequence(const fs::path& dir) : data(EurocDataset::open(simulate(dir))) {}
  static SimOptions options() {
    SimOptions o;
    o.trajectory = "figure8";
    o.duration_s = 1.5;
    o.seed = 7;
    return o;
  }
  static std::string simulate(const fs::path& dir) {
    Simulator(options()).write(dir.string());
    return dir.string();
  }
  EurocDataset data;
  frontend::CameraCalibration camera = options().camera;
  Eigen::Matrix4d T_b_c = options().T_b_c;
  factors::ImuNoiseOptions noise = options().imu_noise;
};

/// Calls image(i, receive_ns) and imu(k, receive_ns) for the sequence's messages in receive
/// order: each message received 2 ms after its stamp, the IMU samples up to an image's stamp
/// before it.
inline void in_receive_order(const Sequence& s,
                             const std::function<void(std::size_t, std::int64_t)>& image,
                             const std::function<void(std::size_t, std::int64_t)>& imu) {
  std::size_t k = 0;
  const auto& images = s.data.images();
  for (std::size_t i = 0; i < images.size(); ++i) {
    for (; k < s.data.imu().size() && s.data.imu()[k].t_ns <= images[i].t_ns; ++k) {
      imu(k, s.data.imu()[k].t_ns + 2000000);
    }
    image(i, images[i].t_ns + 2000000);
  }
  for (; k < s.data.imu().size(); ++k) imu(k, s.data.imu()[k].t_ns + 2000000);
}

inline BagConversionOptions options_for(const Sequence& s, const fs::path& bag,
                                        const fs::path& out) {
  BagConversionOptions o;
  o.bag = bag.string();
  o.output_dir = out.string();
  o.camera = s.camera;
  o.T_b_c = s.T_b_c;
  o.noise = s.noise;
  return o;
}

/// The message of the InputError that converting throws, with the folder written as DIR.
inline std::string error_of(const BagConversionOptions& o, const fs::path& dir) {
  try {
    convert_bag_to_euroc(o);
  } catch (const InputError& e) {
    std::string msg = e.what();
    for (auto at = msg.find(dir.string()); at != std::string::npos; at = msg.find(dir.string())) {
      msg.replace(at, dir.string().size(), "DIR");
    }
    return msg;
  }
  return "";
}

}  // namespace vins::datasets
