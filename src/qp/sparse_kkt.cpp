#include "caravan/qp/sparse_kkt.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

namespace caravan {

namespace {

using Triplet = Eigen::Triplet<double>;
using SparseMatrixD = Eigen::SparseMatrix<double>;

// Adds the symmetric block with lower triangle `lower` at (offset, offset), both triangles.
void AddSymmetricBlock(const MatrixXd& lower, int offset, std::vector<Triplet>& out) {
  for (int j = 0; j < lower.cols(); ++j) {
    for (int i = j; i < lower.rows(); ++i) {
      const double v = lower(i, j);
      if (v == 0.0) continue;
      out.emplace_back(offset + i, offset + j, v);
      if (i != j) out.emplace_back(offset + j, offset + i, v);
    }
  }
}

// Adds `block` at (row, col) (and its transpose at (col, row) when `mirror`).
void AddBlock(const MatrixXd& block, int row, int col, bool mirror, std::vector<Triplet>& out) {
  for (int j = 0; j < block.cols(); ++j) {
    for (int i = 0; i < block.rows(); ++i) {
      const double v = block(i, j);
      if (v == 0.0) continue;
      out.emplace_back(row + i, col + j, v);
      if (mirror) out.emplace_back(col + j, row + i, v);
    }
  }
}

bool AllDataFinite(const OcpQp& qp) {
  for (const auto* blocks : {&qp.A, &qp.B, &qp.Q, &qp.S, &qp.R}) {
    for (const MatrixXd& m : *blocks) {
      if (!m.allFinite()) return false;
    }
  }
  for (const auto* blocks : {&qp.b, &qp.q, &qp.r}) {
    for (const VectorXd& v : *blocks) {
      if (!v.allFinite()) return false;
    }
  }
  return qp.x0.allFinite();
}

// Writes `text` to `path`, every step checked (open, write, flush, sync, close): "" or "cannot write
// <path>: <strerror>", the run folder's message for a failed write (io/run_writer.cpp).
std::string WriteFileChecked(const std::string& path, const std::string& text) {
  int err = 0;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) {
    err = errno;
  } else {
    if (std::fwrite(text.data(), 1, text.size(), f) != text.size() || std::fflush(f) != 0) err = errno;
    // fsync: some filesystems report a full disk only at write-back; a device or a pipe cannot be synced.
    if (err == 0 && ::fsync(fileno(f)) != 0 && errno != EINVAL && errno != EROFS && errno != ENOTSUP) err = errno;
    if (std::fclose(f) != 0 && err == 0) err = errno;
  }
  if (err == 0) return "";
  std::string message = "cannot write ";
  message.append(path).append(": ").append(std::strerror(err));
  return message;
}

std::string WriteCoordinate(const SparseMatrixD& m, const std::string& path) {
  std::ostringstream out;
  out.precision(std::numeric_limits<double>::max_digits10);
  out << "%%MatrixMarket matrix coordinate real general\n"
      << m.rows() << ' ' << m.cols() << ' ' << m.nonZeros() << '\n';
  for (int j = 0; j < m.outerSize(); ++j) {
    for (SparseMatrixD::InnerIterator it(m, j); it; ++it) {
      out << it.row() + 1 << ' ' << it.col() + 1 << ' ' << it.value() << '\n';
    }
  }
  return WriteFileChecked(path, out.str());
}

std::string WriteArray(const VectorXd& v, const std::string& path) {
  std::ostringstream out;
  out.precision(std::numeric_limits<double>::max_digits10);
  out << "%%MatrixMarket matrix array real general\n" << v.size() << " 1\n";
  for (Eigen::Index i = 0; i < v.size(); ++i) out << v[i] << '\n';
  return WriteFileChecked(path, out.str());
}

// A Matrix Market file as ExportQpMatrixMarket writes it: real general, coordinate or array.
struct MatrixMarketFile {
  long rows = 0;
  long cols = 0;
  std::vector<Triplet> entries;  ///< coordinate: 0-based
  std::vector<double> values;    ///< array: column-major
};

std::string ReadMatrixMarket(const std::string& path, bool coordinate, MatrixMarketFile& out) {
  std::ifstream in(path);
  if (!in) return "cannot open " + path;
  std::string line;
  const char* header = coordinate ? "%%MatrixMarket matrix coordinate real general"
                                  : "%%MatrixMarket matrix array real general";
  if (!std::getline(in, line) || line.rfind(header, 0) != 0) {
    std::string message = path;
    message.append(": the first line is not '").append(header).append("'");
    return message;
  }
  while (std::getline(in, line) && (line.empty() || line[0] == '%')) {
  }
  std::istringstream size_line(line);
  long nnz = 0;
  size_line >> out.rows >> out.cols;
  if (coordinate) size_line >> nnz;
  if (!size_line || out.rows < 0 || out.cols < 0 || nnz < 0) return path + ": bad size line";
  if (coordinate) {
    out.entries.reserve(static_cast<std::size_t>(nnz));
    for (long n = 0; n < nnz; ++n) {
      long i = 0, j = 0;
      double v = 0.0;
      if (!(in >> i >> j >> v)) return path + ": fewer entries than the size line says";
      if (i < 1 || i > out.rows || j < 1 || j > out.cols) return path + ": an entry is outside the matrix";
      out.entries.emplace_back(static_cast<int>(i - 1), static_cast<int>(j - 1), v);
    }
  } else {
    out.values.resize(static_cast<std::size_t>(out.rows * out.cols));
    for (double& v : out.values) {
      if (!(in >> v)) return path + ": fewer values than the size line says";
    }
  }
  return "";
}

}  // namespace

