// Runs the `vins eval` binary: exit codes, detected formats, --json keys, --plot.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "datasets/trajectory_io.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

const std::string kGroundTruth =
    std::string(VINS_SHARED_DATA_DIR) + "/groundtruth/V1_02_medium_state_groundtruth_estimate0.csv";

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Extracts the number after "key": in a JSON text (NaN if absent).
double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

class EvalCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("vins_eval_cli_") + info->name() + "_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunResult run(const std::string& args) {
    const fs::path out = dir_ / "stdout.txt";
    const fs::path err = dir_ / "stderr.txt";
    const std::string cmd = std::string("'") + VINS_BINARY + "' eval " + args + " >'" +
                            out.string() + "' 2>'" + err.string() + "'";
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  /// The V1_02 ground truth at 20 Hz, yaw-rotated and shifted, as TUM with ns timestamps; with
  /// zigzag_m, every other pose moved that far along x, the others as far back.
  std::string write_transformed_estimate(double zigzag_m = 0.0,
                                         const std::string& name = "est_ns.tum") {
    const auto gt = datasets::read_euroc_state_csv(kGroundTruth);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.9, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const std::string path = (dir_ / name).string();
    std::ofstream out(path);
    out.precision(12);
    for (std::size_t i = 0; i < gt.size(); i += 10) {
      const double zigzag = (i / 10) % 2 == 0 ? zigzag_m : -zigzag_m;
      const Eigen::Vector3d p =
          R * (gt[i].p_w_b + Eigen::Vector3d(zigzag, 0, 0)) + Eigen::Vector3d(5, -3, 1);
      const Eigen::Quaterniond q = Eigen::Quaterniond(R) * gt[i].q_w_b;
      out << gt[i].t_ns << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << q.x() << ' '
          << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
    }
    return path;
  }

  fs::path dir_;
};

TEST_F(EvalCliTest, GroundTruthAgainstItselfJson) {
  const RunResult r = run("--groundtruth '" + kGroundTruth + "' --estimate '" + kGroundTruth +
                          "' --align se3 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  for (const char* key :
       {"align", "matched", "coverage", "ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m",
        "rot_rmse_deg", "scale", "drift_pct", "rpe", "groundtruth", "estimate"}) {
    EXPECT_NE(r.out.find("\"" + std::string(key) + "\":"), std::string::npos) << key;
  }
  EXPECT_NE(r.out.find("\"align\": \"se3\""), std::string::npos);
  EXPECT_EQ(json_number(r.out, "matched"), 16702.0);
  EXPECT_EQ(json_number(r.out, "coverage"), 1.0);
  EXPECT_LT(json_number(r.out, "ate_rmse_m"), 1e-9);
  EXPECT_NEAR(json_number(r.out, "scale"), 1.0, 1e-9);
  // Exactly one JSON object on stdout.
  EXPECT_EQ(r.out.front(), '{');
  EXPECT_EQ(r.out.substr(r.out.size() - 2), "}\n");
}

