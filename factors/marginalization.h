// Schur-complement marginalization into a linear prior keyed by stable block keys.
//
// MarginalizationInfo collects residual blocks (cost function, optional loss, the keys and the
// current values of their parameter blocks) and a set of keys to drop. Every residual is
// linearized at the current values in tangent coordinates (pose kinds kPose and kExtrinsic use
// PoseManifold, 7 -> 6; all other kinds are Euclidean), with the robust loss applied the way
// Ceres' corrector does (residual and Jacobian scaled by sqrt(rho'), plus the second-order
// correction when rho'' > 0); H = sum J^T J, b = -sum J^T r. linearize() returns that dense system
// (the reference). marginalize() takes the Schur complement of the dropped blocks,
//   H* = H_kk - H_kd H_dd^+ H_dk,  b* = b_k - H_kd H_dd^+ b_d,
// without forming the dense H: dropped inverse depths (scalars, at most one per residual) are
// eliminated first, one landmark at a time (H_dd is diagonal there; a pivot <= eigenvalue_floor
// is treated as 0), then the remaining dropped blocks by the eigen-decomposition pseudo-inverse
// (eigenvalues <= eigenvalue_floor ignored). A residual that is itself a MarginalizationFactor
// without loss is relinearized from the prior's stored information in O(n^2). Equal to the dense
// Schur complement whenever H_dd is positive definite. The kept part is factored by a pivoted
// LDLT, H* = P^T L D L^T P, into J = D^1/2 L^T P, r = -D^-1/2 L^-1 P b* (pivots <= eigenvalue_floor
// give zero rows), so that H* = J^T J, b* = -J^T r, and returned as a MarginalizationPrior value.
//
// MarginalizationFactor evaluates the prior at the kept blocks' current values:
//   residual = r + J * (x [-] x_lin),  x [-] x_lin = PoseManifold::Minus for pose kinds, x - x_lin
// otherwise; its pose Jacobians are J_block * diag(I, Jr^-1(dtheta)) lifted with lift_jacobian.
//
// Ownership: nothing here uses raw new/delete. Cost and loss functions are held by shared_ptr.
// To put a MarginalizationFactor (or any factor) into a ceres::Problem without handing it over,
// create the problem with Problem::Options::cost_function_ownership, loss_function_ownership and
// manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP and keep the shared_ptrs alive for the
// problem's lifetime (this is what the tests do).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "factors/marginalization_options.h"

namespace vins::factors {

/// What a parameter block is.
enum class BlockKind { kPose, kSpeedBias, kExtrinsic, kTimeOffset, kInverseDepth };

/// Stable identity of a parameter block (unused fields = 0); features: kInverseDepth + index = id.
struct BlockKey {
  std::int64_t frame_id = 0;          ///< frame the block belongs to (0 if none)
  BlockKind kind = BlockKind::kPose;  ///< block kind
  std::uint64_t index = 0;            ///< feature id / camera index (0 if none)

  bool operator<(const BlockKey& o) const;   ///< strict order: kind, frame_id, index
  bool operator==(const BlockKey& o) const;  ///< all fields equal
};

/// Readable key, e.g. "pose(frame 12)" or "inverse_depth(id 7)".
std::string to_string(const BlockKey& key);

/// True for kinds stored as [p, q] with the PoseManifold (kPose, kExtrinsic).
bool is_pose_kind(BlockKind kind);

/// The linear prior left by a marginalization: a plain value.
struct MarginalizationPrior {
  std::vector<BlockKey> keys;              ///< kept blocks, in parameter-block order
  std::vector<int> ambient_sizes;          ///< per block: 7 for poses, else the block size
  std::vector<int> tangent_sizes;          ///< per block: 6 for poses, else the block size
  std::vector<std::vector<double>> x_lin;  ///< per block: linearization-point values (ambient)
  Eigen::MatrixXd jacobian;                ///< J (rows x tangent_dim), H* = J^T J
  Eigen::VectorXd residual;                ///< r (rows), b* = -J^T r
  Eigen::MatrixXd information;             ///< J^T J (tangent_dim square), or empty if not known
  Eigen::VectorXd gradient;                ///< J^T r (tangent_dim), or empty if not known

