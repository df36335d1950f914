#include "factors/marginalization.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <random>

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include "factors/imu_factor.h"
#include "factors/pose_manifold.h"
#include "factors/projection_factor.h"
#include "tests/factors/test_scene.h"
#include "tests/factors/test_util.h"

namespace vins::factors {
namespace {

using testing::randn3;
using testing::Scene;

BlockKey pose_key(int frame) { return BlockKey{frame, BlockKind::kPose, 0}; }
BlockKey sb_key(int frame) { return BlockKey{frame, BlockKind::kSpeedBias, 0}; }
BlockKey extrinsic_key() { return BlockKey{0, BlockKind::kExtrinsic, 0}; }
BlockKey depth_key(std::uint64_t id) { return BlockKey{0, BlockKind::kInverseDepth, id}; }

struct ResidualSpec {
  std::shared_ptr<ceres::CostFunction> cost;
  std::shared_ptr<ceres::LossFunction> loss;
  std::vector<BlockKey> keys;
  std::vector<double*> values;
};

// All factors of a scene; projections get a robust loss when `robust` is set.
std::vector<ResidualSpec> scene_factors(Scene& s, bool robust) {
  std::vector<ResidualSpec> out;
  for (std::size_t k = 0; k < s.imu.size(); ++k) {
    const int a = static_cast<int>(k);
    out.push_back({std::make_shared<ImuFactor>(s.imu[k], s.G),
                   nullptr,
                   {pose_key(a), sb_key(a), pose_key(a + 1), sb_key(a + 1)},
                   {s.frames[a].pose, s.frames[a].sb, s.frames[a + 1].pose, s.frames[a + 1].sb}});
  }
  int count = 0;
  for (auto& f : s.features) {
    for (const auto& [frame, xy] : f.obs) {
      std::shared_ptr<ceres::LossFunction> loss;
      if (robust) {
        // Alternate a loss with rho'' < 0 and one with rho'' > 0 (corrector branch).
        if (count++ % 2 == 0) {
          loss = std::make_shared<ceres::CauchyLoss>(1.0);
        } else {
          loss = std::make_shared<ceres::TolerantLoss>(1.0, 2.0);
        }
      }
      out.push_back(
          {std::make_shared<ProjectionFactor>(f.xy_anchor, xy, s.sqrt_info),
           loss,
           {pose_key(f.anchor), pose_key(frame), extrinsic_key(), depth_key(f.id)},
           {s.frames[f.anchor].pose, s.frames[frame].pose, s.extrinsic, &f.inverse_depth}});
    }
  }
  return out;
}

// Perturbs every state block of the scene (not the extrinsic).
void perturb(Scene& s, std::mt19937& rng, double scale) {
  const PoseManifold manifold;
  for (auto& f : s.frames) {
    Eigen::Matrix<double, 6, 1> d;
    d << 0.05 * randn3(rng), 0.02 * randn3(rng);
    d *= scale;
    double out[7];
    manifold.Plus(f.pose, d.data(), out);
    std::copy(out, out + 7, f.pose);
    Eigen::Map<Eigen::Matrix<double, 9, 1>> sb(f.sb);
    sb.head<3>() += scale * 0.05 * randn3(rng);
    sb.segment<3>(3) += scale * 0.01 * randn3(rng);
    sb.tail<3>() += scale * 0.001 * randn3(rng);
  }
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (auto& f : s.features) {
    f.inverse_depth *= 1.0 + scale * u(rng);
  }
}

ceres::Problem::Options non_owning() {
  ceres::Problem::Options o;
  o.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  o.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return o;
}

/// Drops frame 0 (pose, speed-bias) and the depths of the features anchored in it.
void drop_frame0(const Scene& s, MarginalizationInfo* info) {
  info->drop(pose_key(0));
  info->drop(sb_key(0));
  for (const auto& f : s.features) {
    if (f.anchor == 0) info->drop(depth_key(f.id));
  }
}

/// Every residual of specs, with frame 0 and its features to be marginalized.
MarginalizationInfo info_dropping_frame0(const Scene& s, const std::vector<ResidualSpec>& specs) {
  MarginalizationInfo info;
  for (const auto& r : specs) info.add_residual(r.cost, r.loss, r.keys, r.values);
  drop_frame0(s, &info);
  return info;
}

void add_to_problem(const std::vector<ResidualSpec>& specs, ceres::Problem* problem,
                    ceres::Manifold* pose_manifold) {
  for (const auto& r : specs) {
    problem->AddResidualBlock(r.cost.get(), r.loss.get(), r.values);
    for (std::size_t k = 0; k < r.keys.size(); ++k) {
      if (is_pose_kind(r.keys[k].kind)) {
        problem->SetManifold(r.values[k], pose_manifold);
      }
    }
  }
}

std::map<BlockKey, double*> key_values(const std::vector<ResidualSpec>& specs) {
  std::map<BlockKey, double*> out;
  for (const auto& r : specs) {
    for (std::size_t k = 0; k < r.keys.size(); ++k) {
      out[r.keys[k]] = r.values[k];
    }
  }
  return out;
}

// Tangent-space Jacobian and residual by Ceres itself, columns in the order of `keys`.
void ceres_linearize(ceres::Problem& problem, const std::vector<double*>& blocks,
                     Eigen::MatrixXd* J, Eigen::VectorXd* r) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = blocks;
  double cost = 0.0;
  std::vector<double> residuals;
  ceres::CRSMatrix crs;
  ASSERT_TRUE(problem.Evaluate(eo, &cost, &residuals, nullptr, &crs));
  J->setZero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) {
      (*J)(row, crs.cols[k]) = crs.values[k];
    }
  }
  *r = Eigen::Map<Eigen::VectorXd>(residuals.data(), residuals.size());
}

