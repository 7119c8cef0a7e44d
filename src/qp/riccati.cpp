#include "caravan/qp/riccati.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace caravan {

namespace {

using ConstBlock = Eigen::Block<const MatrixXd>;
using RowRange = StageSparsity::RowRange;
using ColumnBlock = StageSparsity::ColumnBlock;

// Cost of one more small product in the sparse path, in multiply-adds per row of P (tuned with
// bench/qp_bench.cpp): a row gap of g zeros in a block of width w is padded when g w is below it.
constexpr long kProductOverhead = 32;
// Diagonal blocks of W at least this wide use a triangular product (half the flops, more overhead).
constexpr int kTriangularMinWidth = 16;

// x * 0 is 0 for finite x and NaN for NaN and +-Inf; the sum is vectorized.
template <typename Derived>
bool AllFinite(const Eigen::DenseBase<Derived>& m) {
  return m.size() == 0 || (m.derived().array() * 0.0).sum() == 0.0;
}

// Columns [c0, c0 + w) and rows [r0, r0 + len) of M_k = [B_k A_k].
ConstBlock MBlock(const OcpQp& qp, int k, int c0, int w, int r0, int len) {
  const int m = qp.dims.nu[k];
  return c0 < m ? ConstBlock(qp.B[k], r0, c0, len, w) : ConstBlock(qp.A[k], r0, c0 - m, len, w);
}

// The nonzero rows of the union of `mask`, covered by ranges; gaps of g rows are padded when
// g * width <= kProductOverhead.
std::vector<RowRange> CoverRows(const std::vector<char>& mask, int width) {
  std::vector<RowRange> runs;
  const int n = static_cast<int>(mask.size());
  for (int i = 0; i < n;) {
    if (!mask[i]) {
      ++i;
      continue;
    }
    int j = i;
    while (j < n && mask[j]) ++j;
    if (!runs.empty() && static_cast<long>(i - runs.back().end) * width <= kProductOverhead) {
      runs.back().end = j;
    } else {
      runs.push_back({i, j});
    }
    i = j;
  }
  return runs;
}

long CoverCost(const std::vector<RowRange>& runs, int width) {
  long cost = 0;
  for (const RowRange& r : runs) cost += kProductOverhead + static_cast<long>(r.end - r.begin) * width;
  return cost;
}

bool ValidShape(const StageSparsity& s, int nx_next, int nu, int nx) {
  if (s.rows != nx_next || s.nu != nu || s.nx != nx) return false;
  int col = 0;
  for (const ColumnBlock& b : s.blocks) {
    if (b.begin != col || b.end <= b.begin || (b.begin < nu && b.end > nu)) return false;
    int row = 0;
    for (const RowRange& r : b.rows) {
      if (r.begin < row || r.end <= r.begin || r.end > nx_next) return false;
      row = r.end;
    }
    col = b.end;
  }
  return col == nu + nx;
}

// Blocked right-looking Cholesky of the leading m columns of the r x m panel X = [G; H'] (lower
// triangle of G read and written): G = L L', H' := H'L^{-T}. Each diagonal block is factored
// unblocked and inverted, so the panel solve and the trailing update are matrix products -- faster
// than Eigen's LLT (8-wide blocks) plus a right-hand triangular solve at these sizes. `scratch` is
// r x kBlock. Returns false when G is not positive definite (X is then partly overwritten).
template <int kBlock>
bool FactorPanelBlocked(Eigen::Ref<MatrixXd> X, MatrixXd& scratch) {
  const Eigen::Index r = X.rows(), m = X.cols();
  Eigen::Matrix<double, kBlock, kBlock> Dinv;
  for (Eigen::Index j0 = 0; j0 < m; j0 += kBlock) {
    const Eigen::Index b = std::min<Eigen::Index>(kBlock, m - j0);
    auto D = X.block(j0, j0, b, b);
    for (Eigen::Index j = 0; j < b; ++j) {
      double d = D(j, j) - D.row(j).head(j).squaredNorm();
      if (!(d > 0.0)) return false;
      d = std::sqrt(d);
      D(j, j) = d;
      for (Eigen::Index i = j + 1; i < b; ++i) {
        D(i, j) = (D(i, j) - D.row(i).head(j).dot(D.row(j).head(j))) / d;
      }
    }
    const Eigen::Index below = r - j0 - b;
    if (below == 0) break;
    Dinv.setZero();
    for (Eigen::Index j = 0; j < b; ++j) {
      Dinv(j, j) = 1.0 / D(j, j);
      for (Eigen::Index i = j + 1; i < b; ++i) {
        double s = 0.0;
        for (Eigen::Index l = j; l < i; ++l) s -= D(i, l) * Dinv(l, j);
        Dinv(i, j) = s / D(i, i);
      }
    }
    auto panel = X.block(j0 + b, j0, below, b);
    auto t = scratch.topLeftCorner(below, b);
    t.noalias() = panel * Dinv.topLeftCorner(b, b).transpose();
    panel = t;
    const Eigen::Index rest = m - j0 - b;  // trailing columns of G
    if (rest > 0) {
      const auto top = panel.topRows(rest);
      X.block(j0 + b, j0 + b, rest, rest).triangularView<Eigen::Lower>() -= top * top.transpose();
      if (below > rest) {
        X.block(j0 + b + rest, j0 + b, below - rest, rest).noalias() -=
            panel.bottomRows(below - rest) * top.transpose();
      }
    }
  }
  return true;
}

constexpr int kPanelBlockSmall = 12;  // for m <= 64 (bench/qp_bench.cpp)
constexpr int kPanelBlockLarge = 16;

bool FactorPanel(Eigen::Ref<MatrixXd> X, MatrixXd& scratch) {
  return X.cols() <= 64 ? FactorPanelBlocked<kPanelBlockSmall>(X, scratch)
                        : FactorPanelBlocked<kPanelBlockLarge>(X, scratch);
}

enum class StageCheck { kOk, kOutsidePattern, kNonFinite };

// Reads every entry of [B A] once: finite inside the pattern, exactly zero outside it. On the way,
// b_col_abs[j] (nu entries) gets the sum of |B(:, j)| inside the pattern (0 exactly when the column
// is zero, as the rest of it is then known to be).
StageCheck CheckAgainstPattern(const StageSparsity& pattern, const OcpQp& qp, int k, VectorXd& b_col_abs) {
  b_col_abs.head(pattern.nu).setZero();
  for (const ColumnBlock& blk : pattern.blocks) {
    const int w = blk.end - blk.begin;
    int row = 0;
    for (const RowRange& seg : blk.rows) {
      if (seg.begin > row &&
          MBlock(qp, k, blk.begin, w, row, seg.begin - row).cwiseAbs().sum() != 0.0) {
        return StageCheck::kOutsidePattern;
      }
      const auto inside = MBlock(qp, k, blk.begin, w, seg.begin, seg.end - seg.begin);
      if (blk.begin < pattern.nu) {
        // One pass gives both the column sums and (when they are finite) the finiteness; a
        // non-finite sum is either a NaN/Inf or an overflow of huge finite entries.
        auto sums = b_col_abs.segment(blk.begin, w);
        sums.transpose() += inside.cwiseAbs().colwise().sum();
        if (!std::isfinite(sums.sum()) && !AllFinite(inside)) return StageCheck::kNonFinite;
      } else if (!AllFinite(inside)) {
        return StageCheck::kNonFinite;
      }
      row = seg.end;
    }
    if (pattern.rows > row &&
        MBlock(qp, k, blk.begin, w, row, pattern.rows - row).cwiseAbs().sum() != 0.0) {
      return StageCheck::kOutsidePattern;
    }
  }
  return StageCheck::kOk;
}

}  // namespace

