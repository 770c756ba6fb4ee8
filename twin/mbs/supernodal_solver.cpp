// Supernodal Cholesky over CHOLMOD's symbolic analysis (sparse_symbolic.hpp).
//
// Natural coordinates make L's columns come in runs with one pattern: a front corner of
// the car (a knuckle's points and vectors, its wishbones' coordinates) is one run 15
// columns wide, the chassis with the rear corners and what fills in with them another 38
// wide (after relaxation, find_supernodes). A run (a supernode) is stored as one dense
// column-major block, its rows being the union of its columns' patterns, so that the
// factorization and the solves work in dense kernels (four lanes at a time) instead of
// entry by entry.
//
// Left-looking (Davis, Direct Methods for Sparse Linear Systems, SIAM 2006, sec. 9.1;
// CHOLMOD's supernodal factorization does the same with BLAS): for each supernode s, every
// earlier supernode d whose rows reach into s's columns subtracts L_d(rows >= s) L_d(rows
// in s)^T from it, then s factorizes its own columns. The updates, their row maps and the
// place of every matrix entry in the blocks are computed once, in the constructor.
//
// Why not CHOLMOD's supernodal factorization: it calls BLAS per supernode and per update
// with general-purpose bookkeeping and workspace; here the blocks are 1 to 38 wide and
// every call's set-up counts (the same reason the simplicial kernel is ours).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>

#include "twin/mbs/dense_kernels.hpp"
#include "twin/mbs/sparse_symbolic.hpp"

