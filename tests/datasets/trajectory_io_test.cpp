#include "datasets/trajectory_io.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "datasets/input_error.h"

namespace vins::datasets {
namespace {

namespace fs = std::filesystem;

class TrajectoryIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("vins_traj_io_") + info->name() + "_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write_file(const std::string& name, const std::string& content) {
    const std::string path = (dir_ / name).string();
    std::ofstream out(path, std::ios::binary);
    out << content;
    return path;
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

/// Asserts that `fn` throws InputError of `kind` with exactly `message`.
template <typename Fn>
void expect_input_error(Fn fn, InputErrorKind kind, const std::string& message) {
  try {
    fn();
    ADD_FAILURE() << "no exception, expected: " << message;
  } catch (const InputError& e) {
    EXPECT_EQ(e.kind(), kind) << e.what();
    EXPECT_EQ(std::string(e.what()), message);
  }
}

std::vector<factors::NavState> random_states(int n, std::int64_t t0_ns, std::int64_t step_ns) {
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss(0.0, 3.0);
  std::vector<factors::NavState> states;
  for (int i = 0; i < n; ++i) {
    factors::NavState s;
    s.t_ns = t0_ns + i * step_ns + (i % 7);  // odd nanoseconds to test exactness
    s.p_w_b = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    s.q_w_b = Eigen::Quaterniond(gauss(rng), gauss(rng), gauss(rng), gauss(rng)).normalized();
    s.v_w_b = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    s.bg = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)) * 1e-3;
    s.ba = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)) * 1e-2;
    states.push_back(s);
  }
  return states;
}

double quat_distance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return std::min((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm());
}

/// A covariance row: stamp, then the upper triangle of diag(1..6) * 1e-4 with 1e-6 off the
/// diagonal.
std::string covariance_row(const std::string& stamp) {
  std::string row = stamp;
  for (int i = 0; i < 6; ++i)
    for (int j = i; j < 6; ++j) row += i == j ? "," + std::to_string((i + 1) * 1e-4) : ",1e-6";
  return row + "\n";
}

TEST_F(TrajectoryIoTest, PoseCovarianceRoundTrip) {
  Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Identity() * 2e-4;
  c(0, 1) = c(1, 0) = 3.25e-5;
  c(2, 5) = c(5, 2) = -1.5e-6;
  {
    PoseCovarianceWriter writer(path("cov.csv"));
    writer.write(1403715273262142976LL, c);
    writer.write(1403715273312142976LL, 2.0 * c);
  }
  const std::vector<PoseCovariance> read = read_pose_covariance(path("cov.csv"));
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].t_ns, 1403715273262142976LL);
  EXPECT_EQ(read[1].t_ns, 1403715273312142976LL);
  EXPECT_LT((read[0].covariance - c).norm(), 1e-15);
  EXPECT_LT((read[1].covariance - 2.0 * c).norm(), 1e-15);
}

TEST_F(TrajectoryIoTest, PoseCovarianceErrorsNameFileAndLine) {
  const std::string head = "# t_ns, covariance\n";
  const std::string ok = covariance_row("100");
  const std::string columns = write_file("columns.csv", head + ok + "200,1,2,3\n");
  expect_input_error([&] { read_pose_covariance(columns); }, InputErrorKind::kMalformedRow,
                     columns + ":3: expected 22 columns, found 4");
  std::string with_nan = covariance_row("200");
  with_nan.replace(with_nan.find(",1e-6"), 5, ",nan");
  const std::string nan = write_file("nan.csv", head + ok + with_nan);
  expect_input_error([&] { read_pose_covariance(nan); }, InputErrorKind::kNonFinite,
                     nan + ":3: column 3: 'nan' is not finite");
  const std::string order = write_file("order.csv", head + ok + covariance_row("50"));
  expect_input_error([&] { read_pose_covariance(order); }, InputErrorKind::kTimestampOrder,
                     order + ":3: timestamp 50 is before the previous row's");
  const std::string twice = write_file("twice.csv", head + ok + covariance_row("100"));
  expect_input_error([&] { read_pose_covariance(twice); }, InputErrorKind::kTimestampOrder,
                     twice + ":3: timestamp 100 duplicates the previous row's");
  std::string negative = covariance_row("200");
  negative.replace(negative.find(",0.0004"), 7, ",-0.0004");  // c_rx_rx... of row 4: rotation
  const std::string indefinite = write_file("indefinite.csv", head + ok + negative);
  expect_input_error([&] { read_pose_covariance(indefinite); }, InputErrorKind::kMalformedRow,
                     indefinite + ":3: the rotation covariance is not positive definite");
  const std::string empty = write_file("empty.csv", head);
  expect_input_error([&] { read_pose_covariance(empty); }, InputErrorKind::kNoData,
                     empty + ": no covariance rows");
}

