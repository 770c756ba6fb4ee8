#pragma once
// Small dense kernels for the sparse factorization (supernodal_solver.cpp) and the block
// products of System (system.cpp). Internal to twin/mbs.
#include <cstddef>
#include <cstring>

namespace twin::mbs::kernels {

// Dense kernels on four-lane vectors (GCC/Clang vector extensions: two SSE2 operations each
// at the x86-64 baseline, NEON pairs on AArch64). On x86-64 with GCC each kernel is also
// compiled for x86-64-v3 (AVX2 and FMA) and the loader picks the clone the processor runs
// (`target_clones`): one binary for every machine, a quarter of the instructions where
// AVX2 is there. The FMA clone rounds a*b + c once instead of twice, so results differ
// between the two kinds of machine in the last bits.
// Written here rather than with Eigen's products: at these sizes (1 to 38 rows and
// columns: the supernodes of L, the mass and tangent blocks) Eigen's general
// matrix-vector product and triangular solve spend more instructions on set-up than on
// arithmetic (callgrind on the car: 4 to 5 instructions per multiply-add through them).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define TWIN_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define TWIN_SIMD_CLONES
#endif
// The kernels are meant to be inlined into a cloned caller (each clone compiles them for
// its target), not called through the loader's dispatch one by one.
#define TWIN_KERNEL [[gnu::always_inline]] inline

// The helpers pass four-lane vectors by value; they are always inlined, so GCC's note that
// such an ABI differs with and without AVX does not concern them. (GCC reports it at the
// end of the translation unit, so the including file keeps it silenced: only the two
// internal files above include this header.)
#pragma GCC diagnostic ignored "-Wpsabi"
using v4d = double __attribute__((vector_size(32)));
[[gnu::always_inline]] inline v4d load4(const double* p) {
  v4d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
[[gnu::always_inline]] inline void store4(double* p, v4d v) { std::memcpy(p, &v, sizeof v); }
[[gnu::always_inline]] inline v4d splat(double x) { return v4d{x, x, x, x}; }
[[gnu::always_inline]] inline double sum(v4d v) { return (v[0] + v[1]) + (v[2] + v[3]); }

// The kernels run over whole vectors of four: up to kSlack entries past n are read and
// written. The caller's blocks have kSlack zero rows below their last (in L they stay
// zero: each update adds products of zeros to them) and its vectors as many spare entries.
constexpr int kSlack = 3;

// y[0:n] -= A x: A column-major (column k at A + k lda), x[k] at x + k incx.
TWIN_KERNEL
void gemv_sub(int n, int K, const double* __restrict A, int lda, const double* __restrict x, int incx,
              double* __restrict y) {
  int k = 0;
  for (; k + 4 <= K; k += 4) {  // four columns per pass over y
    const double* a0 = A + static_cast<ptrdiff_t>(k) * lda;
    const double *a1 = a0 + lda, *a2 = a1 + lda, *a3 = a2 + lda;
    const double x0 = x[k * incx], x1 = x[(k + 1) * incx], x2 = x[(k + 2) * incx], x3 = x[(k + 3) * incx];
    const v4d b0 = splat(x0), b1 = splat(x1), b2 = splat(x2), b3 = splat(x3);
    for (int i = 0; i < n; i += 4)
      store4(y + i, load4(y + i) - load4(a0 + i) * b0 - load4(a1 + i) * b1 - load4(a2 + i) * b2 - load4(a3 + i) * b3);
  }
  for (; k < K; ++k) {
    const double* a0 = A + static_cast<ptrdiff_t>(k) * lda;
    const v4d b0 = splat(x[k * incx]);
    for (int i = 0; i < n; i += 4) store4(y + i, load4(y + i) - load4(a0 + i) * b0);
  }
}

// y[c] -= A(:, c) . x for c < C: A column-major (n rows used, column c at A + c lda); the
// slack entries of x must be finite (they meet the zero rows of A).
TWIN_KERNEL
void gemv_t_sub(int n, int C, const double* __restrict A, int lda, const double* __restrict x, double* __restrict y) {
  int c = 0;
  for (; c + 2 <= C; c += 2) {
    const double* a0 = A + static_cast<ptrdiff_t>(c) * lda;
    const double* a1 = a0 + lda;
    v4d s0 = splat(0.0), s1 = splat(0.0);
    for (int i = 0; i < n; i += 4) {
      const v4d xv = load4(x + i);
      s0 += load4(a0 + i) * xv;
      s1 += load4(a1 + i) * xv;
    }
    y[c] -= sum(s0);
    y[c + 1] -= sum(s1);
  }
  if (c < C) {
    const double* a0 = A + static_cast<ptrdiff_t>(c) * lda;
    v4d s0 = splat(0.0);
    for (int i = 0; i < n; i += 4) s0 += load4(a0 + i) * load4(x + i);
    y[c] -= sum(s0);
  }
}

// y[0:n] *= a
TWIN_KERNEL
void scale(int n, double a, double* y) {
  const v4d b = splat(a);
  for (int i = 0; i < n; i += 4) store4(y + i, load4(y + i) * b);
}

}  // namespace twin::mbs::kernels
