// `vins bag-to-euroc` as a user calls it: a simulated recording written as a ROS bag, converted
// and run, gives the trajectory of the original folder bit for bit.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "app/cli_test_util.h"
#include "datasets/bag_test_writer.h"
#include "datasets/euroc_reader.h"
#include "datasets/ros2_test_writer.h"

namespace {

namespace fs = std::filesystem;
using vins::test::BagTestWriter;
using vins::test::read_file;
using vins::test::run_vins;

/// config/sim/sim_mono_imu.yaml with the simulator's camera written out (a bag carries none).
std::string config_with_camera() {
  std::string text = read_file(std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml");
  const std::string from = "camera: from_dataset";
  text.replace(text.find(from), from.size(),
               "camera:\n"
               "  width: 752\n"
               "  height: 480\n"
               "  intrinsics: [458.654, 457.296, 367.215, 248.375]\n"
               "  distortion: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n"
               "  T_b_c: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,\n"
               "          0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,\n"
               "          -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,\n"
               "          0, 0, 0, 1]");
  return text;
}

TEST(BagToEurocCli, ABagOfASimulatedRecordingRunsLikeTheRecording) {
  const fs::path dir = fs::temp_directory_path() / "vins_bag_cli_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string sim = (dir / "sim").string();
  ASSERT_EQ(run_vins("sim --trajectory figure8 --duration 6 --seed 3 --output " + sim).code, 0);
  const auto data = vins::datasets::EurocDataset::open(sim);

  // The recording as a rosbag would hold it: messages in arrival order, chunks of ~1 MB.
  BagTestWriter writer(1000000);
  const std::uint32_t cam = writer.connection("/cam0/image_raw", "sensor_msgs/Image");
  const std::uint32_t imu = writer.connection("/imu0", "sensor_msgs/Imu");
  std::size_t k = 0;
  for (std::size_t i = 0; i < data.images().size(); ++i) {
    const std::int64_t t = data.images()[i].t_ns;
    for (; k < data.imu().size() && data.imu()[k].t_ns <= t; ++k) {
      writer.message(imu, data.imu()[k].t_ns + 1000000,
                     BagTestWriter::imu(data.imu()[k], static_cast<std::uint32_t>(k)));
    }
    writer.message(cam, t + 5000000,
                   BagTestWriter::image(cv::imread(data.images()[i].path, cv::IMREAD_GRAYSCALE),
                                        "mono8", t, static_cast<std::uint32_t>(i)));
  }
  for (; k < data.imu().size(); ++k) {
    writer.message(imu, data.imu()[k].t_ns + 1000000,
                   BagTestWriter::imu(data.imu()[k], static_cast<std::uint32_t>(k)));
  }
  const std::string bag = (dir / "recording.bag").string();
  BagTestWriter::save(bag, writer.finish());
  const std::string config = (dir / "rig.yaml").string();
  std::ofstream(config) << config_with_camera();

  const std::string converted = (dir / "converted").string();
  const vins::test::CliResult r =
      run_vins("bag-to-euroc --bag " + bag + " --config " + config + " --output " + converted);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out,
            "/cam0/image_raw (sensor_msgs/Image): 121 images, 20.00 Hz, 6.00 s\n"
            "/imu0 (sensor_msgs/Imu): " +
                std::to_string(data.imu().size()) +
                " samples, 200.0 Hz\n"
                "wrote " +
                converted + " (run it with: vins run --config " + config + " --dataset " +
                converted + ")\n");

  for (const auto& [dataset, out] :
       {std::pair{sim, "from_folder"}, std::pair{converted, "from_bag"}}) {
    const vins::test::CliResult run =
        run_vins("run --quiet --no-eval --config " + config + " --dataset " + dataset +
                 " --output " + (dir / out).string() + " --set output.write_plot=false");
    ASSERT_EQ(run.code, 0) << run.out;
  }
  const std::string a = read_file(dir / "from_folder" / "trajectory.tum");
  EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 50);
  EXPECT_EQ(a, read_file(dir / "from_bag" / "trajectory.tum"));

  const vins::test::CliResult bag_as_dataset =
      run_vins("run --quiet --config " + config + " --dataset " + bag);
  EXPECT_EQ(bag_as_dataset.code, 10);
  EXPECT_EQ(bag_as_dataset.out, "vins run: error: " + bag +
                                    ": a ROS bag, not a EuRoC/ASL folder: convert it first with "
                                    "`vins bag-to-euroc --bag " +
                                    bag + " --config CONFIG --output DIR`\n");

  const vins::test::CliResult missing =
      run_vins("bag-to-euroc --bag " + (dir / "none.bag").string() + " --config " + config +
               " --output " + (dir / "x").string());
  EXPECT_EQ(missing.code, 10);
  EXPECT_EQ(missing.out, "vins bag-to-euroc: error: " + (dir / "none.bag").string() +
                             ": no such file or folder\n");
  fs::remove_all(dir);
}

