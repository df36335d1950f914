// Loop closure (loop.enable): keyframes matched against the old ones they revisit, loop edges in
// a 4-DOF pose graph, trajectory_loop.tum (each pose corrected as written) and keyframes_loop.tum
// (every keyframe after the last graph solve). On figure8 the loops, measured against the
// simulator's truth, are within their sigma model; across a reset the IMU bridged they tie the
// poses after it to those before, and across one it did not, the graph starts anew.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli_test_util.h"
#include "app/evaluation.h"
#include "app/pipeline_test_util.h"
#include "app/run_pipeline.h"
#include "config/config.h"
#include "datasets/euroc_reader.h"
#include "datasets/simulator.h"
#include "datasets/trajectory_io.h"
#include "estimator/sliding_window.h"
#include "loop/loop_map.h"

namespace vins::app {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / (name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  return dir;
}

/// figure8 of duration_s (seed 1) and a request on it with loop closure on (revisits after 5
/// s) and the smoothed trajectory.
struct LoopRun {
  fs::path data;
  RunRequest request;
};
LoopRun loop_run(const fs::path& dir, double duration_s) {
  LoopRun run;
  run.data = dir / "data";
  datasets::SimOptions sim;
  sim.trajectory = "figure8";
  sim.duration_s = duration_s;
  sim.seed = 1;
  datasets::Simulator(sim).write(run.data.string());
  run.request = vins::test::sim_config_request(run.data.string());
  run.request.evaluate = true;
  config::Config& c = run.request.config;
  c.output.write_smoothed = true;
  c.output.write_plot = false;
  c.loop.enable = true;
  c.loop.min_gap_s = 5.0;
  return run;
}

/// The data lines of a TUM file (its header dropped).
std::vector<std::string> tum_rows(const fs::path& file) {
  std::vector<std::string> rows;
  std::istringstream in(vins::test::read_file(file));
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') rows.push_back(line);
  return rows;
}

/// The rows of trajectory_loop.tum and trajectory.tum that are the same text, from row `from`:
/// those before the graph's first correction.
std::size_t identical_rows(const fs::path& run_dir, std::size_t from = 0) {
  const std::vector<std::string> a = tum_rows(run_dir / "trajectory.tum");
  const std::vector<std::string> b = tum_rows(run_dir / "trajectory_loop.tum");
  EXPECT_EQ(a.size(), b.size());
  std::size_t n = from;
  while (n < a.size() && n < b.size() && a[n] == b[n]) ++n;
  return n - from;
}

double ate_of(const JsonValue* section, const char* key = "evaluation") {
  const JsonValue* e = section ? section->find(key) : nullptr;
  const JsonValue* v = e ? e->find("ate_rmse_m") : nullptr;
  return v ? v->number() : NAN;
}

/// The ground truth's body pose at a stamp (the simulator writes one every 5 ms, on the stamps
/// of the images); t_ns comes from JSON as a double, within a microsecond.
Eigen::Isometry3d truth_at(const std::map<std::int64_t, factors::NavState>& truth,
                           std::int64_t t_ns) {
  const auto it = truth.lower_bound(t_ns - 1'000'000);
  EXPECT_TRUE(it != truth.end() && std::abs(it->first - t_ns) < 1'000'000) << t_ns;
  if (it == truth.end()) return Eigen::Isometry3d::Identity();
  return estimator::body_pose(it->second);
}

/// Each loop of a summary against the truth: the largest translation error over 1 cm + 2.5 %
/// of the keyframes' distance (the pose graph's sigma model), and the largest rotation error.
struct LoopErrors {
  std::size_t loops = 0;
  double worst_translation_ratio = 0.0;  ///< error / (1 cm + 2.5 % distance)
  double worst_rotation_deg = 0.0;
  std::size_t across_gap = 0;  ///< loops from after gap_s to keyframes before it
};
LoopErrors loop_errors(const JsonValue& summary, const fs::path& data, double gap_s = 0.0) {
  LoopErrors out;
  const datasets::EurocDataset dataset = datasets::EurocDataset::open(data.string());
  std::map<std::int64_t, factors::NavState> truth;
  for (const factors::NavState& s : *dataset.reference_poses()) truth[s.t_ns] = s;
  const std::int64_t t0 = dataset.images().front().t_ns;
  const JsonValue* loops = summary.find("loop")->find("loops");
  for (std::size_t i = 0; i < loops->size(); ++i) {
    const JsonValue& l = loops->at(i);
    const auto t_new = static_cast<std::int64_t>(l.find("t_ns")->number());
    const auto t_old = static_cast<std::int64_t>(l.find("old_t_ns")->number());
    // min_gap_s (5 s) within a segment; none to another segment, which no odometry ties, or
    // to a map's keyframe (its stamp is another run's).
    if (!l.find("joins_segments")->boolean() && !l.find("old_from_map")->boolean()) {
      EXPECT_GE(t_new - t_old, 4'999'000'000LL) << "loop " << i;
    }
    EXPECT_GE(l.find("inliers")->number(), 25.0) << "loop " << i;
    const JsonValue* p = l.find("T_old_new");
    EXPECT_EQ(p->size(), 7u);
    if (p->size() != 7u) continue;
    Eigen::Isometry3d measured = Eigen::Isometry3d::Identity();
    measured.translation() =
        Eigen::Vector3d(p->at(0).number(), p->at(1).number(), p->at(2).number());
    measured.linear() = Eigen::Quaterniond(p->at(6).number(), p->at(3).number(), p->at(4).number(),
                                           p->at(5).number())
                            .normalized()
                            .toRotationMatrix();
    const Eigen::Isometry3d expected = truth_at(truth, t_old).inverse() * truth_at(truth, t_new);
    const Eigen::Isometry3d error = expected.inverse() * measured;
    const double allowed = 0.01 + 0.025 * expected.translation().norm();
    out.worst_translation_ratio =
        std::max(out.worst_translation_ratio, error.translation().norm() / allowed);
    out.worst_rotation_deg =
        std::max(out.worst_rotation_deg, Eigen::AngleAxisd(error.linear()).angle() * 180.0 / M_PI);
    const double old_s = static_cast<double>(t_old - t0) * 1e-9;
    const double new_s = static_cast<double>(t_new - t0) * 1e-9;
    if (gap_s > 0.0 && old_s < gap_s && new_s > gap_s) ++out.across_gap;
    ++out.loops;
  }
  return out;
}

// figure8 20 s: the revisits of its later laps are loops, each within the graph's sigma model of
// the truth; the keyframes after the graph solve are as close to the truth as the odometry's
// final poses (the simulator's odometry drifts less than a loop measures), and the estimator's
// own outputs do not change. Measured: 5 loops, worst translation 0.60 of 1 cm + 2.5 % distance,
// worst rotation 0.19 deg; the keyframes 0.29 cm after the graph solve, 0.25 cm as the odometry
// finalized them (the loops err by 0.2-0.6 cm, more than this odometry drifts in 20 s).
TEST(LoopClosure, RevisitsAreLoopsWithinTheirSigmaAndTheEstimatorIsUntouched) {
  const fs::path dir = fresh_dir("vins_loop_closure_test");
  LoopRun run = loop_run(dir, 20.0);
  run.request.output_dir = (dir / "run").string();
  const JsonValue summary = run_pipeline(run.request);
  const JsonValue* loop = summary.find("loop");
  ASSERT_NE(loop, nullptr);
  const LoopErrors errors = loop_errors(summary, run.data);
  std::cout << "loops " << errors.loops << " worst translation ratio "
            << errors.worst_translation_ratio << " worst rotation " << errors.worst_rotation_deg
            << " deg; smoothed " << ate_of(summary.find("smoothed")) << " keyframes "
            << ate_of(loop, "evaluation_keyframes") << " trajectory_loop " << ate_of(loop)
            << " trajectory " << ate_of(&summary) << "\n";
  EXPECT_GE(errors.loops, 4u);
  EXPECT_EQ(static_cast<std::size_t>(loop->find("loops_accepted")->number()), errors.loops);
  EXPECT_LT(errors.worst_translation_ratio, 1.0);
  EXPECT_LT(errors.worst_rotation_deg, 0.4);
  const auto keyframe_rows =
      datasets::read_tum((dir / "run" / "keyframes_loop.tum").string()).states;
  EXPECT_EQ(keyframe_rows.size(), static_cast<std::size_t>(loop->find("keyframes")->number()));
  // The odometry's final poses of the same keyframes: trajectory_smoothed.tum at their stamps.
  std::map<std::int64_t, factors::NavState> smoothed;
  for (const factors::NavState& s :
       datasets::read_tum((dir / "run" / "trajectory_smoothed.tum").string()).states)
    smoothed[s.t_ns] = s;
  std::vector<factors::NavState> odometry_keyframes;
  for (const factors::NavState& k : keyframe_rows) {
    const auto it = smoothed.find(k.t_ns);
    ASSERT_NE(it, smoothed.end()) << k.t_ns;
    odometry_keyframes.push_back(it->second);
  }
  const datasets::EurocDataset dataset = datasets::EurocDataset::open(run.data.string());
  const double odometry =
      evaluate(*dataset.reference_poses(), odometry_keyframes, EvalOptions{}).ate_m.rmse;
  const double corrected = ate_of(loop, "evaluation_keyframes");
  std::cout << "keyframes: odometry " << odometry << " corrected " << corrected << "\n";
  EXPECT_LT(corrected, 1.3 * odometry);
  // trajectory_loop.tum: a row per row of trajectory.tum, with its stamp.
  const auto rows = datasets::read_tum((dir / "run" / "trajectory.tum").string()).states;
  const auto loop_rows = datasets::read_tum((dir / "run" / "trajectory_loop.tum").string()).states;
  ASSERT_EQ(loop_rows.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) ASSERT_EQ(loop_rows[i].t_ns, rows[i].t_ns);
  // Byte for byte until the first loop (at 11.5 s), moved after it.
  const std::size_t same = identical_rows(dir / "run");
  ASSERT_LT(same, rows.size());
  const double first_loop_t =
      static_cast<double>(
          static_cast<std::int64_t>(loop->find("loops")->at(0).find("t_ns")->number()) -
          rows.front().t_ns) *
      1e-9;
  const double first_moved_t = static_cast<double>(rows[same].t_ns - rows.front().t_ns) * 1e-9;
  EXPECT_GT(same, 150u);
  EXPECT_GT(first_moved_t, first_loop_t);

  // Without loop closure: the same trajectory.tum, byte for byte, and no loop files.
  run.request.config.loop.enable = false;
  run.request.output_dir = (dir / "off").string();
  const JsonValue off = run_pipeline(run.request);
  EXPECT_EQ(off.find("loop"), nullptr);
  EXPECT_EQ(vins::test::read_file(dir / "off" / "trajectory.tum"),
            vins::test::read_file(dir / "run" / "trajectory.tum"));
  EXPECT_FALSE(fs::exists(dir / "off" / "trajectory_loop.tum"));
  EXPECT_FALSE(fs::exists(dir / "off" / "keyframes_loop.tum"));
  fs::remove_all(dir);
}

// The camera blind from 8 to 9.6 s resets the estimator. Continued (the IMU carries the pose
// across, failure.continue_after_reset): the graph ties the keyframes across the gap by its
// loose gap sigmas only, and the revisits after it are loops to keyframes before it. Restarted
// in a frame of its own: a new segment of the graph, which loops found by appearance join to
// the first (trajectory_loop.tum repeats trajectory.tum after the reset until then). Measured,
// continued: 5 loops, all across the gap, keyframes 0.95 cm against trajectory.tum's 2.53 cm
// (its poses after the re-initialization); restarted: 5 loops across the gap, 2 of them
// joining the segments (at 11.5 s), keyframes 1.08 cm against trajectory.tum's 2.1 m.
TEST(LoopClosure, AResetIsBridgedInTheGraphOrStartsANewOne) {
  const fs::path dir = fresh_dir("vins_loop_closure_reset_test");
  LoopRun run = loop_run(dir, 20.0);
  const datasets::EurocDataset dataset = datasets::EurocDataset::open(run.data.string());
  const vins::test::BlindResetRuns runs =
      vins::test::run_blind_reset(run.request, dataset.images().front().t_ns, dir);

  ASSERT_EQ(runs.continued.find("resets")->size(), 1u);
  EXPECT_TRUE(runs.continued.find("resets")->at(0).find("continued")->boolean());
  const LoopErrors continued = loop_errors(runs.continued, run.data, 8.0);
  const JsonValue* loop = runs.continued.find("loop");
  std::cout << "continued: loops " << continued.loops << " across the gap " << continued.across_gap
            << " worst translation ratio " << continued.worst_translation_ratio << "; keyframes "
            << ate_of(loop, "evaluation_keyframes") << " trajectory " << ate_of(&runs.continued)
            << "\n";
  EXPECT_GE(continued.across_gap, 3u);
  EXPECT_LT(continued.worst_translation_ratio, 1.0);
  EXPECT_LT(ate_of(loop, "evaluation_keyframes"), 0.5 * ate_of(&runs.continued));

  ASSERT_EQ(runs.restarted.find("resets")->size(), 1u);
  EXPECT_FALSE(runs.restarted.find("resets")->at(0).find("continued")->boolean());
  const LoopErrors restarted = loop_errors(runs.restarted, run.data, 8.0);
  const JsonValue* restarted_loop = runs.restarted.find("loop");
  std::size_t joining = 0;
  double first_join_s = 0.0;
  const std::int64_t t0_ns = dataset.images().front().t_ns;
  for (std::size_t k = 0; k < restarted_loop->find("loops")->size(); ++k) {
    const JsonValue& l = restarted_loop->find("loops")->at(k);
    if (!l.find("joins_segments")->boolean()) continue;
    if (joining++ == 0)
      first_join_s =
          static_cast<double>(static_cast<std::int64_t>(l.find("t_ns")->number()) - t0_ns) * 1e-9;
  }
  std::cout << "restarted: loops " << restarted.loops << " across the gap " << restarted.across_gap
            << " joining " << joining << " (first at " << first_join_s << " s); keyframes "
            << ate_of(restarted_loop, "evaluation_keyframes") << " trajectory_loop "
            << ate_of(restarted_loop) << " trajectory " << ate_of(&runs.restarted) << "\n";
  // The segments are joined by the loops found by appearance (merge_loops of them agreeing),
  // and these are as accurate as the ones the graph's poses guide.
  EXPECT_EQ(joining, 2u);
  EXPECT_GE(restarted.across_gap, 3u);
  EXPECT_LT(restarted.worst_translation_ratio, 1.0);
  EXPECT_EQ(static_cast<std::size_t>(restarted_loop->find("loops_joining_segments")->number()),
            joining);
  // keyframes_loop.tum is one trajectory again, in the first segment's frame: as close to the
  // truth as the bridged run's, where trajectory.tum's second segment is in a frame of its own.
  const auto keyframe_rows =
      datasets::read_tum((dir / "restarted" / "keyframes_loop.tum").string()).states;
  EXPECT_EQ(keyframe_rows.size(),
            static_cast<std::size_t>(restarted_loop->find("keyframes")->number()));
  EXPECT_LT(ate_of(restarted_loop, "evaluation_keyframes"),
            2.0 * ate_of(loop, "evaluation_keyframes"));
  EXPECT_LT(ate_of(restarted_loop, "evaluation_keyframes"), 0.2 * ate_of(&runs.restarted));
  // The rows after the reset: trajectory.tum's until the segments are joined, moved after.
  const auto rows = datasets::read_tum((dir / "restarted" / "trajectory.tum").string()).states;
  std::size_t after_reset = 0;
  const std::int64_t reset_ns = t0_ns + 8'000'000'000LL;
  while (after_reset < rows.size() && rows[after_reset].t_ns < reset_ns) ++after_reset;
  ASSERT_LT(after_reset, rows.size());
  const std::size_t moved = after_reset + identical_rows(dir / "restarted", after_reset);
  ASSERT_LT(moved, rows.size());
  EXPECT_GT(moved, after_reset + 20u);
  EXPECT_GE(static_cast<double>(rows[moved].t_ns - t0_ns) * 1e-9, first_join_s);
  fs::remove_all(dir);
}

/// RMSE of the positions of poses moved by an alignment against the truth at their stamps.
double aligned_rmse(const std::vector<factors::NavState>& poses, const Similarity3& alignment,
                    const std::map<std::int64_t, factors::NavState>& truth) {
  double sum = 0.0;
  for (const factors::NavState& s : poses)
    sum += (alignment.apply(s.p_w_b) - truth_at(truth, s.t_ns).translation()).squaredNorm();
  return std::sqrt(sum / static_cast<double>(poses.size()));
}

// A map saved by one run (figure8 20 s, the first 9 s) relocalizes the next (from 10 s on):
// loops found by appearance join the second run's keyframes to the map, and from then on they
// are in the map's frame, so the first run's alignment to the truth fits them too. Without the
// map the second run is in a frame of its own. Measured: 51 map keyframes, 2 loops joining;
// with the first run's alignment the second run's keyframes are 1.32 cm from the truth (with
// their own alignment 0.74 cm: the map is held as saved, and the joining loops err by a few
// mm); without the map 3.7 m.
TEST(LoopClosure, AMapSavedByOneRunRelocalizesTheNext) {
  const fs::path dir = fresh_dir("vins_loop_map_test");
  LoopRun run = loop_run(dir, 20.0);
  const datasets::EurocDataset dataset = datasets::EurocDataset::open(run.data.string());
  std::map<std::int64_t, factors::NavState> truth;
  for (const factors::NavState& s : *dataset.reference_poses()) truth[s.t_ns] = s;
  const std::string map = (dir / "map.bin").string();

  RunRequest first = run.request;
  first.end_s = 9.0;
  first.save_map = map;
  first.output_dir = (dir / "first").string();
  const JsonValue a = run_pipeline(first);
  const auto saved =
      static_cast<std::size_t>(a.find("loop")->find("map_keyframes_saved")->number());
  const auto a_keyframes =
      datasets::read_tum((dir / "first" / "keyframes_loop.tum").string()).states;
  EXPECT_EQ(saved, a_keyframes.size());
  EXPECT_GT(saved, 50u);
  EXPECT_EQ(loop::read_map(map).size(), saved);
  const Similarity3 map_frame =
      evaluate(*dataset.reference_poses(), a_keyframes, EvalOptions{}).transform;

  RunRequest second = run.request;
  second.start_s = 10.0;
  second.load_map = map;
  second.save_map = (dir / "grown.bin").string();
  second.output_dir = (dir / "second").string();
  const JsonValue b = run_pipeline(second);
  const JsonValue* loop = b.find("loop");
  EXPECT_EQ(static_cast<std::size_t>(loop->find("map_keyframes_loaded")->number()), saved);
  EXPECT_EQ(loop->find("loops_joining_segments")->number(), 2.0);
  const auto b_keyframes =
      datasets::read_tum((dir / "second" / "keyframes_loop.tum").string()).states;
  // Only this run's keyframes are in keyframes_loop.tum; the grown map holds both runs'.
  EXPECT_EQ(b_keyframes.size(), static_cast<std::size_t>(loop->find("keyframes")->number()));
  EXPECT_GT(b_keyframes.front().t_ns, dataset.images().front().t_ns + 10'000'000'000LL);
  EXPECT_EQ(loop::read_map((dir / "grown.bin").string()).size(), saved + b_keyframes.size());
  const std::string line = format_run_summary(b);
  EXPECT_NE(line.find("(2 joining segments), map of " + std::to_string(saved) +
                      " keyframes loaded and joined, " +
                      std::to_string(saved + b_keyframes.size()) + " keyframes saved as the map"),
            std::string::npos)
      << line;
  const double in_map_frame = aligned_rmse(b_keyframes, map_frame, truth);
  const double own = ate_of(loop, "evaluation_keyframes");
  std::cout << "map keyframes " << saved << "; second run in the map's frame " << in_map_frame
            << " m, aligned on its own " << own << " m\n";
  EXPECT_LT(in_map_frame, 0.025);
  EXPECT_LT(in_map_frame, 3.0 * own);

  RunRequest alone = run.request;
  alone.start_s = 10.0;
  alone.output_dir = (dir / "alone").string();
  run_pipeline(alone);
  const double alone_in_map_frame = aligned_rmse(
      datasets::read_tum((dir / "alone" / "keyframes_loop.tum").string()).states, map_frame, truth);
  std::cout << "without the map, in the first run's alignment: " << alone_in_map_frame << " m\n";
  EXPECT_GT(alone_in_map_frame, 0.2);
  fs::remove_all(dir);
}

// A map of another place (the room of seed 2, its textures and obstacles drawn anew) is tried
// by appearance and never joined: no wrong loop survives PnP, the tilt test and the agreement
// of two loops. Measured: 201 appearance candidates matched, no loop (none with
// loop.merge_loops 1 either: PnP's 25 inliers reject every one).
TEST(LoopClosure, AMapOfAnotherPlaceIsNotJoined) {
  const fs::path dir = fresh_dir("vins_loop_other_map_test");
  LoopRun here = loop_run(dir, 12.0);
  const std::string map = (dir / "map.bin").string();
  RunRequest first = here.request;
  first.save_map = map;
  first.output_dir = (dir / "first").string();
  const JsonValue a = run_pipeline(first);

  datasets::SimOptions sim;
  sim.trajectory = "figure8";
  sim.duration_s = 12.0;
  sim.seed = 2;
  const fs::path other = dir / "other";
  datasets::Simulator(sim).write(other.string());
  RunRequest second = vins::test::sim_config_request(other.string());
  second.config = here.request.config;
  second.load_map = map;
  second.save_map = (dir / "again.bin").string();
  second.output_dir = (dir / "second").string();
  const JsonValue b = run_pipeline(second);
  // Saved again, the map is the loaded one: the run's keyframes, never in its frame, are not
  // added.
  EXPECT_EQ(loop::read_map(second.save_map).size(), loop::read_map(map).size());
  EXPECT_NE(format_run_summary(b).find(" keyframes loaded, never joined (another place?)"),
            std::string::npos)
      << format_run_summary(b);
  const JsonValue* loop = b.find("loop");
  // Without the map, the same run matches its own geometric candidates only.
  RunRequest alone = second;
  alone.load_map.clear();
  alone.output_dir = (dir / "alone").string();
  const double own = run_pipeline(alone).find("loop")->find("candidates_matched")->number();
  const double tried = loop->find("candidates_matched")->number() - own;
  std::cout << "another place: " << tried << " appearance candidates matched, "
            << loop->find("loops_accepted")->number()
            << " loops (the map's own run: " << a.find("loop")->find("loops_accepted")->number()
            << ")\n";
  EXPECT_GT(loop->find("map_keyframes_loaded")->number(), 30.0);
  EXPECT_GT(tried, 30.0);
  EXPECT_EQ(loop->find("loops_joining_segments")->number(), 0.0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace vins::app
