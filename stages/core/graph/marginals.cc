#include "seamap/graph/marginals.h"

#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <unordered_map>

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <Eigen/Cholesky>

#include "seamap/core/error.h"

namespace seamap {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The kept blocks' columns in the reduced system, in the order first met.
struct Columns {
  std::unordered_map<const double*, int> index;  // block -> its kept index
  std::vector<int> offset, size;
  int total = 0;

  int Of(const double* block, int tangent) {
    const auto [it, added] = index.emplace(block, static_cast<int>(offset.size()));
    if (added) {
      offset.push_back(total);
      size.push_back(tangent);
      total += tangent;
    }
    return it->second;
  }
};

// The reduced system's information as dense blocks (a <= b: kept indices).
class BlockInformation {
 public:
  void Add(int a, int b, const Eigen::MatrixXd& m) {
    if (a <= b) {
      Add(Key(a, b), m);
    } else {
      Add(Key(b, a), m.transpose());
    }
  }
  // An explicit zero block (a <= b), so that the factor's pattern holds it.
  void Touch(int a, int b, int rows, int cols) {
    blocks_.try_emplace(Key(std::min(a, b), std::max(a, b)), Eigen::MatrixXd::Zero(rows, cols));
  }
  const std::unordered_map<uint64_t, Eigen::MatrixXd>& Blocks() const { return blocks_; }
  static int First(uint64_t key) { return static_cast<int>(key >> 32); }
  static int Second(uint64_t key) { return static_cast<int>(key & 0xffffffffu); }