TEST(BagToEurocCli, ARos2BagFolderConverts) {
  const fs::path dir = fs::temp_directory_path() / "vins_bag_cli_ros2_test";
  fs::remove_all(dir);
  fs::create_directories(dir / "recording");
  const std::string sim = (dir / "sim").string();
  ASSERT_EQ(run_vins("sim --trajectory figure8 --duration 2 --seed 3 --output " + sim).code, 0);
  const auto data = vins::datasets::EurocDataset::open(sim);

  // `ros2 bag record` writes a folder: metadata.yaml and the MCAP file (zstd chunks here).
  vins::test::McapTestWriter writer("zstd");
  const std::uint16_t cam = writer.channel("/cam0/image_raw", "sensor_msgs/msg/Image");
  const std::uint16_t imu = writer.channel("/imu0", "sensor_msgs/msg/Imu");
  std::size_t k = 0;
  for (const auto& image : data.images()) {
    for (; k < data.imu().size() && data.imu()[k].t_ns <= image.t_ns; ++k) {
      writer.message(imu, data.imu()[k].t_ns + 1000000, vins::test::cdr_imu(data.imu()[k]));
    }
    writer.message(
        cam, image.t_ns + 5000000,
        vins::test::cdr_image(cv::imread(image.path, cv::IMREAD_GRAYSCALE), "mono8", image.t_ns));
  }
  const std::uint16_t mocap = writer.channel("/mocap/rig", "geometry_msgs/msg/TransformStamped");
  for (const auto& state : *data.ground_truth()) {
    writer.message(mocap, state.t_ns + 2000000,
                   vins::test::cdr_pose("TransformStamped", state.t_ns, state.p_w_b, state.q_w_b));
  }
  const fs::path bag = dir / "recording";
  BagTestWriter::save((bag / "recording_0.mcap").string(), writer.finish());
  std::ofstream(bag / "metadata.yaml") << "rosbag2_bagfile_information:\n  version: 8\n";
  const std::string config = (dir / "rig.yaml").string();
  std::ofstream(config) << config_with_camera();

  const vins::test::CliResult as_dataset =
      run_vins("run --quiet --config " + config + " --dataset " + bag.string());
  EXPECT_EQ(as_dataset.code, 10);
  EXPECT_EQ(as_dataset.out, "vins run: error: " + bag.string() +
                                ": a ROS 2 bag, not a EuRoC/ASL folder: convert it first with "
                                "`vins bag-to-euroc --bag " +
                                bag.string() + " --config CONFIG --output DIR`\n");

  const std::string converted = (dir / "converted").string();
  const vins::test::CliResult r =
      run_vins("bag-to-euroc --bag " + bag.string() + " --config " + config + " --output " +
               converted + " --groundtruth-topic /mocap/rig");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out,
            "/cam0/image_raw (sensor_msgs/msg/Image): 41 images, 20.00 Hz, 2.00 s\n"
            "/imu0 (sensor_msgs/msg/Imu): " +
                std::to_string(k) +
                " samples, 200.0 Hz\n"
                "/mocap/rig (geometry_msgs/msg/TransformStamped): " +
                std::to_string(data.ground_truth()->size()) +
                " poses, 200.0 Hz -> groundtruth.tum\n"
                "wrote " +
                converted + " (run it with: vins run --config " + config + " --dataset " +
                converted +
                ")\n"
                "vins run evaluates against the poses of " +
                converted +
                "/groundtruth.tum (they are of the tracked body, not of the IMU: an "
                "offset between them shows in the error)\n");
  // The written ground truth evaluates like the simulator's own.
  const std::string estimate = (dir / "run").string();
  // vins run evaluates against the groundtruth.tum beside mav0/ by itself, and says so.
  const vins::test::CliResult run =
      run_vins("run --config " + config + " --dataset " + converted + " --output " + estimate +
               " --set output.write_plot=false");
  ASSERT_EQ(run.code, 0) << run.out;
  EXPECT_NE(run.out.find(" m RMSE (posyaw alignment, against the poses of " + converted +
                         "/groundtruth.tum)\n"),
            std::string::npos)
      << run.out;
  const std::string summary = read_file(fs::path(estimate) / "summary.json");
  EXPECT_NE(summary.find("\"groundtruth\": \"" + converted + "/groundtruth.tum\""),
            std::string::npos);
  const vins::test::CliResult from_bag =
      run_vins("eval --json --groundtruth " + converted + "/groundtruth.tum --estimate " +
               estimate + "/trajectory.tum");
  const vins::test::CliResult from_sim =
      run_vins("eval --json --groundtruth " + sim + "/mav0/state_groundtruth_estimate0/data.csv" +
               " --estimate " + estimate + "/trajectory.tum");
  ASSERT_EQ(from_bag.code, 0) << from_bag.out;
  ASSERT_EQ(from_sim.code, 0) << from_sim.out;
  const auto number = [](const std::string& json, const std::string& key) {
    const auto at = json.find("\"" + key + "\": ");
    EXPECT_NE(at, std::string::npos) << key;
    return at == std::string::npos ? 0.0 : std::stod(json.substr(at + key.size() + 4));
  };
  for (const char* key : {"matched", "ate_rmse_m", "rot_rmse_deg"}) {
    EXPECT_NEAR(number(from_bag.out, key), number(from_sim.out, key), 1e-6) << key;
  }
  EXPECT_NEAR(number(summary, "ate_rmse_m"), number(from_bag.out, "ate_rmse_m"), 1e-9);
  EXPECT_GT(number(from_bag.out, "matched"), 10.0);
  EXPECT_EQ(read_file(fs::path(converted) / "mav0/cam0/data.csv"),
            read_file(fs::path(sim) / "mav0/cam0/data.csv"));

  const vins::test::CliResult lone =
      run_vins("bag-to-euroc --bag " + bag.string() + " --config " + config + " --output " +
               converted + " --accel-topic /imu0");
  EXPECT_EQ(lone.code, 2);
  EXPECT_EQ(lone.out,
            "vins bag-to-euroc: --accel-topic and --gyro-topic go together, without --imu-topic "
            "(see 'vins bag-to-euroc --help')\n");
  fs::remove_all(dir);
}

}  // namespace
