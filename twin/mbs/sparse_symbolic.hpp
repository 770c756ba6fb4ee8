#pragma once
// The symbolic analysis shared by the sparse numeric kernels (twin/mbs/linear_solvers.cpp,
// twin/mbs/supernodal_solver.cpp): computed once per model, from CHOLMOD.
#include <memory>
#include <vector>

#include "twin/mbs/linear_solvers.hpp"

namespace twin::mbs {

struct SparseSymbolic {
  int n = 0;
  std::vector<int> perm;     // perm[k]: caller coordinate at permuted position k
  std::vector<int> to_perm;  // caller slot -> slot in the permuted upper triangle (Ap, Ai)
  std::vector<int> Ap, Ai;   // permuted upper triangle, compressed columns, rows ascending
  std::vector<int> Lp, Li;   // strictly lower part of L, compressed columns, rows ascending
};

// AMD ordering, elimination tree and the pattern of L of the caller's upper-triangle pattern.
SparseSymbolic analyze_sparse(int n, const std::vector<int>& colptr, const std::vector<int>& rowind);

// Whether L's columns share enough of their patterns for dense blocks to pay (cost model
// in supernodal_solver.cpp), and the supernodal Cholesky over that analysis.
bool supernodal_pays(const SparseSymbolic& sym);
std::unique_ptr<SymmetricSolver> make_supernodal_solver(SparseSymbolic sym);

}  // namespace twin::mbs