namespace twin::mbs {

namespace {

using namespace kernels;

struct Supernode {
  int first = 0;   // first column; its columns are first .. first + width - 1
  int width = 0;
  int nrows = 0;   // rows of the block: the columns themselves, then the rows below
  int ld = 0;      // leading dimension: nrows and kSlack rows of zeros (see gemv_sub)
  int offset = 0;  // of the block (column-major, ld x width) in the factor's storage
  int rows = 0;    // of its row list in rows_
  int updates_begin = 0, updates_end = 0;  // its updates from earlier supernodes in updates_
};

// What supernode d subtracts from a later supernode s: its rows from r0 on (those at or
// after s's first column), of which the first nc fall in s's columns.
struct Update {
  int d = 0;
  int r0 = 0;
  int nc = 0;
  int rel = 0;  // in rel_: the positions in s's row list of d's rows r0 .. nrows - 1
};

// Columns per block of the triangular solves: the triangle inside a block goes entry by
// entry, the rectangle below it through gemv_sub / gemv_t_sub.
constexpr int kSolveBlock = 4;

// Fundamental supernodes, then relaxed (Ashcraft & Grimes 1989): a supernode merges into
// the next when that is its parent in the elimination tree and the merged block would
// store at most 20 % zeros. The zeros cost flops, each supernode calls: on the car the
// singleton columns before each corner's block merge, and its 70 columns make 5 blocks
// (10 % allowed: 6 blocks, 410 k instructions per step; 20 %: 406 k; 30 %: 402 k); the
// N-four-bar's 2-column supernodes stay apart (22 % zeros if two merged; CHOLMOD's rule,
// up to 80 % in blocks of 16, made it 15-wide blocks of mostly zeros).
std::vector<Supernode> find_supernodes(const SparseSymbolic& sym) {
  const int n = sym.n;
  auto count = [&](int j) { return sym.Lp[static_cast<size_t>(j) + 1] - sym.Lp[static_cast<size_t>(j)]; };
  // Column j + 1 continues j's supernode when j's pattern is {j + 1} and j + 1's pattern.
  auto continues = [&](int j) {
    if (count(j) != count(j + 1) + 1 || count(j) == 0) return false;
    const int* a = sym.Li.data() + sym.Lp[static_cast<size_t>(j)];
    const int* b = sym.Li.data() + sym.Lp[static_cast<size_t>(j) + 1];
    return a[0] == j + 1 && std::equal(a + 1, a + count(j), b);
  };
  std::vector<Supernode> fundamental;
  for (int j = 0; j < n; ++j) {
    if (j == 0 || !continues(j - 1)) {
      Supernode s;
      s.first = j;
      s.nrows = 1 + count(j);
      fundamental.push_back(s);
    }
    ++fundamental.back().width;
  }
  // Entries of L a block stores (its lower trapezoid) and those L has.
  auto stored = [](const Supernode& s) { return static_cast<long>(s.width) * s.nrows - static_cast<long>(s.width) * (s.width - 1) / 2; };
  auto entries = [&](const Supernode& s) {
    long e = 0;
    for (int c = s.first; c < s.first + s.width; ++c) e += 1 + count(c);
    return e;
  };
  std::vector<Supernode> out;
  for (const Supernode& t : fundamental) {
    if (!out.empty()) {
      const Supernode& s = out.back();
      const int last = s.first + s.width - 1;
      const bool parent = count(last) > 0 && sym.Li[static_cast<size_t>(sym.Lp[static_cast<size_t>(last)])] == t.first;
      Supernode merged = s;
      merged.width = s.width + t.width;
      merged.nrows = s.width + t.nrows;  // the parent's rows hold the child's (etree)
      const double zeros = static_cast<double>(stored(merged) - entries(s) - entries(t)) / static_cast<double>(stored(merged));
      if (parent && zeros <= 0.2) {
        out.back() = merged;
        continue;
      }
    }
    out.push_back(t);
  }
  return out;
}

// A supernodal factor's plan (from the constructor) and storage.
struct Factor {
  int n = 0;
  std::vector<int> perm;        // perm[k]: the caller's coordinate at permuted position k
  std::vector<Supernode> sn;
  std::vector<Update> updates;  // grouped by the supernode they go to
  std::vector<int> rows;        // the supernodes' row lists, one after the other
  std::vector<int> rel;         // the updates' row positions in their target supernode
  std::vector<int> map;         // caller value slot -> entry of lx
  std::vector<int> diag;        // entry of lx of L(j, j)
  std::vector<double> values;   // the caller's matrix entries
  std::vector<double> lx;       // the blocks of L
  std::vector<double> inv_diag;  // 1 / L(j, j)
  std::vector<double> y, z, scratch;  // solve: permuted vector, one supernode's rows; update column
  std::vector<int> iperm;       // iperm[perm[k]] = k
  std::vector<double> Y;        // solve_units: the right-hand sides, row-major
};

TWIN_SIMD_CLONES
bool factorize_blocks(Factor& f, int* failed) {
  double* L = f.lx.data();
  std::fill(f.lx.begin(), f.lx.end(), 0.0);
  for (size_t t = 0; t < f.map.size(); ++t) L[f.map[t]] = f.values[t];
  double max_diag = 0.0;
  for (int p : f.diag) max_diag = std::max(max_diag, std::abs(L[p]));
  const double tiny = 1e-14 * std::max(max_diag, 1e-300);
  for (const Supernode& s : f.sn) {
    double* Ls = L + s.offset;
    const int m = s.nrows, ld = s.ld;
    for (int k = s.updates_begin; k < s.updates_end; ++k) {
      const Update& u = f.updates[static_cast<size_t>(k)];
      const Supernode& d = f.sn[static_cast<size_t>(u.d)];
      const int nr = d.nrows - u.r0;
      const double* B = L + d.offset + u.r0;  // d's rows from r0 on, column k at B + k d.ld
      const int* rows = f.rows.data() + d.rows + u.r0;
      const int* rel = f.rel.data() + u.rel;
      for (int c = 0; c < u.nc; ++c) {  // column rows[c] of s: rows c .. nr - 1 of B B(c, :)^T
        double* col = Ls + static_cast<ptrdiff_t>(rows[c] - s.first) * ld;
        double* t = f.scratch.data();
        // (Four lanes at a time, as gemv_sub writes: std::fill_n's call cost 4 % of the
        // car's errorEKF, 50 short columns per factorization.)
        for (int i = 0; i < nr - c; i += 4) store4(t + i, splat(0.0));
        gemv_sub(nr - c, d.width, B + c, d.ld, B + c, d.ld, t);
        for (int r = c; r < nr; ++r) col[rel[r]] += t[r - c];
      }
    }
    for (int j = 0; j < s.width; ++j) {  // left-looking inside the block
      double* cj = Ls + static_cast<ptrdiff_t>(j) * ld + j;
      gemv_sub(m - j, j, Ls + j, ld, Ls + j, ld, cj);
      const double dj = cj[0];
      if (!(dj > tiny)) {
        if (failed) *failed = f.perm[static_cast<size_t>(s.first + j)];
        return false;
      }
      const double ljj = std::sqrt(dj), inv = 1.0 / ljj;
      cj[0] = ljj;
      f.inv_diag[static_cast<size_t>(s.first + j)] = inv;
      scale(m - j - 1, inv, cj + 1);
    }
  }
  return true;
}

TWIN_SIMD_CLONES
void solve_blocks(Factor& f, const double* b, double* x) {
  const double* L = f.lx.data();
  const int* perm = f.perm.data();
  double* y = f.y.data();
  for (int k = 0; k < f.n; ++k) y[k] = b[perm[k]];
  double* z = f.z.data();  // one supernode's rows: its own columns, then those below
  for (const Supernode& s : f.sn) {  // L y = b
    const double* Ls = L + s.offset;
    const int m = s.nrows, w = s.width, ld = s.ld;
    std::copy_n(y + s.first, w, z);
    std::fill_n(z + w, ld - w, 0.0);
    for (int j0 = 0; j0 < w; j0 += kSolveBlock) {
      const int j1 = std::min(w, j0 + kSolveBlock);
      const double* inv = f.inv_diag.data() + s.first;
      if (j1 - j0 == 4) {  // the whole triangle, unrolled
        const double* c0 = Ls + static_cast<ptrdiff_t>(j0) * ld + j0;
        const double *c1 = c0 + ld, *c2 = c1 + ld;
        const double z0 = z[j0] * inv[j0];
        const double z1 = (z[j0 + 1] - c0[1] * z0) * inv[j0 + 1];
        const double z2 = (z[j0 + 2] - c0[2] * z0 - c1[2] * z1) * inv[j0 + 2];
        const double z3 = (z[j0 + 3] - c0[3] * z0 - c1[3] * z1 - c2[3] * z2) * inv[j0 + 3];
        z[j0] = z0, z[j0 + 1] = z1, z[j0 + 2] = z2, z[j0 + 3] = z3;
      } else {
        for (int j = j0; j < j1; ++j) {
          const double* cj = Ls + static_cast<ptrdiff_t>(j) * ld;
          z[j] *= inv[j];
          for (int i = j + 1; i < j1; ++i) z[i] -= cj[i] * z[j];
        }
      }
      gemv_sub(m - j1, j1 - j0, Ls + static_cast<ptrdiff_t>(j0) * ld + j1, ld, z + j0, 1, z + j1);
    }
    std::copy_n(z, w, y + s.first);
    const int* rows = f.rows.data() + s.rows;
    for (int r = w; r < m; ++r) y[rows[r]] += z[r];
  }
  for (auto s = f.sn.rbegin(); s != f.sn.rend(); ++s) {  // L^T x = y
    const double* Ls = L + s->offset;
    const int m = s->nrows, w = s->width, ld = s->ld;
    const int* rows = f.rows.data() + s->rows;
    std::copy_n(y + s->first, w, z);
    for (int r = w; r < m; ++r) z[r] = y[rows[r]];
    std::fill_n(z + m, kSlack, 0.0);
    for (int j1 = w; j1 > 0; j1 -= kSolveBlock) {
      const int j0 = std::max(0, j1 - kSolveBlock);
      gemv_t_sub(m - j1, j1 - j0, Ls + static_cast<ptrdiff_t>(j0) * ld + j1, ld, z + j1, z + j0);
      const double* inv = f.inv_diag.data() + s->first;
      if (j1 - j0 == 4) {  // the whole triangle, unrolled
        const double* c0 = Ls + static_cast<ptrdiff_t>(j0) * ld + j0;
        const double *c1 = c0 + ld, *c2 = c1 + ld;
        const double z3 = z[j0 + 3] * inv[j0 + 3];
        const double z2 = (z[j0 + 2] - c2[3] * z3) * inv[j0 + 2];
        const double z1 = (z[j0 + 1] - c1[2] * z2 - c1[3] * z3) * inv[j0 + 1];
        const double z0 = (z[j0] - c0[1] * z1 - c0[2] * z2 - c0[3] * z3) * inv[j0];
        z[j0] = z0, z[j0 + 1] = z1, z[j0 + 2] = z2, z[j0 + 3] = z3;
      } else {
        for (int j = j1 - 1; j >= j0; --j) {
          const double* cj = Ls + static_cast<ptrdiff_t>(j) * ld;
          double v = z[j];
          for (int i = j + 1; i < j1; ++i) v -= cj[i] * z[i];
          z[j] = v * inv[j];
        }
      }
    }
    std::copy_n(z, w, y + s->first);
  }
  for (int k = 0; k < f.n; ++k) x[perm[k]] = y[k];
}

// One pass of solve_units_blocks over NV four-lane groups of right-hand sides (lanes c0 ..
// c0 + 4 NV - 1 of each row of Y): row j of the supernode held in registers while the rows
// below it are updated from it (forward) or folded into it (backward). Through memory,
// each update of row j waited on the store of the one before (the backward pass: 7.5 % of
// the car's errorEKF time for 1.7 % of its instructions).
template <int NV>
TWIN_KERNEL void solve_units_pass(const Factor& f, double* Y, int nr, int c0, int start) {
  const double* L = f.lx.data();
  for (const Supernode& s : f.sn) {  // L Y = E
    if (s.first + s.width <= start) continue;
    const double* Ls = L + s.offset;
    const int* rows = f.rows.data() + s.rows;
    const double* inv = f.inv_diag.data() + s.first;
    for (int j = 0; j < s.width; ++j) {
      double* yj = Y + static_cast<ptrdiff_t>(s.first + j) * nr + c0;
      const double* cj = Ls + static_cast<ptrdiff_t>(j) * s.ld;
      const v4d d = splat(inv[j]);
      v4d a[NV];
      for (int v = 0; v < NV; ++v) store4(yj + 4 * v, a[v] = load4(yj + 4 * v) * d);
      for (int i = j + 1; i < s.nrows; ++i) {
        double* yi = Y + static_cast<ptrdiff_t>(rows[i]) * nr + c0;
        const v4d l = splat(cj[i]);
        for (int v = 0; v < NV; ++v) store4(yi + 4 * v, load4(yi + 4 * v) - l * a[v]);
      }
    }
  }
  for (auto s = f.sn.rbegin(); s != f.sn.rend(); ++s) {  // L^T X = Y
    const double* Ls = L + s->offset;
    const int* rows = f.rows.data() + s->rows;
    const double* inv = f.inv_diag.data() + s->first;
    for (int j = s->width - 1; j >= 0; --j) {
      double* yj = Y + static_cast<ptrdiff_t>(s->first + j) * nr + c0;
      const double* cj = Ls + static_cast<ptrdiff_t>(j) * s->ld;
      v4d a[NV];
      for (int v = 0; v < NV; ++v) a[v] = load4(yj + 4 * v);
      for (int i = j + 1; i < s->nrows; ++i) {
        const double* yi = Y + static_cast<ptrdiff_t>(rows[i]) * nr + c0;
        const v4d l = splat(cj[i]);
        for (int v = 0; v < NV; ++v) a[v] -= l * load4(yi + 4 * v);
      }
      const v4d d = splat(inv[j]);
      for (int v = 0; v < NV; ++v) store4(yj + 4 * v, a[v] * d);
    }
  }
}

// X(:, c) = A^-1 e_{ks[c]}: the right-hand sides side by side, row-major in f.Y (row k:
// kLanes-wide groups of them), so that each entry of L, loaded once, updates them all four
// lanes at a time. The forward substitution starts at the first supernode holding one of
// the unit entries (the rows before it stay zero). On the car (R: 14 columns of 70) this
// is 14 solves at the price of about 4 one by one.
TWIN_SIMD_CLONES
void solve_units_blocks(Factor& f, const int* ks, int count, double* X, int ldx) {
  const int nr = (count + 3) / 4 * 4;  // lanes per row
  f.Y.assign(static_cast<size_t>(f.n) * static_cast<size_t>(nr), 0.0);
  double* Y = f.Y.data();
  int start = f.n;
  for (int c = 0; c < count; ++c) {
    const int k = f.iperm[static_cast<size_t>(ks[c])];
    Y[static_cast<size_t>(k) * nr + c] = 1.0;
    start = std::min(start, k);
  }
  // Sixteen lanes (four registers) per pass, then what is left.
  int c0 = 0;
  for (; c0 + 16 <= nr; c0 += 16) solve_units_pass<4>(f, Y, nr, c0, start);
  switch ((nr - c0) / 4) {
    case 3: solve_units_pass<3>(f, Y, nr, c0, start); break;
    case 2: solve_units_pass<2>(f, Y, nr, c0, start); break;
    case 1: solve_units_pass<1>(f, Y, nr, c0, start); break;
    default: break;
  }
  for (int k = 0; k < f.n; ++k) {
    const double* yk = Y + static_cast<ptrdiff_t>(k) * nr;
    double* xk = X + f.perm[static_cast<size_t>(k)];
    for (int c = 0; c < count; ++c) xk[static_cast<ptrdiff_t>(c) * ldx] = yk[c];
  }
}

class SupernodalSolver final : public SymmetricSolver {
 public:
  explicit SupernodalSolver(SparseSymbolic sym) {
    f_.n = sym.n;
    f_.perm = std::move(sym.perm);
    f_.iperm.resize(f_.perm.size());
    for (size_t k = 0; k < f_.perm.size(); ++k) f_.iperm[static_cast<size_t>(f_.perm[k])] = static_cast<int>(k);
    f_.sn = find_supernodes(sym);
    std::vector<int> sup_of(static_cast<size_t>(f_.n));
    int offset = 0;
    for (size_t k = 0; k < f_.sn.size(); ++k) {
      Supernode& s = f_.sn[k];
      s.offset = offset;
      s.ld = s.nrows + kSlack;
      offset += s.ld * s.width;
      s.rows = static_cast<int>(f_.rows.size());
      // Its columns, then the rows below them: those of its last column (the etree nests
      // every earlier column's pattern in it).
      const int last = s.first + s.width - 1;
      for (int c = s.first; c <= last; ++c) f_.rows.push_back(c);
      const int p0 = sym.Lp[static_cast<size_t>(last)], p1 = sym.Lp[static_cast<size_t>(last) + 1];
      f_.rows.insert(f_.rows.end(), sym.Li.begin() + p0, sym.Li.begin() + p1);
      if (static_cast<int>(f_.rows.size()) - s.rows != s.nrows) throw std::logic_error("supernodal solver: inconsistent supernode rows");
      for (int c = 0; c < s.width; ++c) sup_of[static_cast<size_t>(s.first + c)] = static_cast<int>(k);
    }
    f_.lx.assign(static_cast<size_t>(offset), 0.0);
    auto position = [&](const Supernode& s, int row) {  // of a row in s's row list
      const int* b = f_.rows.data() + s.rows;
      const int* p = std::lower_bound(b, b + s.nrows, row);
      if (p == b + s.nrows || *p != row) throw std::logic_error("supernodal solver: row outside its supernode's pattern");
      return static_cast<int>(p - b);
    };
    // Updates, grouped by the supernode they go to (in order of d within a group).
    std::vector<std::vector<Update>> to(f_.sn.size());
    size_t max_rows = 0;
    for (size_t k = 0; k < f_.sn.size(); ++k) {
      const Supernode& d = f_.sn[k];
      max_rows = std::max(max_rows, static_cast<size_t>(d.ld));
      const int* rows = f_.rows.data() + d.rows;
      for (int r = d.width; r < d.nrows;) {
        const Supernode& s = f_.sn[static_cast<size_t>(sup_of[static_cast<size_t>(rows[r])])];
        int q = r;
        while (q < d.nrows && rows[q] < s.first + s.width) ++q;
        Update u;
        u.d = static_cast<int>(k);
        u.r0 = r;
        u.nc = q - r;
        u.rel = static_cast<int>(f_.rel.size());
        for (int i = r; i < d.nrows; ++i) f_.rel.push_back(position(s, rows[i]));
        to[static_cast<size_t>(sup_of[static_cast<size_t>(rows[r])])].push_back(u);
        r = q;
      }
    }
    for (size_t k = 0; k < f_.sn.size(); ++k) {
      f_.sn[k].updates_begin = static_cast<int>(f_.updates.size());
      f_.updates.insert(f_.updates.end(), to[k].begin(), to[k].end());
      f_.sn[k].updates_end = static_cast<int>(f_.updates.size());
    }
    // Where each matrix entry goes: A(i, k), i <= k, is the block entry (row k, column i).
    std::vector<int> at(sym.Ai.size());
    for (int k = 0; k < f_.n; ++k)
      for (int a = sym.Ap[static_cast<size_t>(k)]; a < sym.Ap[static_cast<size_t>(k) + 1]; ++a) {
        const int i = sym.Ai[static_cast<size_t>(a)];
        const Supernode& s = f_.sn[static_cast<size_t>(sup_of[static_cast<size_t>(i)])];
        at[static_cast<size_t>(a)] = s.offset + (i - s.first) * s.ld + position(s, k);
      }
    f_.map.resize(sym.to_perm.size());
    for (size_t t = 0; t < f_.map.size(); ++t) f_.map[t] = at[static_cast<size_t>(sym.to_perm[t])];
    for (const Supernode& s : f_.sn)
      for (int c = 0; c < s.width; ++c) f_.diag.push_back(s.offset + c * s.ld + c);
    f_.values.assign(f_.map.size(), 0.0);
    f_.scratch.assign(max_rows, 0.0);
    f_.y.assign(static_cast<size_t>(f_.n), 0.0);
    f_.inv_diag.assign(static_cast<size_t>(f_.n), 0.0);
    f_.z.assign(max_rows, 0.0);
  }
  double* values() override { return f_.values.data(); }
  std::string name() const override { return "sparse"; }

  bool factorize(int* failed) override { return factorize_blocks(f_, failed); }
  void solve(const double* b, double* x) override { solve_blocks(f_, b, x); }
  void solve_units(const int* ks, int count, double* X, int ldx, int) override { solve_units_blocks(f_, ks, count, X, ldx); }

 private:
  Factor f_;
};

}  // namespace

// Measured (callgrind, instructions per step): the car, 70 columns in 5 supernodes (14
// wide on average), 545 k with the simplicial kernel against 406 k; the 1/10 car, 42 in 6
// (7), 305 k against 299 k (with fundamental supernodes only, 12 of 3.5 on average: 354 k
// against 367 k); the N = 40 four-bar, 83 in 41 (2.0), simplicial by far. Each supernode
// and each update costs a few calls whatever its size: the blocks pay once they average
// 6 columns or more.
bool supernodal_pays(const SparseSymbolic& sym) {
  const std::vector<Supernode> sn = find_supernodes(sym);
  return sym.n >= 6 * static_cast<int>(sn.size());
}

std::unique_ptr<SymmetricSolver> make_supernodal_solver(SparseSymbolic sym) {
  return std::make_unique<SupernodalSolver>(std::move(sym));
}

}  // namespace twin::mbs