TEST(BlockKey, OrderAndNames) {
  const BlockKey a{3, BlockKind::kPose, 0};
  const BlockKey b{4, BlockKind::kPose, 0};
  const BlockKey c{3, BlockKind::kSpeedBias, 0};
  const BlockKey d{0, BlockKind::kInverseDepth, 17};
  EXPECT_TRUE(a < b);
  EXPECT_FALSE(b < a);
  EXPECT_TRUE(b < c);
  EXPECT_TRUE(c < d);
  EXPECT_FALSE(a < a);
  EXPECT_TRUE(a == (BlockKey{3, BlockKind::kPose, 0}));
  EXPECT_EQ(to_string(a), "pose(frame 3)");
  EXPECT_EQ(to_string(d), "inverse_depth(id 17)");
  EXPECT_TRUE(is_pose_kind(BlockKind::kExtrinsic));
  EXPECT_FALSE(is_pose_kind(BlockKind::kSpeedBias));
}

TEST(MarginalizationInfo, RejectsInconsistentBlocks) {
  Scene s = testing::make_scene(2, 2, 5);
  MarginalizationInfo info;
  auto cost = std::make_shared<ImuFactor>(s.imu[0], s.G);
  EXPECT_THROW(info.add_residual(cost, nullptr, {pose_key(0), sb_key(0)},
                                 {s.frames[0].pose, s.frames[0].sb}),
               std::invalid_argument);
  EXPECT_THROW(
      info.add_residual(cost, nullptr, {sb_key(0), sb_key(0), pose_key(1), sb_key(1)},
                        {s.frames[0].pose, s.frames[0].sb, s.frames[1].pose, s.frames[1].sb}),
      std::invalid_argument);
  EXPECT_THROW(info.add_residual(nullptr, nullptr, {}, {}), std::invalid_argument);
}