StageSparsity DenseStageSparsity(int nx_next, int nu, int nx) {
  StageSparsity s;
  s.rows = nx_next;
  s.nu = nu;
  s.nx = nx;
  std::vector<RowRange> all;
  if (nx_next > 0) all.push_back({0, nx_next});
  if (nu > 0) s.blocks.push_back({0, nu, all});
  if (nx > 0) s.blocks.push_back({nu, nu + nx, all});
  return s;
}

StageSparsity AnalyzeStageSparsity(const MatrixXd& B, const MatrixXd& A) {
  const int rows = static_cast<int>(A.rows());
  const int nu = static_cast<int>(B.cols());
  const int nx = static_cast<int>(A.cols());
  StageSparsity s;
  s.rows = rows;
  s.nu = nu;
  s.nx = nx;
  if (B.rows() != A.rows()) return DenseStageSparsity(rows, nu, nx);
  auto column_mask = [&](int c) {
    std::vector<char> mask(rows, 0);
    for (int i = 0; i < rows; ++i) mask[i] = (c < nu ? B(i, c) : A(i, c - nu)) != 0.0;
    return mask;
  };
  auto close = [&](int begin, int end, const std::vector<char>& mask) {
    s.blocks.push_back({begin, end, CoverRows(mask, end - begin)});
  };
  std::vector<char> mask;
  int begin = 0;
  for (int c = 0; c < nu + nx; ++c) {
    std::vector<char> col = column_mask(c);
    if (c == begin) {
      mask = col;
      continue;
    }
    const int w = c - begin;
    std::vector<char> merged = mask;
    for (int i = 0; i < rows; ++i) merged[i] = merged[i] || col[i];
    const bool boundary = c == nu;  // no block straddles B|A
    if (!boundary && CoverCost(CoverRows(merged, w + 1), w + 1) <=
                         CoverCost(CoverRows(mask, w), w) + CoverCost(CoverRows(col, 1), 1)) {
      mask = std::move(merged);
    } else {
      close(begin, c, mask);
      begin = c;
      mask = std::move(col);
    }
  }
  if (nu + nx > begin) close(begin, nu + nx, mask);
  return s;
}

