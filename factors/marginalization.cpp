#include "factors/marginalization.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <tuple>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "factors/pose_manifold.h"
#include "factors/rotation.h"

namespace vins::factors {

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

int tangent_size_of(BlockKind kind, int ambient) {
  return is_pose_kind(kind) ? kPoseTangentSize : ambient;
}

// Eigen-decomposition pseudo-inverse of a symmetric matrix, ignoring eigenvalues <= floor.
Eigen::MatrixXd symmetric_pseudo_inverse(const Eigen::MatrixXd& A, double floor) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (A + A.transpose()));
  const Eigen::VectorXd s = es.eigenvalues();
  Eigen::VectorXd s_inv(s.size());
  for (int k = 0; k < s.size(); ++k) {
    s_inv[k] = s[k] > floor ? 1.0 / s[k] : 0.0;
  }
  return es.eigenvectors() * s_inv.asDiagonal() * es.eigenvectors().transpose();
}

// Buffers reused across residual evaluations.
struct Scratch {
  std::vector<RowMatrix> jac_ambient;
  std::vector<double*> jac_ptr;
  std::vector<Eigen::MatrixXd> jac;  // tangent Jacobians, rows x tangent
  Eigen::VectorXd r;
};

// Residual and tangent-space Jacobians of one residual block at params, with the robust loss
// applied like Ceres' corrector: r~ = sqrt(rho') / (1 - a) r, J~ = sqrt(rho') (I - a/|r|^2 r r^T)
// J, a = 1 - sqrt(1 + 2 |r|^2 rho'' / rho'), used only when rho'' > 0.
void evaluate_tangent(const ceres::CostFunction& cost, const ceres::LossFunction* loss,
                      const std::vector<BlockKey>& keys, const std::vector<const double*>& params,
                      Scratch* s) {
  const int m = cost.num_residuals();
  const std::size_t nb = keys.size();
  const std::vector<std::int32_t>& sizes = cost.parameter_block_sizes();
  s->jac_ambient.resize(nb);
  s->jac_ptr.resize(nb);
  s->jac.resize(nb);
  for (std::size_t k = 0; k < nb; ++k) {
    s->jac_ambient[k].resize(m, sizes[k]);
    s->jac_ptr[k] = s->jac_ambient[k].data();
  }
  s->r.resize(m);
  if (!cost.Evaluate(params.data(), s->r.data(), s->jac_ptr.data())) {
    throw std::invalid_argument("MarginalizationInfo: a residual failed to evaluate");
  }
  for (std::size_t k = 0; k < nb; ++k) {
    if (is_pose_kind(keys[k].kind)) {
      s->jac[k].resize(m, kPoseTangentSize);
      s->jac[k].noalias() = s->jac_ambient[k] * pose_plus_jacobian(params[k]);
    } else {
      s->jac[k] = s->jac_ambient[k];
    }
  }
  if (loss == nullptr) {
    return;
  }
  Eigen::VectorXd& r = s->r;
  const double sq = r.squaredNorm();
  double rho[3];
  loss->Evaluate(sq, rho);
  const double sqrt_rho1 = std::sqrt(std::max(rho[1], 0.0));
  double residual_scale = sqrt_rho1;
  double alpha_sq = 0.0;
  if (sq > 0.0 && rho[2] > 0.0 && rho[1] > 0.0) {
    const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * sq * rho[2] / rho[1]);
    residual_scale = sqrt_rho1 / (1.0 - alpha);
    alpha_sq = alpha / sq;
  }
  for (std::size_t k = 0; k < nb; ++k) {
    s->jac[k] = sqrt_rho1 * (s->jac[k] - alpha_sq * r * (r.transpose() * s->jac[k]));
  }
  r *= residual_scale;
}