// The prior equals the dense Schur complement of the full problem as linearized by Ceres
// (tangent space, robust losses applied by Ceres' own corrector).
TEST(MarginalizationInfo, PriorEqualsDenseSchurComplement) {
  Scene s = testing::make_scene(3, 6, 41);
  std::mt19937 rng(42);
  perturb(s, rng, 1.0);
  const auto specs = scene_factors(s, true);
  MarginalizationInfo info = info_dropping_frame0(s, specs);
  const LinearSystem sys = info.linearize();
  const MarginalizationPrior prior = info.marginalize();

  PoseManifold pose_manifold;
  ceres::Problem problem(non_owning());
  add_to_problem(specs, &problem, &pose_manifold);
  const auto values = key_values(specs);
  std::vector<double*> order;
  for (const auto& k : sys.keys) {
    order.push_back(values.at(k));
  }
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
  ceres_linearize(problem, order, &J, &r);
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd b = -J.transpose() * r;
  ASSERT_EQ(H.rows(), sys.H.rows());
  EXPECT_LT((H - sys.H).norm(), 1e-9 * H.norm());
  EXPECT_LT((b - sys.b).norm(), 1e-9 * b.norm());

  int m = 0;
  for (std::size_t k = 0; k < sys.keys.size(); ++k) {
    if (info.dropped().count(sys.keys[k]) > 0) {
      m += sys.sizes[k];
    }
  }
  const int n = static_cast<int>(H.rows()) - m;
  ASSERT_EQ(prior.tangent_dim(), n);
  ASSERT_GT(m, 15);
  const Eigen::MatrixXd Hmm_inv = H.topLeftCorner(m, m).inverse();
  const Eigen::MatrixXd H_star =
      H.bottomRightCorner(n, n) - H.bottomLeftCorner(n, m) * Hmm_inv * H.topRightCorner(m, n);
  const Eigen::VectorXd b_star = b.tail(n) - H.bottomLeftCorner(n, m) * Hmm_inv * b.head(m);
  const Eigen::MatrixXd H_prior = prior.jacobian.transpose() * prior.jacobian;
  const Eigen::VectorXd b_prior = -prior.jacobian.transpose() * prior.residual;
  EXPECT_LT((H_prior - H_star).norm(), 1e-8 * H_star.norm());
  EXPECT_LT((b_prior - b_star).norm(), 1e-6 * b_star.norm());

  // Kept keys: frames 1, 2 (pose, speed-bias), extrinsic, features anchored in frame 1.
  EXPECT_EQ(prior.keys.front(), pose_key(1));
  for (const auto& k : prior.keys) {
    EXPECT_EQ(info.dropped().count(k), 0u) << to_string(k);
  }
  for (std::size_t k = 0; k < prior.keys.size(); ++k) {
    const double* v = values.at(prior.keys[k]);
    for (int i = 0; i < prior.ambient_sizes[k]; ++i) {
      EXPECT_EQ(prior.x_lin[k][i], v[i]);
    }
  }
}

// The factor reproduces r at x_lin and its Jacobians pass the GradientChecker far from x_lin.
TEST(MarginalizationFactor, GradientCheckerAwayFromLinearizationPoint) {
  Scene s = testing::make_scene(3, 5, 51);
  std::mt19937 rng(52);
  perturb(s, rng, 1.0);
  const auto specs = scene_factors(s, false);
  MarginalizationInfo info = info_dropping_frame0(s, specs);
  auto prior = std::make_shared<const MarginalizationPrior>(info.marginalize());
  const MarginalizationFactor factor(prior);
  ASSERT_EQ(factor.parameter_block_sizes().size(), prior->keys.size());
  EXPECT_EQ(factor.num_residuals(), prior->tangent_dim());

  std::vector<std::vector<double>> x = prior->x_lin;
  std::vector<const double*> ptrs;
  for (const auto& v : x) {
    ptrs.push_back(v.data());
  }
  Eigen::VectorXd res(factor.num_residuals());
  ASSERT_TRUE(factor.Evaluate(ptrs.data(), res.data(), nullptr));
  EXPECT_LT((res - prior->residual).norm(), 1e-12 * (1.0 + prior->residual.norm()));

  const PoseManifold pose_manifold;
  std::vector<const ceres::Manifold*> manifolds;
  for (const auto& k : prior->keys) {
    manifolds.push_back(is_pose_kind(k.kind) ? &pose_manifold : nullptr);
  }
  for (int trial = 0; trial < 3; ++trial) {
    for (std::size_t k = 0; k < x.size(); ++k) {
      if (is_pose_kind(prior->keys[k].kind)) {
        Eigen::Matrix<double, 6, 1> d;
        d << randn3(rng), 0.5 * randn3(rng);
        pose_manifold.Plus(prior->x_lin[k].data(), d.data(), x[k].data());
      } else {
        for (double& v : x[k]) {
          v += 0.3 * std::normal_distribution<double>(0.0, 1.0)(rng);
        }
      }
    }
    EXPECT_TRUE(testing::gradients_match(factor, manifolds, ptrs, 1e-6)) << trial;
  }
}