TEST(TrajectoryIoFormat, NanosecondsAsExactSeconds) {
  EXPECT_EQ(format_ns_as_seconds(1403715273262142976LL), "1403715273.262142976");
  EXPECT_EQ(format_ns_as_seconds(0), "0.000000000");
  EXPECT_EQ(format_ns_as_seconds(1), "0.000000001");
  EXPECT_EQ(format_ns_as_seconds(-1500000000LL), "-1.500000000");
  EXPECT_EQ(format_ns_as_seconds(9223372036854775807LL), "9223372036.854775807");
}

TEST_F(TrajectoryIoTest, TumRoundTripKeepsNanoseconds) {
  const auto states = random_states(50, 1403715273262142976LL, 50000001LL);
  {
    TumWriter writer(path("a.tum"));
    for (const auto& s : states) writer.write(s);
  }
  const TrajectoryFile file = read_tum(path("a.tum"));
  EXPECT_EQ(file.format, TrajectoryFormat::kTum);
  EXPECT_EQ(file.unit, TimeUnit::kSeconds);
  ASSERT_EQ(file.states.size(), states.size());
  for (std::size_t i = 0; i < states.size(); ++i) {
    EXPECT_EQ(file.states[i].t_ns, states[i].t_ns);
    EXPECT_LT((file.states[i].p_w_b - states[i].p_w_b).norm(), 1e-8);
    EXPECT_LT(quat_distance(file.states[i].q_w_b, states[i].q_w_b), 1e-8);
  }
  const TrajectoryFile detected = read_trajectory(path("a.tum"));
  EXPECT_EQ(detected.format, TrajectoryFormat::kTum);
  EXPECT_EQ(detected.states.size(), states.size());
}

TEST_F(TrajectoryIoTest, TumWriterFlushesEachRow) {
  TumWriter writer(path("live.tum"));
  writer.write(1000000000LL, Eigen::Vector3d(1, 2, 3), Eigen::Quaterniond::Identity());
  // Still open: the row must already be on disk.
  const TrajectoryFile file = read_tum(path("live.tum"));
  ASSERT_EQ(file.states.size(), 1u);
  EXPECT_EQ(file.states[0].t_ns, 1000000000LL);
  EXPECT_DOUBLE_EQ(file.states[0].p_w_b.y(), 2.0);
}

TEST_F(TrajectoryIoTest, APositionNoTrajectoryHasIsAnError) {
  const std::string tum = path("far.tum");
  std::ofstream(tum) << "1.0 0 0 0 0 0 0 1\n1.1 1e300 0 0 0 0 0 1\n";
  try {
    read_tum(tum);
    FAIL() << "1e300 m accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), tum +
                                         ":2: column 2 (tx): 1e300 is beyond any trajectory's "
                                         "extent (at most 1e+08 m)");
    EXPECT_EQ(e.kind(), InputErrorKind::kNonFinite);
  }
}

TEST(TrajectoryWriters, AFullDiskIsAnErrorNotASilentLoss) {
  // /dev/full accepts the open and fails every write (ENOSPC).
  for (int format = 0; format < 2; ++format) {
    try {
      if (format == 0) {
        TumWriter writer("/dev/full");
      } else {
        EurocStateWriter writer("/dev/full");
      }
      FAIL() << "the header write to /dev/full passed";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), "/dev/full: write failed");
      EXPECT_EQ(e.kind(), InputErrorKind::kMissingPath);
    }
  }
}