// x [-] x_lin of every prior block, stacked in tangent coordinates, and Jr^-1(dtheta) of each
// pose block (identity for the others).
void prior_delta(const MarginalizationPrior& p, double const* const* parameters,
                 Eigen::VectorXd* dx, std::vector<Eigen::Matrix3d>* jr_inv) {
  dx->resize(p.tangent_dim());
  jr_inv->assign(p.keys.size(), Eigen::Matrix3d::Identity());
  int offset = 0;
  for (std::size_t k = 0; k < p.keys.size(); ++k) {
    const double* x = parameters[k];
    const double* x0 = p.x_lin[k].data();
    if (is_pose_kind(p.keys[k].kind)) {
      dx->segment<3>(offset) = pose_position(x) - pose_position(x0);
      const Eigen::Vector3d dtheta = log_quat(pose_rotation(x0).conjugate() * pose_rotation(x));
      dx->segment<3>(offset + 3) = dtheta;
      (*jr_inv)[k] = right_jacobian_inv(dtheta);
    } else {
      for (int i = 0; i < p.ambient_sizes[k]; ++i) {
        (*dx)[offset + i] = x[i] - x0[i];
      }
    }
    offset += p.tangent_sizes[k];
  }
}

// True when the prior carries J^T J and J^T r of its own size.
bool has_information(const MarginalizationPrior& p) {
  const int n = p.tangent_dim();
  return p.information.rows() == n && p.information.cols() == n && p.gradient.size() == n;
}

// The dense part of the system being marginalized plus, per eliminated landmark (a dropped
// scalar block sharing no residual with another), its diagonal entry, gradient and its coupling
// to the dense blocks.
struct SplitSystem {
  struct Landmark {
    double h = 0.0;                                         // H_ee
    double b = 0.0;                                         // b_e
    std::vector<std::pair<int, Eigen::VectorXd>> coupling;  // (dense offset, H_{block,e})
  };
  Eigen::MatrixXd H;
  Eigen::VectorXd b;
  std::vector<Landmark> landmarks;

  void add_coupling(int landmark, int offset, const Eigen::VectorXd& h) {
    auto& c = landmarks[landmark].coupling;
    for (auto& [o, v] : c) {
      if (o == offset) {
        v += h;
        return;
      }
    }
    c.emplace_back(offset, h);
  }

  // Schur-complements every landmark with a pivot above floor into the dense part.
  void eliminate_landmarks(double floor) {
    for (const Landmark& lm : landmarks) {
      if (!(lm.h > floor)) {
        continue;
      }
      const double inv = 1.0 / lm.h;
      for (const auto& [oa, va] : lm.coupling) {
        b.segment(oa, va.size()) -= (inv * lm.b) * va;
        const Eigen::VectorXd wa = inv * va;
        for (const auto& [oc, vc] : lm.coupling) {
          H.block(oa, oc, va.size(), vc.size()).noalias() -= wa * vc.transpose();
        }
      }
    }
  }
};

// Writes J, r with J^T J = H*, -J^T r = b* into prior, plus information and gradient. A pivoted
// LDLT, H* = P^T L D L^T P, gives J = D^1/2 L^T P, r = -D^-1/2 L^-1 P b* when every pivot is
// above floor and above kMinPivotRatio times the largest; otherwise H* is (numerically) rank
// deficient and the eigen-decomposition is used: J = S^1/2 V^T, r = -S^-1/2 V^T b*, eigenvalues
// <= floor giving zero rows.
void factor_prior(const Eigen::MatrixXd& H_star, const Eigen::VectorXd& b_star, double floor,
                  MarginalizationPrior* prior) {
  constexpr double kMinPivotRatio = 1e-10;
  const int n = static_cast<int>(b_star.size());
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(H_star);
  const Eigen::VectorXd d = ldlt.vectorD();
  const double largest = d.size() > 0 ? d.maxCoeff() : 0.0;
  bool full_rank = ldlt.info() == Eigen::Success;
  for (int k = 0; k < n && full_rank; ++k) {
    full_rank = d[k] > floor && d[k] > kMinPivotRatio * largest;
  }
  if (full_rank) {
    const Eigen::PermutationMatrix<Eigen::Dynamic> P(ldlt.transpositionsP());
    Eigen::VectorXd z = P * b_star;
    ldlt.matrixL().solveInPlace(z);
    const Eigen::MatrixXd U = ldlt.matrixU();
    const Eigen::VectorXd sqrt_d = d.cwiseSqrt();
    prior->jacobian = (sqrt_d.asDiagonal() * U) * P;
    prior->residual = -(sqrt_d.cwiseInverse().asDiagonal() * z);
    prior->information = H_star;
    prior->gradient = -b_star;
    return;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H_star);
  const Eigen::VectorXd s = es.eigenvalues();
  Eigen::VectorXd sqrt_s(n);
  Eigen::VectorXd inv_sqrt_s(n);
  for (int k = 0; k < n; ++k) {
    const bool keep = s[k] > floor;
    sqrt_s[k] = keep ? std::sqrt(s[k]) : 0.0;
    inv_sqrt_s[k] = keep ? 1.0 / std::sqrt(s[k]) : 0.0;
  }
  const Eigen::MatrixXd Vt = es.eigenvectors().transpose();
  prior->jacobian = sqrt_s.asDiagonal() * Vt;
  prior->residual = -(inv_sqrt_s.asDiagonal() * (Vt * b_star));
  prior->information = prior->jacobian.transpose() * prior->jacobian;
  prior->gradient = prior->jacobian.transpose() * prior->residual;
}

}  // namespace