// A state's time shift moved with the prior's linearization point: the prior's residual at the
// shifted state is the unshifted one up to second order; without the move it is not.
TEST(MarginalizationPrior, ShiftedStateLinearizationFollowsTheState) {
  Scene s = testing::make_scene(3, 5, 61);
  std::mt19937 rng(62);
  perturb(s, rng, 1.0);
  MarginalizationInfo info = info_dropping_frame0(s, scene_factors(s, false));
  const auto prior = std::make_shared<const MarginalizationPrior>(info.marginalize());
  auto index_of = [&](const BlockKey& key) {
    const auto it = std::find(prior->keys.begin(), prior->keys.end(), key);
    EXPECT_NE(it, prior->keys.end()) << to_string(key);
    return static_cast<std::size_t>(it - prior->keys.begin());
  };
  const std::int64_t frame = pose_key(1).frame_id;
  const std::size_t kp = index_of(pose_key(1));
  const std::size_t kv = index_of(sb_key(1));

  // A state near the linearization point, then the same state shifted by a few milliseconds.
  std::vector<std::vector<double>> x = prior->x_lin;
  Eigen::Matrix<double, 6, 1> d;
  d << 0.01, -0.02, 0.015, 0.01, 0.004, -0.008;
  PoseManifold().Plus(prior->x_lin[kp].data(), d.data(), x[kp].data());
  x[kv][0] += 0.02;
  const Eigen::Vector3d dp(0.004, -0.003, 0.002);
  const Eigen::Quaterniond dq = exp_quat(Eigen::Vector3d(0.003, -0.002, 0.004));
  const Eigen::Vector3d dv(0.01, 0.005, -0.02);
  std::vector<std::vector<double>> moved = x;
  pose_to_array(pose_position(x[kp].data()) + dp, pose_rotation(x[kp].data()) * dq,
                moved[kp].data());
  for (int i = 0; i < 3; ++i) moved[kv][static_cast<std::size_t>(i)] += dv[i];

  auto evaluate = [](const MarginalizationPrior& p, const std::vector<std::vector<double>>& v) {
    const MarginalizationFactor factor(std::make_shared<const MarginalizationPrior>(p));
    std::vector<const double*> ptrs;
    for (const auto& b : v) ptrs.push_back(b.data());
    Eigen::VectorXd r(factor.num_residuals());
    EXPECT_TRUE(factor.Evaluate(ptrs.data(), r.data(), nullptr));
    return r;
  };
  const MarginalizationPrior shifted = shift_state_linearization(*prior, {{frame, {dp, dq, dv}}});
  const Eigen::VectorXd before = evaluate(*prior, x);
  const double kept = (evaluate(shifted, moved) - before).norm();
  const double pulled = (evaluate(*prior, moved) - before).norm();
  // Unit-less (whitened) residuals: the shift is many sigmas of the prior, the moved prior keeps
  // only the second-order term, of order |d_rot| |dq| against |dq|.
  std::printf("prior residual change: %.4g with the moved linearization, %.4g without\n", kept,
              pulled);
  EXPECT_GT(pulled, 10.0);
  EXPECT_LT(kept, 0.02 * pulled);
  for (std::size_t b = 0; b < prior->keys.size(); ++b) {
    if (b != kp && b != kv) {
      EXPECT_EQ(shifted.x_lin[b], prior->x_lin[b]);
    }
  }
  // Only the velocity of the speed-bias block moves.
  for (std::size_t i = 3; i < 9; ++i) EXPECT_EQ(shifted.x_lin[kv][i], prior->x_lin[kv][i]);

  // A frame the prior does not hold leaves it as it is.
  const MarginalizationPrior same = shift_state_linearization(*prior, {{999, {dp, dq, dv}}});
  EXPECT_EQ(same.x_lin, prior->x_lin);
}