TEST_F(TrajectoryIoTest, EurocCsvRoundTripAllFields) {
  const auto states = random_states(40, 1403715524907143168LL, 5000000LL);
  {
    EurocStateWriter writer(path("t.csv"));
    for (const auto& s : states) writer.write(s);
  }
  const TrajectoryFile file = read_trajectory(path("t.csv"));
  EXPECT_EQ(file.format, TrajectoryFormat::kEurocCsv);
  EXPECT_EQ(file.unit, TimeUnit::kNanoseconds);
  EXPECT_EQ(file.columns, 17);
  EXPECT_TRUE(file.has_velocity);
  EXPECT_TRUE(file.has_biases);
  const auto read = read_euroc_state_csv(path("t.csv"));
  ASSERT_EQ(read.size(), states.size());
  for (std::size_t i = 0; i < states.size(); ++i) {
    EXPECT_EQ(read[i].t_ns, states[i].t_ns);
    EXPECT_LT((read[i].p_w_b - states[i].p_w_b).norm(), 1e-8);
    EXPECT_LT(quat_distance(read[i].q_w_b, states[i].q_w_b), 1e-8);
    EXPECT_LT((read[i].v_w_b - states[i].v_w_b).norm(), 1e-8);
    EXPECT_LT((read[i].bg - states[i].bg).norm(), 1e-8);
    EXPECT_LT((read[i].ba - states[i].ba).norm(), 1e-8);
  }
}

TEST_F(TrajectoryIoTest, TumInNanosecondsIsDetectedAndEqualsSeconds) {
  const std::string seconds = write_file("s.tum",
                                         "# t x y z qx qy qz qw\n"
                                         "1403715273.262142976 1 2 3 0 0 0 1\n"
                                         "1403715273.312142976 1.1 2 3 0 0 0 1\n");
  const std::string nanos = write_file("ns.tum",
                                       "1403715273262142976 1 2 3 0 0 0 1\n"
                                       "1.403715273312142976e+18 1.1 2 3 0 0 0 1\n");
  const auto a = read_tum(seconds);
  const auto b = read_tum(nanos);
  EXPECT_EQ(a.unit, TimeUnit::kSeconds);
  EXPECT_EQ(b.unit, TimeUnit::kNanoseconds);
  ASSERT_EQ(a.states.size(), 2u);
  ASSERT_EQ(b.states.size(), 2u);
  EXPECT_EQ(a.states[0].t_ns, 1403715273262142976LL);
  EXPECT_EQ(b.states[0].t_ns, 1403715273262142976LL);
  EXPECT_EQ(a.states[1].t_ns, b.states[1].t_ns);
}

TEST_F(TrajectoryIoTest, SingleRowTumIsDetected) {
  const auto file = read_trajectory(write_file("one.tum", "1403715273.5 1 2 3 0 0 0 1\n"));
  EXPECT_EQ(file.format, TrajectoryFormat::kTum);
  ASSERT_EQ(file.states.size(), 1u);
  EXPECT_EQ(file.states[0].t_ns, 1403715273500000000LL);
}

TEST_F(TrajectoryIoTest, SmallNanosecondTimesDetectedByStep) {
  // A simulated sequence starting at t = 0: magnitudes are small, the 50 ms step is not.
  const std::string p = write_file("sim.tum",
                                   "0 0 0 0 0 0 0 1\n"
                                   "50000000 1 0 0 0 0 0 1\n"
                                   "100000000 2 0 0 0 0 0 1\n");
  const auto file = read_tum(p);
  EXPECT_EQ(file.unit, TimeUnit::kNanoseconds);
  EXPECT_EQ(file.states[2].t_ns, 100000000LL);
}

TEST_F(TrajectoryIoTest, ToleratesCrlfBlankLinesAndHeaderWithoutHash) {
  const std::string p = write_file("gt.csv",
                                   "timestamp,p_x,p_y,p_z,q_w,q_x,q_y,q_z\r\n"
                                   "1000,1,2,3,1,0,0,0\r\n"
                                   "\r\n"
                                   "2000,1,2,4,0,1,0,0\r\n"
                                   "\r\n\r\n");
  const auto file = read_trajectory(p);
  EXPECT_EQ(file.format, TrajectoryFormat::kEurocCsv);
  EXPECT_EQ(file.columns, 8);
  EXPECT_FALSE(file.has_velocity);
  ASSERT_EQ(file.states.size(), 2u);
  EXPECT_EQ(file.states[1].t_ns, 2000);
  EXPECT_DOUBLE_EQ(file.states[1].p_w_b.z(), 4.0);
  EXPECT_DOUBLE_EQ(file.states[1].q_w_b.x(), 1.0);  // w first in the csv
  EXPECT_DOUBLE_EQ(file.states[1].q_w_b.w(), 0.0);
}