bool SparsityCovers(const StageSparsity& pattern, const MatrixXd& B, const MatrixXd& A) {
  if (B.rows() != A.rows() ||
      !ValidShape(pattern, static_cast<int>(A.rows()), static_cast<int>(B.cols()),
                  static_cast<int>(A.cols()))) {
    return false;
  }
  for (const ColumnBlock& blk : pattern.blocks) {
    for (int c = blk.begin; c < blk.end; ++c) {
      int row = 0;
      auto zero = [&](int r0, int r1) {
        for (int i = r0; i < r1; ++i) {
          if ((c < pattern.nu ? B(i, c) : A(i, c - pattern.nu)) != 0.0) return false;
        }
        return true;
      };
      for (const RowRange& seg : blk.rows) {
        if (!zero(row, seg.begin)) return false;
        row = seg.end;
      }
      if (!zero(row, pattern.rows)) return false;
    }
  }
  return true;
}

void RiccatiSolver::Setup(const OcpQpDims& dims) {
  dims_ = dims;
  const int N = dims.horizon();
  W_.clear();
  p_.clear();
  kff_.clear();
  pattern_.clear();
  dense_.clear();
  used_dense_.clear();
  coupled_.clear();
  compact_col_.clear();
  num_coupled_.clear();
  delta_.clear();
  if (!dims.IsValid()) return;
  W_.resize(N);
  p_.resize(N + 1);
  kff_.resize(N);
  coupled_.resize(N);
  compact_col_.resize(N);
  num_coupled_.assign(N, 0);
  delta_.assign(N, 0.0);
  Eigen::Index pm_size = 0, nx_max = 0, nz_max = 0, nu_max = 0;
  for (int k = 0; k < N; ++k) {
    const int m = dims.nu[k], n = dims.nx[k], n1 = dims.nx[k + 1];
    W_[k].setZero(m + n, m + n);
    kff_[k].setZero(m);
    coupled_[k].setZero(m);
    compact_col_[k].setZero(m + 1);
    pm_size = std::max<Eigen::Index>(pm_size, Eigen::Index{n1} * (m + n));
    nx_max = std::max<Eigen::Index>(nx_max, n1);
    nz_max = std::max<Eigen::Index>(nz_max, m + n);
    nu_max = std::max<Eigen::Index>(nu_max, m);
    dense_.push_back(DenseStageSparsity(n1, m, n));
  }
  for (int k = 0; k <= N; ++k) p_[k].setZero(dims.nx[k]);
  PN_.setZero(dims.nx[N], dims.nx[N]);
  PM_.setZero(pm_size);
  Pb_.setZero(nx_max);
  gz_.setZero(nz_max);
  panel_scratch_.setZero(nz_max, std::max(kPanelBlockSmall, kPanelBlockLarge));
  Bc_.setZero(nx_max, nu_max);
  uc_.setZero(nu_max);
  b_col_abs_.setZero(nu_max);
  s_row_abs_.setZero(nu_max);
  r_off_abs_.setZero(nu_max);
  pattern_ = dense_;
  used_dense_.assign(N, 0);
}