// Gauge-direction generator in tangent coordinates for [pose k, speed-bias k ..., depths ...].
struct Gauge {
  std::vector<BlockKey> keys;
  std::vector<int> offsets;
  int dim = 0;
};

Eigen::VectorXd gauge_direction(const Gauge& g, const std::map<BlockKey, double*>& values,
                                const Eigen::Vector3d& translation, const Eigen::Vector3d& axis) {
  Eigen::VectorXd n = Eigen::VectorXd::Zero(g.dim);
  for (std::size_t k = 0; k < g.keys.size(); ++k) {
    const double* v = values.at(g.keys[k]);
    const int o = g.offsets[k];
    if (g.keys[k].kind == BlockKind::kPose) {
      n.segment<3>(o) = translation + axis.cross(pose_position(v));
      n.segment<3>(o + 3) = pose_rotation(v).conjugate() * axis;
    } else if (g.keys[k].kind == BlockKind::kSpeedBias) {
      n.segment<3>(o) = axis.cross(Eigen::Map<const Eigen::Vector3d>(v));
    }
  }
  return n;
}

// Without a prior, the IMU + projection Jacobian has the 4-DoF null space (x, y, z, yaw) and
// roll/pitch are observable; the marginalization prior keeps the same null space.
// Four frames: with three, accelerometer bias, scale and velocities keep one more unobservable
// combination (13 unknowns against 12 IMU equations once vision fixes the shape).
TEST(Marginalization, HessianKeepsFourDofGaugeNullSpace) {
  Scene s = testing::make_scene(4, 8, 61);
  std::mt19937 rng(62);
  perturb(s, rng, 1.0);
  const auto specs = scene_factors(s, false);
  const auto values = key_values(specs);
  PoseManifold pose_manifold;
  ceres::Problem problem(non_owning());
  add_to_problem(specs, &problem, &pose_manifold);
  problem.SetParameterBlockConstant(s.extrinsic);
  Gauge g;
  std::vector<double*> order;
  for (const auto& [key, ptr] : values) {
    if (key.kind == BlockKind::kExtrinsic) {
      continue;
    }
    g.keys.push_back(key);
    g.offsets.push_back(g.dim);
    g.dim += key.kind == BlockKind::kPose ? 6 : problem.ParameterBlockSize(ptr);
    order.push_back(ptr);
  }
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
  ceres_linearize(problem, order, &J, &r);
  ASSERT_EQ(J.cols(), g.dim);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const double scale = J.norm();
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::VectorXd n = gauge_direction(g, values, Eigen::Vector3d::Unit(axis), zero);
    EXPECT_LT((J * n).norm(), 1e-9 * scale * n.norm()) << "translation " << axis;
  }
  const Eigen::VectorXd yaw = gauge_direction(g, values, zero, Eigen::Vector3d::UnitZ());
  EXPECT_LT((J * yaw).norm(), 1e-9 * scale * yaw.norm());
  for (int axis = 0; axis < 2; ++axis) {
    const Eigen::VectorXd tilt = gauge_direction(g, values, zero, Eigen::Vector3d::Unit(axis));
    EXPECT_GT((J * tilt).norm(), 1e-4 * scale * tilt.norm()) << "tilt " << axis;
  }
  // Exactly four unobservable directions: the column-equilibrated Jacobian has rank dim - 4.
  Eigen::VectorXd col_scale = J.colwise().norm().cwiseInverse();
  const Eigen::MatrixXd Js = J * col_scale.asDiagonal();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js);
  const Eigen::VectorXd sv = svd.singularValues();
  const int d = static_cast<int>(sv.size());
  // (Seen: four at ~1e-17, the next at ~1e-5 of the largest.)
  EXPECT_LT(sv[d - 4] / sv[0], 1e-12);
  EXPECT_GT(sv[d - 5] / sv[0], 1e-7);

  // The prior after dropping frame 0 keeps the gauge directions of the kept blocks.
  MarginalizationInfo info = info_dropping_frame0(s, specs);
  const MarginalizationPrior prior = info.marginalize();
  Gauge kept;
  for (std::size_t k = 0; k < prior.keys.size(); ++k) {
    kept.keys.push_back(prior.keys[k]);
    kept.offsets.push_back(kept.dim);
    kept.dim += prior.tangent_sizes[k];
  }
  const double prior_scale = prior.jacobian.norm();
  const Eigen::VectorXd yaw_kept = gauge_direction(kept, values, zero, Eigen::Vector3d::UnitZ());
  EXPECT_LT((prior.jacobian * yaw_kept).norm(), 1e-7 * prior_scale * yaw_kept.norm());
  const Eigen::VectorXd x_kept = gauge_direction(kept, values, Eigen::Vector3d::UnitX(), zero);
  EXPECT_LT((prior.jacobian * x_kept).norm(), 1e-7 * prior_scale * x_kept.norm());
}