bool BlockKey::operator<(const BlockKey& o) const {
  return std::make_tuple(static_cast<int>(kind), frame_id, index) <
         std::make_tuple(static_cast<int>(o.kind), o.frame_id, o.index);
}

bool BlockKey::operator==(const BlockKey& o) const {
  return kind == o.kind && frame_id == o.frame_id && index == o.index;
}

std::string to_string(const BlockKey& key) {
  switch (key.kind) {
    case BlockKind::kPose:
      return "pose(frame " + std::to_string(key.frame_id) + ")";
    case BlockKind::kSpeedBias:
      return "speed_bias(frame " + std::to_string(key.frame_id) + ")";
    case BlockKind::kExtrinsic:
      return "extrinsic(camera " + std::to_string(key.index) + ")";
    case BlockKind::kTimeOffset:
      return "time_offset(camera " + std::to_string(key.index) + ")";
    case BlockKind::kInverseDepth:
      return "inverse_depth(id " + std::to_string(key.index) + ")";
  }
  return "unknown";
}

bool is_pose_kind(BlockKind kind) {
  return kind == BlockKind::kPose || kind == BlockKind::kExtrinsic;
}

int MarginalizationPrior::tangent_dim() const {
  int n = 0;
  for (int s : tangent_sizes) {
    n += s;
  }
  return n;
}

void MarginalizationInfo::add_residual(std::shared_ptr<ceres::CostFunction> cost,
                                       std::shared_ptr<ceres::LossFunction> loss,
                                       std::vector<BlockKey> keys, std::vector<double*> values) {
  if (cost == nullptr) {
    throw std::invalid_argument("MarginalizationInfo::add_residual: null cost function");
  }
  const std::vector<std::int32_t>& sizes = cost->parameter_block_sizes();
  if (keys.size() != sizes.size() || values.size() != sizes.size()) {
    throw std::invalid_argument(
        "MarginalizationInfo::add_residual: keys/values do not match the cost function's blocks");
  }
  for (std::size_t k = 0; k < keys.size(); ++k) {
    if (values[k] == nullptr) {
      throw std::invalid_argument("MarginalizationInfo::add_residual: null value for " +
                                  to_string(keys[k]));
    }
    if (is_pose_kind(keys[k].kind) && sizes[k] != kPoseAmbientSize) {
      throw std::invalid_argument("MarginalizationInfo::add_residual: pose block " +
                                  to_string(keys[k]) + " must have 7 values");
    }
    const auto it = ambient_sizes_.find(keys[k]);
    if (it != ambient_sizes_.end() && it->second != sizes[k]) {
      throw std::invalid_argument("MarginalizationInfo::add_residual: block " + to_string(keys[k]) +
                                  " used with different sizes");
    }
  }
  for (std::size_t k = 0; k < keys.size(); ++k) {
    if (ambient_sizes_.count(keys[k]) == 0) {
      for (std::size_t l = k + 1; l < keys.size(); ++l) {
        if (keys[l] == keys[k] && sizes[l] != sizes[k]) {
          throw std::invalid_argument("MarginalizationInfo::add_residual: block " +
                                      to_string(keys[k]) + " used with different sizes");
        }
      }
    }
    ambient_sizes_[keys[k]] = sizes[k];
  }
  residuals_.push_back(
      Residual{std::move(cost), std::move(loss), std::move(keys), std::move(values)});
}