bool RiccatiSolver::SetSparsity(const OcpQp& structure) {
  if (!dims_.IsValid() || structure.dims != dims_ || !CheckSizes(structure)) return false;
  std::vector<StageSparsity> patterns;
  for (int k = 0; k < dims_.horizon(); ++k) {
    patterns.push_back(AnalyzeStageSparsity(structure.B[k], structure.A[k]));
  }
  return SetSparsity(patterns);
}

bool RiccatiSolver::SetSparsity(const std::vector<StageSparsity>& patterns) {
  const int N = dims_.horizon();
  if (!dims_.IsValid() || static_cast<int>(patterns.size()) != N) return false;
  for (int k = 0; k < N; ++k) {
    if (!ValidShape(patterns[k], dims_.nx[k + 1], dims_.nu[k], dims_.nx[k])) return false;
  }
  pattern_ = patterns;
  return true;
}

void RiccatiSolver::ClearSparsity() { pattern_ = dense_; }

int RiccatiSolver::CompactColumn(int k, int c) const {
  const int m = dims_.nu[k];
  return c <= m ? compact_col_[k][c] : c - m + num_coupled_[k];
}

ConstBlock RiccatiSolver::CompactBlock(const OcpQp& qp, int k, int c0, int w, int r0, int len) const {
  const int mc = num_coupled_[k];
  if (c0 >= mc) return ConstBlock(qp.A[k], r0, c0 - mc, len, w);
  return mc < dims_.nu[k] ? ConstBlock(Bc_, r0, c0, len, w) : ConstBlock(qp.B[k], r0, c0, len, w);
}

void RiccatiSolver::ClassifyInputs(const OcpQp& qp, int k) {
  const int m = dims_.nu[k], n = dims_.nx[k];
  Eigen::VectorXi& coupled = coupled_[k];
  Eigen::VectorXi& col = compact_col_[k];
  int mc = 0;
  if (settings_.eliminate_decoupled_inputs && m > 0) {
    // |S(j, :)| summed (S is column-major: accumulate column by column) and the off-diagonal
    // |R(j, :)| + |R(:, j)| over both triangles. A NaN makes a sum NaN, hence nonzero: such an input
    // stays coupled and the finiteness check of the factored data sees it.
    const MatrixXd& S = qp.S[k];
    const MatrixXd& R = qp.R[k];
    auto s_row = s_row_abs_.head(m);
    auto r_off = r_off_abs_.head(m);
    s_row.setZero();
    for (int x = 0; x < n; ++x) s_row += S.col(x).cwiseAbs();
    r_off.setZero();
    for (int j = 0; j < m; ++j) {
      const auto above = R.col(j).head(j).cwiseAbs();
      const auto below = R.col(j).tail(m - j - 1).cwiseAbs();
      r_off(j) += above.sum() + below.sum();
      r_off.head(j) += above;
      r_off.tail(m - j - 1) += below;
    }
    for (int j = 0; j < m; ++j) {
      col(j) = mc;
      const double rjj = R(j, j);
      const bool decoupled = b_col_abs_(j) == 0.0 && s_row(j) == 0.0 && r_off(j) == 0.0 && rjj > 0.0 &&
                             rjj < std::numeric_limits<double>::infinity();
      if (!decoupled) coupled(mc++) = j;
    }
  } else {
    for (int j = 0; j < m; ++j) col(j) = coupled(j) = j;
    mc = m;
  }
  col(m) = mc;
  num_coupled_[k] = mc;
  last_decoupled_inputs_ += m - mc;
}

void RiccatiSolver::LoadInputHessian(const OcpQp& qp, int k) {
  const int m = dims_.nu[k], n = dims_.nx[k], mc = num_coupled_[k];
  MatrixXd& W = W_[k];
  if (mc == m) {
    W.topLeftCorner(m, m) = qp.R[k];
    W.block(m, 0, n, m) = qp.S[k].transpose();
    return;
  }
  const auto idx = coupled_[k].head(mc);
  W.topLeftCorner(mc, mc) = qp.R[k](idx, idx);
  W.block(mc, 0, n, mc) = qp.S[k](idx, Eigen::all).transpose();
}

