// Simulator output folder: EuRoC layout that our own reader opens, values that read back
// exactly, the hidden-truth side file, byte-identical output for the same seed, and a real
// recorded trajectory flown inside its room.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include <unistd.h>

#include "datasets/euroc_reader.h"
#include "datasets/input_error.h"
#include "datasets/simulator.h"

namespace vins::datasets {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// Every regular file under dir, by relative path, with its bytes.
std::map<std::string, std::string> tree(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = slurp(e.path());
  }
  return files;
}

class SimOutput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("vins_sim_output_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  static SimOptions short_options() {
    SimOptions o;
    o.duration_s = 1.0;
    o.seed = 7;
    o.time_offset_s = 0.005;
    return o;
  }
  fs::path dir_;
};

TEST_F(SimOutput, ReadsBackThroughTheEurocReader) {
  const SimOptions options = short_options();
  const Simulator sim(options);
  sim.write(dir_.string());
  const EurocDataset ds = EurocDataset::open(dir_.string());

  ASSERT_EQ(ds.imu().size(), sim.imu().size());
  for (std::size_t k = 0; k < ds.imu().size(); ++k) {
    EXPECT_EQ(ds.imu()[k].t_ns, sim.imu()[k].t_ns);
    EXPECT_EQ(ds.imu()[k].gyr, sim.imu()[k].gyr);  // shortest round-trip text: exact
    EXPECT_EQ(ds.imu()[k].acc, sim.imu()[k].acc);
  }
  ASSERT_EQ(ds.images().size(), sim.frames().size());
  ASSERT_EQ(ds.images().size(), 21u);  // every capture; the IMU starts 5 ms before the first
  for (std::size_t i = 0; i < ds.images().size(); ++i) {
    EXPECT_EQ(ds.images()[i].t_ns, sim.frames()[i].stamp_ns);
  }
  const cv::Mat img = ds.load_image(3);
  ASSERT_EQ(img.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(img, sim.render_frame(3), cv::NORM_INF), 0.0);

  ASSERT_TRUE(ds.ground_truth().has_value());
  const auto& gt = *ds.ground_truth();
  ASSERT_EQ(gt.size(), sim.groundtruth().size());
  for (std::size_t k = 0; k < gt.size(); k += 17) {
    const factors::NavState& s = sim.groundtruth()[k];
    EXPECT_EQ(gt[k].t_ns, s.t_ns);
    EXPECT_LT((gt[k].p_w_b - s.p_w_b).norm(), 1e-8);
    EXPECT_LT(gt[k].q_w_b.angularDistance(s.q_w_b), 1e-8);
    EXPECT_LT((gt[k].v_w_b - s.v_w_b).norm(), 1e-8);
    EXPECT_LT((gt[k].bg - s.bg).norm(), 1e-8);
    EXPECT_LT((gt[k].ba - s.ba).norm(), 1e-8);
  }

  const CameraSensor& cam = ds.camera();
  EXPECT_EQ(cam.calib.width, 752);
  EXPECT_EQ(cam.calib.height, 480);
  EXPECT_EQ(cam.calib.intrinsics, options.camera.intrinsics);
  EXPECT_EQ(cam.calib.distortion, options.camera.distortion);
  EXPECT_EQ(cam.T_BS_file, options.T_b_c);
  EXPECT_DOUBLE_EQ(cam.rate_hz, 20.0);
  EXPECT_DOUBLE_EQ(ds.imu_sensor().noise.gyr_n, options.imu_noise.gyr_n);
  EXPECT_DOUBLE_EQ(ds.imu_sensor().noise.acc_w, options.imu_noise.acc_w);
  EXPECT_DOUBLE_EQ(ds.imu_sensor().rate_hz, 200.0);

  const fs::path mav0 = dir_ / "mav0";
  EXPECT_EQ(slurp(mav0 / "cam0" / "sensor.yaml").rfind("%YAML:1.0\n", 0), 0u);
  EXPECT_EQ(slurp(mav0 / "body.yaml").rfind("%YAML:1.0\n", 0), 0u);
  const std::string imu_csv = slurp(mav0 / "imu0" / "data.csv");
  EXPECT_EQ(imu_csv.substr(0, imu_csv.find('\n')),
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
            "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]");
  const std::string truth = slurp(mav0 / "sim_truth.yaml");
  EXPECT_NE(truth.find("seed: 7\n"), std::string::npos);
  EXPECT_NE(truth.find("time_offset_s: 0.005\n"), std::string::npos);
  EXPECT_NE(truth.find("imu_start_time_ns: " + std::to_string(sim.start_ns() - 5000000) + "\n"),
            std::string::npos);
  EXPECT_NE(truth.find("imu_end_time_ns: " + std::to_string(sim.end_ns()) + "\n"),
            std::string::npos);
  EXPECT_NE(truth.find("initial_gyr_bias: [-0.002, 0.021, 0.076]\n"), std::string::npos);
  EXPECT_NE(truth.find("trajectory: \"figure8\"\n"), std::string::npos);
  EXPECT_NE(truth.find("room_min: ["), std::string::npos);
  EXPECT_NE(truth.find("\nblur_samples: " + std::to_string(options.blur_samples) + "\n"),
            std::string::npos);
  EXPECT_NE(truth.find("\nstatic_duration_s: 3\n"), std::string::npos) << truth;
}