void MarginalizationInfo::drop(const BlockKey& key) { dropped_.insert(key); }

std::map<BlockKey, MarginalizationInfo::BlockInfo> MarginalizationInfo::block_infos() const {
  std::map<BlockKey, BlockInfo> blocks;
  for (const Residual& res : residuals_) {
    const std::vector<std::int32_t>& sizes = res.cost->parameter_block_sizes();
    for (std::size_t k = 0; k < res.keys.size(); ++k) {
      blocks.emplace(res.keys[k], BlockInfo{res.values[k], sizes[k],
                                            tangent_size_of(res.keys[k].kind, sizes[k])});
    }
  }
  return blocks;
}

LinearSystem MarginalizationInfo::linearize() const {
  const std::map<BlockKey, BlockInfo> blocks = block_infos();

  LinearSystem sys;
  std::map<BlockKey, int> offset_of;
  int dim = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const bool want_dropped = pass == 0;
    for (const auto& [key, block] : blocks) {
      if ((dropped_.count(key) > 0) != want_dropped) {
        continue;
      }
      sys.keys.push_back(key);
      sys.offsets.push_back(dim);
      sys.sizes.push_back(block.tangent);
      offset_of[key] = dim;
      dim += block.tangent;
    }
  }
  sys.H = Eigen::MatrixXd::Zero(dim, dim);
  sys.b = Eigen::VectorXd::Zero(dim);

  Scratch scratch;
  std::vector<const double*> params;
  for (const Residual& res : residuals_) {
    const std::size_t nb = res.keys.size();
    params.resize(nb);
    for (std::size_t k = 0; k < nb; ++k) {
      params[k] = blocks.at(res.keys[k]).value;
    }
    evaluate_tangent(*res.cost, res.loss.get(), res.keys, params, &scratch);
    const std::vector<Eigen::MatrixXd>& jac = scratch.jac;
    for (std::size_t a = 0; a < nb; ++a) {
      const int oa = offset_of.at(res.keys[a]);
      const int na = static_cast<int>(jac[a].cols());
      for (std::size_t c = 0; c < nb; ++c) {
        const int oc = offset_of.at(res.keys[c]);
        sys.H.block(oa, oc, na, jac[c].cols()).noalias() += jac[a].transpose() * jac[c];
      }
      sys.b.segment(oa, na).noalias() -= jac[a].transpose() * scratch.r;
    }
  }
  return sys;
}