std::string ImportQpMatrixMarket(const std::string& prefix, OcpQp& qp) {
  OcpQpDims dims;
  {
    const std::string path = prefix + ".json";
    std::ifstream in(path);
    if (!in) return "cannot open " + path;
    const nlohmann::json meta = nlohmann::json::parse(in, nullptr, false);
    if (meta.is_discarded() || !meta.is_object()) return path + ": not JSON";
    try {
      dims.nx = meta.at("nx").get<std::vector<int>>();
      dims.nu = meta.at("nu").get<std::vector<int>>();
    } catch (const nlohmann::json::exception&) {
      return path + ": needs integer arrays nx and nu";
    }
    if (!dims.IsValid()) return path + ": nx needs N+1 and nu N non-negative entries";
  }
  const int N = dims.horizon();
  // Owner of every variable of z = [x_0, u_0, x_1, ..., x_N]: stage, x or u, index in the block.
  struct Owner {
    int stage;
    bool is_u;
    int index;
  };
  std::vector<Owner> owner;
  std::vector<int> row_stage;  // E row -> k of the equality that defines x_k
  std::vector<int> x_offset(N + 1), u_offset(N), row_offset(N + 1);
  for (int k = 0; k <= N; ++k) {
    x_offset[k] = static_cast<int>(owner.size());
    for (int i = 0; i < dims.nx[k]; ++i) owner.push_back({k, false, i});
    if (k < N) {
      u_offset[k] = static_cast<int>(owner.size());
      for (int i = 0; i < dims.nu[k]; ++i) owner.push_back({k, true, i});
    }
    row_offset[k] = static_cast<int>(row_stage.size());
    row_stage.insert(row_stage.end(), static_cast<std::size_t>(dims.nx[k]), k);
  }
  const long nz = static_cast<long>(owner.size()), neq = static_cast<long>(row_stage.size());
  MatrixMarketFile H, g, E, e;
  for (const std::string& error : {ReadMatrixMarket(prefix + "_H.mtx", true, H),
                                   ReadMatrixMarket(prefix + "_g.mtx", false, g),
                                   ReadMatrixMarket(prefix + "_E.mtx", true, E),
                                   ReadMatrixMarket(prefix + "_e.mtx", false, e)}) {
    if (!error.empty()) return error;
  }
  if (H.rows != nz || H.cols != nz || g.rows != nz || g.cols != 1 || E.rows != neq || E.cols != nz ||
      e.rows != neq || e.cols != 1) {
    return prefix + ": the .mtx sizes do not match the stage dims of " + prefix + ".json";
  }
  qp.Resize(dims);
  for (const Triplet& t : H.entries) {
    if (t.row() < t.col()) continue;  // the lower triangle holds everything
    const Owner& i = owner[static_cast<std::size_t>(t.row())];
    const Owner& j = owner[static_cast<std::size_t>(t.col())];
    if (i.stage != j.stage) return prefix + "_H.mtx: an entry couples two stages";
    if (!i.is_u && !j.is_u) {
      qp.Q[i.stage](i.index, j.index) = t.value();
    } else if (i.is_u && j.is_u) {
      qp.R[i.stage](i.index, j.index) = t.value();
    } else {
      qp.S[i.stage](i.index, j.index) = t.value();  // i is u_k, j is x_k (u_k follows x_k in z)
    }
  }
  for (long z = 0; z < nz; ++z) {
    const Owner& o = owner[static_cast<std::size_t>(z)];
    (o.is_u ? qp.r[o.stage] : qp.q[o.stage])(o.index) = g.values[static_cast<std::size_t>(z)];
  }
  for (const Triplet& t : E.entries) {
    const int k = row_stage[static_cast<std::size_t>(t.row())];  // the row defines x_k
    const int i = t.row() - row_offset[k];
    const Owner& j = owner[static_cast<std::size_t>(t.col())];
    if (j.stage == k && !j.is_u) {
      if (j.index != i || t.value() != -1.0) return prefix + "_E.mtx: the x_k block of x_k's row is not -I";
    } else if (j.stage == k - 1) {
      (j.is_u ? qp.B[k - 1] : qp.A[k - 1])(i, j.index) = t.value();
    } else {
      return prefix + "_E.mtx: an entry outside the stage-wise pattern";
    }
  }
  for (long r = 0; r < neq; ++r) {
    const int k = row_stage[static_cast<std::size_t>(r)];
    const double v = -e.values[static_cast<std::size_t>(r)];  // e = [-x0; -b_0; ...]
    (k == 0 ? qp.x0 : qp.b[k - 1])(r - row_offset[k]) = v;
  }
  return "";
}

