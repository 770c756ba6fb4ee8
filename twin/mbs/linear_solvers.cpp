#include "twin/mbs/linear_solvers.hpp"

#include "twin/mbs/sparse_symbolic.hpp"

#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace twin::mbs {

namespace {

// Dense Cholesky in place, for models small enough that sparse bookkeeping would
// dominate. Written here rather than Eigen::LLT because it must report the column where
// positive definiteness was lost, and must not allocate. N > 0 fixes the size at compile
// time (small models: the loops unroll; at n = 8 a solve costs ~110 instructions instead
// of ~650 with the trip counts known only at run time); N = 0 takes it at run time.
// With N fixed, unroll completely (GCC does not by itself: the trip counts are triangular).
#define TWIN_UNROLL _Pragma("GCC unroll 16")

template <int N>
class DenseSolver final : public SymmetricSolver {
 public:
  explicit DenseSolver(int n) : n_(n), a_(static_cast<size_t>(n) * n, 0.0), l_(a_.size(), 0.0), inv_diag_(static_cast<size_t>(n), 0.0) {}
  double* values() override { return a_.data(); }
  std::string name() const override { return "dense"; }
  bool factorize(int* failed) override {
    // Row-major L so that the inner products run over contiguous memory.
    const int n = size();
    const double* a = a_.data();
    double* l = l_.data();
    double* inv_diag = inv_diag_.data();
    double max_diag = 0.0;
    for (int j = 0; j < n; ++j) max_diag = std::max(max_diag, std::abs(a[j * n + j]));
    const double tiny = 1e-14 * std::max(max_diag, 1e-300);
    TWIN_UNROLL
    for (int i = 0; i < n; ++i) {
      double* li = l + i * n;
      TWIN_UNROLL
      for (int j = 0; j < i; ++j) {
        const double* lj = l + j * n;
        double s = a[j * n + i];  // A(i, j), i > j, stored column-major lower
        TWIN_UNROLL
        for (int k = 0; k < j; ++k) s -= li[k] * lj[k];
        li[j] = s * inv_diag[j];
      }
      double d = a[i * n + i];
      TWIN_UNROLL
      for (int k = 0; k < i; ++k) d -= li[k] * li[k];
      if (!(d > tiny)) {
        if (failed) *failed = i;
        return false;
      }
      li[i] = std::sqrt(d);
      inv_diag[i] = 1.0 / li[i];
    }
    return true;
  }
  void solve(const double* b, double* x) override {
    if (x != b) std::copy(b, b + size(), x);
    substitute(x, 0);
  }
  void solve_unit(int k, double* x, int) override {
    std::fill_n(x, size(), 0.0);
    x[k] = 1.0;
    substitute(x, k);
  }