MarginalizationPrior MarginalizationInfo::marginalize(const MarginalizationOptions& options) const {
  const std::vector<std::string> errors = options.validate();
  if (!errors.empty()) {
    throw std::invalid_argument("MarginalizationOptions: " + errors.front());
  }
  const double floor = options.eigenvalue_floor;

  // Blocks, and where each one goes: a landmark slot or an offset in the dense part (dropped
  // non-landmark blocks first, then the kept ones, each in key order).
  struct Block {
    double* value = nullptr;
    int ambient = 0;
    int tangent = 0;
    int landmark = -1;
    int offset = -1;
  };
  std::map<BlockKey, Block> blocks;
  for (const auto& [key, info] : block_infos())
    blocks.emplace(key, Block{info.value, info.ambient, info.tangent});
  // Landmark candidates: dropped scalar inverse depths; two in one residual are both demoted.
  std::set<BlockKey> demoted;
  auto is_candidate = [&](const BlockKey& key) {
    return key.kind == BlockKind::kInverseDepth && dropped_.count(key) > 0 &&
           blocks.at(key).tangent == 1;
  };
  for (const Residual& res : residuals_) {
    const BlockKey* first = nullptr;
    for (const BlockKey& key : res.keys) {
      if (!is_candidate(key)) {
        continue;
      }
      if (first == nullptr) {
        first = &key;
      } else if (!(key == *first)) {
        demoted.insert(key);
        demoted.insert(*first);
      }
    }
  }
  int num_landmarks = 0;
  int m = 0;
  int dim = 0;
  for (auto& [key, block] : blocks) {
    if (is_candidate(key) && demoted.count(key) == 0) {
      block.landmark = num_landmarks++;
    } else if (dropped_.count(key) > 0) {
      block.offset = dim;
      dim += block.tangent;
    }
  }
  m = dim;
  for (auto& [key, block] : blocks) {
    if (dropped_.count(key) == 0) {
      block.offset = dim;
      dim += block.tangent;
    }
  }
  const int n = dim - m;

  MarginalizationPrior prior;
  for (const auto& [key, block] : blocks) {
    if (dropped_.count(key) == 0) {
      prior.keys.push_back(key);
      prior.ambient_sizes.push_back(block.ambient);
      prior.tangent_sizes.push_back(block.tangent);
      prior.x_lin.emplace_back(block.value, block.value + block.ambient);
    }
  }
  if (n == 0) {
    prior.jacobian.resize(0, 0);
    prior.residual.resize(0);
    return prior;
  }

  SplitSystem sys;
  sys.H = Eigen::MatrixXd::Zero(dim, dim);
  sys.b = Eigen::VectorXd::Zero(dim);
  sys.landmarks.resize(num_landmarks);
  Scratch scratch;
  std::vector<const double*> params;
  std::vector<const Block*> slots;
  Eigen::VectorXd dx;
  std::vector<Eigen::Matrix3d> jr_inv;
  for (const Residual& res : residuals_) {
    const std::size_t nb = res.keys.size();
    params.resize(nb);
    slots.resize(nb);
    bool touches_landmark = false;
    for (std::size_t k = 0; k < nb; ++k) {
      slots[k] = &blocks.at(res.keys[k]);
      params[k] = slots[k]->value;
      touches_landmark = touches_landmark || slots[k]->landmark >= 0;
    }
    const auto* previous = dynamic_cast<const MarginalizationFactor*>(res.cost.get());
    if (previous != nullptr && res.loss == nullptr && !touches_landmark &&
        has_information(previous->prior())) {
      // H = M^T (J^T J) M, b = -M^T J^T (r + J dx), M = diag(I, Jr^-1(dtheta)) per pose block.
      const MarginalizationPrior& p = previous->prior();
      prior_delta(p, params.data(), &dx, &jr_inv);
      Eigen::VectorXd g = p.gradient;
      g.noalias() += p.information * dx;
      Eigen::MatrixXd Hp = p.information;
      std::vector<int> po(nb);
      int o = 0;
      for (std::size_t k = 0; k < nb; ++k) {
        po[k] = o;
        if (is_pose_kind(p.keys[k].kind)) {
          const Eigen::Matrix3d& Jk = jr_inv[k];
          Hp.middleCols<3>(o + 3) = (Hp.middleCols<3>(o + 3) * Jk).eval();
          Hp.middleRows<3>(o + 3) = (Jk.transpose() * Hp.middleRows<3>(o + 3)).eval();
          g.segment<3>(o + 3) = (Jk.transpose() * g.segment<3>(o + 3)).eval();
        }
        o += p.tangent_sizes[k];
      }
      for (std::size_t a = 0; a < nb; ++a) {
        const int ta = p.tangent_sizes[a];
        for (std::size_t c = 0; c < nb; ++c) {
          sys.H.block(slots[a]->offset, slots[c]->offset, ta, p.tangent_sizes[c]) +=
              Hp.block(po[a], po[c], ta, p.tangent_sizes[c]);
        }
        sys.b.segment(slots[a]->offset, ta) -= g.segment(po[a], ta);
      }
      continue;
    }
    evaluate_tangent(*res.cost, res.loss.get(), res.keys, params, &scratch);
    const std::vector<Eigen::MatrixXd>& jac = scratch.jac;
    for (std::size_t a = 0; a < nb; ++a) {
      const int la = slots[a]->landmark;
      if (la >= 0) {
        SplitSystem::Landmark& lm = sys.landmarks[la];
        lm.b -= jac[a].col(0).dot(scratch.r);
        for (std::size_t c = 0; c < nb; ++c) {
          if (slots[c]->landmark >= 0) {
            lm.h += jac[a].col(0).dot(jac[c].col(0));
          } else {
            sys.add_coupling(la, slots[c]->offset, jac[c].transpose() * jac[a].col(0));
          }
        }
        continue;
      }
      const int oa = slots[a]->offset;
      const int na = static_cast<int>(jac[a].cols());
      for (std::size_t c = 0; c < nb; ++c) {
        if (slots[c]->landmark >= 0) {
          continue;
        }
        sys.H.block(oa, slots[c]->offset, na, jac[c].cols()).noalias() +=
            jac[a].transpose() * jac[c];
      }
      sys.b.segment(oa, na).noalias() -= jac[a].transpose() * scratch.r;
    }
  }
  sys.eliminate_landmarks(floor);

  // The remaining dropped blocks (the dense first m coordinates).
  Eigen::MatrixXd H_star = sys.H.bottomRightCorner(n, n);
  Eigen::VectorXd b_star = sys.b.tail(n);
  if (m > 0) {
    const Eigen::MatrixXd H_mm_inv = symmetric_pseudo_inverse(sys.H.topLeftCorner(m, m), floor);
    const Eigen::MatrixXd X = H_mm_inv * sys.H.topRightCorner(m, n);
    H_star.noalias() -= sys.H.bottomLeftCorner(n, m) * X;
    b_star.noalias() -= X.transpose() * sys.b.head(m);
  }
  H_star = (0.5 * (H_star + H_star.transpose())).eval();

  factor_prior(H_star, b_star, floor, &prior);
  return prior;
}

