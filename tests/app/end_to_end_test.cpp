// End to end as a user runs it: `vins sim` writes a sequence, `vins run` estimates it twice,
// `vins eval` compares with the ground truth. Asserts accuracy and bit-identical reruns.
#include <gtest/gtest.h>

#include "app/cli_test_util.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;
using vins::test::json_number;
using vins::test::read_file;
using Result = vins::test::CliResult;

Result run(const std::string& args) { return vins::test::run_vins(args); }

class EndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs the cases of this suite in parallel processes, and
    // a shared folder was removed under a running case by the next one's set-up.
    dir_ = fs::temp_directory_path() /
           ("vins_end_to_end_" + std::to_string(static_cast<long>(getpid())));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const Result sim = run("sim --trajectory figure8 --duration 12 --seed 7 --quiet --output " +
                           (dir_ / "seq").string());
    ASSERT_EQ(sim.code, 0) << sim.out;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static Result run_estimator(const std::string& name, const std::string& extra = "") {
    return run("run --quiet --config " + std::string(VINS_SOURCE_DIR) +
               "/config/sim/sim_mono_imu.yaml --dataset " + (dir_ / "seq").string() + " --output " +
               (dir_ / name).string() + extra);
  }
  static fs::path dir_;
};

fs::path EndToEnd::dir_;

TEST_F(EndToEnd, Figure8IsAccurateAndRerunsAreBitIdentical) {
  const Result a = run_estimator("run_a");
  ASSERT_EQ(a.code, 0) << a.out;
  const Result b = run_estimator("run_b");
  ASSERT_EQ(b.code, 0) << b.out;

  const std::string tum_a = read_file(dir_ / "run_a" / "trajectory.tum");
  EXPECT_EQ(tum_a, read_file(dir_ / "run_b" / "trajectory.tum"));
  EXPECT_EQ(read_file(dir_ / "run_a" / "trajectory.csv"),
            read_file(dir_ / "run_b" / "trajectory.csv"));
  // One pose per frame after initialization: 12 s at 20 Hz minus the initialization time.
  const std::string summary = read_file(dir_ / "run_a" / "summary.json");
  EXPECT_NE(summary.find("\"initialized\": true"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"resets\": []"), std::string::npos) << summary;
  const double init_time = json_number(summary, "init_time_s");
  EXPECT_LT(init_time, 3.0);
  const double poses = json_number(summary, "poses_written");
  EXPECT_NEAR(poses, (12.0 - init_time) * 20.0, 2.0);
  EXPECT_EQ(static_cast<double>(std::count(tum_a.begin(), tum_a.end(), '\n')), poses + 1.0);

  // Every output pose counts, including those right after initialization.
  const std::string gt =
      (dir_ / "seq" / "mav0" / "state_groundtruth_estimate0" / "data.csv").string();
  const Result se3 = run("eval --json --align se3 --groundtruth " + gt + " --estimate " +
                         (dir_ / "run_a" / "trajectory.tum").string());
  ASSERT_EQ(se3.code, 0) << se3.out;
  EXPECT_EQ(json_number(se3.out, "matched"), poses);
  EXPECT_LT(json_number(se3.out, "ate_rmse_m"), 0.05) << se3.out;
  EXPECT_LT(json_number(se3.out, "rot_rmse_deg"), 2.0) << se3.out;
  // Metric scale is observable with the IMU: Sim3 finds (almost) no scale correction.
  EXPECT_NEAR(json_number(se3.out, "scale"), 1.0, 0.03) << se3.out;
}

// Without the gyro-seeded search (the default seeds each track where the gyro rotation moves
// it): the option is wired through (the tracks, hence the poses, change), the run is as
// accurate and still bit-identical between runs.
TEST_F(EndToEnd, UnseededTrackingIsAccurateAndDeterministic) {
  const std::string off = " --set tracker.gyro_prediction=false";
  ASSERT_EQ(run_estimator("plain_a", off).code, 0);
  ASSERT_EQ(run_estimator("plain_b", off).code, 0);
  ASSERT_EQ(run_estimator("seeded").code, 0);
  const std::string tum = read_file(dir_ / "plain_a" / "trajectory.tum");
  EXPECT_EQ(tum, read_file(dir_ / "plain_b" / "trajectory.tum"));
  EXPECT_NE(tum, read_file(dir_ / "seeded" / "trajectory.tum"));
  const std::string gt =
      (dir_ / "seq" / "mav0" / "state_groundtruth_estimate0" / "data.csv").string();
  const Result se3 = run("eval --json --align se3 --groundtruth " + gt + " --estimate " +
                         (dir_ / "plain_a" / "trajectory.tum").string());
  ASSERT_EQ(se3.code, 0) << se3.out;
  EXPECT_LT(json_number(se3.out, "ate_rmse_m"), 0.05) << se3.out;
}

