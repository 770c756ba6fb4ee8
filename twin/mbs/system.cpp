#include "twin/mbs/system.hpp"

#include "twin/mbs/dense_kernels.hpp"

#include <sstream>
#include <stdexcept>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

// The products and the assembly below are loops of gathers and scatters that GCC does
// not vectorize; at -O2 it does not unroll them either, and their loop control then costs
// as much as their arithmetic (the car: 9.9 instructions per Jacobian pair assembled).
#define TWIN_UNROLL4 _Pragma("GCC unroll 4")

namespace twin::mbs {

System::System(const Model& m, LinearSolverKind kind, int dense_below) : m_(m) {
  phi = phi_t = phi_tt = jdot = Eigen::VectorXd::Zero(m.nc);
  trig_.assign(static_cast<size_t>(m.nq), TrigCache{});
  Q = Eigen::VectorXd::Zero(m.nq);
  int off = 0;
  for (size_t i = 0; i < m.constraints.size(); ++i) {
    const auto& c = m.constraints[i];
    jac_offset_.push_back(off);
    cslots_.push_back({m.constraint_row[i], c->rows(), c->cols(), off, c->dofs().data()});
    if (c->time_dependent()) rheonomic_.push_back(static_cast<int>(i));
    off += c->rows() * c->cols();
  }
  jac_.assign(static_cast<size_t>(off), 0.0);
  int koff = 0, qoff = 0;
  for (const auto& f : m.forces) {
    if (f->inertial()) inertial_.push_back(static_cast<int>(force_offset_.size()));
    if (f->has_tangents()) tangent_forces_.push_back(static_cast<int>(force_offset_.size()));
    force_offset_.push_back(koff);
    force_q_offset_.push_back(qoff);
    koff += f->cols() * f->cols();
    qoff += f->cols();
  }
  K_.assign(static_cast<size_t>(koff), 0.0);
  C_.assign(static_cast<size_t>(koff), 0.0);
  Mi_.assign(static_cast<size_t>(koff), 0.0);
  Qf_.assign(static_cast<size_t>(qoff), 0.0);
  build_pattern(kind, dense_below);
  build_tangent_pattern();
}

// Blocks of at least this many coordinates go dense (gather, block product, scatter); the
// smaller ones merge into one compressed-row matrix, where a 2 x 2 or 4 x 4 block costs
// less than a block product's set-up (the N = 40 four-bar's 4-coordinate bars: 26 k ->
// 65 k instructions per step for its products all dense; the car's 7- to 12-coordinate
// blocks: 9.3 k -> 5 k per product dense; 6 rather than 8: the car 383 k -> 380 k, the
// scooter 34.7 k -> 33.4 k per step).
constexpr int kDenseBlockMin = 6;

void System::build_tangent_pattern() {
  const int n = m_.nq;
  // Mass blocks over the same coordinates (a knuckle and the rotor lumped into it) sum.
  std::map<std::vector<int>, Eigen::MatrixXd> mass;
  for (const auto& b : m_.mass) {
    auto [it, fresh] = mass.try_emplace(b.dofs, b.M);
    if (!fresh) it->second += b.M;
  }
  int offset = 0;
  size_t max_k = 0;
  auto add_block = [&](const int* dofs, int k, int force) {
    DenseBlock d{dofs, k, k + kernels::kSlack, offset, force};
    offset += d.ld * k;
    max_k = std::max(max_k, static_cast<size_t>(k));
    w_blocks_.push_back(d);
  };
  std::vector<std::set<int>> rows(static_cast<size_t>(n));  // the small blocks' pattern
  auto add_small = [&](const std::vector<int>& dofs) {
    for (int a : dofs)
      for (int c : dofs) rows[static_cast<size_t>(a)].insert(c);
  };
  w_mass_dofs_.reserve(mass.size());
  for (const auto& [dofs, M] : mass) {
    if (static_cast<int>(dofs.size()) < kDenseBlockMin) {
      add_small(dofs);
      continue;
    }
    w_mass_dofs_.push_back(dofs);
    add_block(w_mass_dofs_.back().data(), static_cast<int>(dofs.size()), -1);
  }
  w_mass_blocks_ = w_blocks_.size();
  std::vector<int> with_w = tangent_forces_;
  for (int i : inertial_)
    if (std::find(with_w.begin(), with_w.end(), i) == with_w.end()) with_w.push_back(i);
  for (int i : with_w) {
    const auto& f = *m_.forces[static_cast<size_t>(i)];
    if (f.cols() >= kDenseBlockMin) {
      add_block(f.dofs().data(), f.cols(), i);
    } else {
      add_small(f.dofs());
      w_small_forces_.push_back(i);
    }
  }
  w_block_val_.assign(static_cast<size_t>(offset), 0.0);
  size_t b = 0;
  for (const auto& [dofs, M] : mass) {  // symmetric part, column-major
    if (static_cast<int>(dofs.size()) < kDenseBlockMin) continue;
    const DenseBlock& d = w_blocks_[b++];
    for (int c = 0; c < d.k; ++c)
      for (int a = 0; a < d.k; ++a) w_block_val_[static_cast<size_t>(d.offset + c * d.ld + a)] = 0.5 * (M(a, c) + M(c, a));
  }
  w_x_.assign(max_k + kernels::kSlack, 0.0);
  w_y_.assign(max_k + kernels::kSlack, 0.0);
  // The small blocks in compressed rows (both triangles).
  w_rowptr_.assign(1, 0);
  w_col_.clear();
  for (const auto& r : rows) {
    w_col_.insert(w_col_.end(), r.begin(), r.end());
    w_rowptr_.push_back(static_cast<int>(w_col_.size()));
  }
  const auto slot = [&](int i, int j) {
    const auto first = w_col_.begin() + w_rowptr_[static_cast<size_t>(i)];
    const auto last = w_col_.begin() + w_rowptr_[static_cast<size_t>(i) + 1];
    return static_cast<int>(std::lower_bound(first, last, j) - w_col_.begin());
  };
  w_csr_mass_.assign(w_col_.size(), 0.0);
  for (const auto& [dofs, M] : mass) {
    if (static_cast<int>(dofs.size()) >= kDenseBlockMin) continue;
    for (size_t a = 0; a < dofs.size(); ++a)
      for (size_t c = 0; c < dofs.size(); ++c)
        w_csr_mass_[static_cast<size_t>(slot(dofs[a], dofs[c]))] +=
            0.5 * (M(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(c)) + M(static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(a)));
  }
  w_slot_.assign(K_.size(), 0);
  for (int i : w_small_forces_) {
    const auto& dofs = m_.forces[static_cast<size_t>(i)]->dofs();
    const size_t k = dofs.size(), off = static_cast<size_t>(force_offset_[static_cast<size_t>(i)]);
    for (size_t a = 0; a < k; ++a)
      for (size_t c = 0; c < k; ++c) w_slot_[off + a * k + c] = slot(dofs[a], dofs[c]);
  }
  w_csr_val_ = w_csr_mass_;
}

void System::build_tangent(bool mass, double cc, double ck) const {
  // The symmetric part of each block, as the assembly takes it: one triangle, mirrored.
  w_block_zero_.assign(w_blocks_.size(), !mass);  // (the mass blocks)
  for (size_t b = w_mass_blocks_; b < w_blocks_.size(); ++b) {
    const DenseBlock& d = w_blocks_[b];
    const size_t i = static_cast<size_t>(d.force), off = static_cast<size_t>(force_offset_[i]);
    const bool tangent = m_.forces[i]->has_tangents() && (cc != 0.0 || ck != 0.0);
    const bool inertial = m_.forces[i]->inertial() && mass;
    w_block_zero_[b] = !tangent && !inertial;
    if (w_block_zero_[b]) continue;
    const double* K = K_.data() + off;
    const double* C = C_.data() + off;
    const double* Mi = Mi_.data() + off;
    double* W = w_block_val_.data() + d.offset;
    const int k = d.k, ld = d.ld;
    const double hc = 0.5 * cc, hk = 0.5 * ck;
    for (int c = 0; c < k; ++c)
      for (int a = 0; a <= c; ++a) {
        const int ac = a * k + c, ca = c * k + a;
        double v = 0.0;
        if (tangent) v = hc * (C[ac] + C[ca]) + hk * (K[ac] + K[ca]);
        if (inertial) v += 0.5 * (Mi[ac] + Mi[ca]);
        W[c * ld + a] = v;
        W[a * ld + c] = v;
      }
  }
  if (mass)
    std::copy(w_csr_mass_.begin(), w_csr_mass_.end(), w_csr_val_.begin());
  else
    std::fill(w_csr_val_.begin(), w_csr_val_.end(), 0.0);
  for (int fi : w_small_forces_) {
    const size_t i = static_cast<size_t>(fi), off = static_cast<size_t>(force_offset_[i]);
    const bool tangent = m_.forces[i]->has_tangents(), inertial = m_.forces[i]->inertial() && mass;
    const size_t k = m_.forces[i]->dofs().size();
    const double* K = K_.data() + off;
    const double* C = C_.data() + off;
    const double* Mi = Mi_.data() + off;
    const int* slot = w_slot_.data() + off;
    for (size_t a = 0; a < k; ++a)
      for (size_t c = 0; c < k; ++c) {
        const size_t ac = a * k + c, ca = c * k + a;
        double v = 0.0;
        if (tangent) v = cc * (C[ac] + C[ca]) + ck * (K[ac] + K[ca]);
        if (inertial) v += Mi[ac] + Mi[ca];
        w_csr_val_[static_cast<size_t>(slot[ac])] += 0.5 * v;
      }
  }
  w_mass_ = mass;
  w_cc_ = cc;
  w_ck_ = ck;
  w_valid_ = true;
}

System::~System() = default;

EvalContext System::context(const Data& d, const double* q, const double* qd, double t) const {
  EvalContext x;
  x.t = t;
  x.q = q;
  x.qd = qd;
  x.qdd = d.qdd.size() ? d.qdd.data() : nullptr;
  x.trig = trig_.data();
  if (d.force_state.size()) x.force_state = d.force_state.data();
  if (d.applied_force.size() == m_.nq) x.applied_force = d.applied_force.data();
  if (d.input_value.size()) {
    x.input_value = d.input_value.data();
    x.input_rate = d.input_rate.data();
    x.input_accel = d.input_accel.data();
  }
  return x;
}

void System::build_pattern(LinearSolverKind kind, int dense_below) {
  const int n = m_.nq;
  dense_ = kind == LinearSolverKind::dense || (kind == LinearSolverKind::automatic && n < dense_below);
  if (dense_) {
    solver_ = make_dense_solver(n);
  } else {
    // Column j holds rows i <= j (upper triangle), sorted, diagonal last.
    std::vector<std::set<int>> rows(static_cast<size_t>(n));
    auto add = [&](const std::vector<int>& dofs) {
      for (int a : dofs)
        for (int b : dofs) rows[static_cast<size_t>(std::max(a, b))].insert(std::min(a, b));
    };
    for (int j = 0; j < n; ++j) rows[static_cast<size_t>(j)].insert(j);
    for (const auto& b : m_.mass) add(b.dofs);
    for (const auto& c : m_.constraints) add(c->dofs());
    for (const auto& f : m_.forces) add(f->dofs());
    colptr_.assign(static_cast<size_t>(n) + 1, 0);
    rowind_.clear();
    for (int j = 0; j < n; ++j) {
      colptr_[static_cast<size_t>(j)] = static_cast<int>(rowind_.size());
      for (int i : rows[static_cast<size_t>(j)]) rowind_.push_back(i);
    }
    colptr_[static_cast<size_t>(n)] = static_cast<int>(rowind_.size());
    solver_ = make_sparse_solver(kind, n, colptr_, rowind_);
  }
  for (const auto& b : m_.mass) mass_blocks_.push_back(make_block(b.dofs));
  // M is constant: its scattered values are computed once.
  mass_values_.assign(dense_ ? static_cast<size_t>(n) * n : rowind_.size(), 0.0);
  for (size_t i = 0; i < m_.mass.size(); ++i) scatter(mass_blocks_[i], m_.mass[i].M.data(), 1.0, mass_values_.data());
  for (const auto& c : m_.constraints) constraint_blocks_.push_back(make_block(c->dofs()));
  jac_row_.clear();
  jac_dof_.clear();
  jac_leads_.clear();
  jac_pair_slot_.clear();
  for (size_t i = 0; i < cslots_.size(); ++i) {
    const ConstraintSlot& cs = cslots_[i];
    const int* slots = constraint_blocks_[i].slot.data();
    for (int r = 0; r < cs.rows; ++r) {
      const int first = cs.jac + r * cs.cols;
      for (int a = 0; a < cs.cols; ++a) {
        jac_row_.push_back(cs.row + r);
        jac_dof_.push_back(cs.dofs[a]);
        const int begin = static_cast<int>(jac_pair_slot_.size());
        for (int c = a; c < cs.cols; ++c) {
          jac_pair_slot_.push_back(slots[a * cs.cols + c]);
        }
        jac_leads_.push_back({first + a, cs.row + r, begin, static_cast<int>(jac_pair_slot_.size())});
      }
    }
  }
  for (const auto& f : m_.forces) force_blocks_.push_back(make_block(f->dofs()));
  std::vector<int> all(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) all[static_cast<size_t>(j)] = j;
  diag_slot_.resize(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    diag_slot_[static_cast<size_t>(j)] = dense_ ? j * n + j : colptr_[static_cast<size_t>(j) + 1] - 1;
  }
}

System::Block System::make_block(const std::vector<int>& dofs) const {
  Block b;
  b.dofs = &dofs;
  const int k = static_cast<int>(dofs.size()), n = m_.nq;
  b.slot.resize(static_cast<size_t>(k) * k);
  for (int a = 0; a < k; ++a)
    for (int c = 0; c < k; ++c) {
      const int i = std::max(dofs[a], dofs[c]), j = std::min(dofs[a], dofs[c]);
      int s;
      if (dense_) {
        s = j * n + i;  // column-major lower: A(i, j), i >= j
      } else {
        // upper: row j of column i
        const auto first = rowind_.begin() + colptr_[static_cast<size_t>(i)];
        const auto last = rowind_.begin() + colptr_[static_cast<size_t>(i) + 1];
        s = static_cast<int>(std::lower_bound(first, last, j) - rowind_.begin());
      }
      b.slot[static_cast<size_t>(a * k + c)] = s;
    }
  return b;
}

// values[entry(a, c)] += scale * sym(B)(a, c) + scale2 * sym(B2)(a, c) (B2 optional), over
// the block's upper triangle: (a, c) and (c, a) land in one entry.
void System::scatter(const Block& b, const double* B, double scale, double* values, const double* B2,
                     double scale2) const {
  const int k = static_cast<int>(b.dofs->size());
  const double h = 0.5 * scale, h2 = 0.5 * scale2;
  for (int a = 0; a < k; ++a) {
    const int* slot = b.slot.data() + static_cast<size_t>(a) * k;
    const double* ra = B + a * k;
    values[slot[a]] += scale * ra[a] + (B2 ? scale2 * B2[a * k + a] : 0.0);
    if (B2) {
      const double* r2 = B2 + a * k;
      for (int c = a + 1; c < k; ++c) values[slot[c]] += h * (ra[c] + B[c * k + a]) + h2 * (r2[c] + B2[c * k + a]);
    } else {
      for (int c = a + 1; c < k; ++c) values[slot[c]] += h * (ra[c] + B[c * k + a]);
    }
  }
}

void System::eval_constraints(const EvalContext& x, bool jacobian) {
  const auto& cs = m_.constraints;
  if (jacobian) std::fill(jac_.begin(), jac_.end(), 0.0);
  for (size_t i = 0; i < cs.size(); ++i)
    cs[i]->evaluate(x, phi.data() + m_.constraint_row[i], jacobian ? jac_.data() + jac_offset_[i] : nullptr);
}

void System::eval_time_terms(const EvalContext& x) {
  // Phi_t and Phi_tt stay zero (from the constructor) outside the rheonomic constraints.
  const auto& cs = m_.constraints;
  for (int i : rheonomic_) {
    const int r = m_.constraint_row[static_cast<size_t>(i)];
    cs[static_cast<size_t>(i)]->time_derivatives(x, phi_t.data() + r, phi_tt.data() + r);
  }
}

void System::eval_jdot(const EvalContext& x) {
  const auto& cs = m_.constraints;
  for (size_t i = 0; i < cs.size(); ++i) cs[i]->jdot_qd(x, jdot.data() + m_.constraint_row[i]);
}

void System::eval_forces(const EvalContext& x, bool tangents) {
  Q = m_.gravity_force;
  if (x.applied_force) Q += Eigen::Map<const Eigen::VectorXd>(x.applied_force, m_.nq);
  if (m_.forces.empty()) return;
  std::fill(Qf_.begin(), Qf_.end(), 0.0);
  if (tangents) {
    std::fill(K_.begin(), K_.end(), 0.0);
    std::fill(C_.begin(), C_.end(), 0.0);
  }
  for (size_t i = 0; i < m_.forces.size(); ++i) {
    const auto& f = m_.forces[i];
    double* q = Qf_.data() + force_q_offset_[i];
    f->evaluate(x, q, tangents ? K_.data() + force_offset_[i] : nullptr,
                tangents ? C_.data() + force_offset_[i] : nullptr);
    const auto& dofs = f->dofs();
    for (size_t a = 0; a < dofs.size(); ++a) Q[dofs[a]] += q[a];
  }
  if (tangents) {
    eval_inertia(x);
    w_valid_ = false;
  }
  // A NaN from a finite state stops the run naming the element that produced it (v - v
  // is 0 for finite v). From a state that is itself not finite (a diverging Newton
  // iteration), the step fails as it would anyway and the caller can retry it smaller.
  double bad = 0.0;
  for (double v : Qf_) bad += v - v;
  if (bad != 0.0) report_non_finite_force(x);
}

void System::eval_inertia(const EvalContext& x) {
  for (int i : inertial_) {
    const size_t k = static_cast<size_t>(m_.forces[static_cast<size_t>(i)]->cols());
    double* B = Mi_.data() + force_offset_[static_cast<size_t>(i)];
    std::fill_n(B, k * k, 0.0);
    m_.forces[static_cast<size_t>(i)]->inertia(x, B);
  }
  if (!inertial_.empty()) w_valid_ = false;
}

void System::report_non_finite_force(const EvalContext& x) const {
  for (int i = 0; i < m_.nq; ++i)
    if (!std::isfinite(x.q[i]) || !std::isfinite(x.qd[i])) return;
  for (size_t i = 0; i < m_.forces.size(); ++i) {
    const double* q = Qf_.data() + force_q_offset_[i];
    for (size_t a = 0; a < m_.forces[i]->dofs().size(); ++a) {
      if (std::isfinite(q[a])) continue;
      std::ostringstream os;
      os << "force element '" << m_.forces[i]->label() << "' gave a non-finite generalized force (on "
         << m_.coords[static_cast<size_t>(m_.forces[i]->dofs()[a])].name << ") at t = " << x.t
         << " s from a finite state";
      throw std::runtime_error(os.str());
    }
  }
}

void System::jac_times(const double* v, double* out) const {
  std::fill_n(out, m_.nc, 0.0);
  const size_t n = jac_.size();
  const double* J = jac_.data();
  const int* row = jac_row_.data();
  const int* dof = jac_dof_.data();
  TWIN_UNROLL4
  for (size_t k = 0; k < n; ++k) out[row[k]] += J[k] * v[dof[k]];
}

void System::jac_transpose_add(const double* w, double* out) const {
  const size_t n = jac_.size();
  const double* J = jac_.data();
  const int* row = jac_row_.data();
  const int* dof = jac_dof_.data();
  TWIN_UNROLL4
  for (size_t k = 0; k < n; ++k) out[dof[k]] += J[k] * w[row[k]];
}

namespace {

// out += B v over dense blocks: gather the block's coordinates, multiply, scatter.
TWIN_SIMD_CLONES
void block_products(const DenseBlock* blocks, size_t count, const double* vals, const double* v,
                    double* out, double* x, double* y, const char* skip = nullptr) {
  for (size_t b = 0; b < count; ++b) {
    if (skip && skip[b]) continue;
    const DenseBlock& d = blocks[b];
    const int k = d.k;
    for (int a = 0; a < k; ++a) x[a] = v[d.dofs[a]];
    std::fill_n(y, k + kernels::kSlack, 0.0);
    kernels::gemv_sub(k, k, vals + d.offset, d.ld, x, 1, y);  // y = -B x
    for (int a = 0; a < k; ++a) out[d.dofs[a]] -= y[a];
  }
}

}  // namespace

void System::csr_add(const double* val, const double* v, double* out) const {
  const int n = m_.nq;
  const int* rp = w_rowptr_.data();
  const int* col = w_col_.data();
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    TWIN_UNROLL4
    for (int k = rp[i]; k < rp[i + 1]; ++k) s += val[k] * v[col[k]];
    out[i] += s;
  }
}