TEST_F(SimOutput, SameSeedGivesIdenticalFilesOtherSeedDoesNot) {
  SimOptions options = short_options();
  options.duration_s = 0.5;
  write_sim_sequence(options, (dir_ / "a").string());
  write_sim_sequence(options, (dir_ / "b").string());
  options.seed = 8;
  write_sim_sequence(options, (dir_ / "c").string());
  const auto a = tree(dir_ / "a");
  const auto b = tree(dir_ / "b");
  const auto c = tree(dir_ / "c");
  EXPECT_EQ(a.size(), 7u + 11u);  // 7 csv/yaml files + 11 images (every capture, td > 0 too)
  EXPECT_TRUE(a == b);
  ASSERT_EQ(a.size(), c.size());
  int differing = 0;
  for (const auto& [name, bytes] : a) differing += c.at(name) != bytes;
  EXPECT_GE(differing, 12);  // IMU, ground truth, truth file and every image differ
}

TEST_F(SimOutput, ASequenceWrittenAgainReplacesItsOwnAndNoOtherDataset) {
  SimOptions options = short_options();
  write_sim_sequence(options, (dir_ / "a").string());
  options.duration_s = 0.5;
  write_sim_sequence(options, (dir_ / "a").string());
  write_sim_sequence(options, (dir_ / "b").string());
  // The shorter sequence written over the longer is the shorter one alone: no images of the
  // first left behind, unlisted.
  EXPECT_TRUE(tree(dir_ / "a") == tree(dir_ / "b"));
  EXPECT_EQ(tree(dir_ / "a").size(), 7u + 11u);
  // A dataset vins sim did not write (no sim_truth.yaml of it) is not touched.
  fs::remove(dir_ / "b" / "mav0" / "sim_truth.yaml");
  try {
    write_sim_sequence(options, (dir_ / "b").string());
    ADD_FAILURE() << "wrote over a dataset of another origin";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir_ / "b" / "mav0").string() +
                  ": already exists and is not a vins sim sequence (no sim_truth.yaml of vins "
                  "sim in it): give another --output, or remove it");
    EXPECT_EQ(e.exit_code(), 10);
  }
  EXPECT_EQ(tree(dir_ / "b").size(), 6u + 11u);
}

TEST_F(SimOutput, RecordedTrajectoryStaysInsideItsRoom) {
  SimOptions options;
  options.trajectory_file =
      std::string(VINS_SHARED_DATA_DIR) + "/groundtruth/V1_01_easy_body_tum_20hz.txt";
  options.duration_s = 0.0;  // the whole flight
  options.write_images = false;
  const Simulator sim(options);
  EXPECT_NEAR(sim.seconds_since_start(sim.end_ns()), 144.7, 0.01);
  EXPECT_EQ(sim.start_ns(), 1403715273262140000LL);  // the file's own clock
  EXPECT_GE(sim.min_surface_distance_m(), options.min_clearance_m);
  EXPECT_GE(sim.scene().objects().size(), 5u);
  const Eigen::AlignedBox3d room = sim.scene().room();
  for (const auto& s : sim.groundtruth()) {
    const Eigen::Vector3d cam = s.p_w_b + s.q_w_b * sim.T_b_c().translation();
    ASSERT_GE(sim.scene().distance_to_surfaces(cam), options.min_clearance_m);
    ASSERT_TRUE(room.contains(s.p_w_b));
  }
  // Without images (write_images = false) the csv files are still complete.
  sim.write(dir_.string());
  const std::string imu = slurp(dir_ / "mav0" / "imu0" / "data.csv");
  EXPECT_EQ(static_cast<std::size_t>(std::count(imu.begin(), imu.end(), '\n')),
            sim.imu().size() + 1);
  EXPECT_FALSE(fs::exists(dir_ / "mav0" / "cam0" / "data" /
                          (std::to_string(sim.frames()[0].stamp_ns) + ".png")));
}