 private:
  // x = A^-1 x, where x[i] = 0 for i < first (the forward substitution starts there).
  void substitute(double* x, int first) {
    const int n = size();
    const double* __restrict l = l_.data();
    const double* __restrict inv_diag = inv_diag_.data();
    double* __restrict xr = x;  // (L and x never overlap)
    TWIN_UNROLL
    for (int i = first; i < n; ++i) {  // L y = b
      const double* li = l + i * n;
      double s = xr[i];
      TWIN_UNROLL
      for (int k = first; k < i; ++k) s -= li[k] * xr[k];
      xr[i] = s * inv_diag[i];
    }
    TWIN_UNROLL
    for (int i = n - 1; i >= 0; --i) {  // L^T x = y, column by column of L^T
      const double xi = xr[i] *= inv_diag[i];
      const double* li = l + i * n;
      TWIN_UNROLL
      for (int k = 0; k < i; ++k) xr[k] -= li[k] * xi;
    }
  }
  int size() const {
    if constexpr (N > 0) return N;
    return n_;
  }
  int n_;
  std::vector<double> a_, l_, inv_diag_;
};

#undef TWIN_UNROLL

// Fixed sizes for the small models (linkages, a pendulum, Andrews' mechanism): up to 16.
constexpr int kFixedDenseMax = 16;

template <int... Ns>
std::unique_ptr<SymmetricSolver> make_fixed_dense(int n, std::integer_sequence<int, Ns...>) {
  std::unique_ptr<SymmetricSolver> out;
  ((n == Ns + 1 ? (out = std::make_unique<DenseSolver<Ns + 1>>(n), true) : false) || ...);
  return out;
}

// The caller's pattern under CHOLMOD's fill-reducing ordering (AMD), computed once: the
// permuted upper triangle and where each caller entry goes in it. Factorizing the
// permuted matrix in natural order spares CHOLMOD permuting (and allocating) the whole
// matrix at every factorization.
struct PermutedPattern {
  std::vector<int> perm;     // perm[k]: caller coordinate at permuted position k
  std::vector<int> to_perm;  // caller slot -> slot in the permuted pattern
  cholmod_sparse* A = nullptr;  // permuted upper triangle, owned by the caller's common
};

PermutedPattern permute_pattern(int n, const std::vector<int>& colptr, const std::vector<int>& rowind, cholmod_common* c) {
  PermutedPattern out;
  const size_t nnz = rowind.size();
  cholmod_sparse* A0 = cholmod_allocate_sparse(n, n, nnz, 1, 1, 1, CHOLMOD_REAL, c);
  std::copy(colptr.begin(), colptr.end(), static_cast<int*>(A0->p));
  std::copy(rowind.begin(), rowind.end(), static_cast<int*>(A0->i));
  std::fill_n(static_cast<double*>(A0->x), nnz, 1.0);
  cholmod_factor* L0 = cholmod_analyze(A0, c);
  if (!L0) throw std::runtime_error("CHOLMOD: symbolic analysis failed");
  out.perm.assign(static_cast<const int*>(L0->Perm), static_cast<const int*>(L0->Perm) + n);
  cholmod_free_factor(&L0, c);
  cholmod_free_sparse(&A0, c);
  std::vector<int> inv(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) inv[static_cast<size_t>(out.perm[static_cast<size_t>(k)])] = k;
  std::vector<std::vector<std::pair<int, int>>> cols(static_cast<size_t>(n));  // (row, caller slot)
  for (int j = 0; j < n; ++j)
    for (int s = colptr[static_cast<size_t>(j)]; s < colptr[static_cast<size_t>(j) + 1]; ++s) {
      const int i = rowind[static_cast<size_t>(s)];
      const int pi = inv[static_cast<size_t>(i)], pj = inv[static_cast<size_t>(j)];
      cols[static_cast<size_t>(std::max(pi, pj))].push_back({std::min(pi, pj), s});
    }
  out.A = cholmod_allocate_sparse(n, n, nnz, 1, 1, 1, CHOLMOD_REAL, c);
  int* Ap = static_cast<int*>(out.A->p);
  int* Ai = static_cast<int*>(out.A->i);
  out.to_perm.assign(nnz, 0);
  size_t k = 0;
  for (int j = 0; j < n; ++j) {
    Ap[j] = static_cast<int>(k);
    auto& col = cols[static_cast<size_t>(j)];
    std::sort(col.begin(), col.end());
    for (const auto& [row, slot] : col) {
      Ai[k] = row;
      out.to_perm[static_cast<size_t>(slot)] = static_cast<int>(k);
      ++k;
    }
  }
  Ap[n] = static_cast<int>(k);
  std::fill_n(static_cast<double*>(out.A->x), nnz, 1.0);
  return out;
}

void start_quiet(cholmod_common* c) {
  cholmod_start(c);
  c->print = 0;
  c->error_handler = nullptr;
  c->quick_return_if_not_posdef = 1;
}

// CHOLMOD's numeric factorization, simplicial LDL^T, so that solve() can run the two
// triangular sweeps itself: cholmod_solve2 reshapes its workspace on every call and then
// reallocates it.
class CholmodSolver final : public SymmetricSolver {
 public:
  CholmodSolver(int n, const std::vector<int>& colptr, const std::vector<int>& rowind) : n_(n) {
    start_quiet(&c_);
    values_.assign(rowind.size(), 0.0);
    PermutedPattern p = permute_pattern(n, colptr, rowind, &c_);
    perm_ = std::move(p.perm);
    to_perm_ = std::move(p.to_perm);
    A_ = p.A;
    c_.nmethods = 1;
    c_.method[0].ordering = CHOLMOD_NATURAL;
    c_.postorder = 0;
    c_.supernodal = CHOLMOD_SIMPLICIAL;
    c_.final_ll = 0;
    L_ = cholmod_analyze(A_, &c_);
    if (!L_) throw std::runtime_error("CHOLMOD: symbolic analysis failed");
    work_.assign(static_cast<size_t>(n), 0.0);
  }
  ~CholmodSolver() override {
    cholmod_free_factor(&L_, &c_);
    cholmod_free_sparse(&A_, &c_);
    cholmod_finish(&c_);
  }
  CholmodSolver(const CholmodSolver&) = delete;
  CholmodSolver& operator=(const CholmodSolver&) = delete;
  double* values() override { return values_.data(); }
  std::string name() const override { return "cholmod"; }
  bool factorize(int* failed) override {
    double* x = static_cast<double*>(A_->x);
    for (size_t s = 0; s < values_.size(); ++s) x[to_perm_[s]] = values_[s];
    cholmod_factorize(A_, L_, &c_);
    if (c_.status == CHOLMOD_NOT_POSDEF || L_->minor < static_cast<size_t>(n_)) {
      if (failed) *failed = perm_[std::min(L_->minor, static_cast<size_t>(n_ - 1))];
      return false;
    }
    if (c_.status < CHOLMOD_OK || L_->is_super) return false;
    // LDL^T succeeds on indefinite matrices: the leading matrix must be definite.
    const int* Lp = static_cast<const int*>(L_->p);
    const double* Lx = static_cast<const double*>(L_->x);
    double dmax = 0.0;
    for (int j = 0; j < n_; ++j) dmax = std::max(dmax, std::abs(Lx[Lp[j]]));
    for (int j = 0; j < n_; ++j)
      if (!(Lx[Lp[j]] > 1e-14 * dmax)) {
        if (failed) *failed = perm_[static_cast<size_t>(j)];
        return false;
      }
    return true;
  }
  void solve(const double* b, double* x) override {
    const int* Lp = static_cast<const int*>(L_->p);
    const int* Li = static_cast<const int*>(L_->i);
    const int* Lnz = static_cast<const int*>(L_->nz);
    const double* Lx = static_cast<const double*>(L_->x);
    double* y = work_.data();
    for (int k = 0; k < n_; ++k) y[k] = b[perm_[static_cast<size_t>(k)]];
    const bool ll = L_->is_ll;
    for (int j = 0; j < n_; ++j) {  // L y = b (column sweep)
      if (ll) y[j] /= Lx[Lp[j]];
      const double yj = y[j];
      for (int k = Lp[j] + 1; k < Lp[j] + Lnz[j]; ++k) y[Li[k]] -= Lx[k] * yj;
    }
    if (!ll)
      for (int j = 0; j < n_; ++j) y[j] /= Lx[Lp[j]];  // D
    for (int j = n_ - 1; j >= 0; --j) {  // L^T x = y
      double s = y[j];
      for (int k = Lp[j] + 1; k < Lp[j] + Lnz[j]; ++k) s -= Lx[k] * y[Li[k]];
      y[j] = ll ? s / Lx[Lp[j]] : s;
    }
    for (int k = 0; k < n_; ++k) x[perm_[static_cast<size_t>(k)]] = y[k];
  }

