#pragma once
#include <cstddef>
// Symmetric positive-definite solvers over the fixed pattern of a model's system matrix.
//  - dense:   Cholesky on the full matrix, for small models: up to 16 coordinates, where
//             its loops unroll at a size fixed at compile time (above, on the N = 10
//             four-bar's 23, Andrews' mechanism and the 1/10 car's 42, sparse is faster).
//  - sparse:  CHOLMOD's symbolic analysis (AMD ordering, elimination tree, the pattern of
//             every row of L), once per model; the numeric factorization replays that
//             pattern without searching it (twin/mbs/linear_solvers.cpp says why it is
//             ours): entry by entry (simplicial LDL^T) where L's columns share little,
//             in dense blocks of columns with one pattern (supernodal Cholesky,
//             twin/mbs/supernodal_solver.cpp) where they share enough to pay for them.
//  - cholmod: CHOLMOD for the numeric factorization too (simplicial LDL^T), to compare.
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "twin/mbs/integrator.hpp"

namespace twin::mbs {

class SymmetricSolver {
 public:
  virtual ~SymmetricSolver() = default;
  // Factorizes the matrix whose triangle values are `values()`. On failure returns
  // false and sets *failed_column (the coordinate where positive definiteness was lost).
  virtual bool factorize(int* failed_column) = 0;
  virtual void solve(const double* b, double* x) = 0;  // x = A^-1 b (b and x may alias)
  // x = A^-1 e_k (a column of the inverse: matrix-R's R = G^-1 B^T). The dense solver
  // starts the forward substitution at k.
  virtual void solve_unit(int k, double* x, int n) {
    std::fill_n(x, n, 0.0);
    x[k] = 1.0;
    solve(x, x);
  }
  // X(:, c) = A^-1 e_{ks[c]} for c < count: X column-major, leading dimension ldx >= n
  // (matrix-R's R, all its columns at once). The supernodal solver carries the columns
  // through L together, four lanes at a time; the others solve them one by one.
  virtual void solve_units(const int* ks, int count, double* X, int ldx, int n) {
    for (int c = 0; c < count; ++c) solve_unit(ks[c], X + static_cast<std::ptrdiff_t>(c) * ldx, n);
  }
  virtual double* values() = 0;                         // entries, in the pattern's order
  virtual std::string name() const = 0;
};

// Dense: values() is the n x n matrix, column-major, lower triangle read.
std::unique_ptr<SymmetricSolver> make_dense_solver(int n);
// Which numeric kernel the sparse kind uses: chosen from L's pattern, or forced (tests).
enum class SparseKernel { automatic, simplicial, supernodal };

// Sparse kinds: the pattern is the upper triangle in compressed columns, each column's
// rows sorted (colptr n+1, rowind); values() follow rowind.
std::unique_ptr<SymmetricSolver> make_sparse_solver(LinearSolverKind kind, int n, const std::vector<int>& colptr,
                                                    const std::vector<int>& rowind,
                                                    SparseKernel kernel = SparseKernel::automatic);

}  // namespace twin::mbs