// Reference: the dense Schur complement of the dropped blocks of info.linearize(), with the
// eigen-decomposition pseudo-inverse of the whole dropped block (floor 1e-8).
struct DenseReference {
  std::vector<BlockKey> kept;
  Eigen::MatrixXd H_star;
  Eigen::VectorXd b_star;
};

DenseReference dense_reference(const MarginalizationInfo& info) {
  const LinearSystem sys = info.linearize();
  DenseReference ref;
  int m = 0;
  for (std::size_t k = 0; k < sys.keys.size(); ++k) {
    if (info.dropped().count(sys.keys[k]) > 0) {
      m += sys.sizes[k];
    } else {
      ref.kept.push_back(sys.keys[k]);
    }
  }
  const int n = static_cast<int>(sys.b.size()) - m;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(sys.H.topLeftCorner(m, m));
  Eigen::VectorXd s_inv = es.eigenvalues();
  for (int k = 0; k < m; ++k) {
    s_inv[k] = s_inv[k] > 1e-8 ? 1.0 / s_inv[k] : 0.0;
  }
  const Eigen::MatrixXd H_mm_inv =
      es.eigenvectors() * s_inv.asDiagonal() * es.eigenvectors().transpose();
  const Eigen::MatrixXd H_nm = sys.H.bottomLeftCorner(n, m);
  ref.H_star = sys.H.bottomRightCorner(n, n) - H_nm * H_mm_inv * sys.H.topRightCorner(m, n);
  ref.b_star = sys.b.tail(n) - H_nm * H_mm_inv * sys.b.head(m);
  return ref;
}

// The prior's J^T J and -J^T r equal the reference to `tol` relative, and its stored
// information and gradient agree with its J and r.
void expect_prior_equals(const MarginalizationPrior& prior, const DenseReference& ref, double tol) {
  ASSERT_EQ(prior.keys, ref.kept);
  ASSERT_EQ(prior.tangent_dim(), ref.H_star.rows());
  const Eigen::MatrixXd H = prior.jacobian.transpose() * prior.jacobian;
  const Eigen::VectorXd b = -prior.jacobian.transpose() * prior.residual;
  EXPECT_LT((H - ref.H_star).norm(), tol * ref.H_star.norm());
  EXPECT_LT((b - ref.b_star).norm(), tol * ref.b_star.norm());
  ASSERT_EQ(prior.information.rows(), H.rows());
  ASSERT_EQ(prior.gradient.size(), b.size());
  EXPECT_LT((prior.information - H).norm(), 1e-10 * H.norm());
  EXPECT_LT((prior.gradient + b).norm(), 1e-10 * b.norm());
}

// Adds the factors of `specs` that touch frame `frame` as their first block, and drops that
// frame's pose, speed-bias and the depths anchored there.
void add_frame_terms(const Scene& s, const std::vector<ResidualSpec>& specs, int frame,
                     MarginalizationInfo* info) {
  for (const auto& r : specs) {
    if (r.keys[0] == pose_key(frame)) {
      info->add_residual(r.cost, r.loss, r.keys, r.values);
    }
  }
  info->drop(pose_key(frame));
  info->drop(sb_key(frame));
  for (const auto& f : s.features) {
    if (f.anchor == frame) {
      info->drop(depth_key(f.id));
    }
  }
}