 private:
  int n_;
  cholmod_common c_{};
  cholmod_sparse* A_ = nullptr;
  cholmod_factor* L_ = nullptr;
  std::vector<double> values_, work_;
  std::vector<int> perm_, to_perm_;
};

}  // namespace

SparseSymbolic analyze_sparse(int n, const std::vector<int>& colptr, const std::vector<int>& rowind) {
  cholmod_common c{};
  start_quiet(&c);
  SparseSymbolic out;
  out.n = n;
  PermutedPattern p = permute_pattern(n, colptr, rowind, &c);
  out.perm = std::move(p.perm);
  out.to_perm = std::move(p.to_perm);
  out.Ap.assign(static_cast<const int*>(p.A->p), static_cast<const int*>(p.A->p) + n + 1);
  out.Ai.assign(static_cast<const int*>(p.A->i), static_cast<const int*>(p.A->i) + out.Ap.back());
  // Elimination tree and the pattern of every row of L, from CHOLMOD.
  std::vector<int> parent(static_cast<size_t>(n));
  cholmod_sparse* R = cholmod_allocate_sparse(n, 1, n, 0, 1, 0, CHOLMOD_PATTERN, &c);
  const bool ok = cholmod_etree(p.A, parent.data(), &c) && R;
  std::vector<std::vector<int>> row_pattern(static_cast<size_t>(n));
  std::vector<int> count(static_cast<size_t>(n), 0);
  for (int k = 0; ok && k < n; ++k) {
    if (!cholmod_row_subtree(p.A, nullptr, static_cast<size_t>(k), parent.data(), R, &c)) break;
    const int* Rp = static_cast<const int*>(R->p);
    const int* Ri = static_cast<const int*>(R->i);
    auto& row = row_pattern[static_cast<size_t>(k)];
    row.assign(Ri, Ri + Rp[1]);
    for (int j : row) ++count[static_cast<size_t>(j)];
  }
  const bool complete = ok && c.status == CHOLMOD_OK;
  cholmod_free_sparse(&R, &c);
  cholmod_free_sparse(&p.A, &c);
  cholmod_finish(&c);
  if (!complete) throw std::runtime_error("CHOLMOD: elimination tree or row patterns failed");
  // Columns of L (strictly lower part), rows ascending: fill them row by row.
  out.Lp.assign(static_cast<size_t>(n) + 1, 0);
  for (int j = 0; j < n; ++j) out.Lp[static_cast<size_t>(j) + 1] = out.Lp[static_cast<size_t>(j)] + count[static_cast<size_t>(j)];
  out.Li.assign(static_cast<size_t>(out.Lp.back()), 0);
  std::vector<int> next(out.Lp.begin(), out.Lp.end() - 1);
  for (int k = 0; k < n; ++k)
    for (int j : row_pattern[static_cast<size_t>(k)]) out.Li[static_cast<size_t>(next[static_cast<size_t>(j)]++)] = k;
  return out;
}