 private:
  static uint64_t Key(int a, int b) { return (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b); }
  void Add(uint64_t key, const Eigen::MatrixXd& m) {
    const auto [it, added] = blocks_.try_emplace(key, m);
    if (!added) it->second += m;
  }
  std::unordered_map<uint64_t, Eigen::MatrixXd> blocks_;
};

// A residual block's Jacobians (tangent space, loss applied) for each of its
// parameter blocks; empty for a constant one.
struct ResidualJacobians {
  std::vector<double*> blocks;
  std::vector<RowMatrix> jacobian;
};

void Evaluate(ceres::Problem& problem, ceres::ResidualBlockId id, const std::string& source, ResidualJacobians* out) {
  problem.GetParameterBlocksForResidualBlock(id, &out->blocks);
  const int rows = problem.GetCostFunctionForResidualBlock(id)->num_residuals();
  out->jacobian.assign(out->blocks.size(), RowMatrix());
  std::vector<double*> pointers(out->blocks.size(), nullptr);
  for (size_t b = 0; b < out->blocks.size(); ++b) {
    if (problem.IsParameterBlockConstant(out->blocks[b])) continue;
    out->jacobian[b].resize(rows, problem.ParameterBlockTangentSize(out->blocks[b]));
    pointers[b] = out->jacobian[b].data();
  }
  std::vector<double> residuals(rows);
  double cost = 0;
  if (!problem.EvaluateResidualBlock(id, /*apply_loss_function=*/true, &cost, residuals.data(), pointers.data())) {
    throw Error(source + ": a residual cannot be evaluated for the covariances");
  }
}

// Adds J_a' J_b of the residual's kept blocks (`kept`: their kept indices,
// -1 for eliminated or constant blocks) to `information`.
void AddKept(const ResidualJacobians& r, const std::vector<int>& kept, BlockInformation* information) {
  for (size_t x = 0; x < r.blocks.size(); ++x) {
    if (kept[x] < 0) continue;
    for (size_t y = x; y < r.blocks.size(); ++y) {
      if (kept[y] < 0) continue;
      information->Add(kept[x], kept[y], r.jacobian[x].transpose() * r.jacobian[y]);
    }
  }
}

// The information of the kept blocks with the eliminated ones
// Schur-complemented out: residuals without an eliminated block add J'J;
// those of one eliminated block p add theirs and then -W_a C_p^-1 W_b'
// (C_p = sum J_p' J_p, W_a = sum J_a' J_p over p's residuals).
BlockInformation ReducedInformation(ceres::Problem& problem, const std::function<bool(const double*)>& eliminated,
                                    const std::string& source, Columns* columns) {
  std::vector<ceres::ResidualBlockId> residuals;
  problem.GetResidualBlocks(&residuals);
  BlockInformation information;
  std::unordered_map<const double*, std::vector<ceres::ResidualBlockId>> of_point;
  std::vector<const double*> points;  // in the order first met
  ResidualJacobians r;
  std::vector<int> kept;
  // The kept indices of `r`'s blocks; the eliminated block, if any.
  const auto classify = [&]() {
    kept.assign(r.blocks.size(), -1);
    const double* point = nullptr;
    for (size_t b = 0; b < r.blocks.size(); ++b) {
      if (problem.IsParameterBlockConstant(r.blocks[b])) continue;
      if (!eliminated(r.blocks[b])) {
        kept[b] = columns->Of(r.blocks[b], problem.ParameterBlockTangentSize(r.blocks[b]));
      } else if (point && point != r.blocks[b]) {
        throw Error(source + ": a residual joins two eliminated parameter blocks (covariances)");
      } else {
        point = r.blocks[b];
      }
    }
    return point;
  };
  for (ceres::ResidualBlockId id : residuals) {
    problem.GetParameterBlocksForResidualBlock(id, &r.blocks);
    const double* point = classify();
    if (point) {
      auto [it, added] = of_point.try_emplace(point);
      if (added) points.push_back(point);
      it->second.push_back(id);
      continue;
    }
    Evaluate(problem, id, source, &r);
    AddKept(r, kept, &information);
  }
  std::vector<std::pair<int, Eigen::MatrixXd>> w;  // per kept block of the point: W_a
  for (const double* point : points) {
    const int size = problem.ParameterBlockTangentSize(point);
    Eigen::MatrixXd c = Eigen::MatrixXd::Zero(size, size);
    w.clear();
    for (ceres::ResidualBlockId id : of_point[point]) {
      Evaluate(problem, id, source, &r);
      classify();
      AddKept(r, kept, &information);
      for (size_t b = 0; b < r.blocks.size(); ++b) {
        if (r.blocks[b] == point) c += r.jacobian[b].transpose() * r.jacobian[b];
      }
      for (size_t b = 0; b < r.blocks.size(); ++b) {
        if (kept[b] < 0) continue;
        const size_t p = std::find(r.blocks.begin(), r.blocks.end(), point) - r.blocks.begin();
        const Eigen::MatrixXd wa = r.jacobian[b].transpose() * r.jacobian[p];
        const auto found = std::find_if(w.begin(), w.end(), [&](const auto& e) { return e.first == kept[b]; });
        if (found == w.end()) {
          w.emplace_back(kept[b], wa);
        } else {
          found->second += wa;
        }
      }
    }
    const Eigen::LLT<Eigen::MatrixXd> llt(c);
    if (llt.info() != Eigen::Success) {
      throw Error(source + ": the covariances cannot be computed (a point is not constrained)");
    }
    const Eigen::MatrixXd c_inverse = llt.solve(Eigen::MatrixXd::Identity(size, size));
    for (size_t x = 0; x < w.size(); ++x) {
      const Eigen::MatrixXd wc = w[x].second * c_inverse;
      for (size_t y = 0; y < w.size(); ++y) {
        if (w[x].first <= w[y].first) information.Add(w[x].first, w[y].first, -wc * w[y].second.transpose());
      }
    }
  }
  return information;
}

// The inverse Z of a symmetric positive definite matrix on the pattern of its
// LDL' factor (CHOLMOD, simplicial, fill-reducing permutation P): the
// Takahashi recursion, from the last column back,
//   Z_ij = -sum_{k in L(:,j), k > j} L_kj Z_ik (i > j in L(:,j)),
//   Z_jj = 1 / D_j - sum_{k > j} L_kj Z_kj,
// needs only entries in that pattern (it is closed under the recursion).
class SelectedInverse {
 public:
  SelectedInverse(const BlockInformation& information, int n, const Columns& columns, const std::string& source) {
    cholmod_common common;
    cholmod_start(&common);
    common.supernodal = CHOLMOD_SIMPLICIAL;
    common.final_ll = false;
    const auto finish = std::unique_ptr<cholmod_common, int (*)(cholmod_common*)>(&common, cholmod_finish);
    size_t entries = 0;
    for (const auto& [key, m] : information.Blocks()) entries += m.size();
    cholmod_triplet* t = cholmod_allocate_triplet(n, n, entries, /*stype=upper*/ 1, CHOLMOD_REAL, &common);
    if (!t) throw Error(source + ": out of memory for the covariances' system");
    auto* ti = static_cast<int*>(t->i);
    auto* tj = static_cast<int*>(t->j);
    auto* tx = static_cast<double*>(t->x);
    std::vector<double> diagonal(n, 0.0);
    size_t k = 0;
    for (const auto& [key, m] : information.Blocks()) {
      const int a = BlockInformation::First(key), b = BlockInformation::Second(key);
      for (int r = 0; r < m.rows(); ++r) {
        for (int c = 0; c < m.cols(); ++c) {
          const int row = columns.offset[a] + r, col = columns.offset[b] + c;
          if (row > col) continue;  // a diagonal block's lower half
          ti[k] = row, tj[k] = col, tx[k] = m(r, c), ++k;
          if (row == col) diagonal[row] = m(r, c);
        }
      }
    }
    t->nnz = k;
    cholmod_sparse* a = cholmod_triplet_to_sparse(t, k, &common);
    cholmod_free_triplet(&t, &common);
    if (!a) throw Error(source + ": out of memory for the covariances' system");
    cholmod_factor* l = cholmod_analyze(a, &common);
    if (l) cholmod_factorize(a, l, &common);
    cholmod_free_sparse(&a, &common);
    if (!l || common.status < CHOLMOD_OK) {
      if (l) cholmod_free_factor(&l, &common);
      throw Error(source + ": the covariances' system cannot be factored (CHOLMOD status " +
                  std::to_string(common.status) + ")");
    }
    CopyFactor(*l, diagonal, source);
    cholmod_free_factor(&l, &common);
    Invert();
  }