TEST(TrajectoryIoReal, OfficialEurocGroundTruth) {
  const std::string p = std::string(VINS_SHARED_DATA_DIR) +
                        "/groundtruth/V1_02_medium_state_groundtruth_estimate0.csv";
  const auto file = read_trajectory(p);
  EXPECT_EQ(file.format, TrajectoryFormat::kEurocCsv);
  EXPECT_EQ(file.columns, 17);
  ASSERT_EQ(file.states.size(), 16702u);
  const auto& s = file.states.front();
  EXPECT_EQ(s.t_ns, 1403715524907143168LL);
  EXPECT_DOUBLE_EQ(s.p_w_b.x(), 0.515356);
  EXPECT_NEAR(s.q_w_b.w(), 0.161996, 1e-5);  // normalized from the 6-digit file values
  EXPECT_NEAR(s.q_w_b.x(), 0.789985, 1e-5);
  EXPECT_DOUBLE_EQ(s.v_w_b.x(), -0.002276);
  EXPECT_DOUBLE_EQ(s.bg.y(), 0.020744);
  EXPECT_DOUBLE_EQ(s.ba.z(), 0.093086);
  EXPECT_EQ(file.states.back().t_ns, 1403715608412143104LL);
}

TEST(TrajectoryIoReal, TumGroundTruthFiles) {
  const std::string dir = std::string(VINS_SHARED_DATA_DIR) + "/groundtruth/";
  const auto v101 = read_trajectory(dir + "V1_01_easy_body_tum_20hz.txt");
  EXPECT_EQ(v101.format, TrajectoryFormat::kTum);
  EXPECT_EQ(v101.unit, TimeUnit::kSeconds);
  ASSERT_EQ(v101.states.size(), 2895u);
  EXPECT_EQ(v101.states.front().t_ns, 1403715273262140000LL);
  EXPECT_DOUBLE_EQ(v101.states.front().p_w_b.x(), 0.878895);
  // Scientific notation with 19 significant digits.
  const auto mh04 = read_trajectory(dir + "MH_04_difficult_body_tum_200hz.txt");
  EXPECT_EQ(mh04.unit, TimeUnit::kSeconds);
  ASSERT_EQ(mh04.states.size(), 19753u);
  EXPECT_EQ(mh04.states.front().t_ns, 1403638128940097094LL);
}