void BuildSparseQp(const OcpQp& qp, SparseQp& out) {
  const OcpQpDims& d = qp.dims;
  const int N = d.horizon();
  out.x_offset.assign(N + 1, 0);
  out.u_offset.assign(N, 0);
  out.row_offset.assign(N + 1, 0);
  int nz = 0;
  for (int k = 0; k <= N; ++k) {
    out.x_offset[k] = nz;
    nz += d.nx[k];
    if (k < N) {
      out.u_offset[k] = nz;
      nz += d.nu[k];
    }
  }
  int neq = 0;
  for (int k = 0; k <= N; ++k) {
    out.row_offset[k] = neq;
    neq += d.nx[k];
  }

  std::vector<Triplet> h, e;
  out.g.resize(nz);
  out.e.resize(neq);
  for (int k = 0; k <= N; ++k) {
    const int xo = out.x_offset[k];
    AddSymmetricBlock(qp.Q[k], xo, h);
    out.g.segment(xo, d.nx[k]) = qp.q[k];
    if (k < N) {
      const int uo = out.u_offset[k];
      AddSymmetricBlock(qp.R[k], uo, h);
      AddBlock(qp.S[k], uo, xo, true, h);
      out.g.segment(uo, d.nu[k]) = qp.r[k];
    }
  }
  // -x_0 = -x0
  for (int i = 0; i < d.nx[0]; ++i) e.emplace_back(i, out.x_offset[0] + i, -1.0);
  out.e.head(d.nx[0]) = -qp.x0;
  // A_k x_k + B_k u_k - x_{k+1} = -b_k
  for (int k = 0; k < N; ++k) {
    const int row = out.row_offset[k + 1];
    AddBlock(qp.A[k], row, out.x_offset[k], false, e);
    AddBlock(qp.B[k], row, out.u_offset[k], false, e);
    for (int i = 0; i < d.nx[k + 1]; ++i) e.emplace_back(row + i, out.x_offset[k + 1] + i, -1.0);
    out.e.segment(row, d.nx[k + 1]) = -qp.b[k];
  }
  out.H.resize(nz, nz);
  out.H.setFromTriplets(h.begin(), h.end());
  out.E.resize(neq, nz);
  out.E.setFromTriplets(e.begin(), e.end());
}

