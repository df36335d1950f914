// landmarks.csv (output.write_landmarks): one row per triangulated track as it leaves the
// window, plus the window's at the end, in the frame of trajectory.tum. On a simulated sequence
// every point is compared with the scene surface seen at its first observation's pixel, after
// the trajectory's own 4-DoF alignment to the ground truth.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "app/evaluation.h"
#include "app/pipeline_test_util.h"
#include "app/run_pipeline.h"
#include "config/config.h"
#include "datasets/simulator.h"
#include "datasets/trajectory_io.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

struct LandmarkRow {
  std::uint64_t id = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  int frames = 0;
  std::int64_t first_t_ns = 0;
  std::int64_t last_t_ns = 0;
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, ',')) fields.push_back(field);
  return fields;
}

std::vector<LandmarkRow> read_landmarks(const fs::path& path, std::string* header) {
  std::ifstream in(path);
  std::getline(in, *header);
  std::vector<LandmarkRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split(line);
    EXPECT_EQ(f.size(), 7u) << line;
    if (f.size() != 7) continue;
    rows.push_back(LandmarkRow{std::stoull(f[0]),
                               {std::stod(f[1]), std::stod(f[2]), std::stod(f[3])},
                               std::stoi(f[4]),
                               std::stoll(f[5]),
                               std::stoll(f[6])});
  }
  return rows;
}

/// tracks.csv: the pixel of each (image stamp, feature id).
std::map<std::pair<std::int64_t, std::uint64_t>, Eigen::Vector2d> read_tracks(
    const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::map<std::pair<std::int64_t, std::uint64_t>, Eigen::Vector2d> pixels;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split(line);
    if (f.size() < 4) continue;
    pixels[{std::stoll(f[0]), std::stoull(f[1])}] = {std::stod(f[2]), std::stod(f[3])};
  }
  return pixels;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

/// Errors of a run's landmarks against the scene surface at their first observation's pixel.
struct LandmarkErrors {
  std::vector<LandmarkRow> rows;
  std::vector<double> errors;  ///< [m], of the landmarks on a scene point first seen in the span
  std::size_t unphysical = 0;  ///< landmarks on no scene point
  double median = 0.0;
  double p90 = 0.0;
};

/// run_dir holds landmarks.csv, tracks.csv and trajectory.tum; the trajectory's own 4-DoF
/// alignment to the truth carries the points into the simulator's world. Only landmarks first
/// seen at or after from_s (since the first image) are scored.
LandmarkErrors landmark_errors(const datasets::Simulator& sim, const fs::path& run_dir,
                               double from_s = 0.0) {
  LandmarkErrors out;
  std::string header;
  out.rows = read_landmarks(run_dir / "landmarks.csv", &header);
  EXPECT_EQ(header,
            "# id, x y z [m] (the world frame of trajectory.tum), frames (that observed it), "
            "first_t_ns, last_t_ns (image stamps of its first and last observation)");

  const datasets::TrajectoryFile estimate =
      datasets::read_tum((run_dir / "trajectory.tum").string());
  const Association matched = associate(sim.groundtruth(), estimate.states, 1e-3);
  EXPECT_GT(matched.est_index.size(), 100u);
  std::vector<Eigen::Vector3d> est_p, gt_p;
  for (std::size_t k = 0; k < matched.est_index.size(); ++k) {
    est_p.push_back(estimate.states[matched.est_index[k]].p_w_b);
    gt_p.push_back(sim.groundtruth()[matched.gt_index[k]].p_w_b);
  }
  const Similarity3 align = pos_yaw_alignment(est_p, gt_p);

  std::map<std::int64_t, std::size_t> frame_index;
  for (std::size_t i = 0; i < sim.frames().size(); ++i) frame_index[sim.frames()[i].stamp_ns] = i;
  const auto pixels = read_tracks(run_dir / "tracks.csv");
  const std::int64_t from_ns =
      sim.frames().front().stamp_ns + static_cast<std::int64_t>(from_s * 1e9);

  std::set<std::uint64_t> ids;
  for (const LandmarkRow& l : out.rows) {
    EXPECT_TRUE(ids.insert(l.id).second) << "landmark " << l.id << " written twice";
    EXPECT_GE(l.frames, 2) << l.id;
    EXPECT_LE(l.first_t_ns, l.last_t_ns) << l.id;
    if (l.first_t_ns < from_ns) continue;
    const auto pixel = pixels.find({l.first_t_ns, l.id});
    const auto index = frame_index.find(l.first_t_ns);
    const auto last_pixel = pixels.find({l.last_t_ns, l.id});
    const auto last_index = frame_index.find(l.last_t_ns);
    if (pixel == pixels.end() || index == frame_index.end() || last_pixel == pixels.end() ||
        last_index == frame_index.end()) {
      ADD_FAILURE() << "landmark " << l.id << " not tracked at its first or last stamp";
      continue;
    }
    const std::optional<Eigen::Vector3d> truth =
        sim.landmark_at_pixel(index->second, pixel->second);
    if (!truth) {
      ADD_FAILURE() << "landmark " << l.id << ": no surface at its first pixel";
      continue;
    }
    // A corner where an edge crosses a farther surface is no point of the scene: the surface
    // seen at its first pixel is not where its last one is. Such tracks have no true point.
    const std::optional<Eigen::Vector2d> seen = sim.project_visible(last_index->second, *truth);
    if (!seen || (*seen - last_pixel->second).norm() > 1.0) {
      ++out.unphysical;
      continue;
    }
    out.errors.push_back((align.apply(l.p) - *truth).norm());
  }
  if (!out.errors.empty()) {
    out.median = percentile(out.errors, 0.5);
    out.p90 = percentile(out.errors, 0.9);
  }
  return out;
}

