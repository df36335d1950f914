#include "estimator/window_optimizer.h"

#include <chrono>
#include <memory>
#include <vector>

#include <ceres/ceres.h>

#include "factors/pose_manifold.h"

namespace vins::estimator {

bool extrinsic_free(const CalibrationOptions& options, const Calibration& calib) {
  return options.extrinsic != ExtrinsicMode::kFixed && calib.extrinsic_released &&
         !calib.hold_extrinsic;
}

WindowOptimizer::WindowOptimizer(const EstimatorOptions& options,
                                 const factors::ImuNoiseOptions& noise, double focal_length_px)
    : options_(options), factors_(options, noise, focal_length_px) {}

SolveReport WindowOptimizer::solve(SlidingWindow& window, FeatureManager& features,
                                   std::shared_ptr<const factors::MarginalizationPrior> prior,
                                   Calibration& calib) const {
  const auto start = std::chrono::steady_clock::now();
  SolveReport report;
  if (window.size() < 2) return report;
  WindowBlocks blocks = WindowBlocks::from(window, features, calib);
  // A non-finite state (a diverged prediction) would abort inside Ceres' manifold checks; the
  // failed solve lets the estimator reset instead.
  if (!blocks.all_finite()) return report;

  factors::PoseManifold pose_manifold;
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);

  for (const WindowFrame& f : window.frames()) {
    problem.AddParameterBlock(blocks.pose.at(f.id), 7, &pose_manifold);
    problem.AddParameterBlock(blocks.speed_bias.at(f.id), 9);
  }
  problem.AddParameterBlock(blocks.extrinsic, 7, &pose_manifold);
  const bool estimate_extrinsic = extrinsic_free(options_.calibration, calib);
  if (!estimate_extrinsic) problem.SetParameterBlockConstant(blocks.extrinsic);
  const bool estimate_td = factors_.uses_time_offset();
  if (factors_.has_time_offset_block()) {
    problem.AddParameterBlock(blocks.td, 1);
    if (estimate_td) {
      const CalibrationOptions& c = options_.calibration;
      problem.SetParameterLowerBound(blocks.td, 0, c.time_offset_s - c.time_offset_range_s);
      problem.SetParameterUpperBound(blocks.td, 0, c.time_offset_s + c.time_offset_range_s);
    }
    if (!estimate_td || calib.hold_time_offset) problem.SetParameterBlockConstant(blocks.td);
  }
  const WindowTerms terms =
      factors_.window_terms(window, features, blocks, prior, calib, estimate_extrinsic);
  for (const WindowTerm& term : terms.terms)
    problem.AddResidualBlock(term.cost.get(), term.loss.get(), term.values);
  report.used_prior = terms.used_prior;
  const int visual_terms = terms.visual_terms;
  // Tracks with a depth but no second observation in the window stay out of the problem.
  for (auto it = blocks.inv_depth.begin(); it != blocks.inv_depth.end();) {
    it = problem.HasParameterBlock(it->second) ? std::next(it) : blocks.inv_depth.erase(it);
  }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type =
      options_.solver.sparse_schur ? ceres::SPARSE_SCHUR : ceres::DENSE_SCHUR;
  // Eliminate exactly the inverse depths. Left to itself, Ceres' Schur ordering (a greedy
  // independent set, lowest degree first) also eliminates the newest frames' blocks, which
  // takes longer to find and leaves no fixed block sizes to specialize on. The groups of a
  // ParameterBlockOrdering are ordered by address; WindowBlocks keeps its blocks in one array
  // in solver order, so the order (and the rounding) is the same in every run.
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  std::vector<double*> parameter_blocks;
  problem.GetParameterBlocks(&parameter_blocks);
  for (double* p : parameter_blocks) ordering->AddElementToGroup(p, 1);
  for (const auto& [id, p] : blocks.inv_depth) ordering->AddElementToGroup(p, 0);
  solver_options.linear_solver_ordering = ordering;
  solver_options.trust_region_strategy_type = ceres::DOGLEG;
  solver_options.max_num_iterations = options_.solver.max_iterations;
  solver_options.function_tolerance = options_.solver.function_tolerance;
  if (options_.solver.max_solver_time_s > 0.0)
    solver_options.max_solver_time_in_seconds = options_.solver.max_solver_time_s;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);

  report.iterations = static_cast<int>(summary.iterations.size());
  report.initial_cost = summary.initial_cost;
  report.final_cost = summary.final_cost;
  report.ok = summary.IsSolutionUsable() && blocks.all_finite() && visual_terms > 0;
  if (report.ok) blocks.write_back(window, features, calib, estimate_extrinsic, estimate_td);
  report.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace vins::estimator