// Landmark-first elimination equals the dense Schur complement of the same linearization, for
// a first marginalization (robust visual terms, IMU), for a second one that relinearizes the
// first prior away from its linearization point, and for a prior-only drop of a middle frame.
TEST(MarginalizationInfo, LandmarkFirstEqualsDenseSchurComplementAlongAChain) {
  Scene s = testing::make_scene(5, 12, 91);
  std::mt19937 rng(92);
  perturb(s, rng, 0.5);
  const auto specs = scene_factors(s, true);
  const auto values = key_values(specs);

  MarginalizationInfo first;
  add_frame_terms(s, specs, 0, &first);
  auto prior1 = std::make_shared<const MarginalizationPrior>(first.marginalize());
  expect_prior_equals(*prior1, dense_reference(first), 1e-8);
  ASSERT_GT(prior1->tangent_dim(), 30);

  perturb(s, rng, 0.3);
  MarginalizationInfo second;
  std::vector<double*> ptrs;
  for (const auto& k : prior1->keys) {
    ptrs.push_back(values.at(k));
  }
  second.add_residual(std::make_shared<MarginalizationFactor>(prior1), nullptr, prior1->keys, ptrs);
  add_frame_terms(s, specs, 1, &second);
  auto prior2 = std::make_shared<const MarginalizationPrior>(second.marginalize());
  expect_prior_equals(*prior2, dense_reference(second), 1e-8);

  perturb(s, rng, 0.3);
  MarginalizationInfo third;
  ptrs.clear();
  for (const auto& k : prior2->keys) {
    ptrs.push_back(values.at(k));
  }
  third.add_residual(std::make_shared<MarginalizationFactor>(prior2), nullptr, prior2->keys, ptrs);
  third.drop(pose_key(3));
  third.drop(sb_key(3));
  const MarginalizationPrior prior3 = third.marginalize();
  expect_prior_equals(prior3, dense_reference(third), 1e-8);
  EXPECT_EQ(std::count(prior2->keys.begin(), prior2->keys.end(), pose_key(3)), 1);
  EXPECT_EQ(prior3.tangent_dim(), prior2->tangent_dim() - 6);

  // Same input, bit-identical prior.
  const MarginalizationPrior again = third.marginalize();
  EXPECT_EQ(again.jacobian, prior3.jacobian);
  EXPECT_EQ(again.residual, prior3.residual);
}

// Two dropped depths coupled by one residual: both are eliminated with the dense blocks.
struct DepthPairResidual {
  template <typename T>
  bool operator()(const T* a, const T* b, const T* sb, T* r) const {
    r[0] = T(50.0) * (a[0] - T(0.7) * b[0]) + sb[0];
    r[1] = T(30.0) * (a[0] + b[0]) - sb[1];
    return true;
  }
};

TEST(MarginalizationInfo, CoupledDroppedDepthsEqualDenseSchurComplement) {
  Scene s = testing::make_scene(3, 6, 101);
  std::mt19937 rng(102);
  perturb(s, rng, 0.5);
  const auto specs = scene_factors(s, false);
  MarginalizationInfo info;
  add_frame_terms(s, specs, 0, &info);
  auto& fa = s.features[0];
  auto& fb = s.features[1];
  ASSERT_EQ(fa.anchor, 0);
  ASSERT_EQ(fb.anchor, 0);
  info.add_residual(std::make_shared<ceres::AutoDiffCostFunction<DepthPairResidual, 2, 1, 1, 9>>(
                        std::make_unique<DepthPairResidual>().release()),
                    nullptr, {depth_key(fa.id), depth_key(fb.id), sb_key(1)},
                    {&fa.inverse_depth, &fb.inverse_depth, s.frames[1].sb});
  expect_prior_equals(info.marginalize(), dense_reference(info), 1e-8);
}

ceres::Solver::Options solver_options() {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_SCHUR;
  o.max_num_iterations = 50;
  o.function_tolerance = 1e-14;
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = 1e-14;
  o.num_threads = 1;
  return o;
}