/// figure8, seed 1, of the given length.
datasets::SimOptions figure8(double duration_s) {
  datasets::SimOptions o;
  o.trajectory = "figure8";
  o.duration_s = duration_s;
  o.seed = 1;
  return o;
}

/// Writes the sequence into a fresh dir/data.
void write_fresh(const datasets::Simulator& sim, const fs::path& dir) {
  fs::remove_all(dir);
  sim.write((dir / "data").string());
}

RunRequest landmark_request(const fs::path& dir) {
  RunRequest request = vins::test::sim_config_request((dir / "data").string());
  request.config.output.write_landmarks = true;
  request.save_tracks = true;
  return request;
}

TEST(Landmarks, PointsLieOnTheSimulatedSurfaces) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_landmarks_test_" + std::to_string(getpid()));
  const datasets::Simulator sim(figure8(10.0));
  write_fresh(sim, dir);
  RunRequest request = landmark_request(dir);
  request.output_dir = (dir / "run").string();
  const JsonValue summary = run_pipeline(request);

  const LandmarkErrors e = landmark_errors(sim, dir / "run");
  ASSERT_GT(e.rows.size(), 500u);
  ASSERT_NE(summary.find("landmarks_written"), nullptr);
  EXPECT_EQ(summary.find("landmarks_written")->number(), static_cast<double>(e.rows.size()));
  std::cout << e.rows.size() << " landmarks, " << e.unphysical
            << " on no scene point; the others' error: median " << 100.0 * e.median
            << " cm, 90th percentile " << 100.0 * e.p90 << " cm\n";
  EXPECT_LT(static_cast<double>(e.unphysical), 0.2 * static_cast<double>(e.rows.size()));
  EXPECT_LT(e.median, 0.02);
  EXPECT_LT(e.p90, 0.10);

  // Without the key no file is written and the summary has no count.
  request.config.output.write_landmarks = false;
  request.save_tracks = false;
  request.output_dir = (dir / "off").string();
  const JsonValue off = run_pipeline(request);
  EXPECT_FALSE(fs::exists(dir / "off" / "landmarks.csv"));
  EXPECT_EQ(off.find("landmarks_written"), nullptr);
  fs::remove_all(dir);
}

// The camera sees nothing from 8 to 9.6 s: the estimator resets and initializes again. The
// landmarks after the reset are in the output frame, as the poses (failure.continue_after_reset):
// one alignment of the whole trajectory fits the points of both initializations. Restarted in a
// frame of their own, they are meters off under that alignment.
TEST(Landmarks, AfterAResetThePointsStayInTheOutputFrame) {
  const fs::path dir =
      fs::temp_directory_path() / ("vins_landmarks_reset_" + std::to_string(getpid()));
  const datasets::Simulator sim(figure8(16.0));
  write_fresh(sim, dir);
  const vins::test::BlindResetRuns runs =
      vins::test::run_blind_reset(landmark_request(dir), sim.frames().front().stamp_ns, dir);
  const JsonValue& continued = runs.continued;
  ASSERT_EQ(continued.find("resets")->size(), 1u);
  ASSERT_TRUE(continued.find("resets")->at(0).find("continued")->boolean());

  const LandmarkErrors after = landmark_errors(sim, dir / "continued", 9.6);
  const LandmarkErrors apart = landmark_errors(sim, dir / "restarted", 9.6);
  ASSERT_GT(after.errors.size(), 200u);
  std::cout << "after the reset: " << after.errors.size() << " landmarks, error median "
            << 100.0 * after.median << " cm, 90th percentile " << 100.0 * after.p90
            << " cm; restarted in a frame of their own: median " << 100.0 * apart.median << " cm\n";
  EXPECT_LT(after.median, 0.06);
  EXPECT_GT(apart.median, 0.5);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace vins::app