TEST(SimRealData, ImuDerivedFromTheV101GroundTruthMatchesTheRealImu) {
  // Flying the real V1_01 ground truth gives an IMU that agrees with the real ADIS16448 of that
  // flight (0.25 s averages) up to its biases: conventions (gravity, body frame, time) and the
  // smoothing are right.
  SimOptions options;
  options.trajectory_file =
      std::string(VINS_SHARED_DATA_DIR) + "/groundtruth/V1_01_easy_body_tum_20hz.txt";
  options.duration_s = 0.0;
  options.add_noise = false;
  options.initial_gyr_bias.setZero();
  options.initial_acc_bias.setZero();
  options.num_boxes = 0;
  options.num_pillars = 0;
  const Simulator sim(options);
  const EurocDataset real =
      EurocDataset::open(std::string(VINS_SHARED_DATA_DIR) + "/euroc_v101_static_clip");
  const auto& r = real.imu();
  std::vector<Eigen::Vector3d> dg, da;
  std::size_t j = 0;
  for (std::size_t k = 0; k < sim.imu().size(); k += 10) {
    const factors::ImuSample& m = sim.imu()[k];
    const double t = sim.seconds_since_start(m.t_ns);
    if (t < 2.0 || t > sim.seconds_since_start(sim.end_ns()) - 2.0) continue;
    while (j < r.size() && r[j].t_ns < m.t_ns) ++j;
    ASSERT_TRUE(j >= 25 && j + 25 < r.size());
    Eigen::Vector3d g = Eigen::Vector3d::Zero(), a = Eigen::Vector3d::Zero();
    for (std::size_t q = j - 25; q < j + 25; ++q) {
      g += r[q].gyr / 50.0;
      a += r[q].acc / 50.0;
    }
    dg.push_back(g - m.gyr);
    da.push_back(a - m.acc);
  }
  ASSERT_GT(dg.size(), 2500u);
  Eigen::Vector3d mg = Eigen::Vector3d::Zero(), ma = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < dg.size(); ++i) {
    mg += dg[i] / static_cast<double>(dg.size());
    ma += da[i] / static_cast<double>(da.size());
  }
  double sg = 0.0, sa = 0.0;
  for (std::size_t i = 0; i < dg.size(); ++i) {
    sg += (dg[i] - mg).squaredNorm() / static_cast<double>(dg.size());
    sa += (da[i] - ma).squaredNorm() / static_cast<double>(da.size());
  }
  // The mean difference is the real gyro bias of V1_01 (official: -0.0022, 0.0210, 0.0768).
  EXPECT_LT((mg - Eigen::Vector3d(-0.0022, 0.021, 0.0766)).norm(), 0.003) << mg.transpose();
  EXPECT_LT(ma.norm(), 0.3) << ma.transpose();
  EXPECT_LT(std::sqrt(sg), 0.03);  // [rad/s]
  EXPECT_LT(std::sqrt(sa), 0.15);  // [m/s^2]
}

TEST(SimInput, BadTrajectoryFileIsAnInputError) {
  SimOptions options;
  options.trajectory_file = "/nonexistent/trajectory.txt";
  try {
    const Simulator sim(options);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.kind(), InputErrorKind::kMissingPath);
  }
  options.trajectory_file =
      std::string(VINS_SHARED_DATA_DIR) + "/groundtruth/V1_01_easy_body_tum_20hz.txt";
  options.duration_s = 500.0;
  try {
    const Simulator sim(options);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.kind(), InputErrorKind::kNoData);
    EXPECT_NE(std::string(e.what()).find("144.7"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vins::datasets