void expect_at_truth(const Scene& s, int first_frame, double tol) {
  for (std::size_t k = first_frame; k < s.frames.size(); ++k) {
    const auto& f = s.frames[k];
    const NavState est = nav_state_from_arrays(f.pose, f.sb);
    EXPECT_LT((est.p_w_b - f.truth.p_w_b).norm(), tol) << "frame " << k;
    EXPECT_LT(log_quat(est.q_w_b.conjugate() * f.truth.q_w_b).norm(), tol) << "frame " << k;
    EXPECT_LT((est.v_w_b - f.truth.v_w_b).norm(), tol) << "frame " << k;
    EXPECT_LT((est.ba - f.truth.ba).norm(), 100 * tol) << "frame " << k;
    EXPECT_LT((est.bg - f.truth.bg).norm(), tol) << "frame " << k;
  }
  for (const auto& f : s.features) {
    if (f.anchor >= first_frame) {
      EXPECT_NEAR(f.inverse_depth, f.inverse_depth_truth, tol) << "feature " << f.id;
    }
  }
}

// A three-frame problem built from truth, perturbed, solves back to truth. Frame 0's pose is the
// gauge; its biases are held too, since with three frames the accelerometer bias, the scale and
// the velocities keep one unobservable combination (13 unknowns, 12 IMU equations).
TEST(Marginalization, ThreeFrameProblemSolvesBackToTruth) {
  Scene s = testing::make_scene(3, 10, 71);
  std::mt19937 rng(72);
  const std::vector<double> pose0(s.frames[0].pose, s.frames[0].pose + 7);
  const std::vector<double> sb0(s.frames[0].sb, s.frames[0].sb + 9);
  perturb(s, rng, 1.0);
  std::copy(pose0.begin(), pose0.end(), s.frames[0].pose);
  std::copy(sb0.begin() + 3, sb0.end(), s.frames[0].sb + 3);
  const auto specs = scene_factors(s, true);
  PoseManifold pose_manifold;
  ceres::SubsetManifold hold_biases(9, {3, 4, 5, 6, 7, 8});
  ceres::Problem problem(non_owning());
  add_to_problem(specs, &problem, &pose_manifold);
  problem.SetParameterBlockConstant(s.frames[0].pose);
  problem.SetParameterBlockConstant(s.extrinsic);
  problem.SetManifold(s.frames[0].sb, &hold_biases);
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options(), &problem, &summary);
  EXPECT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
  EXPECT_LT(summary.final_cost, 1e-6);
  expect_at_truth(s, 0, 1e-5);
}

// Four frames; marginalizing frame 0 at truth, the prior plus the remaining factors solve back to
// truth with only frame 1's pose held: the three remaining frames alone would leave the
// bias/scale/velocity combination free, so the prior must carry frame 0's information.
TEST(Marginalization, PriorReplacesMarginalizedFrame) {
  Scene s = testing::make_scene(4, 10, 81);
  const auto specs = scene_factors(s, false);
  MarginalizationInfo info;
  std::vector<ResidualSpec> remaining;
  for (const auto& r : specs) {
    const bool touches_frame0 = r.keys[0] == pose_key(0);
    if (touches_frame0) {
      info.add_residual(r.cost, r.loss, r.keys, r.values);
    } else {
      remaining.push_back(r);
    }
  }
  drop_frame0(s, &info);
  auto prior = std::make_shared<const MarginalizationPrior>(info.marginalize());
  const auto values = key_values(specs);
  std::vector<double*> prior_blocks;
  for (const auto& k : prior->keys) {
    prior_blocks.push_back(values.at(k));
  }
  auto prior_factor = std::make_shared<MarginalizationFactor>(prior);
  remaining.push_back({prior_factor, nullptr, prior->keys, prior_blocks});

  const std::vector<double> pose1(s.frames[1].pose, s.frames[1].pose + 7);
  std::mt19937 rng(82);
  perturb(s, rng, 1.0);
  std::copy(pose1.begin(), pose1.end(), s.frames[1].pose);
  PoseManifold pose_manifold;
  ceres::Problem problem(non_owning());
  add_to_problem(remaining, &problem, &pose_manifold);
  problem.SetParameterBlockConstant(s.frames[1].pose);
  problem.SetParameterBlockConstant(s.extrinsic);
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options(), &problem, &summary);
  EXPECT_TRUE(summary.IsSolutionUsable()) << summary.BriefReport();
  expect_at_truth(s, 1, 1e-5);
}

}  // namespace
}  // namespace vins::factors