TEST_F(TrajectoryIoTest, ReaderErrorsNameFileLineAndCause) {
  const std::string missing = path("nope.tum");
  expect_input_error([&] { read_trajectory(missing); }, InputErrorKind::kMissingPath,
                     missing + ": file does not exist");

  const std::string empty = write_file("empty.tum", "# only a header\n\n");
  expect_input_error([&] { read_tum(empty); }, InputErrorKind::kNoData,
                     empty + ": no trajectory rows");

  const std::string columns = write_file("cols.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n");
  expect_input_error(
      [&] { read_tum(columns); }, InputErrorKind::kMalformedRow,
      columns + ":2: expected 8 space-separated columns (t tx ty tz qx qy qz qw), got 7");

  const std::string nan = write_file("nan.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 nan 0 0 0 0 1\n");
  expect_input_error([&] { read_tum(nan); }, InputErrorKind::kNonFinite,
                     nan + ":2: column 3 (ty): 'nan' is not finite");

  const std::string word = write_file("word.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 x 0 1\n");
  expect_input_error([&] { read_tum(word); }, InputErrorKind::kMalformedRow,
                     word + ":2: column 6 (qy): 'x' is not a number");

  const std::string named = write_file(
      "named.csv",
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z []\n10,0,zero,0,1,0,0,0\n");
  expect_input_error([&] { read_trajectory(named); }, InputErrorKind::kMalformedRow,
                     named + ":2: column 3 (p_RS_R_y [m]): 'zero' is not a number");

  const std::string order =
      write_file("order.tum", "1.0 0 0 0 0 0 0 1\n3.0 0 0 0 0 0 0 1\n2.5 0 0 0 0 0 0 1\n");
  expect_input_error([&] { read_tum(order); }, InputErrorKind::kTimestampOrder,
                     order + ":3: timestamp 2.5 is before the previous row's 3.0");

  const std::string dup = write_file("dup.csv", "#t\n10,0,0,0,1,0,0,0\n10,0,0,0,1,0,0,0\n");
  expect_input_error([&] { read_euroc_state_csv(dup); }, InputErrorKind::kTimestampOrder,
                     dup + ":3: timestamp 10 duplicates the previous row's 10");

  const std::string quat = write_file("quat.tum", "1.0 0 0 0 0 0 0 0\n");
  expect_input_error(
      [&] { read_tum(quat); }, InputErrorKind::kMalformedRow,
      quat + ":1: quaternion norm 0 is not 1 (wrong column order or not a rotation)");

  const std::string secs = write_file("secs.csv", "#t\n1403715524.9,0,0,0,1,0,0,0\n");
  expect_input_error([&] { read_euroc_state_csv(secs); }, InputErrorKind::kMalformedRow,
                     secs + ":2: timestamp '1403715524.9' is not integer nanoseconds");

  const std::string ragged = write_file("ragged.csv", "10,0,0,0,1,0,0,0,0,0,0\n20,0,0,0,1,0,0,0\n");
  expect_input_error([&] { read_euroc_state_csv(ragged); }, InputErrorKind::kMalformedRow,
                     ragged + ":2: expected 11 columns like the first row, got 8");

  const std::string unknown = write_file("unknown.txt", "1 2 3\n");
  expect_input_error([&] { read_trajectory(unknown); }, InputErrorKind::kMalformedRow,
                     unknown +
                         ":1: cannot detect the trajectory format: expected TUM (8 space-separated "
                         "columns t tx ty tz qx qy qz qw) or EuRoC csv (comma separated), got 3 "
                         "space-separated columns");

  const std::string bad_csv = write_file("bad.csv", "1.5,0,0,0,1,0,0,0\n");
  expect_input_error([&] { read_trajectory(bad_csv); }, InputErrorKind::kMalformedRow,
                     bad_csv +
                         ":1: cannot detect the trajectory format: comma separated but not EuRoC "
                         "csv (needs >= 8 columns and integer nanoseconds first, got 8 columns, "
                         "first '1.5'); TUM files are space separated");
}

TEST_F(TrajectoryIoTest, WriterErrorOnUnwritablePath) {
  const std::string bad = path("no_such_dir/out.tum");
  expect_input_error([&] { TumWriter w(bad); }, InputErrorKind::kMissingPath,
                     bad + ": cannot create trajectory file");
  expect_input_error([&] { EurocStateWriter w(bad); }, InputErrorKind::kMissingPath,
                     bad + ": cannot create trajectory file");
}

// The hole rule shared by the simulator and the evaluation: 10 median spacings, at least 0.5 s.
TEST(TrajectoryIo, HolesAreTenMedianSpacingsAndAtLeastHalfASecond) {
  std::vector<factors::NavState> poses(5);
  const std::int64_t stamps[] = {0, 10, 20, 35, 1000};
  for (int i = 0; i < 5; ++i) poses[static_cast<std::size_t>(i)].t_ns = stamps[i];
  EXPECT_EQ(median_spacing_ns(poses), 15);  // spacings 10, 10, 15, 965
  EXPECT_EQ(median_spacing_ns({}), 0);
  EXPECT_EQ(median_spacing_ns(std::vector<factors::NavState>(1)), 0);
  EXPECT_EQ(hole_threshold_ns(15), 500000000);          // 0.5 s dominates at 200 Hz
  EXPECT_EQ(hole_threshold_ns(100000000), 1000000000);  // 10 spacings of 0.1 s
}

}  // namespace
}  // namespace vins::datasets
