#pragma once
// Evaluation of a Model's constraints and forces at a state, and assembly of the
// symmetric system matrices every formulation solves with:
//   A = cm M + cc C + ck K + cj Phi_q^T diag(w) Phi_q
// (M with the inertial force elements' mass blocks, Force::inertia, as last evaluated)
// over one sparsity pattern fixed per model (mass blocks, constraint blocks, force blocks,
// the diagonal), so the symbolic factorization is done once and a step never allocates.
// Non-symmetric tangents (friction, some dampers) enter through their symmetric part: the
// Newton iteration then converges linearly instead of quadratically, to the same answer.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "twin/mbs/data.hpp"
#include "twin/mbs/integrator.hpp"
#include "twin/mbs/linear_solvers.hpp"

namespace twin::mbs {

// A dense block of a product matrix over some coordinates (System's mass and tangent
// products): column-major at `offset`, k x k with ld - k rows of zeros below.
struct DenseBlock {
  const int* dofs;
  int k, ld, offset;
  int force;  // the force element it comes from, -1 for a mass block
};

class System {
 public:
  System(const Model& m, LinearSolverKind kind, int dense_below);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  const Model& model() const { return m_; }
  EvalContext context(const Data& d, const double* q, const double* qd, double t) const;

  // Stage 1: Phi (nc) and, with jacobian, the element Jacobian blocks.
  void eval_constraints(const EvalContext& x, bool jacobian);
  // Stage 2: Phi_t, Phi_tt (nc) of rheonomic constraints (zero elsewhere).
  bool rheonomic() const { return !rheonomic_.empty(); }
  void eval_time_terms(const EvalContext& x);
  // Stage 3: (d/dt Phi_q) qd (nc).
  void eval_jdot(const EvalContext& x);
  // Stage 4: Q = gravity + forces (nq) and, with tangents, the element K and C blocks.
  // Throws std::runtime_error naming the element (and the time) when a force is not finite
  // at a finite state.
  void eval_forces(const EvalContext& x, bool tangents);
  // The inertial elements' mass blocks alone (eval_forces with tangents includes them).
  void eval_inertia(const EvalContext& x);

  // out = Phi_q v (nc); out += Phi_q^T w (nq); out += M v (nq).
  void jac_times(const double* v, double* out) const;
  void jac_transpose_add(const double* w, double* out) const;
  void mass_add(const double* v, double* out) const;  // the constant M only
  // out += W v, W = M + inertia blocks + cc C + ck K (the symmetric part of each block, as
  // assemble() takes it), from one compressed-row matrix merged once per tangent
  // evaluation (a projection and matrix-R's tangent take several products of it).
  void tangent_add(double cc, double ck, const double* v, double* out) const { tangent_add(true, cc, ck, v, out); }
  // The same with or without the mass part (M and the inertia blocks): without, cc C + ck K
  // over the force elements' blocks alone.
  void tangent_add(bool mass, double cc, double ck, const double* v, double* out) const;

  // Assembles A into the solver's values (row_weight: per constraint row, null = 1), then
  // optionally adds a diagonal, then factorizes.
  void assemble(double cm, double cc, double ck, double cj, const double* row_weight);
  void add_diagonal(int coord, double value) { solver_->values()[diag_slot_[static_cast<size_t>(coord)]] += value; }
  bool factorize(int* failed_column) { return solver_->factorize(failed_column); }
  double mean_mass_diagonal() const;
  Eigen::VectorXd row_norms_squared() const;  // |Phi_q row|^2 from the last Jacobian
  void solve(const double* b, double* x) { solver_->solve(b, x); }
  void solve_unit(int k, double* x) { solver_->solve_unit(k, x, m_.nq); }
  // X(:, c) = A^-1 e_{ks[c]}: X column-major, nq x ks.size().
  void solve_units(const std::vector<int>& ks, double* X) {
    solver_->solve_units(ks.data(), static_cast<int>(ks.size()), X, m_.nq, m_.nq);
  }
  std::string solver_name() const { return solver_->name(); }
  bool dense() const { return dense_; }

  // Results of the stages (sizes nc / nq).
  Eigen::VectorXd phi, phi_t, phi_tt, jdot;
  Eigen::VectorXd Q;