namespace {

// LDL^T with CHOLMOD's symbolic analysis and our numeric replay of it. Why not CHOLMOD's
// numeric factorization: its simplicial row factorization rediscovers the pattern of each
// row of L through the elimination tree and carries general-purpose bookkeeping at every
// call; on the N = 40 four-bar (83 coordinates, 286 entries of L, 1014 flops) it costs
// about 30,000 instructions per factorization (callgrind), the replay about 3,000. The
// pattern, the ordering and the elimination tree stay CHOLMOD's; `--solver cholmod`
// factorizes with CHOLMOD itself, and the tests check both agree.
//
// Up-looking factorization (Davis, Direct Methods for Sparse Linear Systems, SIAM 2006,
// sec. 4.7): row k of L solves L(0:k-1, 0:k-1) y = A(0:k-1, k) over the row's pattern,
// L(k, j) = y_j / D_j, D_k = A_kk - sum_j L(k, j) y_j. Column j of L is stored with its
// rows ascending, so the entries computed before row k are those before slot(k, j).
class SparseLdltSolver final : public SymmetricSolver {
 public:
  explicit SparseLdltSolver(SparseSymbolic sym)
      : n_(sym.n), perm_(std::move(sym.perm)), to_perm_(std::move(sym.to_perm)), Ap_(std::move(sym.Ap)),
        Ai_(std::move(sym.Ai)), Lp_(std::move(sym.Lp)), Li_(std::move(sym.Li)) {
    values_.assign(to_perm_.size(), 0.0);
    Ax_.assign(Ai_.size(), 0.0);
    Lx_.assign(Li_.size(), 0.0);
    // For each row k of L, its (column j, slot) list with j ascending (a topological order).
    std::vector<std::vector<std::pair<int, int>>> rows(static_cast<size_t>(n_));
    for (int j = 0; j < n_; ++j)
      for (int p = Lp_[static_cast<size_t>(j)]; p < Lp_[static_cast<size_t>(j) + 1]; ++p)
        rows[static_cast<size_t>(Li_[static_cast<size_t>(p)])].push_back({j, p});
    rp_.assign(1, 0);
    for (const auto& row : rows) {
      for (const auto& [j, slot] : row) {
        rcol_.push_back(j);
        rslot_.push_back(slot);
      }
      rp_.push_back(static_cast<int>(rcol_.size()));
    }
    y_.assign(static_cast<size_t>(n_), 0.0);
    inv_d_.assign(static_cast<size_t>(n_), 0.0);
  }
  double* values() override { return values_.data(); }
  std::string name() const override { return "sparse"; }
  bool factorize(int* failed) override {
    for (size_t s = 0; s < values_.size(); ++s) Ax_[static_cast<size_t>(to_perm_[s])] = values_[s];
    const int* Ap = Ap_.data();
    const int* Ai = Ai_.data();
    const int* Li = Li_.data();
    const int* Lp = Lp_.data();
    const double* Ax = Ax_.data();
    double* Lx = Lx_.data();
    double* y = y_.data();
    double* inv_d = inv_d_.data();
    double max_diag = 0.0;
    for (int k = 0; k < n_; ++k) max_diag = std::max(max_diag, std::abs(Ax[Ap[k + 1] - 1]));
    const double tiny = 1e-14 * std::max(max_diag, 1e-300);
    for (int k = 0; k < n_; ++k) {
      for (int p = Ap[k]; p < Ap[k + 1]; ++p) y[Ai[p]] = Ax[p];  // A(0:k, k): diagonal last
      double d = y[k];
      y[k] = 0.0;
      for (int r = rp_[static_cast<size_t>(k)]; r < rp_[static_cast<size_t>(k) + 1]; ++r) {
        const int j = rcol_[static_cast<size_t>(r)], slot = rslot_[static_cast<size_t>(r)];
        const double yj = y[j];
        y[j] = 0.0;
        for (int p = Lp[j]; p < slot; ++p) y[Li[p]] -= Lx[p] * yj;
        const double lkj = yj * inv_d[j];
        Lx[slot] = lkj;
        d -= lkj * yj;
      }
      if (!(d > tiny)) {  // y is clean again: every entry the row touched was in its pattern
        if (failed) *failed = perm_[static_cast<size_t>(k)];
        return false;
      }
      inv_d[k] = 1.0 / d;
    }
    return true;
  }
  void solve(const double* b, double* x) override {
    const int* Lp = Lp_.data();
    const int* Li = Li_.data();
    const double* Lx = Lx_.data();
    const int* perm = perm_.data();
    double* y = y_.data();  // all zero between factorizations: solve() leaves it so
    for (int k = 0; k < n_; ++k) y[k] = b[perm[k]];
    for (int j = 0; j < n_; ++j) {  // L y = b
      const double yj = y[j];
      for (int p = Lp[j]; p < Lp[j + 1]; ++p) y[Li[p]] -= Lx[p] * yj;
    }
    for (int j = n_ - 1; j >= 0; --j) {  // D L^T x = y
      double s = y[j] * inv_d_[static_cast<size_t>(j)];
      for (int p = Lp[j]; p < Lp[j + 1]; ++p) s -= Lx[p] * y[Li[p]];
      y[j] = s;
    }
    for (int k = 0; k < n_; ++k) {
      x[perm[k]] = y[k];
      y[k] = 0.0;
    }
  }