std::string ExportQpMatrixMarket(const OcpQp& qp, const std::string& prefix) {
  std::string message;
  if (!CheckSizes(qp, &message)) return "size mismatch: " + message;
  SparseQp sparse;
  BuildSparseQp(qp, sparse);
  for (const std::string& error :
       {WriteCoordinate(sparse.H, prefix + "_H.mtx"), WriteArray(sparse.g, prefix + "_g.mtx"),
        WriteCoordinate(sparse.E, prefix + "_E.mtx"), WriteArray(sparse.e, prefix + "_e.mtx")}) {
    if (!error.empty()) return error;
  }
  nlohmann::json meta;
  meta["horizon"] = qp.dims.horizon();
  meta["nx"] = qp.dims.nx;
  meta["nu"] = qp.dims.nu;
  meta["num_variables"] = sparse.H.rows();
  meta["num_constraints"] = sparse.E.rows();
  meta["variable_order"] = "x0,u0,x1,u1,...,xN";
  meta["x_offset"] = sparse.x_offset;
  meta["u_offset"] = sparse.u_offset;
  meta["constraint_order"] = "x0 = x0_meas, then dynamics k=0..N-1";
  meta["constraint_rows"] = "-x_0 = -x0_meas; A_k x_k + B_k u_k - x_{k+1} = -b_k";
  meta["row_offset"] = sparse.row_offset;
  meta["objective"] = "1/2 z'Hz + g'z, s.t. E z = e; H stores both triangles";
  meta["multiplier_convention"] = "H z + g + E'y = 0; y[row_offset[k]..] is lam_k";
  meta["files"] = {{"H", prefix + "_H.mtx"}, {"g", prefix + "_g.mtx"}, {"E", prefix + "_E.mtx"},
                   {"e", prefix + "_e.mtx"}};
  return WriteFileChecked(prefix + ".json", meta.dump(2) + "\n");
}

void SparseKktSolver::Setup(const OcpQpDims& dims) {
  dims_ = dims;
  analyzed_ = false;
  kkt_.resize(0, 0);
  if (!dims.IsValid()) return;
  const int N = dims.horizon();
  x_offset_.assign(N + 1, 0);
  u_offset_.assign(N, 0);
  row_offset_.assign(N + 1, 0);
  int nz = 0, neq = 0;
  for (int k = 0; k <= N; ++k) {
    x_offset_[k] = nz;
    nz += dims.nx[k];
    if (k < N) {
      u_offset_[k] = nz;
      nz += dims.nu[k];
    }
    row_offset_[k] = neq;
    neq += dims.nx[k];
  }
  num_z_ = nz;
  num_eq_ = neq;
  FillKkt(nullptr);
  rhs_.setZero(nz + neq);
  w_.setZero(nz + neq);
  residual_.setZero(nz + neq);
  candidate_.setZero(nz + neq);
}

void SparseKktSolver::FillKkt(const OcpQp* qp) {
  const int N = dims_.horizon();
  const int size = num_z_ + num_eq_;
  const double rho = settings_.primal_regularization, delta = settings_.dual_regularization;
  const bool layout = qp == nullptr;
  if (layout) {
    // Count the entries of each column of the lower triangle.
    Eigen::VectorXi count = Eigen::VectorXi::Ones(size);  // the diagonal
    for (int k = 0; k <= N; ++k) {
      const int nx = dims_.nx[k], nu = k < N ? dims_.nu[k] : 0, nx1 = k < N ? dims_.nx[k + 1] : 0;
      for (int i = 0; i < nx; ++i) count[x_offset_[k] + i] += (nx - 1 - i) + nu + 1 + nx1;
      for (int i = 0; i < nu; ++i) count[u_offset_[k] + i] += (nu - 1 - i) + nx1;
    }
    kkt_.resize(size, size);
    kkt_.reserve(count);
  }
  // Column by column, rows ascending: H's lower triangle, then E (rows n_z + ...), then -delta I.
  double* values = layout ? nullptr : kkt_.valuePtr();
  Eigen::Index next = 0;
  auto emit = [&](int row, int col, double value) {
    if (layout) {
      kkt_.insert(row, col) = 1.0;
    } else {
      values[next++] = value;
    }
  };
  for (int k = 0; k <= N; ++k) {
    const int nx = dims_.nx[k], nu = k < N ? dims_.nu[k] : 0, nx1 = k < N ? dims_.nx[k + 1] : 0;
    const int xo = x_offset_[k], uo = k < N ? u_offset_[k] : 0;
    for (int j = 0; j < nx; ++j) {
      const int col = xo + j;
      for (int i = j; i < nx; ++i) {
        emit(xo + i, col, layout ? 0.0 : qp->Q[k](i, j) + (i == j ? rho : 0.0));
      }
      for (int i = 0; i < nu; ++i) emit(uo + i, col, layout ? 0.0 : qp->S[k](i, j));
      emit(num_z_ + row_offset_[k] + j, col, -1.0);
      for (int i = 0; i < nx1; ++i) {
        emit(num_z_ + row_offset_[k + 1] + i, col, layout ? 0.0 : qp->A[k](i, j));
      }
    }
    for (int j = 0; j < nu; ++j) {
      const int col = uo + j;
      for (int i = j; i < nu; ++i) {
        emit(uo + i, col, layout ? 0.0 : qp->R[k](i, j) + (i == j ? rho : 0.0));
      }
      for (int i = 0; i < nx1; ++i) {
        emit(num_z_ + row_offset_[k + 1] + i, col, layout ? 0.0 : qp->B[k](i, j));
      }
    }
  }
  for (int r = 0; r < num_eq_; ++r) emit(num_z_ + r, num_z_ + r, -delta);
  if (layout) kkt_.makeCompressed();
}