TEST_F(EvalCliTest, TransformedNanosecondTumIsDetectedAndAlignedByDefault) {
  const std::string est = write_transformed_estimate();
  const RunResult r = run("--groundtruth '" + kGroundTruth + "' --estimate '" + est + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("EuRoC csv, 17 columns, time in nanoseconds, 16702 poses"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("TUM, 8 columns, time in nanoseconds, 1671 poses"), std::string::npos);
  EXPECT_NE(r.out.find("alignment    posyaw (yaw -51.566 deg"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1671 of 1671 estimate poses matched"), std::string::npos);
  const RunResult j = run("--groundtruth '" + kGroundTruth + "' --estimate '" + est +
                          "' --json --rpe 5,10 --rpe-dt 0.5,2");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  EXPECT_LT(json_number(j.out, "ate_rmse_m"), 1e-6);
  EXPECT_LT(json_number(j.out, "rot_rmse_deg"), 1e-4);
  EXPECT_NE(j.out.find("\"delta_m\": 5,"), std::string::npos) << j.out;
  EXPECT_NE(j.out.find("\"delta_m\": 10,"), std::string::npos);
  EXPECT_NE(j.out.find("\"delta_s\": 0.5,"), std::string::npos);
  EXPECT_NE(j.out.find("\"delta_s\": 2,"), std::string::npos);
  // No alignment: the offset shows.
  const RunResult none =
      run("--groundtruth '" + kGroundTruth + "' --estimate '" + est + "' --json --align none");
  ASSERT_EQ(none.exit_code, 0) << none.err;
  EXPECT_GT(json_number(none.out, "ate_rmse_m"), 3.0);
}

// --covariance: an estimate 1 cm off the truth along x, one way then the other, with 1 cm
// sigmas: every position NEES is 1, every rotation NEES 0.
TEST_F(EvalCliTest, CovarianceGivesTheNees) {
  const auto gt = datasets::read_euroc_state_csv(kGroundTruth);
  const std::string est = (dir_ / "est.csv").string();
  const std::string cov = (dir_ / "cov.csv").string();
  {
    datasets::EurocStateWriter est_out(est);
    datasets::PoseCovarianceWriter cov_out(cov);
    Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
    c.bottomRightCorner<3, 3>() *= 1e-2;  // 0.1 rad^2 * 1e-3: 0.57 deg
    for (std::size_t i = 0; i < gt.size(); i += 10) {
      factors::NavState s = gt[i];
      s.p_w_b.x() += (i / 10) % 2 == 0 ? 0.01 : -0.01;
      est_out.write(s);
      cov_out.write(s.t_ns, c);
    }
  }
  const std::string args =
      "--groundtruth '" + kGroundTruth + "' --estimate '" + est + "' --align none --covariance '";
  const RunResult r = run(args + cov + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("NEES position 1.00, rotation 0.00 (3 when consistent; 100 % / 100 % of "
                       "1671 poses within the 95 % bound), sigma 1.73 cm / 0.099 deg\n"),
            std::string::npos)
      << r.out;
  const RunResult j = run(args + cov + "' --json");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const std::string nees = j.out.substr(j.out.find("\"nees\""));
  EXPECT_NEAR(json_number(nees, "position_mean"), 1.0, 1e-9) << j.out;
  EXPECT_EQ(json_number(nees, "poses"), 1671.0);

  // Covariances of other stamps: nothing to compare, exit 17.
  const std::string other = (dir_ / "other.csv").string();
  {
    datasets::PoseCovarianceWriter out(other);
    out.write(1, Eigen::Matrix<double, 6, 6>::Identity());
  }
  const RunResult none = run(args + other + "'");
  EXPECT_EQ(none.exit_code, 17);
  EXPECT_EQ(none.err, "vins eval: error: " + other +
                          ": no matched pose of the estimate has a covariance (their stamps "
                          "differ) [estimate: EuRoC csv, 17 columns, time in nanoseconds, 1671 "
                          "poses, 1403715524.907143168 s to 1403715608.407143168 s]\n");
  const RunResult missing = run(args + (dir_ / "nope.csv").string() + "'");
  EXPECT_EQ(missing.exit_code, 10) << missing.err;
}

TEST_F(EvalCliTest, PlotIsWritten) {
  const std::string est = write_transformed_estimate();
  const std::string png = (dir_ / "eval.png").string();
  const RunResult r =
      run("--groundtruth '" + kGroundTruth + "' --estimate '" + est + "' --plot '" + png + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat image = cv::imread(png);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 1600);
  EXPECT_EQ(image.rows, 1200);
  // Not blank: drawn lines and text cover a good part of the figure.
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(gray < 200), 20000);
  const std::string missing = (dir_ / "missing_dir" / "x.png").string();
  const RunResult bad =
      run("--groundtruth '" + kGroundTruth + "' --estimate '" + est + "' --plot '" + missing + "'");
  EXPECT_EQ(bad.exit_code, 10);
  EXPECT_EQ(bad.err, "vins eval: error: " + missing + ": folder " +
                         (dir_ / "missing_dir").string() + " does not exist\n");
  const std::string txt = (dir_ / "x.txt").string();
  const RunResult not_png =
      run("--groundtruth '" + kGroundTruth + "' --estimate '" + est + "' --plot '" + txt + "'");
  EXPECT_EQ(not_png.exit_code, 10);
  EXPECT_EQ(not_png.err, "vins eval: error: " + txt +
                             ": a plot is written as PNG: give a file name ending in .png\n");
}

/// The numbers after every "key": in a JSON text, in order.
std::vector<double> json_numbers(const std::string& json, const std::string& key) {
  std::vector<double> values;
  const std::string pattern = "\"" + key + "\":";
  for (auto at = json.find(pattern); at != std::string::npos; at = json.find(pattern, at + 1)) {
    values.push_back(std::strtod(json.c_str() + at + pattern.size(), nullptr));
  }
  return values;
}

// Several --estimate: one table row per estimate, one JSON object per estimate, and a plot with
// them all; the later estimates get the first one's RPE lengths.
TEST_F(EvalCliTest, SeveralEstimatesAreComparedSideBySide) {
  const std::string exact = write_transformed_estimate();
  const std::string zigzag = write_transformed_estimate(0.01, "zigzag.tum");
  const std::string both =
      "--groundtruth '" + kGroundTruth + "' --estimate '" + exact + "' --estimate '" + zigzag + "'";
  const RunResult r = run(both);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("estimate 1   " + exact + "\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("estimate 2   " + zigzag + "\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("comparison   posyaw alignment; drift over the segments of "),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  #  poses  coverage  ATE rmse [m]  ATE max [m]  rot rmse [deg]  drift "
                       "[%]  RPE 1 s [m]  Sim3 scale  estimate\n"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  1   1671   100.0 %        0.0000       0.0000           0.000"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("  2   1671   100.0 %        0.0100       0.0100           0.000"),
            std::string::npos)
      << r.out;

  const RunResult j = run(both + " --json");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const std::vector<double> ate = json_numbers(j.out, "ate_rmse_m");
  ASSERT_EQ(ate.size(), 2u) << j.out;
  EXPECT_LT(ate[0], 1e-6);
  EXPECT_NEAR(ate[1], 0.01, 1e-4);
  EXPECT_EQ(json_numbers(j.out, "poses"), std::vector<double>({16702, 1671, 1671}));
  // The same segments for both (10-50 % of the first one's path).
  const std::vector<double> lengths = json_numbers(j.out, "delta_m");
  ASSERT_EQ(lengths.size(), 10u) << j.out;
  for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(lengths[i], lengths[i + 5]) << i;

  // --errors: every matched pose of both, numbered.
  const std::string csv = (dir_ / "errors.csv").string();
  const RunResult e = run(both + " --errors '" + csv + "'");
  ASSERT_EQ(e.exit_code, 0) << e.err;
  EXPECT_NE(e.out.find("errors       " + csv + "\n"), std::string::npos) << e.out;
  std::ifstream rows(csv);
  std::string line;
  std::getline(rows, line);
  EXPECT_EQ(line,
            "estimate,t_ns,gt_x_m,gt_y_m,gt_z_m,gt_qw,gt_qx,gt_qy,gt_qz,est_x_m,est_y_m,est_z_m,"
            "est_qw,est_qx,est_qy,est_qz,pos_err_m,rot_err_deg");
  std::vector<int> count(3, 0);
  double worst_exact = 0.0, least_zigzag = 1.0;
  while (std::getline(rows, line)) {
    std::vector<double> f;
    std::stringstream fields(line);
    for (std::string item; std::getline(fields, item, ',');) f.push_back(std::stod(item));
    ASSERT_EQ(f.size(), 18u) << line;
    const int which = static_cast<int>(f[0]);
    ASSERT_TRUE(which == 1 || which == 2) << line;
    ++count[which];
    EXPECT_GE(f[5], 0.0) << line;   // ground-truth qw
    EXPECT_GE(f[12], 0.0) << line;  // estimate qw
    if (which == 1) worst_exact = std::max(worst_exact, f[16]);
    if (which == 2) least_zigzag = std::min(least_zigzag, f[16]);
  }
  EXPECT_EQ(count[1], 1671);
  EXPECT_EQ(count[2], 1671);
  EXPECT_LT(worst_exact, 1e-6);
  EXPECT_NEAR(least_zigzag, 0.01, 1e-4);

  const std::string png = (dir_ / "compare.png").string();
  ASSERT_EQ(run(both + " --plot '" + png + "'").exit_code, 0);
  const cv::Mat image = cv::imread(png);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 1600);
  EXPECT_EQ(image.rows, 1200);

  // --errors is checked before anything is read: never one of the inputs, and nothing is left
  // behind by a run that fails.
  const std::string before = slurp(zigzag);
  EXPECT_EQ(
      run(both + " --errors '" + zigzag + "'").err,
      "vins eval: error: " + zigzag + ": is one of the files read: --errors needs another file\n");
  EXPECT_EQ(slurp(zigzag), before);
  const std::string left = (dir_ / "left.csv").string();
  EXPECT_EQ(
      run(both + " --estimate '" + (dir_ / "missing.tum").string() + "' --errors '" + left + "'")
          .exit_code,
      10);
  EXPECT_FALSE(fs::exists(left));

  EXPECT_EQ(run(both + " --covariance c.csv").err,
            "vins eval: option '--covariance' needs a single '--estimate' (the covariances of one "
            "trajectory) (see 'vins eval --help')\n");
  const std::string bad = (dir_ / "bad.tum").string();
  std::ofstream(bad) << "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n";
  const RunResult malformed = run(both + " --estimate '" + bad + "'");
  EXPECT_EQ(malformed.exit_code, 11);
  EXPECT_EQ(malformed.err, "vins eval: error: " + bad +
                               ":2: expected 8 space-separated columns (t tx ty tz qx qy qz qw), "
                               "got 7\n");
}

TEST_F(EvalCliTest, TooFewPosesAreNamedAsSuch) {
  const std::string two = (dir_ / "two.tum").string();
  {
    std::ofstream out(two);
    out << "1403715273.262142976 0 0 0 0 0 0 1\n1403715273.312142976 0 0 0 0 0 0 1\n";
  }
  const RunResult r = run("--groundtruth '" + kGroundTruth + "' --estimate '" + two + "'");
  EXPECT_EQ(r.exit_code, 17);
  EXPECT_NE(r.err.find(two + ": the estimate has 2 pose(s); at least 10 are needed to compare "
                             "trajectories"),
            std::string::npos)
      << r.err;
  // A ground truth that is too short is named, not the estimate beside it.
  const RunResult gt = run("--groundtruth '" + two + "' --estimate '" + kGroundTruth + "'");
  EXPECT_EQ(gt.exit_code, 17);
  EXPECT_EQ(gt.err.rfind("vins eval: error: " + two +
                             ": the ground truth has 2 pose(s); at least 10 are needed to compare "
                             "trajectories [ground truth: ",
                         0),
            0u)
      << gt.err;
}

// Lengths and times beyond what a trajectory has are refused: they would round to 0 ns or
// overflow (an RPE delta of 1e-10 s paired every pose with itself and printed zeros).
TEST_F(EvalCliTest, HugeOrTinyLengthsAndTimesAreRefused) {
  const std::string est = (dir_ / "huge_dt.csv").string();
  std::filesystem::copy_file(kGroundTruth, est, std::filesystem::copy_options::overwrite_existing);
  const std::string args = "--groundtruth '" + kGroundTruth + "' --estimate '" + est + "' ";
  EXPECT_EQ(run(args + "--max-dt 10").exit_code, 0);
  const RunResult huge = run(args + "--max-dt 1e12");
  EXPECT_EQ(huge.exit_code, 2);
  EXPECT_EQ(huge.err,
            "vins eval: option '--max-dt' must be at most 10 s (poses further apart in time are "
            "not the same pose) (see 'vins eval --help')\n");
  const RunResult tiny_dt = run(args + "--rpe-dt 1,1e-10");
  EXPECT_EQ(tiny_dt.exit_code, 2);
  EXPECT_EQ(
      tiny_dt.err,
      "vins eval: option '--rpe-dt': 1e-10 is outside 0.001 .. 1e6 s (see 'vins eval --help')\n");
  const RunResult huge_dt = run(args + "--rpe-dt 9.2e9");
  EXPECT_EQ(huge_dt.exit_code, 2);
  EXPECT_EQ(
      huge_dt.err,
      "vins eval: option '--rpe-dt': 9.2e9 is outside 0.001 .. 1e6 s (see 'vins eval --help')\n");
  const RunResult tiny_length = run(args + "--rpe 1e-300");
  EXPECT_EQ(tiny_length.exit_code, 2);
  EXPECT_EQ(
      tiny_length.err,
      "vins eval: option '--rpe': 1e-300 is outside 0.001 .. 1e8 m (see 'vins eval --help')\n");
}

TEST_F(EvalCliTest, MismatchedTimeBasesRefusedWithHint) {
  const std::string tum =
      std::string(VINS_SHARED_DATA_DIR) + "/groundtruth/V1_01_easy_body_tum_20hz.txt";
  const RunResult r = run("--groundtruth '" + kGroundTruth + "' --estimate '" + tum + "'");
  EXPECT_EQ(r.exit_code, 17);  // InputErrorKind::kNoData
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err.rfind("vins eval: error: " + tum +
                            ": only 0 of 2895 estimate poses match a ground-truth pose within "
                            "0.01 s (need 10): time bases differ by -251.645 s",
                        0),
            0u)
      << r.err;
  EXPECT_NE(r.err.find("estimate: TUM, 8 columns, time in seconds, 2895 poses"), std::string::npos);
}