 private:
  int n_;
  std::vector<double> values_, Ax_, Lx_, y_, inv_d_;
  std::vector<int> perm_, to_perm_, Ap_, Ai_, Lp_, Li_;
  std::vector<int> rp_, rcol_, rslot_;  // per row k of L: the columns j and slots of L(k, j)
};

}  // namespace

std::unique_ptr<SymmetricSolver> make_dense_solver(int n) {
  if (n >= 1 && n <= kFixedDenseMax) return make_fixed_dense(n, std::make_integer_sequence<int, kFixedDenseMax>{});
  return std::make_unique<DenseSolver<0>>(n);
}

std::unique_ptr<SymmetricSolver> make_sparse_solver(LinearSolverKind kind, int n, const std::vector<int>& colptr,
                                                    const std::vector<int>& rowind, SparseKernel kernel) {
  if (kind == LinearSolverKind::cholmod) return std::make_unique<CholmodSolver>(n, colptr, rowind);
  SparseSymbolic sym = analyze_sparse(n, colptr, rowind);
  const bool supernodal = kernel == SparseKernel::supernodal || (kernel == SparseKernel::automatic && supernodal_pays(sym));
  if (supernodal) return make_supernodal_solver(std::move(sym));
  return std::make_unique<SparseLdltSolver>(std::move(sym));
}

}  // namespace twin::mbs