// Poses are stamped on the IMU clock: image stamp + td (here a configured, fixed 4 ms).
TEST_F(EndToEnd, PosesAreStampedImageTimePlusTheTimeOffset) {
  ASSERT_EQ(run_estimator("td4", " --set calibration.time_offset_s=0.004").code, 0);
  std::set<long long> images;
  std::istringstream cam(read_file(dir_ / "seq" / "mav0" / "cam0" / "data.csv"));
  for (std::string line; std::getline(cam, line);) {
    if (!line.empty() && line[0] != '#') images.insert(std::stoll(line.substr(0, line.find(','))));
  }
  std::istringstream traj(read_file(dir_ / "td4" / "trajectory.csv"));
  int rows = 0;
  long long first_row = 0;
  for (std::string line; std::getline(traj, line);) {
    if (line.empty() || line[0] == '#') continue;
    const long long t = std::stoll(line.substr(0, line.find(',')));
    EXPECT_EQ(images.count(t - 4'000'000), 1u) << t;
    if (rows++ == 0) first_row = t;
  }
  EXPECT_GT(rows, 150);
  // init_time_s is on one clock: from the first image to the first pose's image.
  const std::string summary = read_file(dir_ / "td4" / "summary.json");
  EXPECT_NEAR(json_number(summary, "init_time_s"),
              static_cast<double>(first_row - 4'000'000 - *images.begin()) * 1e-9, 1e-9)
      << summary;
}

// Ctrl-C or SIGTERM mid-run: the run stops after the frame at hand, writes its outputs for the
// frames processed and then ends by the signal (so that a shell loop stops too). The signal is
// sent once the first poses are on disk, long before the 12 s sequence ends.
TEST_F(EndToEnd, ASignalStopsTheRunWithItsOutputsWritten) {
  for (const int signal : {SIGINT, SIGTERM}) {
    const std::string name = signal == SIGINT ? "SIGINT" : "SIGTERM";
    const fs::path out = dir_ / ("signal_" + name);
    const fs::path tum = out / "trajectory.tum";
    const std::string err = out.string() + ".err";
    const std::string config = std::string(VINS_SOURCE_DIR) + "/config/sim/sim_mono_imu.yaml";
    const std::string dataset = (dir_ / "seq").string();
    const std::string out_dir = out.string();
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      // The child: default signal actions (a test run in the background inherits SIGINT
      // ignored, and vins keeps an inherited ignore), stderr into a file.
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      const int fd = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0 || dup2(fd, 2) < 0) _exit(100);
      execl(VINS_BINARY, VINS_BINARY, "run", "--quiet", "--config", config.c_str(), "--dataset",
            dataset.c_str(), "--output", out_dir.c_str(), static_cast<char*>(nullptr));
      _exit(101);
    }
    int status = 0;
    bool exited = false;
    for (int i = 0; i < 6000 && !exited; ++i) {  // at most 2 minutes
      const std::string rows = read_file(tum);
      if (std::count(rows.begin(), rows.end(), '\n') >= 3) break;
      exited = waitpid(pid, &status, WNOHANG) == pid;
      if (!exited) usleep(20000);
    }
    ASSERT_FALSE(exited) << name << ": the run ended before the signal, status " << status;
    ASSERT_EQ(kill(pid, signal), 0);
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == signal) << name << " " << status;
    const std::string summary = read_file(out / "summary.json");
    EXPECT_NE(summary.find("\"interrupted\": true"), std::string::npos) << summary;
    const double processed = json_number(summary, "frames_processed");
    EXPECT_LT(processed, 200.0) << name;  // of 241
    const std::string rows = read_file(tum);
    EXPECT_EQ(json_number(summary, "poses_written"),
              static_cast<double>(std::count(rows.begin(), rows.end(), '\n')) - 1.0);
    EXPECT_EQ(read_file(err), "vins run: stopped by " + name + " after " +
                                  std::to_string(static_cast<int>(processed)) +
                                  " of 241 frames; the outputs cover the frames processed\n");
  }
}

}  // namespace