// The estimate on a clock 2.5 s behind: --t-offset 2.5 matches every pose again, the table
// says so, and --align-first fits the alignment to the first seconds.
TEST_F(EvalCliTest, TimeOffsetAndAlignFirst) {
  const auto gt = datasets::read_euroc_state_csv(kGroundTruth);
  const std::string path = (dir_ / "late.tum").string();
  {
    std::ofstream out(path);
    out.precision(12);
    for (std::size_t i = 0; i < gt.size(); i += 10) {
      const Eigen::Vector3d& p = gt[i].p_w_b;
      const Eigen::Quaterniond& q = gt[i].q_w_b;
      out << gt[i].t_ns - 2500000000LL << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << ' '
          << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
    }
  }
  const RunResult shifted =
      run("--groundtruth '" + kGroundTruth + "' --estimate '" + path + "' --t-offset 2.5");
  EXPECT_EQ(shifted.exit_code, 0) << shifted.err;
  EXPECT_NE(shifted.out.find("(largest |dt| 0.0000 s, estimate stamps + 2.5 s)"), std::string::npos)
      << shifted.out;
  const RunResult first = run("--groundtruth '" + kGroundTruth + "' --estimate '" + path +
                              "' --t-offset 2.5 --align-first 10 --json");
  EXPECT_EQ(first.exit_code, 0) << first.err;
  EXPECT_NE(first.out.find("\"t_offset_s\": 2.5,"), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("\"align_first_s\": 10,"), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("\"ate_rmse_m\": 0,"), std::string::npos) << first.out;
  const RunResult early =
      run("--groundtruth '" + kGroundTruth + "' --estimate '" + path + "' --t-offset -1000");
  EXPECT_EQ(early.exit_code, 17) << early.err;
  EXPECT_NE(early.err.find(" after adding -1000 s to their stamps "), std::string::npos)
      << early.err;
}