QpStatus SparseKktSolver::Solve(const OcpQp& qp, OcpQpSolution& sol) {
  last_residual_ = 0.0;
  last_refinement_steps_ = 0;
  if (!dims_.IsValid() || qp.dims != dims_ || !CheckSizes(qp)) return QpStatus::kSizeMismatch;
  if (!AllDataFinite(qp)) return QpStatus::kNonFinite;
  if (!sol.HasDims(dims_)) sol.Resize(dims_);
  const int N = dims_.horizon();
  const int nz = num_z_, neq = num_eq_;

  FillKkt(&qp);
  if (!analyzed_) {
    ldlt_.analyzePattern(kkt_);
    analyzed_ = true;
  }
  ldlt_.factorize(kkt_);
  if (ldlt_.info() != Eigen::Success) return QpStatus::kNotPositiveDefinite;
  const auto D = ldlt_.vectorD();
  if (!D.allFinite()) return QpStatus::kNonFinite;
  const int positive = static_cast<int>((D.array() > 0.0).count());
  const int negative = static_cast<int>((D.array() < 0.0).count());
  if (positive != nz || negative != neq) return QpStatus::kNotPositiveDefinite;

  // rhs = [-g; e] with g = [q_0; r_0; ...; q_N] and e = [-x0; -b_0; ...] (see SparseQp).
  for (int k = 0; k <= N; ++k) {
    rhs_.segment(x_offset_[k], dims_.nx[k]) = -qp.q[k];
    if (k < N) {
      rhs_.segment(u_offset_[k], dims_.nu[k]) = -qp.r[k];
      rhs_.segment(nz + row_offset_[k + 1], dims_.nx[k + 1]) = -qp.b[k];
    }
  }
  rhs_.segment(nz, dims_.nx[0]) = -qp.x0;

  // Iterative refinement on the unregularized system K0 = K - diag(rho I, -delta I).
  const double rho = settings_.primal_regularization, delta = settings_.dual_regularization;
  auto residual_of = [&](const VectorXd& w, VectorXd& res) {
    res.noalias() = rhs_ - kkt_.selfadjointView<Eigen::Lower>() * w;
    res.head(nz) += rho * w.head(nz);
    res.tail(neq) -= delta * w.tail(neq);
    return res.lpNorm<Eigen::Infinity>();
  };
  w_ = ldlt_.solve(rhs_);
  const double scale = 1.0 + rhs_.lpNorm<Eigen::Infinity>();
  last_residual_ = residual_of(w_, residual_);
  for (int step = 0; step < settings_.max_refinement_steps; ++step) {
    if (!(last_residual_ > settings_.refinement_tolerance * scale)) break;
    candidate_ = w_ + ldlt_.solve(residual_);
    VectorXd candidate_residual(nz + neq);
    const double norm = residual_of(candidate_, candidate_residual);
    if (!(norm < last_residual_)) break;  // refinement stalled at the rounding level
    w_.swap(candidate_);
    residual_.swap(candidate_residual);
    last_residual_ = norm;
    last_refinement_steps_ = step + 1;
  }

  for (int k = 0; k <= N; ++k) {
    sol.x[k] = w_.segment(x_offset_[k], dims_.nx[k]);
    sol.lam[k] = w_.segment(nz + row_offset_[k], dims_.nx[k]);
    if (k < N) sol.u[k] = w_.segment(u_offset_[k], dims_.nu[k]);
  }
  return w_.allFinite() ? QpStatus::kSuccess : QpStatus::kNonFinite;
}

}  // namespace caravan