 private:
  void report_non_finite_force(const EvalContext& x) const;  // throws unless the state is not finite
  struct Block {
    const std::vector<int>* dofs;
    std::vector<int> slot;  // k*k entries: index into values of the stored entry of (a, c)
  };
  void build_pattern(LinearSolverKind kind, int dense_below);
  Block make_block(const std::vector<int>& dofs) const;
  void scatter(const Block& b, const double* B, double scale, double* values, const double* B2 = nullptr,
               double scale2 = 0.0) const;

  const Model& m_;
  // Per constraint, what the products need without virtual calls: first row in Phi,
  // rows, cols, offset of its Jacobian block (rows x cols, row-major) in jac_, dofs.
  struct ConstraintSlot {
    int row, rows, cols, jac;
    const int* dofs;
  };
  std::vector<ConstraintSlot> cslots_;
  std::vector<int> rheonomic_;  // constraints with Phi_t (drivers)
  // Every entry k of jac_ flattened: its row in Phi and its coordinate, so the products
  // are single loops (the nested loops over blocks of 1 to 4 columns cost more in loop
  // control than in flops); and the pairs of entries of one row whose product lands in
  // the upper triangle of Phi_q^T W Phi_q, with the slot it lands in.
  std::vector<int> jac_row_, jac_dof_;
  // Phi_q^T W Phi_q over pairs of Jacobian entries of one row: for each entry a of a row,
  // w[row] jac_[a] is formed once and multiplies the entries c >= a of the same row.
  struct JacLead {
    int a, row, begin, end;  // pairs [begin, end) of jac_pair_slot_: jac_[a + k - begin] -> values[slot k]
  };
  std::vector<JacLead> jac_leads_;
  std::vector<int> jac_pair_slot_;
  std::vector<int> jac_offset_;
  std::vector<double> jac_;
  std::vector<int> force_offset_;  // force i: cols x cols blocks in K_ and C_, cols in Qf_
  std::vector<int> force_q_offset_;
  std::vector<double> K_, C_, Qf_;
  std::vector<double> Mi_;     // inertial elements' -dQ/dqdd, at force_offset_
  std::vector<int> inertial_;  // indices of the inertial force elements
  std::vector<int> tangent_forces_;  // indices of the force elements with K or C
  // W of tangent_add and M of mass_add: the mass blocks summed per set of coordinates
  // (constant), then one block per force element with tangents or an inertia block,
  // cc sym(C) + ck sym(K) + sym(Mi), refilled for (w_mass_, w_cc_, w_ck_) when those
  // change (without the mass part: the mass blocks and sym(Mi) left out) (a block that is zero then, flagged in w_block_zero_, is skipped). Large
  // blocks as dense blocks over their coordinates (a product gathers, multiplies a dense
  // block, scatters), the small ones merged into one compressed-row matrix (both
  // triangles; the constant mass part, each small force block entry's slot).
  void build_tangent_pattern();
  void build_tangent(bool mass, double cc, double ck) const;
  std::vector<DenseBlock> w_blocks_;
  size_t w_mass_blocks_ = 0;  // the first ones: M
  std::vector<std::vector<int>> w_mass_dofs_;
  mutable std::vector<double> w_block_val_;
  mutable std::vector<char> w_block_zero_;
  mutable std::vector<double> w_x_, w_y_;  // a block's gathered vector and product
  std::vector<int> w_small_forces_;
  std::vector<int> w_rowptr_, w_col_, w_slot_;
  std::vector<double> w_csr_mass_;
  mutable std::vector<double> w_csr_val_;
  void csr_add(const double* val, const double* v, double* out) const;
  mutable bool w_mass_ = true;
  mutable double w_cc_ = 0.0, w_ck_ = 0.0;
  mutable bool w_valid_ = false;
  std::vector<Block> mass_blocks_, constraint_blocks_, force_blocks_;
  std::vector<int> diag_slot_;
  std::vector<double> mass_values_;  // M scattered into the pattern, once
  // Sparse pattern (upper triangle, CSC, diagonal last in each column): column pointers
  // and row indices. Dense: column-major, lower triangle used.
  std::vector<int> colptr_, rowind_;
  bool dense_ = false;
  std::unique_ptr<SymmetricSolver> solver_;
  // cos/sin per coordinate for the contexts this System makes (EvalContext::cos_sin):
  // scratch of this System's owner, so mutable behind the const context().
  mutable std::vector<TrigCache> trig_;
};

}  // namespace twin::mbs