  // Z at (p, q), columns of the reduced system; the pair must be in the pattern.
  double operator()(int p, int q) const { return Z(inverse_perm_[p], inverse_perm_[q]); }

 private:
  void CopyFactor(const cholmod_factor& l, const std::vector<double>& diagonal, const std::string& source) {
    const int n = static_cast<int>(l.n);
    const auto* lp = static_cast<const int*>(l.p);
    const auto* li = static_cast<const int*>(l.i);
    const auto* lx = static_cast<const double*>(l.x);
    const auto* lnz = static_cast<const int*>(l.nz);
    const auto* perm = static_cast<const int*>(l.Perm);
    inverse_perm_.resize(n);
    for (int j = 0; j < n; ++j) inverse_perm_[perm[j]] = j;
    start_.assign(n + 1, 0);
    d_.resize(n);
    for (int j = 0; j < n; ++j) start_[j + 1] = start_[j] + lnz[j] - 1;
    rows_.resize(start_[n]);
    l_.resize(start_[n]);
    std::vector<std::pair<int, double>> column;
    for (int j = 0; j < n; ++j) {
      // The diagonal (D_j in an LDL' factor) comes first in each column.
      d_[j] = lx[lp[j]];
      // Singular: a pivot that is nothing against its row of the information
      // (below Ceres' min_reciprocal_condition_number: a direction nothing
      // constrains gives 1e-15 here, tiny sigmas beside loose ones 5e-13).
      if (!(d_[j] > 1e-14 * std::abs(diagonal[perm[j]]))) {
        throw Error(source + ": the covariances cannot be computed (the information is singular: a direction "
                             "that nothing constrains)");
      }
      column.clear();
      for (int e = lp[j] + 1; e < lp[j] + lnz[j]; ++e) column.emplace_back(li[e], lx[e]);
      std::sort(column.begin(), column.end());
      for (size_t e = 0; e < column.size(); ++e) {
        rows_[start_[j] + e] = column[e].first;
        l_[start_[j] + e] = column[e].second;
      }
    }
  }

  void Invert() {
    const int n = static_cast<int>(d_.size());
    z_.assign(rows_.size(), 0.0);
    z_diag_.assign(n, 0.0);
    for (int j = n - 1; j >= 0; --j) {
      const int begin = start_[j], end = start_[j + 1];
      for (int a = begin; a < end; ++a) {
        const int i = rows_[a];
        double sum = 0;
        for (int b = begin; b < end; ++b) sum += l_[b] * Z(i, rows_[b]);
        z_[a] = -sum;
      }
      double sum = 0;
      for (int a = begin; a < end; ++a) sum += l_[a] * z_[a];
      z_diag_[j] = 1 / d_[j] - sum;
    }
  }

  // Z at permuted (i, k), in the pattern.
  double Z(int i, int k) const {
    if (i == k) return z_diag_[i];
    const int column = std::min(i, k), row = std::max(i, k);
    const auto begin = rows_.begin() + start_[column], end = rows_.begin() + start_[column + 1];
    const auto it = std::lower_bound(begin, end, row);
    SEAMAP_CHECK(it != end && *it == row);
    return z_[it - rows_.begin()];
  }

  std::vector<int> start_, rows_, inverse_perm_;  // per column of L: its off-diagonal rows, ascending
  std::vector<double> l_, d_, z_, z_diag_;
};

}  // namespace

std::vector<Eigen::MatrixXd> MarginalCovariances(ceres::Problem& problem,
                                                 const std::function<bool(const double*)>& eliminated,
                                                 const std::vector<std::pair<const double*, const double*>>& wanted,
                                                 const std::string& source) {
  Columns columns;
  BlockInformation information = ReducedInformation(problem, eliminated, source, &columns);
  const auto kept = [&](const double* block) {
    const auto it = columns.index.find(block);
    return it == columns.index.end() ? -1 : it->second;
  };
  for (const auto& [x, y] : wanted) {
    const int a = kept(x), b = kept(y);
    if (a >= 0 && b >= 0) information.Touch(a, b, columns.size[std::min(a, b)], columns.size[std::max(a, b)]);
  }
  std::vector<Eigen::MatrixXd> out;
  if (columns.total == 0) {
    for (const auto& [x, y] : wanted) {
      out.push_back(Eigen::MatrixXd::Zero(problem.ParameterBlockTangentSize(x), problem.ParameterBlockTangentSize(y)));
    }
    return out;
  }
  const SelectedInverse z(information, columns.total, columns, source);
  for (const auto& [x, y] : wanted) {
    const int a = kept(x), b = kept(y);
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(problem.ParameterBlockTangentSize(x), problem.ParameterBlockTangentSize(y));
    if (a >= 0 && b >= 0) {
      for (int r = 0; r < m.rows(); ++r) {
        for (int c = 0; c < m.cols(); ++c) m(r, c) = z(columns.offset[a] + r, columns.offset[b] + c);
      }
    }
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace seamap
