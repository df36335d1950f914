#include "factors/marginalization.h"

#include <cmath>
#include <map>
#include <stdexcept>
#include <tuple>
#include <utility>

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

LinearSystem MarginalizationInfo::linearize() const {
  struct Block {
    double* value = nullptr;
    int ambient = 0;
    int tangent = 0;
  };
  std::map<BlockKey, Block> blocks;
  for (const Residual& res : residuals_) {
    const std::vector<std::int32_t>& sizes = res.cost->parameter_block_sizes();
    for (std::size_t k = 0; k < res.keys.size(); ++k) {
      const auto it = blocks.find(res.keys[k]);
      if (it == blocks.end()) {
        blocks[res.keys[k]] =
            Block{res.values[k], sizes[k], tangent_size_of(res.keys[k].kind, sizes[k])};
      } else if (it->second.ambient != sizes[k]) {
        throw std::invalid_argument("MarginalizationInfo: block " + to_string(res.keys[k]) +
                                    " used with different sizes");
      }
    }
  }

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

  for (const Residual& res : residuals_) {
    const int m = res.cost->num_residuals();
    const std::size_t nb = res.keys.size();
    const std::vector<std::int32_t>& sizes = res.cost->parameter_block_sizes();
    std::vector<RowMatrix> jac_amb(nb);
    std::vector<double*> jac_ptr(nb);
    std::vector<const double*> params(nb);
    for (std::size_t k = 0; k < nb; ++k) {
      jac_amb[k].resize(m, sizes[k]);
      jac_ptr[k] = jac_amb[k].data();
      params[k] = blocks.at(res.keys[k]).value;
    }
    Eigen::VectorXd r(m);
    if (!res.cost->Evaluate(params.data(), r.data(), jac_ptr.data())) {
      throw std::invalid_argument("MarginalizationInfo: a residual failed to evaluate");
    }
    std::vector<Eigen::MatrixXd> jac(nb);
    for (std::size_t k = 0; k < nb; ++k) {
      if (is_pose_kind(res.keys[k].kind)) {
        jac[k] = jac_amb[k] * pose_plus_jacobian(params[k]);
      } else {
        jac[k] = jac_amb[k];
      }
    }
    if (res.loss != nullptr) {
      // Ceres' corrector: r~ = sqrt(rho') / (1 - a) r, J~ = sqrt(rho') (I - a/|r|^2 r r^T) J,
      // a = 1 - sqrt(1 + 2 |r|^2 rho'' / rho'), used only when rho'' > 0.
      const double sq = r.squaredNorm();
      double rho[3];
      res.loss->Evaluate(sq, rho);
      const double sqrt_rho1 = std::sqrt(std::max(rho[1], 0.0));
      double residual_scale = sqrt_rho1;
      double alpha_sq = 0.0;
      if (sq > 0.0 && rho[2] > 0.0 && rho[1] > 0.0) {
        const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * sq * rho[2] / rho[1]);
        residual_scale = sqrt_rho1 / (1.0 - alpha);
        alpha_sq = alpha / sq;
      }
      for (std::size_t k = 0; k < nb; ++k) {
        jac[k] = sqrt_rho1 * (jac[k] - alpha_sq * r * (r.transpose() * jac[k]));
      }
      r *= residual_scale;
    }
    for (std::size_t a = 0; a < nb; ++a) {
      const int oa = offset_of.at(res.keys[a]);
      const int na = static_cast<int>(jac[a].cols());
      for (std::size_t c = 0; c < nb; ++c) {
        const int oc = offset_of.at(res.keys[c]);
        sys.H.block(oa, oc, na, jac[c].cols()) += jac[a].transpose() * jac[c];
      }
      sys.b.segment(oa, na) -= jac[a].transpose() * r;
    }
  }
  return sys;
}