MarginalizationFactor::MarginalizationFactor(std::shared_ptr<const MarginalizationPrior> prior)
    : prior_(std::move(prior)) {
  for (int size : prior_->ambient_sizes) {
    mutable_parameter_block_sizes()->push_back(size);
  }
  set_num_residuals(static_cast<int>(prior_->residual.size()));
}

bool MarginalizationFactor::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  const MarginalizationPrior& p = *prior_;
  const int rows = static_cast<int>(p.residual.size());
  Eigen::VectorXd dx;
  std::vector<Eigen::Matrix3d> jr_inv;
  prior_delta(p, parameters, &dx, &jr_inv);
  Eigen::Map<Eigen::VectorXd> res{residuals, rows};
  res = p.residual;
  res.noalias() += p.jacobian * dx;
  if (jacobians == nullptr) {
    return true;
  }
  int offset = 0;
  Eigen::Matrix<double, Eigen::Dynamic, kPoseTangentSize> j_min(rows, kPoseTangentSize);
  for (std::size_t k = 0; k < p.keys.size(); ++k) {
    const int t = p.tangent_sizes[k];
    if (jacobians[k] != nullptr) {
      if (is_pose_kind(p.keys[k].kind)) {
        j_min.leftCols<3>() = p.jacobian.middleCols<3>(offset);
        j_min.rightCols<3>().noalias() = p.jacobian.middleCols<3>(offset + 3) * jr_inv[k];
        lift_jacobian(j_min, parameters[k], jacobians[k]);
      } else {
        Eigen::Map<RowMatrix>{jacobians[k], rows, t} = p.jacobian.middleCols(offset, t);
      }
    }
    offset += t;
  }
  return true;
}

MarginalizationPrior shift_state_linearization(const MarginalizationPrior& prior,
                                               const std::map<std::int64_t, StateShift>& shifts) {
  MarginalizationPrior out = prior;
  for (std::size_t k = 0; k < out.keys.size(); ++k) {
    const auto shift = shifts.find(out.keys[k].frame_id);
    if (shift == shifts.end()) continue;
    const StateShift& d = shift->second;
    std::vector<double>& x = out.x_lin[k];
    if (out.keys[k].kind == BlockKind::kPose) {
      pose_to_array(pose_position(x.data()) + d.dp, (pose_rotation(x.data()) * d.dq).normalized(),
                    x.data());
    } else if (out.keys[k].kind == BlockKind::kSpeedBias) {
      for (int i = 0; i < 3; ++i) x[static_cast<std::size_t>(i)] += d.dv[i];
    }
  }
  return out;
}

}  // namespace vins::factors