void RiccatiSolver::AccumulateBlockRow(const OcpQp& qp, int k, int c0, int w,
                                       const std::vector<RowRange>& rows, int col_end, bool diagonal) {
  const int n = dims_.nx[k], n1 = dims_.nx[k + 1], mc = num_coupled_[k];
  MatrixXd& W = W_[k];  // compact indices: W_[k]'s leading (mc + n) x (mc + n) corner
  const Eigen::Map<const MatrixXd> PM(PM_.data(), n1, mc + n);
  for (const RowRange& seg : rows) {
    const int len = seg.end - seg.begin;
    const auto Mt = CompactBlock(qp, k, c0, w, seg.begin, len).transpose();
    if (col_end > 0) {
      W.block(c0, 0, w, col_end).noalias() += Mt * PM.block(seg.begin, 0, len, col_end);
    }
    if (diagonal) {
      auto dst = W.block(c0, c0, w, w);
      if (w >= kTriangularMinWidth) {
        dst.triangularView<Eigen::Lower>() += Mt * PM.block(seg.begin, c0, len, w);
      } else {
        dst.noalias() += Mt * PM.block(seg.begin, c0, len, w);
      }
    }
  }
}

QpStatus RiccatiSolver::BackwardStage(const OcpQp& qp, int k, const StageSparsity& pattern) {
  const int N = dims_.horizon();
  const int m = dims_.nu[k], n = dims_.nx[k], n1 = dims_.nx[k + 1];
  const int mc = num_coupled_[k];  // the factorization sees only the coupled inputs
  const bool first = k == 0;       // stage 0 needs only G, H and g_u (x_0 is fixed)
  auto W = W_[k].topLeftCorner(mc + n, mc + n);
  const int mc1 = k + 1 < N ? num_coupled_[k + 1] : 0;
  const auto P1 = k + 1 == N ? PN_.topLeftCorner(n1, n1) : W_[k + 1].block(mc1, mc1, n1, n1);
  const VectorXd& p1 = k + 1 == N ? qp.q[N] : p_[k + 1];
  Eigen::Map<MatrixXd> PM(PM_.data(), n1, mc + n);

  // The coupled columns of B, in order, in one matrix (contiguous runs copied as blocks).
  if (mc < m) {
    const Eigen::VectorXi& col = compact_col_[k];
    for (int j = 0; j < m;) {
      if (col(j + 1) == col(j)) {
        ++j;
        continue;
      }
      int end = j + 1;
      while (end < m && col(end + 1) > col(end)) ++end;
      Bc_.block(0, col(j), n1, end - j) = qp.B[k].middleCols(j, end - j);
      j = end;
    }
  }

  // W = [R S; S' Q] + M'PM over the coupled inputs, lower triangle. The finiteness check reads the
  // copies while they are in the cache: [R; S'] of the coupled inputs and Q (stage 0: Q_0 itself,
  // whose block of W stays zero); the decoupled inputs' S rows and R off-diagonals are exactly
  // zero and their R_jj finite (ClassifyInputs).
  LoadInputHessian(qp, k);
  if (!first) W.bottomRightCorner(n, n) = qp.Q[k];
  if (!AllFinite(W.leftCols(mc)) || !(first ? AllFinite(qp.Q[0]) : AllFinite(W.bottomRightCorner(n, n))) ||
      !AllFinite(qp.q[k]) || !AllFinite(qp.r[k]) || !AllFinite(qp.b[k])) {
    return QpStatus::kNonFinite;
  }
  for (const ColumnBlock& blk : pattern.blocks) {
    if (first && blk.begin >= m) break;  // P A is not needed at stage 0
    const int c0 = CompactColumn(k, blk.begin), w = CompactColumn(k, blk.end) - c0;
    if (w == 0) continue;
    auto dst = PM.middleCols(c0, w);
    if (blk.rows.empty()) dst.setZero();
    for (std::size_t i = 0; i < blk.rows.size(); ++i) {
      const RowRange& seg = blk.rows[i];
      const int len = seg.end - seg.begin;
      const auto rhs = CompactBlock(qp, k, c0, w, seg.begin, len);
      if (i == 0) {
        dst.noalias() = P1.middleCols(seg.begin, len) * rhs;
      } else {
        dst.noalias() += P1.middleCols(seg.begin, len) * rhs;
      }
    }
  }
  // W += M'PM; inputs_only (stage 0, and the rebuild after a failed factorization): [G; H'] only.
  auto accumulate = [&](bool inputs_only) {
    for (const ColumnBlock& blk : pattern.blocks) {
      const int c0 = CompactColumn(k, blk.begin), w = CompactColumn(k, blk.end) - c0;
      if (w == 0) continue;
      if (blk.begin < m || !inputs_only) {
        AccumulateBlockRow(qp, k, c0, w, blk.rows, c0, true);
      } else {
        AccumulateBlockRow(qp, k, c0, w, blk.rows, mc, false);  // only H'
      }
    }
  };
  accumulate(first);

  // G = L L' and V = H'L^{-T} in one blocked sweep over W's first mc columns (stage 0: G only),
  // regularized with delta I when G is not positive definite; then P_k = Q + A'PA - V V'.
  double delta = 0.0;
  const int panel_rows = first ? mc : mc + n;
  while (mc > 0 && !FactorPanel(W.topLeftCorner(panel_rows, mc), panel_scratch_)) {
    delta = delta == 0.0 ? settings_.initial_regularization : 10.0 * delta;
    if (!(delta > 0.0) || delta > settings_.max_regularization * (1.0 + 1e-12)) {
      return QpStatus::kNotPositiveDefinite;
    }
    // Rebuild the columns the failed sweep touched: [R; S'] + M'PM(:, 0:mc), then G += delta I.
    LoadInputHessian(qp, k);
    accumulate(true);
    W.topLeftCorner(mc, mc).diagonal().array() += delta;
  }
  delta_[k] = delta;
  last_regularization_ = std::max(last_regularization_, delta);
  const auto L = W.topLeftCorner(mc, mc).triangularView<Eigen::Lower>();
  auto V = W.bottomLeftCorner(n, mc);
  auto P = W.bottomRightCorner(n, n);
  if (!first && mc > 0) P.selfadjointView<Eigen::Lower>().rankUpdate(V, -1.0);
  if (!first) {
    for (int j = 1; j < n; ++j) P.col(j).head(j) = P.row(j).head(j).transpose();
  }

  // Pb = P b + p;  gz = [r; q] + M'Pb;  l = L^{-1} g_u;  p_k = g_x - V l.
  auto Pb = Pb_.head(n1);
  Pb.noalias() = P1 * qp.b[k];
  Pb += p1;
  if (mc == m) {
    gz_.head(m) = qp.r[k];
  } else {
    gz_.head(mc) = qp.r[k](coupled_[k].head(mc));
  }
  if (!first) gz_.segment(mc, n) = qp.q[k];
  for (const ColumnBlock& blk : pattern.blocks) {
    if (first && blk.begin >= m) break;
    const int c0 = CompactColumn(k, blk.begin), w = CompactColumn(k, blk.end) - c0;
    if (w == 0) continue;
    for (const RowRange& seg : blk.rows) {
      const int len = seg.end - seg.begin;
      gz_.segment(c0, w).noalias() +=
          CompactBlock(qp, k, c0, w, seg.begin, len).transpose() * Pb.segment(seg.begin, len);
    }
  }
  auto l = kff_[k].head(mc);
  l = gz_.head(mc);
  if (!first) {
    if (mc > 0) L.solveInPlace(l);
    p_[k] = gz_.segment(mc, n);
    if (mc > 0) p_[k].noalias() -= V * l;
  }
  return delta > 0.0 ? QpStatus::kRegularized : QpStatus::kSuccess;
}