void System::mass_add(const double* v, double* out) const {
  if (!w_col_.empty()) csr_add(w_csr_mass_.data(), v, out);
  block_products(w_blocks_.data(), w_mass_blocks_, w_block_val_.data(), v, out, w_x_.data(), w_y_.data());
}

void System::tangent_add(bool mass, double cc, double ck, const double* v, double* out) const {
  if (!w_valid_ || mass != w_mass_ || cc != w_cc_ || ck != w_ck_) build_tangent(mass, cc, ck);
  if (!w_col_.empty()) csr_add(w_csr_val_.data(), v, out);
  block_products(w_blocks_.data(), w_blocks_.size(), w_block_val_.data(), v, out, w_x_.data(), w_y_.data(),
                 w_block_zero_.data());
}

Eigen::VectorXd System::row_norms_squared() const {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(m_.nc);
  for (size_t i = 0; i < m_.constraints.size(); ++i) {
    const int rows = m_.constraints[i]->rows(), cols = m_.constraints[i]->cols();
    const double* J = jac_.data() + jac_offset_[i];
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) out[m_.constraint_row[i] + r] += J[r * cols + c] * J[r * cols + c];
  }
  return out;
}

double System::mean_mass_diagonal() const {
  double sum = 0.0;
  int n = 0;
  for (const auto& b : m_.mass)
    for (Eigen::Index i = 0; i < b.M.rows(); ++i) {
      sum += b.M(i, i);
      ++n;
    }
  return n ? sum / n : 1.0;
}

