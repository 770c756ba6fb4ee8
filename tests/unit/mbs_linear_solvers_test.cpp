// The three symmetric solvers against Eigen's dense Cholesky on patterns with fill
// (an arrow with a band, which AMD reorders), and their report of a matrix that is not
// positive definite.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdlib>
#include <random>
#include <set>

#include "twin/mbs/linear_solvers.hpp"

namespace twin::mbs {
namespace {

struct Problem {
  int n = 0;
  std::vector<int> colptr, rowind;  // upper triangle, rows sorted per column
  Eigen::MatrixXd A;                // the full symmetric matrix
};

// Band of half-width 2, plus a dense last row/column and a few random couplings: enough
// structure for AMD to permute and for L to fill.
Problem make_problem(int n, unsigned seed, bool definite) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::set<int>> rows(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    for (int i = std::max(0, j - 2); i <= j; ++i) rows[static_cast<size_t>(j)].insert(i);
    rows[static_cast<size_t>(n - 1)].insert(j);
  }
  for (int k = 0; k < n; ++k) {
    const int a = static_cast<int>(rng() % n), b = static_cast<int>(rng() % n);
    rows[static_cast<size_t>(std::max(a, b))].insert(std::min(a, b));
  }
  Problem p;
  p.n = n;
  p.A = Eigen::MatrixXd::Zero(n, n);
  for (int j = 0; j < n; ++j) {
    p.colptr.push_back(static_cast<int>(p.rowind.size()));
    for (int i : rows[static_cast<size_t>(j)]) {
      p.rowind.push_back(i);
      if (i != j) p.A(i, j) = p.A(j, i) = u(rng);
    }
  }
  p.colptr.push_back(static_cast<int>(p.rowind.size()));
  // Diagonal dominance makes it definite; one negative pivot makes it indefinite.
  for (int j = 0; j < n; ++j) p.A(j, j) = p.A.row(j).cwiseAbs().sum() + 1.0;
  if (!definite) p.A(n / 2, n / 2) = -1.0;
  return p;
}

void fill(SymmetricSolver& s, const Problem& p, bool dense) {
  double* v = s.values();
  if (dense) {
    for (int j = 0; j < p.n; ++j)
      for (int i = 0; i < p.n; ++i) v[j * p.n + i] = p.A(i, j);
    return;
  }
  for (int j = 0; j < p.n; ++j)
    for (int k = p.colptr[static_cast<size_t>(j)]; k < p.colptr[static_cast<size_t>(j) + 1]; ++k)
      v[k] = p.A(p.rowind[static_cast<size_t>(k)], j);
}

// Every solver under test: the dense one, CHOLMOD, and the sparse kind with each kernel.
struct Kind {
  LinearSolverKind kind;
  SparseKernel kernel = SparseKernel::automatic;
  std::string label() const {
    const char* k[] = {"automatic", "sparse", "cholmod", "dense"};
    const char* e[] = {"", " simplicial", " supernodal"};
    return std::string(k[static_cast<int>(kind)]) + e[static_cast<int>(kernel)];
  }
  bool dense() const { return kind == LinearSolverKind::dense; }
  std::unique_ptr<SymmetricSolver> make(const Problem& p) const {
    return dense() ? make_dense_solver(p.n) : make_sparse_solver(kind, p.n, p.colptr, p.rowind, kernel);
  }
};
const Kind kAllKinds[] = {{LinearSolverKind::sparse, SparseKernel::simplicial},
                          {LinearSolverKind::sparse, SparseKernel::supernodal},
                          {LinearSolverKind::cholmod},
                          {LinearSolverKind::dense}};

TEST(LinearSolvers, AgreeWithEigenCholesky) {
  for (int n : {5, 40, 200}) {
    const Problem p = make_problem(n, 7u + static_cast<unsigned>(n), true);
    Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
    const Eigen::VectorXd ref = p.A.llt().solve(b);
    for (const Kind& kind : kAllKinds) {
      SCOPED_TRACE("n = " + std::to_string(n) + ", " + kind.label());
      const bool dense = kind.dense();
      auto s = kind.make(p);
      // Twice, with different values: the second factorization must not see the first.
      for (double scale : {1.0, 3.0}) {
        Problem q = p;
        q.A *= scale;
        fill(*s, q, dense);
        int failed = -2;
        ASSERT_TRUE(s->factorize(&failed));
        Eigen::VectorXd x(n);
        s->solve(b.data(), x.data());
        EXPECT_LT((x - ref / scale).lpNorm<Eigen::Infinity>(), 1e-12 * ref.lpNorm<Eigen::Infinity>());
        Eigen::VectorXd y = b;
        s->solve(y.data(), y.data());  // in place
        EXPECT_LT((y - x).lpNorm<Eigen::Infinity>(), 1e-15 * x.lpNorm<Eigen::Infinity>());
      }
    }
  }
}

// Natural coordinates come in triples (a point's or a vector's x, y, z) that couple to the
// same coordinates: the supernodal factorization then works on dense blocks. A pattern of
// 3 x 3 blocks (a block arrow with a band and random couplings), against Eigen.
Problem make_block_problem(int blocks, unsigned seed) {
  const Problem b = make_problem(blocks, seed, true);
  std::mt19937 rng(seed + 1u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Problem p;
  p.n = 3 * blocks;
  p.A = Eigen::MatrixXd::Zero(p.n, p.n);
  for (int J = 0; J < blocks; ++J)
    for (int k = b.colptr[static_cast<size_t>(J)]; k < b.colptr[static_cast<size_t>(J) + 1]; ++k) {
      const int I = b.rowind[static_cast<size_t>(k)];
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) {
          const int i = 3 * I + a, j = 3 * J + c;
          if (i < j) p.A(i, j) = p.A(j, i) = u(rng);
        }
    }
  for (int j = 0; j < p.n; ++j) {
    p.colptr.push_back(static_cast<int>(p.rowind.size()));
    for (int i = 0; i <= j; ++i)
      if (i == j || p.A(i, j) != 0.0) p.rowind.push_back(i);
  }
  p.colptr.push_back(static_cast<int>(p.rowind.size()));
  for (int j = 0; j < p.n; ++j) p.A(j, j) = p.A.row(j).cwiseAbs().sum() + 1.0;
  return p;
}

TEST(LinearSolvers, BlockPatternsOfNaturalCoordinatesAgreeWithEigen) {
  for (int blocks : {4, 30, 70}) {
    const Problem p = make_block_problem(blocks, 11u + static_cast<unsigned>(blocks));
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(p.n, 2.0, -1.0);
    const Eigen::VectorXd ref = p.A.llt().solve(b);
    for (const Kind& kind : kAllKinds) {
      if (kind.dense()) continue;
      SCOPED_TRACE("blocks " + std::to_string(blocks) + ", " + kind.label());
      auto s = kind.make(p);
      fill(*s, p, false);
      int failed = -2;
      ASSERT_TRUE(s->factorize(&failed));
      Eigen::VectorXd x(p.n);
      s->solve(b.data(), x.data());
      EXPECT_LT((x - ref).lpNorm<Eigen::Infinity>(), 1e-12 * ref.lpNorm<Eigen::Infinity>());
      for (int k : {0, p.n / 2, p.n - 1}) {  // columns of the inverse
        s->solve_unit(k, x.data(), p.n);
        EXPECT_LT((p.A * x - Eigen::VectorXd::Unit(p.n, k)).lpNorm<Eigen::Infinity>(), 1e-12);
      }
    }
  }
}

// Columns of the inverse all at once (matrix-R's R): every kind, as many columns as fill
// whole lanes and not, unit entries in the first, the middle and the last supernodes.
TEST(LinearSolvers, ColumnsOfTheInverseAtOnceAgreeWithEigen) {
  for (int blocks : {4, 30}) {
    const Problem p = make_block_problem(blocks, 5u + static_cast<unsigned>(blocks));
    const Eigen::MatrixXd inv = p.A.llt().solve(Eigen::MatrixXd::Identity(p.n, p.n));
    for (const Kind& kind : kAllKinds) {
      SCOPED_TRACE("blocks " + std::to_string(blocks) + ", " + kind.label());
      auto s = kind.make(p);
      fill(*s, p, kind.dense());
      int failed = -2;
      ASSERT_TRUE(s->factorize(&failed));
      for (const std::vector<int>& ks : {std::vector<int>{p.n - 1}, std::vector<int>{0, p.n / 2, p.n - 1, 5},
                                         std::vector<int>{3, 1, p.n - 2, 7, p.n / 3, 2, p.n - 1}}) {
        const int ldx = p.n + 2;  // (a leading dimension past n)
        Eigen::MatrixXd X = Eigen::MatrixXd::Constant(ldx, static_cast<Eigen::Index>(ks.size()), 7.0);
        s->solve_units(ks.data(), static_cast<int>(ks.size()), X.data(), ldx, p.n);
        for (size_t c = 0; c < ks.size(); ++c) {
          const Eigen::Index cc = static_cast<Eigen::Index>(c);
          EXPECT_LT((X.col(cc).head(p.n) - inv.col(ks[c])).lpNorm<Eigen::Infinity>(), 1e-12 * inv.lpNorm<Eigen::Infinity>());
          EXPECT_EQ(X(p.n, cc), 7.0);  // nothing written past n
        }
      }
    }
  }
}

TEST(LinearSolvers, IndefiniteMatrixIsReportedWithAColumn) {
  const int n = 40;
  const Problem p = make_problem(n, 3u, false);
  std::vector<int> failed_sparse;  // the column each sparse kernel reports
  for (const Kind& kind : kAllKinds) {
    SCOPED_TRACE(kind.label());
    const bool dense = kind.dense();
    auto s = kind.make(p);
    fill(*s, p, dense);
    int failed = -1;
    EXPECT_FALSE(s->factorize(&failed));
    EXPECT_GE(failed, 0);
    EXPECT_LT(failed, n);
    if (kind.kind == LinearSolverKind::sparse) failed_sparse.push_back(failed);
    // And it recovers: the definite matrix factorizes afterwards.
    const Problem ok = make_problem(n, 3u, true);
    fill(*s, ok, dense);
    EXPECT_TRUE(s->factorize(&failed));
    Eigen::VectorXd b = Eigen::VectorXd::Ones(n), x(n);
    s->solve(b.data(), x.data());
    EXPECT_LT((ok.A * x - b).lpNorm<Eigen::Infinity>(), 1e-12);
  }
  // Both kernels eliminate in the same order: the same pivot fails first.
  ASSERT_EQ(failed_sparse.size(), 2u);
  EXPECT_EQ(failed_sparse[0], failed_sparse[1]);
}

// The shape of a vehicle's matrix: corners (dense blocks) that couple only through a
// chassis block, each corner's columns one supernode, the chassis another, plus single
// coordinates coupled to one corner and the chassis. The supernodal kernel against Eigen,
// with values changing between factorizations.
TEST(LinearSolvers, CornersOnAChassisAgreeWithEigen) {
  const int corner = 14, chassis = 26, corners = 4;
  const int n = corners * (corner + 1) + chassis;
  std::mt19937 rng(5u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd pattern = Eigen::MatrixXd::Zero(n, n);
  const int c0 = corners * (corner + 1);
  for (int k = 0; k < corners; ++k) {
    const int b = k * (corner + 1);
    pattern.block(b, b, corner, corner).setOnes();
    pattern.block(b, c0, corner, chassis).setOnes();
    pattern(b + corner, b + 3) = pattern(b + corner, c0 + 1) = 1.0;  // a single coordinate
  }
  pattern.block(c0, c0, chassis, chassis).setOnes();
  pattern = (pattern + pattern.transpose()).eval();
  Problem p;
  p.n = n;
  for (int j = 0; j < n; ++j) {
    p.colptr.push_back(static_cast<int>(p.rowind.size()));
    for (int i = 0; i <= j; ++i)
      if (i == j || pattern(i, j) != 0.0) p.rowind.push_back(i);
  }
  p.colptr.push_back(static_cast<int>(p.rowind.size()));
  auto s = make_sparse_solver(LinearSolverKind::sparse, n, p.colptr, p.rowind, SparseKernel::supernodal);
  auto automatic = make_sparse_solver(LinearSolverKind::sparse, n, p.colptr, p.rowind);
  for (int round = 0; round < 3; ++round) {
    SCOPED_TRACE(round);
    p.A = Eigen::MatrixXd::Zero(n, n);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < j; ++i)
        if (pattern(i, j) != 0.0) p.A(i, j) = p.A(j, i) = u(rng);
    for (int j = 0; j < n; ++j) p.A(j, j) = p.A.row(j).cwiseAbs().sum() + 0.5;
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -3.0, 1.0);
    const Eigen::VectorXd ref = p.A.llt().solve(b);
    for (SymmetricSolver* solver : {s.get(), automatic.get()}) {
      fill(*solver, p, false);
      int failed = -2;
      ASSERT_TRUE(solver->factorize(&failed));
      Eigen::VectorXd x = b;
      solver->solve(x.data(), x.data());
      EXPECT_LT((x - ref).lpNorm<Eigen::Infinity>(), 1e-13 * ref.lpNorm<Eigen::Infinity>());
    }
  }
}

// Which clone of the vector kernels this processor runs (dense_kernels.hpp); under
// TWIN_EXPECT_BASELINE (the emulated run of tests/CMakeLists.txt) it must be the baseline.
TEST(LinearSolvers, KernelCloneMatchesTheProcessor) {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  testing::Test::RecordProperty("avx2_fma", avx2 ? "yes" : "no");
  if (std::getenv("TWIN_EXPECT_BASELINE")) {
    EXPECT_FALSE(avx2) << "the emulated processor reports AVX2: the baseline clone is not tested";
  }
#else
  GTEST_SKIP() << "one build of the kernels on this compiler or processor";
#endif
}

}  // namespace
}  // namespace twin::mbs
