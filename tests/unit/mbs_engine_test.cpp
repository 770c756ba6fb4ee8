// The natural-coordinate engine checked by identities and physics, not by stored numbers:
//  1. every constraint's Jacobian, (d/dt Phi_q) qd and Phi_t, Phi_tt against central
//     differences at random (seeded) states;
//  2. mass matrices against the rigid-body kinetic energy, gravity against m g . dr_cog;
//  3. kinematics: four-bar assembly, non-assembling and singular models;
//  4. dynamics: free body under gravity, double-pendulum energy and order of accuracy;
//  5. a driven mechanism follows its driver;
//  6. Integrator::step does not allocate (operator new, malloc and CHOLMOD's allocator).
#include <gtest/gtest.h>

#include <suitesparse/SuiteSparse_config.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <new>
#include <sstream>
#include <random>
#include <string>

#include "twin/mbs/constraints.hpp"
#include "twin/mbs/integrator.hpp"
#include "twin/mbs/linear_solvers.hpp"
#include "twin/mbs/model_builder.hpp"

// ---- allocation counting ----------------------------------------------------------------
// Counting is enabled per thread and only inside the measured region. operator new is
// replaced (all forms); malloc, calloc and realloc are interposed (forwarding to glibc's
// __libc_* entry points, which is what malloc itself is), because Eigen allocates through
// std::malloc, not operator new; CHOLMOD allocates through SuiteSparse_config's function
// pointers (malloc by default), which are wrapped in the test to attribute its share.
namespace alloc_count {
thread_local bool enabled = false;
thread_local long news = 0;        // operator new calls
thread_local long mallocs = 0;     // malloc/calloc/realloc calls (any caller)
thread_local long suitesparse = 0; // of which through SuiteSparse_config (CHOLMOD)
}  // namespace alloc_count

#if !defined(__SANITIZE_ADDRESS__) && defined(__GLIBC__)
#define TWIN_TEST_COUNTS_MALLOC 1
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) noexcept {
  if (alloc_count::enabled) ++alloc_count::mallocs;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) noexcept {
  if (alloc_count::enabled) ++alloc_count::mallocs;
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) noexcept {
  if (alloc_count::enabled) ++alloc_count::mallocs;
  return __libc_realloc(p, n);
}
}
namespace {
void* raw_alloc(std::size_t n) { return __libc_malloc(n ? n : 1); }
void* raw_aligned(std::size_t n, std::size_t a) { return __libc_memalign(a, n ? n : 1); }
void raw_free(void* p) { __libc_free(p); }
}  // namespace
#else
#define TWIN_TEST_COUNTS_MALLOC 0
namespace {
void* raw_alloc(std::size_t n) { return std::malloc(n ? n : 1); }
void* raw_aligned(std::size_t n, std::size_t a) { return std::aligned_alloc(a, (n + a - 1) / a * a); }
void raw_free(void* p) { std::free(p); }
}  // namespace
#endif