  /// Sum of tangent sizes.
  int tangent_dim() const;
  /// True when no block is kept.
  bool empty() const { return keys.empty(); }
};

/// How a time shift moves one frame's state: p += dp, q *= dq (right increment), v += dv.
struct StateShift {
  Eigen::Vector3d dp = Eigen::Vector3d::Zero();            ///< position change [m]
  Eigen::Quaterniond dq = Eigen::Quaterniond::Identity();  ///< rotation increment (right)
  Eigen::Vector3d dv = Eigen::Vector3d::Zero();            ///< velocity change [m/s]
};

/// The prior with the linearization point of each listed frame's state moved by its shift, in
/// the kPose block and the velocity of the kSpeedBias block ([v, ba, bg]): the move the states
/// get when their times are shifted (time-offset re-cut). The prior's residual at the moved
/// states then equals its residual at the unmoved ones up to second order in (q_lin^-1 q, dq);
/// without the move it would pull the states back to where they were before the shift. Blocks
/// the prior does not hold are skipped.
MarginalizationPrior shift_state_linearization(const MarginalizationPrior& prior,
                                               const std::map<std::int64_t, StateShift>& shifts);

/// A dense linear system over tangent coordinates, blocks in the order of keys.
struct LinearSystem {
  std::vector<BlockKey> keys;  ///< block order
  std::vector<int> offsets;    ///< tangent offset of each block
  std::vector<int> sizes;      ///< tangent size of each block
  Eigen::MatrixXd H;           ///< sum J^T J
  Eigen::VectorXd b;           ///< -sum J^T r
};

/// Collects residual blocks and the blocks to drop, then marginalizes them.
class MarginalizationInfo {
 public:
  /// Adds a residual block; keys[k] names the block whose current values are values[k] (read at
  /// marginalize()). loss may be null. Throws std::invalid_argument on inconsistent sizes.
  void add_residual(std::shared_ptr<ceres::CostFunction> cost,
                    std::shared_ptr<ceres::LossFunction> loss, std::vector<BlockKey> keys,
                    std::vector<double*> values);

  /// Marks a block for elimination (keys that no residual touches are ignored).
  void drop(const BlockKey& key);

  /// Blocks marked for elimination.
  const std::set<BlockKey>& dropped() const { return dropped_; }

  /// H, b of all residuals at the current values; dropped blocks first, then kept, each sorted.
  LinearSystem linearize() const;

  /// Schur-complements the dropped blocks; throws std::invalid_argument on invalid options or a
  /// failing residual evaluation.
  MarginalizationPrior marginalize(const MarginalizationOptions& options = {}) const;

 private:
  struct Residual {
    std::shared_ptr<ceres::CostFunction> cost;
    std::shared_ptr<ceres::LossFunction> loss;
    std::vector<BlockKey> keys;
    std::vector<double*> values;
  };
  /// A block's value pointer and sizes (checked consistent by add_residual).
  struct BlockInfo {
    double* value = nullptr;
    int ambient = 0;
    int tangent = 0;
  };
  /// Every block some residual touches, in key order.
  std::map<BlockKey, BlockInfo> block_infos() const;

  std::vector<Residual> residuals_;
  std::map<BlockKey, int> ambient_sizes_;
  std::set<BlockKey> dropped_;
};

/// The prior as a Ceres cost function over the kept blocks (in prior.keys order).
class MarginalizationFactor : public ceres::CostFunction {
 public:
  /// Shares the prior value.
  explicit MarginalizationFactor(std::shared_ptr<const MarginalizationPrior> prior);

  /// residual = r + J (x [-] x_lin), ambient Jacobians lifted consistently with PoseManifold.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// The prior in use.
  const MarginalizationPrior& prior() const { return *prior_; }

 private:
  std::shared_ptr<const MarginalizationPrior> prior_;
};

}  // namespace vins::factors