void System::assemble(double cm, double cc, double ck, double cj, const double* row_weight) {
  double* values = solver_->values();
  const size_t nv = dense_ ? static_cast<size_t>(m_.nq) * m_.nq : rowind_.size();
  if (cm == 1.0)
    std::copy(mass_values_.begin(), mass_values_.end(), values);
  else if (cm == 0.0)
    std::fill_n(values, nv, 0.0);
  else
    for (size_t i = 0; i < nv; ++i) values[i] = cm * mass_values_[i];
  if (cj != 0.0) {
    // J^T W J is symmetric: its upper triangle, one pair of entries of a row at a time.
    const double* J = jac_.data();
    const int* ps = jac_pair_slot_.data();
    for (const JacLead& l : jac_leads_) {
      const double wa = cj * (row_weight ? row_weight[l.row] : 1.0) * J[l.a];
      // The pair entries are the row's entries from column a on, contiguous in jac_.
      const double* Jr = J + l.a - l.begin;
      TWIN_UNROLL4
      for (int k = l.begin; k < l.end; ++k) values[ps[k]] += wa * Jr[k];
    }
  }
  if (cm != 0.0)
    for (int i : inertial_) scatter(force_blocks_[static_cast<size_t>(i)], Mi_.data() + force_offset_[static_cast<size_t>(i)], cm, values);
  for (int fi : tangent_forces_) {
    const size_t i = static_cast<size_t>(fi);
    const double* K = K_.data() + force_offset_[i];
    const double* C = C_.data() + force_offset_[i];
    if (ck != 0.0 && cc != 0.0)
      scatter(force_blocks_[i], K, ck, values, C, cc);
    else if (ck != 0.0)
      scatter(force_blocks_[i], K, ck, values);
    else if (cc != 0.0)
      scatter(force_blocks_[i], C, cc, values);
  }
}

}  // namespace twin::mbs