namespace {
void* counted_new(std::size_t n) {
  if (alloc_count::enabled) ++alloc_count::news;
  void* p = raw_alloc(n);
  if (!p) throw std::bad_alloc();
  return p;
}
void* counted_new_aligned(std::size_t n, std::align_val_t a) {
  if (alloc_count::enabled) ++alloc_count::news;
  void* p = raw_aligned(n, static_cast<std::size_t>(a));
  if (!p) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(std::size_t n) { return counted_new(n); }
void* operator new[](std::size_t n) { return counted_new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try { return counted_new(n); } catch (...) { return nullptr; }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try { return counted_new(n); } catch (...) { return nullptr; }
}
void* operator new(std::size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try { return counted_new_aligned(n, a); } catch (...) { return nullptr; }
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  try { return counted_new_aligned(n, a); } catch (...) { return nullptr; }
}
void operator delete(void* p) noexcept { raw_free(p); }
void operator delete[](void* p) noexcept { raw_free(p); }
void operator delete(void* p, std::size_t) noexcept { raw_free(p); }
void operator delete[](void* p, std::size_t) noexcept { raw_free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { raw_free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { raw_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { raw_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { raw_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { raw_free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { raw_free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { raw_free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { raw_free(p); }

namespace twin::mbs {
namespace {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec2 = Eigen::Vector2d;

// ---- helpers ----------------------------------------------------------------------------

// A state at which elements are evaluated: q, qd, t and model inputs u(t) with their
// derivatives (u_k(t) = 0.1 + 0.3 sin(2 t + k), so derivatives in time are consistent).
struct State {
  Eigen::VectorXd q, qd, in_v, in_r, in_a;
  double t = 0.0;
  void set_time(double time) {
    t = time;
    for (Eigen::Index k = 0; k < in_v.size(); ++k) {
      const double a = 2.0 * t + static_cast<double>(k);
      in_v[k] = 0.1 + 0.3 * std::sin(a);
      in_r[k] = 0.6 * std::cos(a);
      in_a[k] = -1.2 * std::sin(a);
    }
  }
  EvalContext ctx() const {
    EvalContext x;
    x.t = t;
    x.q = q.data();
    x.qd = qd.data();
    if (in_v.size()) {
      x.input_value = in_v.data();
      x.input_rate = in_r.data();
      x.input_accel = in_a.data();
    }
    return x;
  }
};

State random_state(const Model& m, unsigned seed, double spread = 0.3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s;
  s.q = m.q0;
  s.qd = Eigen::VectorXd::Zero(m.nq);
  for (int i = 0; i < m.nq; ++i) {
    s.q[i] += spread * u(rng);
    s.qd[i] = u(rng);
  }
  const auto ni = static_cast<Eigen::Index>(m.inputs.size());
  s.in_v = s.in_r = s.in_a = Eigen::VectorXd::Zero(ni);
  s.set_time(0.37 + 0.5 * (u(rng) + 1.0));
  return s;
}

Eigen::VectorXd phi_of(const Constraint& c, const State& s, RowMat* jac = nullptr) {
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(c.rows());
  if (jac) *jac = RowMat::Zero(c.rows(), c.cols());
  c.evaluate(s.ctx(), phi.data(), jac ? jac->data() : nullptr);
  return phi;
}

// Phi_q(q) qd, over the constraint's dofs.
Eigen::VectorXd jac_times_qd(const Constraint& c, const State& s) {
  RowMat J;
  phi_of(c, s, &J);
  Eigen::VectorXd v(c.cols());
  for (int j = 0; j < c.cols(); ++j) v[j] = s.qd[c.dofs()[static_cast<size_t>(j)]];
  return J * v;
}

double max_abs(const Eigen::MatrixXd& a) { return a.size() ? a.cwiseAbs().maxCoeff() : 0.0; }

// For RecordProperty: 3 significant digits, any magnitude.
std::string sci(double v) {
  std::ostringstream os;
  os << std::scientific << std::setprecision(2) << v;
  return os.str();
}

// All four identities of one constraint at one state.
void expect_constraint_derivatives(const Constraint& c, const State& s) {
  SCOPED_TRACE(c.label());
  const int r = c.rows(), n = c.cols();
  ASSERT_GT(r, 0);
  ASSERT_EQ(static_cast<int>(c.dofs().size()), n);
  // Jacobian: central differences of phi, column by column.
  RowMat J;
  const Eigen::VectorXd phi0 = phi_of(c, s, &J);
  // The Jacobian must not depend on whether it was asked for.
  EXPECT_LE(max_abs(phi0 - phi_of(c, s)), 0.0);
  RowMat Jfd(r, n);
  for (int j = 0; j < n; ++j) {
    const int g = c.dofs()[static_cast<size_t>(j)];
    const double h = 1e-6 * std::max(1.0, std::abs(s.q[g]));
    State p = s, m = s;
    p.q[g] += h;
    m.q[g] -= h;
    Jfd.col(j) = (phi_of(c, p) - phi_of(c, m)) / (2.0 * h);
  }
  const double js = std::max(1.0, max_abs(J));
  EXPECT_LE(max_abs(J - Jfd), 1e-7 * js) << "Phi_q\n" << J << "\nfinite differences\n" << Jfd;

  // (d/dt Phi_q) qd = d/dh [Phi_q(q + h qd) qd] at h = 0.
  Eigen::VectorXd jd(r);
  c.jdot_qd(s.ctx(), jd.data());
  const double h = 1e-6;
  State p = s, m = s;
  p.q += h * s.qd;
  m.q -= h * s.qd;
  const Eigen::VectorXd jd_fd = (jac_times_qd(c, p) - jac_times_qd(c, m)) / (2.0 * h);
  EXPECT_LE(max_abs(jd - jd_fd), 1e-7 * std::max(1.0, max_abs(jd_fd)))
      << "jdot_qd " << jd.transpose() << "\nfinite differences " << jd_fd.transpose();

  // Phi_t and Phi_tt against differences in time (zero for scleronomic constraints).
  Eigen::VectorXd pt(r), ptt(r);
  c.time_derivatives(s.ctx(), pt.data(), ptt.data());
  const double ht = 1e-5;
  State tp = s, tm = s;
  tp.set_time(s.t + ht);
  tm.set_time(s.t - ht);
  const Eigen::VectorXd pt_fd = (phi_of(c, tp) - phi_of(c, tm)) / (2.0 * ht);
  Eigen::VectorXd ptp(r), ptm(r), dummy(r);
  c.time_derivatives(tp.ctx(), ptp.data(), dummy.data());
  c.time_derivatives(tm.ctx(), ptm.data(), dummy.data());
  const Eigen::VectorXd ptt_fd = (ptp - ptm) / (2.0 * ht);
  EXPECT_LE(max_abs(pt - pt_fd), 1e-7 * std::max(1.0, max_abs(pt_fd)))
      << "Phi_t " << pt.transpose() << " fd " << pt_fd.transpose();
  EXPECT_LE(max_abs(ptt - ptt_fd), 1e-6 * std::max(1.0, max_abs(ptt_fd)))
      << "Phi_tt " << ptt.transpose() << " fd " << ptt_fd.transpose();
  if (!c.time_dependent()) {
    EXPECT_EQ(max_abs(pt), 0.0);
    EXPECT_EQ(max_abs(ptt), 0.0);
  }
}

TimeFunction poly(std::vector<double> c) {
  TimeFunction f;
  f.kind = TimeFunction::Kind::polynomial;
  f.coeffs = std::move(c);
  return f;
}
TimeFunction sine(double offset, double amplitude, double omega, double phase) {
  TimeFunction f;
  f.kind = TimeFunction::Kind::sine;
  f.offset = offset;
  f.amplitude = amplitude;
  f.omega = omega;
  f.phase = phase;
  return f;
}
TimeFunction table(std::vector<double> t, std::vector<double> v) {
  TimeFunction f;
  f.kind = TimeFunction::Kind::table;
  f.times = std::move(t);
  f.values = std::move(v);
  return f;
}
TimeFunction input_fn(int k) {
  TimeFunction f;
  f.kind = TimeFunction::Kind::input;
  f.input = k;
  return f;
}

// Random states evaluate drivers away from table breakpoints (t in [0.37, 1.37]; the
// breakpoints used below are 0, 0.3, 1.5, 2).
const std::vector<double> kTableT = {0.0, 0.3, 1.5, 2.0}, kTableV = {0.2, -0.4, 0.9, 0.1};

// Planar model with every planar constraint and joint helper (not meant to assemble).
Model planar_zoo() {
  ModelBuilder b("planar_zoo", 2);
  const PointId O = b.add_point("O", {0, 0, 0}, true);
  const PointId A = b.add_point("A", {1.0, 0.4, 0});
  const PointId B = b.add_point("B", {2.1, 0.9, 0});
  const PointId C = b.add_point("C", {3.0, 0.2, 0});
  const PointId E = b.add_point("E", {2.6, 1.5, 0});
  const PointId F = b.add_point("F", {1.5, -0.8, 0});
  const PointId G = b.add_point("G", {2.4, -0.6, 0});
  const PointId H = b.add_point("H", {0.5, -1.2, 0});
  const PointId K = b.add_point("K", {1.9, -1.7, 0});
  b.add_bar("crank", O, A, 1.0);   // dot, same, one end fixed
  b.add_bar("link", A, B, 0.5);    // dot, same, both ends moving
  const int plate = b.add_planar_body("plate", {B, C, E}, 2.0, {2.5, 0.8, 0}, 0.3);  // + linear
  b.add_planar_body("slider", {F, G, H, K}, 1.0, {1.6, -1.0, 0}, 0.1);
  const CoordId th = b.add_angle("theta", VecExpr::fixed({1, 0, 0}), VecExpr::diff(A, O), NAN);
  const CoordId ph = b.add_angle("phi", VecExpr::diff(B, A), VecExpr::diff(C, B), NAN);
  // From an oblique fixed direction to two moving points (the scalar path of
  // AngleConstraint with both components of the direction).
  b.add_angle("psi", VecExpr::fixed({0.6, 0.8, 0}), VecExpr::diff(C, A), NAN);
  const CoordId s = b.add_distance("s", B, F, NAN);
  const double lcb = (Vec3(3.0, 0.2, 0) - Vec3(2.1, 0.9, 0)).norm();
  const CoordId sx = b.add_distance("sx", A, G, NAN, VecExpr::diff(C, B).scale(1.0 / lcb));
  b.add_distance("sf", A, H, NAN, VecExpr::fixed({0.6, 0.8, 0}));
  b.add_prismatic("prism", B, VecExpr::diff(C, B), F, VecExpr::diff(C, B), VecExpr::diff(G, F));
  // The other branch of the prismatic's "no rotation" equation (dot form).
  b.add_prismatic("prism2", A, VecExpr::diff(B, A), K, VecExpr::diff(B, A),
                  VecExpr().add(VecExpr::diff(B, A), rot90()));
  b.add_point_on_line("pol", H, A, VecExpr::diff(B, A));
  b.add_perpendicular("perp", VecExpr::diff(A, O), VecExpr::diff(G, F));
  b.add_parallel("par", VecExpr::diff(E, C), VecExpr::fixed({0.3, 1.0, 0}));
  b.add_coincident("rev", E, G);
  // A point of the plate (rot90 coefficients) tied to a point of the slider.
  b.add_linear("pin", VecExpr(b.body_point(plate, {2.8, 1.1, 0})).add(VecExpr::point(K), -Mat3::Identity()));
  const int in0 = b.add_input("u0");
  b.add_driver("drive poly", th, poly({0.3, -0.7, 0.25, 0.1}));
  b.add_driver("drive sine", s, sine(0.1, 0.4, 3.0, 0.2));
  b.add_driver("drive table", ph, table(kTableT, kTableV));
  b.add_driver("drive input", sx, input_fn(in0));
  b.add_driver("drive const", b.point_coord(B, 1), TimeFunction::constant_value(0.7));
  return b.build();
}

// Spatial model with every spatial constraint and joint helper (not meant to assemble).
Model spatial_zoo() {
  ModelBuilder b("spatial_zoo", 3);
  const PointId O = b.add_point("O", {0, 0, 0}, true);
  const PointId P0 = b.add_point("P0", {0.2, 0.1, 0.3});
  const PointId P1 = b.add_point("P1", {1.2, 0.3, 0.2});
  const PointId P2 = b.add_point("P2", {0.4, 1.1, 0.5});
  const PointId P3 = b.add_point("P3", {0.9, 0.8, 1.0});
  const Vec3 u1d = Vec3(0.1, -0.2, 1.0).normalized();
  const Vec3 v1d = u1d.cross(Vec3(1, 0, 0)).normalized();
  const VectorId u1 = b.add_vector("u1", u1d);
  const VectorId v1 = b.add_vector("v1", v1d);
  const PointId Q0 = b.add_point("Q0", {0.5, -0.6, 0.8});
  const PointId Q1 = b.add_point("Q1", {1.4, -0.2, 1.1});
  const Vec3 u2d = Vec3(-0.2, 0.3, 1.0).normalized();
  const Vec3 v2d = u2d.cross(Vec3(0, 1, 0)).normalized();
  const VectorId u2 = b.add_vector("u2", u2d);
  const VectorId v2 = b.add_vector("v2", v2d);
  const VectorId w2 = b.add_vector("w2", u2d.cross(v2d));
  const VectorId wf = b.add_vector("wf", {0.3, 0.4, 0.5}, true);  // fixed unit vector
  // body1: basis P1-P0, P2-P0, u1 (point . vector rows); v1 fixed to it (linear).
  b.add_spatial_body("body1", {P0, P1, P2}, {u1, v1}, 3.0, {0.6, 0.5, 0.5},
                     Mat3(Eigen::Vector3d(0.2, 0.3, 0.25).asDiagonal()));
  // body3: four points, the last one fixed to the frame of the first three (linear).
  const PointId S1 = b.add_point("S1", {1.8, 0.9, 1.2}), S2 = b.add_point("S2", {1.1, 1.7, 0.9}),
                S3 = b.add_point("S3", {1.3, 1.2, 1.9}), S4 = b.add_point("S4", {1.6, 1.5, 1.4});
  b.add_spatial_body("body3", {P3, S1, S2, S3, S4}, {}, 1.0, {1.3, 1.2, 1.3},
                     Mat3(Eigen::Vector3d(0.05, 0.06, 0.07).asDiagonal()));
  b.add_spatial_body("body2", {Q0, Q1}, {u2, v2, w2}, 2.0, {0.9, -0.4, 0.9},
                     Mat3(Eigen::Vector3d(0.1, 0.15, 0.12).asDiagonal()));
  b.add_bar("bar3", O, P0, 1.0);
  b.add_bar("bar3b", P3, Q0, 0.5);
  b.add_revolute("rev", P3, Q0, u1, u2);
  b.add_cylindrical("cyl", P0, u1, Q1, u2);
  b.add_prismatic_spatial("pri", P0, u1, v1, Q0, u2, v2);
  b.add_universal("uni", P2, Q1, v1, w2);
  b.add_point_on_line("pol3", Q1, P0, VecExpr::vector(u1));
  b.add_point_on_plane("pop", Q0, P1, VecExpr::vector(u1));
  b.add_parallel("par3", VecExpr::diff(Q1, Q0), VecExpr::vector(wf));
  const CoordId psi = b.add_angle("psi", VecExpr::vector(v1), VecExpr::vector(v2), NAN, VecExpr::vector(u1));
  const CoordId chi = b.add_angle("chi", VecExpr::diff(P1, P0), VecExpr::diff(Q1, Q0), NAN,
                                  VecExpr::fixed({0, 0, 1}));
  const CoordId d3 = b.add_distance("d3", P0, Q0, NAN);
  const CoordId d3a = b.add_distance("d3a", P0, Q1, NAN, VecExpr::vector(u1));
  // A tie rod from P2 to the point sliding from Q1 along u2 by r3.
  b.add_sliding_link("slide link", VecExpr::point(P2), VecExpr::point(Q1), VecExpr::vector(u2), "r3", 0.1);
  const int in0 = b.add_input("u0");
  b.add_input("u1in");
  const int in2 = b.add_input("u2in");
  b.add_driver("drive poly", psi, poly({-0.2, 1.1, -0.3}));
  b.add_driver("drive sine", d3, sine(1.0, 0.2, 5.0, -0.4));
  b.add_driver("drive table", chi, table(kTableT, kTableV));
  b.add_driver("drive input", d3a, input_fn(in2));
  b.add_driver("drive input 0", b.vector_coord(u2, 2), input_fn(in0));
  return b.build();
}

const Constraint* find_constraint(const Model& m, const std::string& label) {
  for (const auto& c : m.constraints)
    if (c->label() == label) return c.get();
  return nullptr;
}

template <class T>
int count_of(const Model& m, int rows = -1) {
  int n = 0;
  for (const auto& c : m.constraints)
    if (dynamic_cast<const T*>(c.get()) && (rows < 0 || c->rows() == rows)) ++n;
  return n;
}

// ---- 1. constraint derivatives ------------------------------------------------------------

TEST(EngineConstraints, PlanarZooCoversEveryPlanarType) {
  const Model m = planar_zoo();
  EXPECT_GE(count_of<LinearConstraint>(m), 3);
  EXPECT_GE(count_of<DotConstraint>(m), 5);
  EXPECT_GE(count_of<CrossConstraint>(m, 1), 3);
  EXPECT_GE(count_of<AngleConstraint>(m), 3);
  EXPECT_GE(count_of<DistanceConstraint>(m), 3);
  EXPECT_EQ(count_of<DriverConstraint>(m), 5);
  for (const char* l : {"bar 'link' length", "perp", "par", "pol", "angle 'theta'", "angle 'phi'", "angle 'psi'",
                        "distance 's'", "distance 'sx'", "distance 'sf'", "prism (no rotation)",
                        "prism2 (no rotation)", "drive input"})
    EXPECT_NE(find_constraint(m, l), nullptr) << l;
}

TEST(EngineConstraints, SpatialZooCoversEverySpatialType) {
  const Model m = spatial_zoo();
  EXPECT_GE(count_of<LinearConstraint>(m), 4);
  EXPECT_GE(count_of<DotConstraint>(m), 12);
  EXPECT_GE(count_of<CrossConstraint>(m, 3), 4);
  EXPECT_EQ(count_of<CrossConstraint>(m, 1), 0);
  EXPECT_EQ(count_of<AngleConstraint>(m), 2);
  EXPECT_EQ(count_of<DistanceConstraint>(m), 2);
  EXPECT_EQ(count_of<SlidingLinkConstraint>(m), 1);
  EXPECT_EQ(count_of<DriverConstraint>(m), 5);
  // Same (|e|^2) and non-same (e_a . e_b) rigid-body dot products.
  EXPECT_NE(find_constraint(m, "body 'body1' rigid (point P1 . point P1)"), nullptr);
  EXPECT_NE(find_constraint(m, "body 'body1' rigid (point P1 . vector u1)"), nullptr);
  EXPECT_NE(find_constraint(m, "body 'body1' rigid (vector u1 . vector u1)"), nullptr);
  EXPECT_NE(find_constraint(m, "body 'body2' rigid (vector u2 . vector v2)"), nullptr);
  EXPECT_NE(find_constraint(m, "body 'body1' rigid (vector v1)"), nullptr);
  EXPECT_NE(find_constraint(m, "body 'body3' rigid (point S4)"), nullptr);
}

TEST(EngineConstraints, PlanarDerivativesMatchFiniteDifferences) {
  const Model m = planar_zoo();
  for (unsigned seed : {11u, 12u, 13u}) {
    const State s = random_state(m, seed);
    for (const auto& c : m.constraints) expect_constraint_derivatives(*c, s);
  }
}

TEST(EngineConstraints, SpatialDerivativesMatchFiniteDifferences) {
  const Model m = spatial_zoo();
  for (unsigned seed : {21u, 22u, 23u}) {
    const State s = random_state(m, seed);
    for (const auto& c : m.constraints) expect_constraint_derivatives(*c, s);
  }
}

// Terms of one point summed before they take columns: P + Q - P is Q (3 columns, not 6),
// 0.5 P + 0.5 (Q - P) + R is 0.5 Q + R, and a term whose coefficient is zero takes none;
// the derivatives still match finite differences. A joint whose terms all cancel (two
// locations of one body) is refused by name.
TEST(EngineConstraints, TermsOfOneEntitySumAndZerosTakeNoColumn) {
  ModelBuilder b("terms", 3);
  const PointId P = b.add_point("P", {0.2, 0.1, 0.3});
  const PointId Q = b.add_point("Q", {1.2, 0.3, 0.2});
  const PointId R = b.add_point("R", {0.4, 1.1, 0.5});
  const PointId S = b.add_point("S", {0.9, 0.8, 1.0});
  VecExpr q_only = VecExpr::point(P);
  q_only.add(VecExpr::point(Q)).add(VecExpr::point(P), -Mat3::Identity());
  b.add_dot("q only", q_only, VecExpr::point(R), 0.0);
  VecExpr mid = VecExpr::point(P);
  mid.scale(0.5).add(VecExpr::diff(Q, P), 0.5 * Mat3::Identity()).add(VecExpr::point(S), Mat3::Zero());
  b.add_dot("s", VecExpr::point(S), VecExpr::point(S), 1.81);
  b.add_link("half", mid, VecExpr::point(R), 1.0);
  EXPECT_THROW(
      {
        try {
          b.add_dot("same body", VecExpr::diff(P, P), VecExpr::diff(Q, Q), 0.0);
        } catch (const ModelError& e) {
          EXPECT_NE(std::string(e.what()).find("'same body': the equation involves no coordinates"), std::string::npos)
              << e.what();
          throw;
        }
      },
      ModelError);
  const Model m = b.build();
  const Constraint* c = find_constraint(m, "q only");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->cols(), 6);  // Q and R
  const Constraint* h = find_constraint(m, "half");
  ASSERT_NE(h, nullptr);
  EXPECT_EQ(h->cols(), 6);  // Q and R: P's coefficients cancel, S's zero term took none
  for (unsigned seed : {31u, 32u}) {
    const State st = random_state(m, seed);
    for (const auto& k : m.constraints) expect_constraint_derivatives(*k, st);
  }
}

TEST(EngineConstraints, DriversEvaluateTheirTimeFunctions) {
  const Model m = planar_zoo();
  State s = random_state(m, 5);
  s.set_time(0.9);
  const double t = s.t;
  auto check = [&](const char* label, const char* coord, double f, double fd, double fdd) {
    SCOPED_TRACE(label);
    const Constraint* c = find_constraint(m, label);
    ASSERT_NE(c, nullptr);
    ASSERT_TRUE(c->time_dependent());
    RowMat J;
    const Eigen::VectorXd phi = phi_of(*c, s, &J);
    EXPECT_NEAR(phi[0], s.q[m.coordinate_index(coord)] - f, 1e-14);
    EXPECT_EQ(J(0, 0), 1.0);
    double pt = 0, ptt = 0;
    c->time_derivatives(s.ctx(), &pt, &ptt);
    EXPECT_NEAR(pt, -fd, 1e-13);
    EXPECT_NEAR(ptt, -fdd, 1e-13);
  };
  check("drive poly", "theta", 0.3 - 0.7 * t + 0.25 * t * t + 0.1 * t * t * t, -0.7 + 0.5 * t + 0.3 * t * t,
        0.5 + 0.6 * t);
  check("drive sine", "s", 0.1 + 0.4 * std::sin(3 * t + 0.2), 1.2 * std::cos(3 * t + 0.2),
        -3.6 * std::sin(3 * t + 0.2));
  const double slope = (0.9 + 0.4) / 1.2;
  check("drive table", "phi", -0.4 + slope * (t - 0.3), slope, 0.0);
  check("drive input", "sx", s.in_v[0], s.in_r[0], s.in_a[0]);
  check("drive const", "B.y", 0.7, 0.0, 0.0);
  // Table: constant outside its range.
  s.set_time(-1.0);
  check("drive table", "phi", 0.2, 0.0, 0.0);
  s.set_time(5.0);
  check("drive table", "phi", 0.1, 0.0, 0.0);
}

// ---- 2. mass matrices and gravity ------------------------------------------------------------

Mat3 random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond qn(n(rng), n(rng), n(rng), n(rng));
  return qn.normalized().toRotationMatrix();
}

Mat3 rot_z(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

// Places every moving point and vector of the model by the rigid motion
// x -> R (x_ref - c_ref) + c_ref + T, with velocities v + w x (x - c) (points) and w x u
// (vectors), c = c_ref + T. Non-point coordinates are left at q0 (zero velocity).
Data rigid_state(const Model& m, const Mat3& R, const Vec3& T, const Vec3& c_ref, const Vec3& v,
                 const Vec3& w) {
  Data d(m);
  const Vec3 c = c_ref + T;
  for (const auto& p : m.points) {
    if (p.fixed) continue;
    const Vec3 x = R * (p.position - c_ref) + c;
    const Vec3 xd = v + w.cross(x - c);
    for (int k = 0; k < m.dim; ++k) {
      d.q[p.coord + k] = x[k];
      d.qd[p.coord + k] = xd[k];
    }
  }
  for (const auto& u : m.vectors) {
    if (u.fixed) continue;
    const Vec3 x = R * u.direction;
    const Vec3 xd = w.cross(x);
    for (int k = 0; k < 3; ++k) {
      d.q[u.coord + k] = x[k];
      d.qd[u.coord + k] = xd[k];
    }
  }
  return d;
}

Vec3 cog_of(const Model& m, int body, const Eigen::VectorXd& q) {
  const BodyInfo& b = m.bodies[static_cast<size_t>(body)];
  Vec3 r = b.origin.value(q.data());
  for (size_t k = 0; k < b.basis.size(); ++k) r += b.cog_local[static_cast<Eigen::Index>(k)] * b.basis[k].value(q.data());
  return r;
}

Vec3 cog_velocity(const Model& m, int body, const Eigen::VectorXd& qd) {
  const BodyInfo& b = m.bodies[static_cast<size_t>(body)];
  Vec3 r = b.origin.rate(qd.data());
  for (size_t k = 0; k < b.basis.size(); ++k) r += b.cog_local[static_cast<Eigen::Index>(k)] * b.basis[k].rate(qd.data());
  return r;
}

TEST(EngineMass, PlanarBodyKineticEnergyIsRigidBodyEnergy) {
  const double mass = 2.5, inertia = 0.7;
  const Vec3 cog(1.3, 0.6, 0.0);
  ModelBuilder b("plate", 2);
  const PointId A = b.add_point("A", {0.2, 0.1, 0});
  const PointId B = b.add_point("B", {1.9, 0.4, 0});
  const PointId C = b.add_point("C", {1.0, 1.5, 0});
  b.add_planar_body("plate", {A, B, C}, mass, cog, inertia);
  b.set_gravity({0.4, -9.81, 0});
  const Model m = b.build();
  std::mt19937 rng(101);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Data prev;
  Vec3 prev_cog = Vec3::Zero();
  for (int trial = 0; trial < 8; ++trial) {
    const Mat3 R = rot_z(M_PI * u(rng));
    const Vec3 T(3 * u(rng), 3 * u(rng), 0), v(2 * u(rng), 2 * u(rng), 0), w(0, 0, 3 * u(rng));
    const Data d = rigid_state(m, R, T, cog, v, w);
    const double expected = 0.5 * mass * v.squaredNorm() + 0.5 * inertia * w.squaredNorm();
    EXPECT_NEAR(kinetic_energy(m, d), expected, 1e-12 * std::max(1.0, expected));
    // The body's cog bookkeeping follows the rigid motion.
    EXPECT_LE((cog_of(m, 0, d.q) - (cog + T)).norm(), 1e-12);
    EXPECT_LE((cog_velocity(m, 0, d.qd) - v).norm(), 1e-12);
    if (trial > 0) {
      const Vec3 dc = (cog + T) - prev_cog;
      EXPECT_NEAR(potential_energy(m, d) - potential_energy(m, prev), -mass * m.gravity.dot(dc), 1e-11);
    }
    prev = d;
    prev_cog = cog + T;
  }
}

TEST(EngineMass, SpatialBodyKineticEnergyIsRigidBodyEnergy) {
  const double mass = 3.2;
  const Vec3 cog(0.7, 0.4, 0.3);
  std::mt19937 rng(202);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.1, 1.0);
  // A physical inertia tensor about the cog: principal second moments s_k > 0.
  const Vec3 sm(pos(rng), pos(rng), pos(rng));
  const Mat3 Q = random_rotation(rng);
  const Mat3 I_ref = Q * Vec3(sm[1] + sm[2], sm[0] + sm[2], sm[0] + sm[1]).asDiagonal() * Q.transpose();
  ModelBuilder b("block", 3);
  const PointId P0 = b.add_point("P0", {0.1, 0.2, 0.0});
  const PointId P1 = b.add_point("P1", {1.3, 0.1, 0.2});
  const PointId P2 = b.add_point("P2", {0.3, 1.2, -0.1});
  const PointId P3 = b.add_point("P3", {0.9, 0.9, 0.8});
  const VectorId uz = b.add_vector("uz", {0.1, -0.1, 1.0});
  const VectorId ux = b.add_vector("ux", {1.0, 0.5, 0.2});
  b.add_spatial_body("block", {P0, P1, P2, P3}, {uz, ux}, mass, cog, I_ref);
  b.set_gravity({0.3, -9.81, 0.5});
  const Model m = b.build();
  Data prev;
  Vec3 prev_cog = Vec3::Zero();
  for (int trial = 0; trial < 8; ++trial) {
    const Mat3 R = random_rotation(rng);
    const Vec3 T(3 * u(rng), 3 * u(rng), 3 * u(rng)), v(2 * u(rng), 2 * u(rng), 2 * u(rng)),
        w(3 * u(rng), 3 * u(rng), 3 * u(rng));
    const Data d = rigid_state(m, R, T, cog, v, w);
    const Mat3 I = R * I_ref * R.transpose();
    const double expected = 0.5 * mass * v.squaredNorm() + 0.5 * w.dot(I * w);
    EXPECT_NEAR(kinetic_energy(m, d), expected, 1e-11 * std::max(1.0, expected));
    EXPECT_LE((cog_of(m, 0, d.q) - (cog + T)).norm(), 1e-12);
    if (trial > 0) {
      const Vec3 dc = (cog + T) - prev_cog;
      EXPECT_NEAR(potential_energy(m, d) - potential_energy(m, prev), -mass * m.gravity.dot(dc), 1e-10);
    }
    prev = d;
    prev_cog = cog + T;
  }
}

TEST(EngineMass, UniformBarEnergyIsMassOverSixQuadratic) {
  std::mt19937 rng(303);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int dim : {2, 3}) {
    for (bool fixed_end : {false, true}) {
      SCOPED_TRACE("dim " + std::to_string(dim) + (fixed_end ? ", fixed end" : ""));
      const double mass = 1.7;
      ModelBuilder b("bar", dim);
      const PointId i = b.add_point("I", {0.3, -0.2, dim == 3 ? 0.4 : 0.0}, fixed_end);
      const PointId j = b.add_point("J", {1.1, 0.5, dim == 3 ? -0.3 : 0.0});
      b.add_bar("bar", i, j, mass);
      b.set_gravity({0.2, -9.81, 0.7});
      const Model m = b.build();
      Data prev;
      Vec3 prev_mid = Vec3::Zero();
      for (int trial = 0; trial < 6; ++trial) {
        Data d(m);
        Vec3 xi = m.points[0].position, xj = Vec3::Zero(), vi = Vec3::Zero(), vj = Vec3::Zero();
        for (int k = 0; k < dim; ++k) {
          if (!fixed_end) {
            xi[k] = 2 * u(rng);
            vi[k] = 2 * u(rng);
          }
          xj[k] = 2 * u(rng);
          vj[k] = 2 * u(rng);
        }
        if (dim == 2) xj.z() = vj.z() = 0.0;
        // Arbitrary (not rigid) end velocities: the identity holds for any linear field.
        for (int k = 0; k < dim; ++k) {
          if (!fixed_end) {
            d.q[m.points[0].coord + k] = xi[k];
            d.qd[m.points[0].coord + k] = vi[k];
          }
          d.q[m.points[1].coord + k] = xj[k];
          d.qd[m.points[1].coord + k] = vj[k];
        }
        const double expected = mass / 6.0 * (vi.squaredNorm() + vi.dot(vj) + vj.squaredNorm());
        EXPECT_NEAR(kinetic_energy(m, d), expected, 1e-12 * std::max(1.0, expected));
        const Vec3 mid = 0.5 * (xi + xj);
        if (trial > 0) {
          const Vec3 g = dim == 2 ? Vec3(m.gravity.x(), m.gravity.y(), 0) : m.gravity;
          EXPECT_NEAR(potential_energy(m, d) - potential_energy(m, prev), -mass * g.dot(mid - prev_mid), 1e-11);
        }
        prev = d;
        prev_mid = mid;
      }
    }
  }
}

// ---- 3. kinematics ----------------------------------------------------------------------------

// Four-bar: pivots O (0, 0), D (10, 0); crank O-A 2, coupler A-B 8, rocker D-B 5; theta the
// crank angle from +x. B on the upper branch.
constexpr double kCrank = 2.0, kCoupler = 8.0, kRocker = 5.0;
const Vec2 kO(0, 0), kD(10, 0);

Vec2 crank_pin(double theta) { return kO + kCrank * Vec2(std::cos(theta), std::sin(theta)); }

// Intersection of |B - A| = coupler, |B - D| = rocker, upper branch (left of A -> D).
Vec2 coupler_pin(double theta) {
  const Vec2 A = crank_pin(theta);
  const Vec2 e = kD - A;
  const double dist = e.norm();
  const double a = (kCoupler * kCoupler - kRocker * kRocker + dist * dist) / (2.0 * dist);
  const double h = std::sqrt(kCoupler * kCoupler - a * a);
  const Vec2 ex = e / dist, ey(-ex.y(), ex.x());
  return A + a * ex + h * ey;
}

struct FourBarOptions {
  double theta0 = M_PI / 3.0;
  Vec2 perturb_A = Vec2::Zero(), perturb_B = Vec2::Zero();
  bool given_theta = true;
  const TimeFunction* drive = nullptr;
  bool gravity = false;
};

std::shared_ptr<const Model> four_bar(const FourBarOptions& o) {
  ModelBuilder b("four_bar", 2);
  const Vec2 a = crank_pin(o.theta0), c = coupler_pin(o.theta0);
  const PointId O = b.add_point("O", {kO.x(), kO.y(), 0}, true);
  const PointId D = b.add_point("D", {kD.x(), kD.y(), 0}, true);
  const PointId A = b.add_point("A", {a.x(), a.y(), 0});
  const PointId B = b.add_point("B", {c.x(), c.y(), 0});
  b.add_bar("crank", O, A, 1.0);
  b.add_bar("coupler", A, B, 2.0);
  b.add_bar("rocker", D, B, 1.5);
  const CoordId th = b.add_angle("theta", VecExpr::fixed({1, 0, 0}), VecExpr::diff(A, O), o.theta0);
  if (o.given_theta) b.set_initial_position(th, o.theta0, true);
  if (o.drive) b.add_driver("crank driver", th, *o.drive);
  // The guess the assembly starts from (lengths were taken from the exact positions).
  for (int k = 0; k < 2; ++k) {
    b.set_initial_position(b.point_coord(A, k), a[k] + o.perturb_A[k], false);
    b.set_initial_position(b.point_coord(B, k), c[k] + o.perturb_B[k], false);
  }
  if (o.gravity) b.set_gravity({0, -9.81, 0});
  return std::make_shared<const Model>(b.build());
}

TEST(EngineKinematics, FourBarAssemblesFromAPerturbedGuess) {
  FourBarOptions o;
  o.perturb_A = Vec2(0.15, -0.2);
  o.perturb_B = Vec2(0.6, -0.45);
  const auto m = four_bar(o);
  for (Formulation f : {Formulation::ali3p, Formulation::matrix_r, Formulation::penalty}) {
    SCOPED_TRACE(to_string(f));
    IntegratorOptions io;
    io.formulation = f;
    auto integ = make_integrator(m, io);
    Data d(*m);
    ASSERT_NO_THROW(integ->initialize(d));
    const Vec2 A = crank_pin(o.theta0), B = coupler_pin(o.theta0);
    EXPECT_NEAR(d.q[m->coordinate_index("theta")], o.theta0, 1e-12);
    EXPECT_NEAR(d.q[m->coordinate_index("A.x")], A.x(), 1e-10);
    EXPECT_NEAR(d.q[m->coordinate_index("A.y")], A.y(), 1e-10);
    EXPECT_NEAR(d.q[m->coordinate_index("B.x")], B.x(), 1e-10);
    EXPECT_NEAR(d.q[m->coordinate_index("B.y")], B.y(), 1e-10);
    const ConstraintViolation v = constraint_violation(*m, d);
    EXPECT_LT(v.position, 1e-11);
    EXPECT_LT(v.velocity, 1e-11);
    // At rest with no gravity: nothing moves.
    EXPECT_LT(d.qd.lpNorm<Eigen::Infinity>(), 1e-12);
    EXPECT_LT(d.qdd.lpNorm<Eigen::Infinity>(), 1e-9);
  }
}

TEST(EngineKinematics, NonAssemblingModelNamesAConstraint) {
  // Crank 2, coupler 3, rocker 3 between pivots 10 apart: the loop cannot close.
  ModelBuilder b("open_loop", 2);
  const PointId O = b.add_point("O", {0, 0, 0}, true);
  const PointId D = b.add_point("D", {10, 0, 0}, true);
  const PointId A = b.add_point("A", {2, 0, 0});
  const PointId B1 = b.add_point("B1", {5, 0, 0});
  const PointId B2 = b.add_point("B2", {7, 0, 0});
  b.add_bar("crank", O, A, 1.0);
  b.add_bar("coupler", A, B1, 1.0);
  b.add_bar("rocker", D, B2, 1.0);
  b.add_coincident("joint B", B1, B2);
  auto m = std::make_shared<const Model>(b.build());
  auto integ = make_integrator(m, IntegratorOptions{});
  Data d(*m);
  try {
    integ->initialize(d);
    FAIL() << "initialize() assembled a loop that cannot close";
  } catch (const KinematicsError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("do not assemble"), std::string::npos) << msg;
    EXPECT_NE(msg.find("open_loop"), std::string::npos) << msg;
    bool names = false;
    for (const char* l : {"constraint bar 'crank' length", "constraint bar 'coupler' length",
                          "constraint bar 'rocker' length", "constraint joint B"})
      names = names || msg.find(l) != std::string::npos;
    EXPECT_TRUE(names) << msg;
  }
}

TEST(EngineKinematics, MasslessUnconstrainedPointNamesItsCoordinate) {
  for (LinearSolverKind solver : {LinearSolverKind::dense, LinearSolverKind::sparse, LinearSolverKind::cholmod}) {
    SCOPED_TRACE(static_cast<int>(solver));
    ModelBuilder b("loose", 2);
    const PointId O = b.add_point("O", {0, 0, 0}, true);
    const PointId P = b.add_point("P", {1, 0, 0});
    b.add_point("Floating", {0.5, 0.5, 0});
    b.add_bar("link", O, P, 0.0);
    b.add_point_mass(P, 1.0);
    b.set_gravity({0, -9.81, 0});
    auto m = std::make_shared<const Model>(b.build());
    IntegratorOptions io;
    io.solver = solver;
    auto integ = make_integrator(m, io);
    Data d(*m);
    try {
      integ->initialize(d);
      FAIL() << "initialize() accepted a coordinate with no mass and no constraint";
    } catch (const KinematicsError& e) {
      const std::string msg = e.what();
      EXPECT_TRUE(msg.find("'Floating.x'") != std::string::npos || msg.find("'Floating.y'") != std::string::npos)
          << msg;
    }
  }
}

// Degrees of freedom at q0: nq - rank(Phi_q) (first order; redundant rows are fine).
int mobility(const Model& m) {
  State s;
  s.q = m.q0;
  s.qd = Eigen::VectorXd::Zero(m.nq);
  s.in_v = s.in_r = s.in_a = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(m.inputs.size()));
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m.nc, m.nq);
  for (size_t i = 0; i < m.constraints.size(); ++i) {
    const Constraint& c = *m.constraints[i];
    RowMat Jc;
    phi_of(c, s, &Jc);
    for (int r = 0; r < c.rows(); ++r)
      for (int j = 0; j < c.cols(); ++j) J(m.constraint_row[i] + r, c.dofs()[static_cast<size_t>(j)]) += Jc(r, j);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  const Eigen::VectorXd sv = svd.singularValues();
  int rank = 0;
  for (Eigen::Index k = 0; k < sv.size(); ++k) rank += sv[k] > 1e-9 * sv[0] ? 1 : 0;
  return m.nq - rank;
}

enum class Joint { spherical, revolute, cylindrical, prismatic_perpendicular, prismatic_parallel,
                   universal, point_on_line, point_on_plane, none };

// Ground (fixed point A at the origin, fixed unit vectors x, y, z) and one spatial body
// (points B at A and B1, unit vectors bz = z and bx = x), joined by `j`.
std::shared_ptr<const Model> jointed(Joint j) {
  ModelBuilder b("jointed", 3);
  const PointId A = b.add_point("A", {0, 0, 0}, true);
  const VectorId gx = b.add_vector("gx", {1, 0, 0}, true), gy = b.add_vector("gy", {0, 1, 0}, true),
                 gz = b.add_vector("gz", {0, 0, 1}, true);
  const PointId B = b.add_point("B", {0, 0, 0});
  const PointId B1 = b.add_point("B1", {0.3, 1.0, 0.2});
  const VectorId bz = b.add_vector("bz", {0, 0, 1}), bx = b.add_vector("bx", {1, 0, 0});
  b.add_spatial_body("body", {B, B1}, {bz, bx}, 1.0, {0.1, 0.4, 0.1},
                     Mat3(Eigen::Vector3d(0.1, 0.1, 0.1).asDiagonal()));
  switch (j) {
    case Joint::spherical: b.add_coincident("j", A, B); break;
    case Joint::revolute: b.add_revolute("j", A, B, gz, bz); break;
    case Joint::cylindrical: b.add_cylindrical("j", A, gz, B, bz); break;
    // Orientation directions: ground y and body x (perpendicular), or ground x and body x
    // (parallel: the same direction on both bodies, the natural choice).
    case Joint::prismatic_perpendicular: b.add_prismatic_spatial("j", A, gz, gy, B, bz, bx); break;
    case Joint::prismatic_parallel: b.add_prismatic_spatial("j", A, gz, gx, B, bz, bx); break;
    case Joint::universal: b.add_universal("j", A, B, gx, bz); break;
    case Joint::point_on_line: b.add_point_on_line("j", B, A, VecExpr::vector(gz)); break;
    case Joint::point_on_plane: b.add_point_on_plane("j", B, A, VecExpr::vector(gz)); break;
    case Joint::none: break;
  }
  return std::make_shared<const Model>(b.build());
}

TEST(EngineKinematics, SpatialJointsLeaveTheirDegreesOfFreedom) {
  EXPECT_EQ(mobility(*jointed(Joint::none)), 6);
  EXPECT_EQ(mobility(*jointed(Joint::spherical)), 3);
  EXPECT_EQ(mobility(*jointed(Joint::revolute)), 1);
  EXPECT_EQ(mobility(*jointed(Joint::cylindrical)), 2);
  EXPECT_EQ(mobility(*jointed(Joint::prismatic_perpendicular)), 1);
  EXPECT_EQ(mobility(*jointed(Joint::universal)), 2);
  EXPECT_EQ(mobility(*jointed(Joint::point_on_line)), 4);
  EXPECT_EQ(mobility(*jointed(Joint::point_on_plane)), 5);
}

// add_prismatic_spatial keeps v1 . v2 at its initial value. With v1 parallel to v2 (the
// same direction on both bodies) that dot product is stationary (d(v1.v2) = v1.(w x v2) = 0
// for any rotation w about the axis), so the rotation about the axis is not removed to
// first order: the joint leaves 2 freedoms instead of 1 (rank-deficient Phi_q).
// The planar add_prismatic picks the sine or cosine form by conditioning; the spatial one
// does not. See the report.
TEST(EngineKinematics, SpatialPrismaticWithParallelOrientationVectorsLeavesOneFreedom) {
  EXPECT_EQ(mobility(*jointed(Joint::prismatic_parallel)), 1);
}

TEST(EngineKinematics, PlanarJointsLeaveTheirDegreesOfFreedom) {
  auto planar = [](int which) {
    ModelBuilder b("planar_joint", 2);
    const PointId O = b.add_point("O", {0, 0, 0}, true);
    const PointId G = b.add_point("G", {1, 0.2, 0}, true);
    const PointId P = b.add_point("P", {0, 0, 0});
    const PointId Q = b.add_point("Q", {0.8, 0.6, 0});
    b.add_planar_body("body", {P, Q}, 1.0, {0.4, 0.3, 0}, 0.1);
    if (which == 1) b.add_coincident("rev", O, P);
    // Parallel (cross-form) and non-parallel (dot-form) orientation equations.
    if (which == 2) b.add_prismatic("pri", O, VecExpr::diff(G, O), P, VecExpr::diff(G, O), VecExpr::diff(Q, P));
    if (which == 3) b.add_point_on_line("pol", P, O, VecExpr::diff(G, O));
    if (which == 4)
      b.add_prismatic("pri", O, VecExpr::diff(G, O), P, VecExpr::diff(G, O),
                      VecExpr().add(VecExpr::diff(Q, P), rot90()));
    return std::make_shared<const Model>(b.build());
  };
  EXPECT_EQ(mobility(*planar(0)), 3);
  EXPECT_EQ(mobility(*planar(1)), 1);
  EXPECT_EQ(mobility(*planar(2)), 1);
  EXPECT_EQ(mobility(*planar(3)), 2);
  EXPECT_EQ(mobility(*planar(4)), 1);
}

// ---- 4. dynamics identities ---------------------------------------------------------------------

// A free plate (three points) under gravity with a rigid initial motion, and the angle of
// its edge A-B from +x. cog_at_A: the cog is point A (so that the matrix-R independent
// coordinates A.x, A.y, theta are the cog and the rotation, and its trapezoidal rule is exact).
struct FreeBody {
  std::shared_ptr<const Model> m;
  Vec3 cog0, v0;
  double w0;
};

Model free_body_model(bool cog_at_A, bool with_angle) {
  const Vec3 a(0.3, 1.0, 0), bp(1.5, 1.4, 0), c(0.8, 2.1, 0);
  const Vec3 cog = cog_at_A ? a : Vec3(0.9, 1.6, 0);
  const Vec3 v(1.2, 3.0, 0);
  const double w = 2.5;
  ModelBuilder b("free_plate", 2);
  const PointId A = b.add_point("A", a), B = b.add_point("B", bp), C = b.add_point("C", c);
  b.add_planar_body("plate", {A, B, C}, 2.0, cog, 0.4);
  const CoordId th = with_angle ? b.add_angle("theta", VecExpr::fixed({1, 0, 0}), VecExpr::diff(B, A), NAN)
                                : CoordId{};
  for (auto [p, x] : {std::pair{A, a}, std::pair{B, bp}, std::pair{C, c}}) {
    const Vec3 xd = v + Vec3(0, 0, w).cross(x - cog);
    for (int k = 0; k < 2; ++k) b.set_initial_velocity(b.point_coord(p, k), xd[k]);
  }
  if (with_angle) b.set_independent({b.point_coord(A, 0), b.point_coord(A, 1), th});
  b.set_gravity({0, -9.81, 0});
  return b.build();
}

FreeBody free_body(bool cog_at_A, bool with_angle = true) {
  return {std::make_shared<const Model>(free_body_model(cog_at_A, with_angle)),
          cog_at_A ? Vec3(0.3, 1.0, 0) : Vec3(0.9, 1.6, 0), Vec3(1.2, 3.0, 0), 2.5};
}

double planar_angular_velocity(const Model& m, const Data& d) {
  const int a = m.coordinate_index("A.x"), b = m.coordinate_index("B.x");
  const Vec2 e(d.q[b] - d.q[a], d.q[b + 1] - d.q[a + 1]);
  const Vec2 ed(d.qd[b] - d.qd[a], d.qd[b + 1] - d.qd[a + 1]);
  return (e.x() * ed.y() - e.y() * ed.x()) / e.squaredNorm();
}

// The trapezoidal rule integrates the constant acceleration of the cog exactly, and a
// uniform rotation is an exact discrete solution (at the rate 2 atan(w dt / 2) / dt per
// step, with |v| = w r kept), so both hold to the Newton tolerance and round-off.
struct FreeBodyBounds {
  double cog = 1e-9, spin = 1e-8;
  double theta_rate = 1e-8;  // the massless angle coordinate's rate against the spin
};
void expect_free_body_exact(Formulation f, const FreeBodyBounds& bound, bool with_angle = true,
                            bool full_newton = false, double t_end = 1.0) {
  const FreeBody fb = free_body(f == Formulation::matrix_r, with_angle);
  const Model& m = *fb.m;
  IntegratorOptions io;
  io.formulation = f;
  io.tolerance = 1e-12;
  io.full_newton = full_newton;
  auto integ = make_integrator(fb.m, io);
  Data d(m);
  integ->initialize(d);
  EXPECT_NEAR(planar_angular_velocity(m, d), fb.w0, 1e-10);
  EXPECT_LE((cog_velocity(m, 0, d.qd) - fb.v0).norm(), 1e-10);
  // initialize() solves the accelerations: each point's is g - w^2 (p - cog), theta's 0.
  // They come out to ~1e-8 relative (round-off of the alpha = 1e8 M augmented system);
  // the integration below starts from the exact ones, so that its own exactness is seen
  // (with initialize()'s, the cog error at 1 s is dt/2 x 1 s x 1.2e-7 m/s^2 = 6e-10 more).
  Eigen::VectorXd qdd_exact = Eigen::VectorXd::Zero(m.nq);
  for (const auto& p : m.points) {
    const Vec3 x(d.q[p.coord], d.q[p.coord + 1], 0.0);
    const Vec3 a = m.gravity - fb.w0 * fb.w0 * (x - fb.cog0);
    qdd_exact[p.coord] = a.x();
    qdd_exact[p.coord + 1] = a.y();
  }
  const double acc_err = (d.qdd - qdd_exact).lpNorm<Eigen::Infinity>();
  testing::Test::RecordProperty("initialize_acceleration_error_m_s2", sci(acc_err));
  EXPECT_LE(acc_err, 1e-6);
  d.qdd = qdd_exact;
  const double dt = 0.01;
  const int th = m.coordinate_index("theta");
  double cog_err = 0.0, w_err = 0.0, wtheta_err = 0.0;
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int i = 0; i < n; ++i) {
    const StepReport r = integ->step(d, dt);
    ASSERT_TRUE(r.converged) << "step " << i << ": " << r.message;
    const double t = d.t;
    const Vec3 exact = fb.cog0 + fb.v0 * t + 0.5 * m.gravity * t * t;
    cog_err = std::max(cog_err, (cog_of(m, 0, d.q) - exact).norm());
    w_err = std::max(w_err, std::abs(planar_angular_velocity(m, d) - fb.w0));
    if (th >= 0) wtheta_err = std::max(wtheta_err, std::abs(d.qd[th] - fb.w0));
  }
  EXPECT_NEAR(d.t, t_end, 1e-12);
  testing::Test::RecordProperty("cog_error_m", sci(cog_err));
  testing::Test::RecordProperty("spin_error_rad_s", sci(w_err));
  EXPECT_LT(cog_err, bound.cog);
  EXPECT_LT(w_err, bound.spin) << "spin " << fb.w0 << " rad/s";
  EXPECT_LT(wtheta_err, bound.theta_rate);
}

// ALI3-P: 3.7e-9 m and 5e-8 rad/s after 1 s (round-off floor of the alpha-augmented
// systems; the same without the angle coordinate, and on the angle's own rate, 1e-8),
// hence 1e-8 and 1e-7 here.
TEST(EngineDynamics, FreeBodyIsExactWithAli3p) {
  expect_free_body_exact(Formulation::ali3p, {1e-8, 1e-7, 1e-7});
}
// Matrix-R with z = (A.x, A.y, theta) and the cog at A: the cog and the spin are
// independent coordinates, so the trapezoidal rule on z is exact.
TEST(EngineDynamics, FreeBodyIsExactWithMatrixR) { expect_free_body_exact(Formulation::matrix_r, {}); }
TEST(EngineDynamics, FreeBodyIsExactWithPenalty) {
  expect_free_body_exact(Formulation::penalty, {}, /*with_angle=*/false);
}
// The same plate with the angle coordinate theta. With the former pair of angle equations
// (cos and sin forms) the penalty forces also constrained |B - A|, redundantly with the
// rigid-body equation, and fought as theta lagged: the spin of 2.5 rad/s lost 0.29 rad/s
// in 0.5 s at dt = 0.01. The single equation (constraints.hpp) keeps the body's spin; the
// massless theta itself follows through the penalty's own constraint dynamics (omega =
// 10 rad/s, critically damped), so its rate carries a decaying start-up transient
// (1.2e-4 rad/s here), bounded at 1e-3.
TEST(EngineDynamics, PenaltyKeepsTheSpinWithAnAngleCoordinate) {
  FreeBodyBounds b{1e-8, 1e-6, 1e-3};
  expect_free_body_exact(Formulation::penalty, b, /*with_angle=*/true, /*full_newton=*/false, 0.5);
}
// The suggested fix, checked: one equation per angle coordinate instead of two,
//   Phi = (a x b)_z cos(theta) - (a . b) sin(theta) = |a||b| sin(angle(a, b) - theta),
// which constrains the angle only (no |b| component, no redundancy) and is well
// conditioned at every angle (dPhi/dtheta = -|a||b| cos(angle - theta) = -|a||b|).
// Written here for the plate's a = +x, b = B - A.
class SingleRowAngle final : public Constraint {
 public:
  SingleRowAngle(int ax, int bx, int th) : ax_(ax), bx_(bx), th_(th) { set_dofs({bx, bx + 1, ax, ax + 1, th}); }
  int rows() const override { return 1; }
  void evaluate(const EvalContext& x, double* phi, double* jac) const override {
    const double px = x.q[bx_] - x.q[ax_], py = x.q[bx_ + 1] - x.q[ax_ + 1];
    const double c = std::cos(x.q[th_]), s = std::sin(x.q[th_]);
    phi[0] = py * c - px * s;
    if (!jac) return;
    jac[0] += -s;
    jac[1] += c;
    jac[2] += s;
    jac[3] += -c;
    jac[4] += -py * s - px * c;
  }
  void jdot_qd(const EvalContext& x, double* out) const override {
    const double px = x.q[bx_] - x.q[ax_], py = x.q[bx_ + 1] - x.q[ax_ + 1];
    const double vx = x.qd[bx_] - x.qd[ax_], vy = x.qd[bx_ + 1] - x.qd[ax_ + 1];
    const double c = std::cos(x.q[th_]), s = std::sin(x.q[th_]), w = x.qd[th_];
    out[0] = -2.0 * w * (vy * s + vx * c) - w * w * (py * c - px * s);
  }

 private:
  int ax_, bx_, th_;
};

std::shared_ptr<const Model> free_body_single_row_angle() {
  Model m = free_body_model(false, true);
  for (auto& c : m.constraints)
    if (dynamic_cast<const AngleConstraint*>(c.get()))
      c = std::make_unique<SingleRowAngle>(m.coordinate_index("A.x"), m.coordinate_index("B.x"),
                                           m.coordinate_index("theta"));
  m.constraint_row.clear();
  int row = 0;
  for (const auto& c : m.constraints) {
    m.constraint_row.push_back(row);
    row += c->rows();
  }
  m.nc = row;
  return std::make_shared<const Model>(std::move(m));
}

TEST(EngineDynamics, PenaltyKeepsTheSpinWithASingleRowAngle) {
  const auto m = free_body_single_row_angle();
  {
    SCOPED_TRACE("SingleRowAngle derivatives");
    for (const auto& c : m->constraints)
      if (dynamic_cast<const SingleRowAngle*>(c.get())) expect_constraint_derivatives(*c, random_state(*m, 7));
  }
  for (bool full : {false, true}) {
    SCOPED_TRACE(full ? "full Newton" : "modified Newton");
    IntegratorOptions io;
    io.formulation = Formulation::penalty;
    io.full_newton = full;
    auto integ = make_integrator(m, io);
    Data d(*m);
    integ->initialize(d);
    double w_err = 0.0;
    for (int i = 0; i < 50; ++i) {
      const StepReport r = integ->step(d, 0.01);
      ASSERT_TRUE(r.converged) << "step " << i << ": " << r.message;
      w_err = std::max(w_err, std::abs(planar_angular_velocity(*m, d) - 2.5));
    }
    EXPECT_LT(w_err, 1e-6);
  }
}

// Default options (modified Newton) on the same model: a step fails with "the leading
// matrix is not positive definite ... last update 2e3..2e4" -- the iteration diverges
// with the stale tangent (full Newton converges in 6 iterations; with the single-row
// angle equation the modified Newton converges too).
TEST(EngineDynamics, PenaltyModifiedNewtonConvergesWithAnAngleCoordinate) {
  const FreeBody fb = free_body(false, true);
  IntegratorOptions io;
  io.formulation = Formulation::penalty;
  auto integ = make_integrator(fb.m, io);
  Data d(*fb.m);
  integ->initialize(d);
  for (int i = 0; i < 10; ++i) {
    const StepReport r = integ->step(d, 0.01);
    ASSERT_TRUE(r.converged) << "step " << i << ": " << r.message;
  }
}

std::shared_ptr<const Model> double_pendulum() {
  ModelBuilder b("double_pendulum", 2);
  const PointId O = b.add_point("O", {0, 0, 0}, true);
  const PointId A = b.add_point("A", {1.0, 0, 0});
  const PointId B = b.add_point("B", {1.0 + 0.8, 0.6, 0});
  b.add_bar("upper", O, A, 1.0);
  b.add_bar("lower", A, B, 1.0);
  b.set_gravity({0, -9.81, 0});
  return std::make_shared<const Model>(b.build());
}

// Positions of A and B at t_end.
Eigen::VectorXd run(const std::shared_ptr<const Model>& m, Formulation f, double dt, double t_end,
                    double* drift = nullptr) {
  IntegratorOptions io;
  io.formulation = f;
  io.tolerance = 1e-12;
  auto integ = make_integrator(m, io);
  Data d(*m);
  integ->initialize(d);
  const double e0 = kinetic_energy(*m, d) + potential_energy(*m, d);
  double worst = 0.0;
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int i = 0; i < n; ++i) {
    const StepReport r = integ->step(d, dt);
    EXPECT_TRUE(r.converged) << r.message;
    if (!r.converged) break;
    worst = std::max(worst, std::abs(kinetic_energy(*m, d) + potential_energy(*m, d) - e0));
  }
  if (drift) *drift = worst;
  return d.q;
}

TEST(EngineDynamics, DoublePendulumConservesEnergyWithAli3p) {
  const auto m = double_pendulum();
  double drift = 0.0;
  run(m, Formulation::ali3p, 1e-3, 2.0, &drift);
  // Energy scale: both bars' weight over the total length.
  const double scale = 2.0 * 9.81 * 2.0;
  RecordProperty("energy_drift_J", sci(drift));
  RecordProperty("energy_drift_relative", sci(drift / scale));
  EXPECT_LT(drift / scale, 1e-3);
}

TEST(EngineDynamics, Ali3pIsSecondOrderOnTheDoublePendulum) {
  const auto m = double_pendulum();
  const double dt = 4e-3, t_end = 1.0;
  const Eigen::VectorXd ref = run(m, Formulation::ali3p, dt / 16.0, t_end);
  const double e1 = (run(m, Formulation::ali3p, dt, t_end) - ref).norm();
  const double e2 = (run(m, Formulation::ali3p, dt / 2.0, t_end) - ref).norm();
  const double ratio = e1 / e2;
  RecordProperty("error_dt", sci(e1));
  RecordProperty("error_dt_half", sci(e2));
  RecordProperty("ratio", sci(ratio));
  EXPECT_GT(ratio, 3.0) << e1 << " " << e2;
  EXPECT_LT(ratio, 5.0) << e1 << " " << e2;
}

// ---- 5. driven mechanism ---------------------------------------------------------------------

// Violations per constraint row divided by the row's Jacobian norm: metres (or radians)
// off the manifold and m/s (rad/s) off its tangent, whatever the row's units.
struct ScaledViolation {
  double position = 0.0, velocity = 0.0;
};
ScaledViolation scaled_violation(const Model& m, const Data& d) {
  State s;
  s.q = d.q;
  s.qd = d.qd;
  s.in_v = d.input_value;
  s.in_r = d.input_rate;
  s.in_a = d.input_accel;
  s.t = d.t;
  ScaledViolation out;
  for (const auto& c : m.constraints) {
    RowMat J;
    const Eigen::VectorXd phi = phi_of(*c, s, &J);
    Eigen::VectorXd pt(c->rows()), ptt(c->rows()), qd(c->cols());
    c->time_derivatives(s.ctx(), pt.data(), ptt.data());
    for (int j = 0; j < c->cols(); ++j) qd[j] = d.qd[c->dofs()[static_cast<size_t>(j)]];
    const Eigen::VectorXd v = J * qd + pt;
    for (int r = 0; r < c->rows(); ++r) {
      const double n = J.row(r).norm();
      if (n == 0.0) continue;
      out.position = std::max(out.position, std::abs(phi[r]) / n);
      out.velocity = std::max(out.velocity, std::abs(v[r]) / n);
    }
  }
  return out;
}

struct DriveBounds {
  double angle, rate, position, velocity, pin;
};

// The four-bar's crank driven at 2 pi rad/s for one turn, under gravity.
void expect_crank_follows_driver(Formulation f, const DriveBounds& bound) {
  const double theta0 = M_PI / 3.0, omega = 2.0 * M_PI;
  const TimeFunction drive = poly({theta0, omega});
  FourBarOptions o;
  o.given_theta = false;
  o.drive = &drive;
  o.gravity = true;
  o.perturb_B = Vec2(0.3, 0.2);
  const auto m = four_bar(o);
  IntegratorOptions io;
  io.formulation = f;
  auto integ = make_integrator(m, io);
  Data d(*m);
  integ->initialize(d);
  const int th = m->coordinate_index("theta");
  EXPECT_NEAR(d.q[th], theta0, 1e-12);
  EXPECT_NEAR(d.qd[th], omega, 1e-9);
  double angle_err = 0.0, rate_err = 0.0, b_err = 0.0, engine_vel = 0.0;
  ScaledViolation worst;
  const double dt = 1e-3;
  for (int i = 0; i < 1000; ++i) {
    const StepReport r = integ->step(d, dt);
    ASSERT_TRUE(r.converged) << r.message;
    angle_err = std::max(angle_err, std::abs(d.q[th] - (theta0 + omega * d.t)));
    rate_err = std::max(rate_err, std::abs(d.qd[th] - omega));
    const ScaledViolation v = scaled_violation(*m, d);
    worst.position = std::max(worst.position, v.position);
    worst.velocity = std::max(worst.velocity, v.velocity);
    engine_vel = std::max(engine_vel, constraint_violation(*m, d).velocity);
    const Vec2 B = coupler_pin(theta0 + omega * d.t);
    b_err = std::max(b_err, std::hypot(d.q[m->coordinate_index("B.x")] - B.x(),
                                       d.q[m->coordinate_index("B.y")] - B.y()));
  }
  testing::Test::RecordProperty("angle_error_rad", sci(angle_err));
  testing::Test::RecordProperty("rate_error_rad_s", sci(rate_err));
  testing::Test::RecordProperty("position_violation_m", sci(worst.position));
  testing::Test::RecordProperty("velocity_violation_m_s", sci(worst.velocity));
  testing::Test::RecordProperty("constraint_violation_velocity", sci(engine_vel));
  testing::Test::RecordProperty("coupler_pin_error_m", sci(b_err));
  EXPECT_LT(angle_err, bound.angle);
  EXPECT_LT(rate_err, bound.rate);
  EXPECT_LT(worst.position, bound.position);
  EXPECT_LT(worst.velocity, bound.velocity);
  EXPECT_LT(b_err, bound.pin);  // the coupler pin is where the loop equations put it
}

// Crank speed 2 pi rad/s, pin speeds up to ~13 m/s: ALI3-P holds the driver and the loop
// to the Newton tolerance, the projected velocities to ~1e-8 relative.
TEST(EngineDriven, CrankFollowsItsDriverWithAli3p) {
  expect_crank_follows_driver(Formulation::ali3p, {1e-9, 1e-6, 1e-9, 1e-7, 1e-9});
}
// The penalty formulation satisfies the constraints only through its critically damped
// 10 rad/s error dynamics: micrometres here, by design.
TEST(EngineDriven, CrankFollowsItsDriverWithPenalty) {
  expect_crank_follows_driver(Formulation::penalty, {1e-6, 1e-4, 1e-5, 1e-3, 1e-4});
}

// Five-bar with one crank driven (one degree of freedom left): also for matrix-R.
std::shared_ptr<const Model> five_bar(bool driven) {
  ModelBuilder b("five_bar", 2);
  const PointId O1 = b.add_point("O1", {0, 0, 0}, true);
  const PointId O2 = b.add_point("O2", {4, 0, 0}, true);
  const PointId A = b.add_point("A", {1.0, 1.5, 0});
  const PointId B = b.add_point("B", {3.5, 1.8, 0});
  const PointId P = b.add_point("P", {2.2, 3.5, 0});
  b.add_bar("crank1", O1, A, 1.0);
  b.add_bar("crank2", O2, B, 1.0);
  b.add_bar("coupler1", A, P, 1.5);
  b.add_bar("coupler2", B, P, 1.5);
  const CoordId th = b.add_angle("theta1", VecExpr::fixed({1, 0, 0}), VecExpr::diff(A, O1), NAN);
  b.add_angle("theta2", VecExpr::fixed({1, 0, 0}), VecExpr::diff(B, O2), NAN);
  if (driven) b.add_driver("drive", th, sine(b.initial_value(th), 0.3, 4.0, 0.0));
  b.set_gravity({0, -9.81, 0});
  return std::make_shared<const Model>(b.build());
}

void expect_five_bar_follows_driver(Formulation f, double angle_bound, double velocity_bound) {
  const auto m = five_bar(true);
  const int th = m->coordinate_index("theta1");
  const double th0 = m->q0[th];
  IntegratorOptions io;
  io.formulation = f;
  auto integ = make_integrator(m, io);
  Data d(*m);
  integ->initialize(d);
  double err = 0.0;
  ScaledViolation worst;
  for (int i = 0; i < 300; ++i) {
    const StepReport r = integ->step(d, 1e-3);
    ASSERT_TRUE(r.converged) << r.message;
    err = std::max(err, std::abs(d.q[th] - (th0 + 0.3 * std::sin(4.0 * d.t))));
    const ScaledViolation v = scaled_violation(*m, d);
    worst.position = std::max(worst.position, v.position);
    worst.velocity = std::max(worst.velocity, v.velocity);
  }
  testing::Test::RecordProperty("angle_error_rad", sci(err));
  testing::Test::RecordProperty("position_violation_m", sci(worst.position));
  testing::Test::RecordProperty("velocity_violation_m_s", sci(worst.velocity));
  EXPECT_LT(err, angle_bound);
  EXPECT_LT(worst.velocity, velocity_bound);
}

TEST(EngineDriven, FiveBarFollowsItsDriverWithAli3p) {
  expect_five_bar_follows_driver(Formulation::ali3p, 1e-9, 1e-7);
}
TEST(EngineDriven, FiveBarFollowsItsDriverWithMatrixR) {
  expect_five_bar_follows_driver(Formulation::matrix_r, 1e-9, 1e-9);
}
TEST(EngineDriven, FiveBarFollowsItsDriverWithPenalty) {
  expect_five_bar_follows_driver(Formulation::penalty, 1e-6, 1e-4);
}

// ---- 6. no allocation in step --------------------------------------------------------------------

struct SuiteSparseHook {
  using M = void* (*)(size_t);
  using C = void* (*)(size_t, size_t);
  using R = void* (*)(void*, size_t);
  static inline M malloc0 = nullptr;
  static inline C calloc0 = nullptr;
  static inline R realloc0 = nullptr;
  static void* m(size_t n) {
    if (alloc_count::enabled) ++alloc_count::suitesparse;
    return malloc0(n);
  }
  static void* c(size_t n, size_t s) {
    if (alloc_count::enabled) ++alloc_count::suitesparse;
    return calloc0(n, s);
  }
  static void* r(void* p, size_t n) {
    if (alloc_count::enabled) ++alloc_count::suitesparse;
    return realloc0(p, n);
  }
  SuiteSparseHook() {
    malloc0 = SuiteSparse_config.malloc_func;
    calloc0 = SuiteSparse_config.calloc_func;
    realloc0 = SuiteSparse_config.realloc_func;
    SuiteSparse_config.malloc_func = &m;
    SuiteSparse_config.calloc_func = &c;
    SuiteSparse_config.realloc_func = &r;
  }
  ~SuiteSparseHook() {
    SuiteSparse_config.malloc_func = malloc0;
    SuiteSparse_config.calloc_func = calloc0;
    SuiteSparse_config.realloc_func = realloc0;
  }
};

struct Counts {
  long news = 0, mallocs = 0, suitesparse = 0;
};

Counts count_step_allocations(const std::shared_ptr<const Model>& m, Formulation f, int steps,
                              LinearSolverKind kind, std::string* solver) {
  IntegratorOptions io;
  io.formulation = f;
  io.solver = kind;
  auto integ = make_integrator(m, io);
  Data d(*m);
  integ->initialize(d);
  *solver = integ->solver_name();
  Counts c;
  for (int i = 0; i < steps; ++i) {
    alloc_count::news = alloc_count::mallocs = alloc_count::suitesparse = 0;
    alloc_count::enabled = true;
    const StepReport r = integ->step(d, 1e-3);
    alloc_count::enabled = false;
    c.news += alloc_count::news;
    c.mallocs += alloc_count::mallocs;
    c.suitesparse += alloc_count::suitesparse;
    EXPECT_TRUE(r.converged) << r.message;
  }
  return c;
}

TEST(EngineAllocation, CountersSeeAllocations) {
  // The counters themselves work (else zero below would prove nothing).
  alloc_count::news = alloc_count::mallocs = 0;
  alloc_count::enabled = true;
  auto* p = new double[100];
  Eigen::VectorXd v = Eigen::VectorXd::Zero(1000);
  alloc_count::enabled = false;
  delete[] p;
  EXPECT_EQ(alloc_count::news, 1);
#if TWIN_TEST_COUNTS_MALLOC
  EXPECT_GE(alloc_count::mallocs, 1);  // Eigen: std::malloc
#endif
  EXPECT_EQ(v.size(), 1000);
  // CHOLMOD's allocator (SuiteSparse_malloc -> SuiteSparse_config.malloc_func) is seen.
  SuiteSparseHook hook;
  alloc_count::suitesparse = 0;
  alloc_count::enabled = true;
  void* q = SuiteSparse_malloc(10, sizeof(double));
  alloc_count::enabled = false;
  SuiteSparse_free(q);
  EXPECT_EQ(alloc_count::suitesparse, 1);
}

// The first step included: ALI3-P and penalty size their per-row penalty factors on the
// first step (fill_step_alpha / fill_alpha into an empty vector), one malloc.
void expect_no_allocation(const std::shared_ptr<const Model>& m, Formulation f, int steps,
                          const char* solver_expected, LinearSolverKind kind = LinearSolverKind::automatic) {
  SuiteSparseHook hook;
  std::string solver;
  const Counts c = count_step_allocations(m, f, steps, kind, &solver);
  EXPECT_EQ(solver, solver_expected);
  testing::Test::RecordProperty("operator_new", std::to_string(c.news));
  testing::Test::RecordProperty("malloc", std::to_string(c.mallocs));
  testing::Test::RecordProperty("cholmod_malloc", std::to_string(c.suitesparse));
  EXPECT_EQ(c.news, 0) << "operator new calls in " << steps << " steps";
  EXPECT_EQ(c.suitesparse, 0) << "allocations through SuiteSparse_config (CHOLMOD) in " << steps << " steps";
  EXPECT_EQ(c.mallocs, 0) << "malloc/calloc/realloc calls in " << steps << " steps, of which "
                          << c.suitesparse << " by CHOLMOD";
}

TEST(EngineAllocation, Ali3pStepDoesNotAllocateDense) {
  expect_no_allocation(five_bar(true), Formulation::ali3p, 5, "dense");
}
TEST(EngineAllocation, MatrixRStepDoesNotAllocateDense) {
  expect_no_allocation(five_bar(true), Formulation::matrix_r, 5, "dense");
}
TEST(EngineAllocation, PenaltyStepDoesNotAllocateDense) {
  expect_no_allocation(five_bar(true), Formulation::penalty, 5, "dense");
}

std::shared_ptr<const Model> chain(int n) {
  ModelBuilder b("chain", 2);
  PointId prev = b.add_point("P0", {0, 0, 0}, true);
  for (int k = 1; k <= n; ++k) {
    // A gentle zig-zag: no bar is parallel to an axis.
    const PointId p = b.add_point("P" + std::to_string(k), {0.1 * k, (k % 2) * 0.03, 0});
    b.add_bar("bar" + std::to_string(k), prev, p, 0.2);
    prev = p;
  }
  b.set_gravity({0, -9.81, 0});
  return std::make_shared<const Model>(b.build());
}

// 30 bars: 60 coordinates, above dense_below = 17, so the sparse LDL^T factorizes and
// solves (automatic; the chain's columns share little, so entry by entry), or CHOLMOD
// itself (cholmod).
// cholmod_solve2 (SuiteSparse 5.12) re-creates its Y/E workspace at every call: it leaves
// them reshaped, so cholmod_ensure_dense finds the wrong dimensions on the next call and
// frees and reallocates them (2-3 mallocs per solve). Before b5001da, cholmod_factorize
// also built the permuted copy A(p,p) at every call (cholmod_ptranspose).
// The supernodal kernel (the car's) on a block pattern: four dense 12 x 12 blocks coupled
// through a dense 20 x 20 one. Its factorizations and solves allocate nothing.
TEST(EngineAllocation, SupernodalFactorizationAndSolveDoNotAllocate) {
  const int block = 12, blocks = 4, hub = 20, n = block * blocks + hub;
  auto coupled = [&](int i, int j) {  // i <= j
    return j >= block * blocks || i / block == j / block;
  };
  std::vector<int> colptr{0}, rowind;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i <= j; ++i)
      if (coupled(i, j)) rowind.push_back(i);
    colptr.push_back(static_cast<int>(rowind.size()));
  }
  auto solver = make_sparse_solver(LinearSolverKind::sparse, n, colptr, rowind, SparseKernel::supernodal);
  SuiteSparseHook hook;
  Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, 1.0, 2.0), x(n);
  alloc_count::news = alloc_count::mallocs = alloc_count::suitesparse = 0;
  alloc_count::enabled = true;
  bool ok = true;
  for (int round = 0; round < 3; ++round) {
    double* v = solver->values();
    for (int j = 0; j < n; ++j)
      for (int k = colptr[static_cast<size_t>(j)]; k < colptr[static_cast<size_t>(j) + 1]; ++k)
        v[k] = rowind[static_cast<size_t>(k)] == j ? 2.0 * n + round : 1.0 / (1 + j + rowind[static_cast<size_t>(k)]);
    int failed = -1;
    ok = solver->factorize(&failed) && ok;
    solver->solve(b.data(), x.data());
    solver->solve_unit(n / 2, x.data(), n);
  }
  alloc_count::enabled = false;
  EXPECT_TRUE(ok);
  EXPECT_EQ(alloc_count::news, 0);
  EXPECT_EQ(alloc_count::mallocs, 0);
  EXPECT_EQ(alloc_count::suitesparse, 0);
}

TEST(EngineAllocation, Ali3pStepDoesNotAllocateSparse) {
  expect_no_allocation(chain(30), Formulation::ali3p, 3, "sparse");
}
TEST(EngineAllocation, MatrixRStepDoesNotAllocateSparse) {
  expect_no_allocation(chain(30), Formulation::matrix_r, 3, "sparse");
}
TEST(EngineAllocation, PenaltyStepDoesNotAllocateSparse) {
  expect_no_allocation(chain(30), Formulation::penalty, 3, "sparse");
}
TEST(EngineAllocation, Ali3pStepDoesNotAllocateCholmod) {
  expect_no_allocation(chain(30), Formulation::ali3p, 3, "cholmod", LinearSolverKind::cholmod);
}
TEST(EngineAllocation, MatrixRStepDoesNotAllocateCholmod) {
  expect_no_allocation(chain(30), Formulation::matrix_r, 3, "cholmod", LinearSolverKind::cholmod);
}
TEST(EngineAllocation, PenaltyStepDoesNotAllocateCholmod) {
  expect_no_allocation(chain(30), Formulation::penalty, 3, "cholmod", LinearSolverKind::cholmod);
}


// Given initial velocities the constraints do not allow (a pendulum bob given a radial
// velocity): initialize() says so, naming the coordinate, and leaves the steps'
// projections to make them consistent; consistent ones pass without a word.
TEST(EngineInitialization, ConflictingGivenVelocitiesAreReportedNotSilentlyKept) {
  for (bool conflicting : {false, true}) {
    SCOPED_TRACE(conflicting ? "radial velocity given" : "tangential velocity only");
    ModelBuilder b("pendulum", 2);
    const PointId O = b.add_point("O", {0, 0, 0}, true);
    const PointId P = b.add_point("P", {1, 0, 0});
    b.add_bar("bar", O, P, 1.0);
    b.set_gravity({0, -9.81, 0});
    b.set_initial_velocity(b.point_coord(P, 1), 2.0);
    if (conflicting) b.set_initial_velocity(b.point_coord(P, 0), 1.0);
    auto m = std::make_shared<const Model>(b.build());
    auto integ = make_integrator(m, IntegratorOptions{});
    Data d(*m);
    integ->initialize(d);
    if (!conflicting) {
      EXPECT_TRUE(integ->initial_warning().empty()) << integ->initial_warning();
      EXPECT_LT(constraint_violation(*m, d).velocity, 1e-12);
      continue;
    }
    EXPECT_NE(integ->initial_warning().find("do not satisfy the constraints"), std::string::npos) << integ->initial_warning();
    EXPECT_NE(integ->initial_warning().find("'P."), std::string::npos) << integ->initial_warning();
    // Each projection leaves 1 / (1 + 1e6) of the violation it meets.
    for (int k = 0; k < 2; ++k) ASSERT_TRUE(integ->step(d, 1e-3).converged);
    EXPECT_LT(constraint_violation(*m, d).velocity, 1e-9);
  }
}

}  // namespace
}  // namespace twin::mbs