MarginalizationPrior MarginalizationInfo::marginalize(const MarginalizationOptions& options) const {
  const std::vector<std::string> errors = options.validate();
  if (!errors.empty()) {
    throw std::invalid_argument("MarginalizationOptions: " + errors.front());
  }
  const LinearSystem sys = linearize();
  int m = 0;
  std::size_t first_kept = 0;
  while (first_kept < sys.keys.size() && dropped_.count(sys.keys[first_kept]) > 0) {
    m += sys.sizes[first_kept];
    ++first_kept;
  }
  const int dim = static_cast<int>(sys.b.size());
  const int n = dim - m;

  MarginalizationPrior prior;
  // Values of the kept blocks: look them up from the residuals.
  std::map<BlockKey, std::pair<double*, int>> values;
  for (const Residual& res : residuals_) {
    for (std::size_t k = 0; k < res.keys.size(); ++k) {
      values.emplace(res.keys[k],
                     std::make_pair(res.values[k], res.cost->parameter_block_sizes()[k]));
    }
  }
  for (std::size_t k = first_kept; k < sys.keys.size(); ++k) {
    const auto& [ptr, ambient] = values.at(sys.keys[k]);
    prior.keys.push_back(sys.keys[k]);
    prior.ambient_sizes.push_back(ambient);
    prior.tangent_sizes.push_back(sys.sizes[k]);
    prior.x_lin.emplace_back(ptr, ptr + ambient);
  }
  if (n == 0) {
    prior.jacobian.resize(0, 0);
    prior.residual.resize(0);
    return prior;
  }

  Eigen::MatrixXd H_star = sys.H.bottomRightCorner(n, n);
  Eigen::VectorXd b_star = sys.b.tail(n);
  if (m > 0) {
    const Eigen::MatrixXd H_mm_inv =
        symmetric_pseudo_inverse(sys.H.topLeftCorner(m, m), options.eigenvalue_floor);
    const Eigen::MatrixXd H_nm = sys.H.bottomLeftCorner(n, m);
    H_star -= H_nm * H_mm_inv * sys.H.topRightCorner(m, n);
    b_star -= H_nm * H_mm_inv * sys.b.head(m);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (H_star + H_star.transpose()));
  const Eigen::VectorXd s = es.eigenvalues();
  Eigen::VectorXd sqrt_s(n);
  Eigen::VectorXd inv_sqrt_s(n);
  for (int k = 0; k < n; ++k) {
    const bool keep = s[k] > options.eigenvalue_floor;
    sqrt_s[k] = keep ? std::sqrt(s[k]) : 0.0;
    inv_sqrt_s[k] = keep ? 1.0 / std::sqrt(s[k]) : 0.0;
  }
  const Eigen::MatrixXd Vt = es.eigenvectors().transpose();
  prior.jacobian = sqrt_s.asDiagonal() * Vt;
  prior.residual = -(inv_sqrt_s.asDiagonal() * (Vt * b_star));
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
  const int n = p.tangent_dim();
  const int rows = static_cast<int>(p.residual.size());
  Eigen::VectorXd dx(n);
  std::vector<Eigen::Matrix3d> jr_inv(p.keys.size(), Eigen::Matrix3d::Identity());
  int offset = 0;
  for (std::size_t k = 0; k < p.keys.size(); ++k) {
    const int a = p.ambient_sizes[k];
    const double* x = parameters[k];
    const double* x0 = p.x_lin[k].data();
    if (is_pose_kind(p.keys[k].kind)) {
      dx.segment<3>(offset) = pose_position(x) - pose_position(x0);
      const Eigen::Vector3d dtheta = log_quat(pose_rotation(x0).conjugate() * pose_rotation(x));
      dx.segment<3>(offset + 3) = dtheta;
      jr_inv[k] = right_jacobian_inv(dtheta);
    } else {
      for (int i = 0; i < a; ++i) {
        dx[offset + i] = x[i] - x0[i];
      }
    }
    offset += p.tangent_sizes[k];
  }
  Eigen::Map<Eigen::VectorXd>{residuals, rows} = p.residual + p.jacobian * dx;
  if (jacobians == nullptr) {
    return true;
  }
  offset = 0;
  for (std::size_t k = 0; k < p.keys.size(); ++k) {
    const int t = p.tangent_sizes[k];
    if (jacobians[k] != nullptr) {
      if (is_pose_kind(p.keys[k].kind)) {
        Eigen::MatrixXd j_min = p.jacobian.middleCols(offset, t);
        j_min.rightCols<3>() = (j_min.rightCols<3>() * jr_inv[k]).eval();
        lift_jacobian(j_min, parameters[k], jacobians[k]);
      } else {
        Eigen::Map<RowMatrix>{jacobians[k], rows, t} = p.jacobian.middleCols(offset, t);
      }
    }
    offset += t;
  }
  return true;
}

}  // namespace vins::factors