QpStatus RiccatiSolver::Solve(const OcpQp& qp, OcpQpSolution& sol) {
  last_regularization_ = 0.0;
  last_dense_fallbacks_ = 0;
  last_decoupled_inputs_ = 0;
  if (!dims_.IsValid() || qp.dims != dims_ || !CheckSizes(qp)) return QpStatus::kSizeMismatch;
  if (!sol.HasDims(dims_)) sol.Resize(dims_);
  const int N = dims_.horizon();

  if (!AllFinite(qp.Q[N]) || !AllFinite(qp.q[N]) || !AllFinite(qp.x0)) return QpStatus::kNonFinite;
  // P_N = Q_N from its lower triangle, like every other consumer.
  PN_.triangularView<Eigen::Lower>() = qp.Q[N];
  PN_.triangularView<Eigen::StrictlyUpper>() = qp.Q[N].transpose();

  bool regularized = false;
  for (int k = N - 1; k >= 0; --k) {
    // Check the stage's data right before it is used, while it is on its way into the cache.
    const StageSparsity* pattern = &pattern_[k];
    StageCheck check = CheckAgainstPattern(*pattern, qp, k, b_col_abs_);
    if (check == StageCheck::kOutsidePattern) {
      ++last_dense_fallbacks_;
      pattern = &dense_[k];
      check = CheckAgainstPattern(*pattern, qp, k, b_col_abs_);
    }
    if (check != StageCheck::kOk) return QpStatus::kNonFinite;
    ClassifyInputs(qp, k);
    const QpStatus status = BackwardStage(qp, k, *pattern);
    if (!Succeeded(status)) return status;
    regularized = regularized || status == QpStatus::kRegularized;
    // Remember which products stage k used, for the forward pass.
    used_dense_[k] = pattern != &pattern_[k];
  }

  // Forward roll-out; for k >= 1 one product [V P_k]'x_k = [V'x_k; P_k x_k] gives both the
  // feedback and the costate lam_k = P_k x_k + p_k.
  sol.x[0] = qp.x0;
  for (int k = 0; k < N; ++k) {
    const int m = dims_.nu[k], n = dims_.nx[k], mc = num_coupled_[k];
    const auto W = W_[k].topLeftCorner(mc + n, mc + n);
    const VectorXd& x = sol.x[k];
    VectorXd& u = sol.u[k];
    const VectorXd& u_const = u;
    if (k == 0) {
      gz_.head(mc).noalias() = W.bottomLeftCorner(n, mc).transpose() * x;  // H x_0
    } else {
      gz_.head(mc + n).noalias() = W.bottomRows(n).transpose() * x;
      sol.lam[k] = gz_.segment(mc, n) + p_[k];
    }
    // u_c = -L^{-T}(V'x + l) (stage 0: -G^{-1}(H x_0 + g_u)), straight into u when all are coupled.
    auto uc = mc == m ? u.head(m) : uc_.head(mc);
    if (mc > 0) {
      uc = gz_.head(mc) + kff_[k].head(mc);
      if (k == 0) W.topLeftCorner(mc, mc).triangularView<Eigen::Lower>().solveInPlace(uc);
      W.topLeftCorner(mc, mc).transpose().triangularView<Eigen::Upper>().solveInPlace(uc);
      uc = -uc;
    }
    if (mc < m) {
      const Eigen::VectorXi& col = compact_col_[k];
      const MatrixXd& R = qp.R[k];
      const VectorXd& r = qp.r[k];
      for (int j = 0; j < m; ++j) {
        // A decoupled input's stationarity (R_jj + delta) u_j + r_j = 0: zero B column and S row.
        u(j) = col(j + 1) > col(j) ? uc_(col(j)) : -r(j) / (R(j, j) + delta_[k]);
      }
    }
    VectorXd& x_next = sol.x[k + 1];
    x_next = qp.b[k];
    const StageSparsity& pattern = used_dense_[k] ? dense_[k] : pattern_[k];
    for (const ColumnBlock& blk : pattern.blocks) {
      const int w = blk.end - blk.begin;
      const auto z = blk.begin < m ? u_const.segment(blk.begin, w) : x.segment(blk.begin - m, w);
      for (const RowRange& seg : blk.rows) {
        const int len = seg.end - seg.begin;
        x_next.segment(seg.begin, len).noalias() += MBlock(qp, k, blk.begin, w, seg.begin, len) * z;
      }
    }
  }

  // lam_N = P_N x_N + q_N; lam_0 from the stationarity in x_0 (stage 0 has no P_0).
  sol.lam[N].noalias() = PN_ * sol.x[N];
  sol.lam[N] += qp.q[N];
  if (N > 0) {
    sol.lam[0].noalias() = qp.Q[0].selfadjointView<Eigen::Lower>() * sol.x[0];
    sol.lam[0].noalias() += qp.S[0].transpose() * sol.u[0];
    sol.lam[0].noalias() += qp.A[0].transpose() * sol.lam[1];
    sol.lam[0] += qp.q[0];
  }

  for (int k = 0; k <= N; ++k) {
    if (!AllFinite(sol.x[k]) || !AllFinite(sol.lam[k]) || (k < N && !AllFinite(sol.u[k]))) {
      return QpStatus::kNonFinite;
    }
  }
  return regularized ? QpStatus::kRegularized : QpStatus::kSuccess;
}

}  // namespace caravan