TEST_F(EvalCliTest, BadInputsAndUsageExitCodes) {
  EXPECT_EQ(run("--help").exit_code, 0);
  EXPECT_EQ(run("--groundtruth '" + kGroundTruth + "'").exit_code, 2);  // --estimate missing
  EXPECT_EQ(run("--groundtruth a --estimate b --align se2").exit_code, 2);
  EXPECT_EQ(run("--groundtruth a --estimate b --max-dt -1").exit_code, 2);
  EXPECT_EQ(run("--groundtruth a --estimate b --rpe 5,x").exit_code, 2);
  EXPECT_EQ(run("--groundtruth a --estimate b --rpe 1,").err,
            "vins eval: option '--rpe' expects comma-separated positive numbers, got '1,' (a "
            "trailing comma) (see 'vins eval --help')\n");
  EXPECT_EQ(run("--groundtruth a --estimate b --bogus").exit_code, 2);
  EXPECT_EQ(run("--groundtruth a --estimate b --align-first 0").err,
            "vins eval: option '--align-first' must be > 0 s (see 'vins eval --help')\n");
  EXPECT_EQ(run("--groundtruth a --estimate b --t-offset 1s").exit_code, 2);
  EXPECT_EQ(run("--groundtruth a --estimate b --t-offset 1e300").err,
            "vins eval: option '--t-offset' must be within +-4e9 s (see 'vins eval --help')\n");
  const RunResult missing =
      run("--groundtruth '" + (dir_ / "nope.csv").string() + "' --estimate '" + kGroundTruth + "'");
  EXPECT_EQ(missing.exit_code, 10);
  EXPECT_EQ(missing.err,
            "vins eval: error: " + (dir_ / "nope.csv").string() + ": file does not exist\n");
  const std::string bad = (dir_ / "bad.tum").string();
  std::ofstream(bad) << "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n";
  const RunResult malformed = run("--groundtruth '" + kGroundTruth + "' --estimate '" + bad + "'");
  EXPECT_EQ(malformed.exit_code, 11);
  EXPECT_EQ(malformed.err, "vins eval: error: " + bad +
                               ":2: expected 8 space-separated columns (t tx ty tz qx qy qz qw), "
                               "got 7\n");
  const std::string unwritable = (dir_ / "no_such_dir" / "e.csv").string();
  const RunResult no_errors = run("--groundtruth '" + kGroundTruth + "' --estimate '" +
                                  kGroundTruth + "' --errors '" + unwritable + "'");
  EXPECT_EQ(no_errors.exit_code, 10);
  EXPECT_EQ(no_errors.err, "vins eval: error: " + unwritable + ": folder " +
                               (dir_ / "no_such_dir").string() + " does not exist\n");
  const std::string nan = (dir_ / "nan.tum").string();
  std::ofstream(nan) << "1.0 0 0 0 0 0 0 1\n2.0 0 0 nan 0 0 0 1\n";
  EXPECT_EQ(run("--groundtruth '" + kGroundTruth + "' --estimate '" + nan + "'").exit_code, 12);
}

}  // namespace
}  // namespace vins::app
