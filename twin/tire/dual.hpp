#pragma once
// Forward-mode automatic differentiation for the tire models: a value with its gradient
// with respect to N seeded inputs. The models are written once as templates over the
// scalar and evaluated with double (values) or Dual<N> (values and exact partials), as
// Pinocchio does for its algorithms. No allocation: the gradient is a std::array.
#include <array>
#include <cmath>

namespace twin::tire::detail {

template <int N>
struct Dual {
  double v = 0.0;
  std::array<double, N> d{};

  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: implicit, constants mix into expressions
  static Dual seed(double value, int i) {
    Dual x(value);
    x.d[i] = 1.0;
    return x;
  }
};

template <int N>
inline Dual<N> make(double v, const Dual<N>& a, double da) {
  Dual<N> r(v);
  for (int i = 0; i < N; ++i) r.d[i] = da * a.d[i];
  return r;
}

template <int N>
inline Dual<N> operator+(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v + b.v);
  for (int i = 0; i < N; ++i) r.d[i] = a.d[i] + b.d[i];
  return r;
}
template <int N>
inline Dual<N> operator-(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v - b.v);
  for (int i = 0; i < N; ++i) r.d[i] = a.d[i] - b.d[i];
  return r;
}
template <int N>
inline Dual<N> operator-(const Dual<N>& a) {
  return make(-a.v, a, -1.0);
}
template <int N>
inline Dual<N> operator*(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v * b.v);
  for (int i = 0; i < N; ++i) r.d[i] = a.d[i] * b.v + a.v * b.d[i];
  return r;
}
template <int N>
inline Dual<N> operator/(const Dual<N>& a, const Dual<N>& b) {
  const double q = a.v / b.v;
  Dual<N> r(q);
  for (int i = 0; i < N; ++i) r.d[i] = (a.d[i] - q * b.d[i]) / b.v;
  return r;
}
template <int N> inline Dual<N> operator+(const Dual<N>& a, double b) { return a + Dual<N>(b); }
template <int N> inline Dual<N> operator+(double a, const Dual<N>& b) { return Dual<N>(a) + b; }
template <int N> inline Dual<N> operator-(const Dual<N>& a, double b) { return a - Dual<N>(b); }
template <int N> inline Dual<N> operator-(double a, const Dual<N>& b) { return Dual<N>(a) - b; }
template <int N> inline Dual<N> operator*(const Dual<N>& a, double b) { return make(a.v * b, a, b); }
template <int N> inline Dual<N> operator*(double a, const Dual<N>& b) { return make(a * b.v, b, a); }
template <int N> inline Dual<N> operator/(const Dual<N>& a, double b) { return make(a.v / b, a, 1.0 / b); }
template <int N> inline Dual<N> operator/(double a, const Dual<N>& b) { return Dual<N>(a) / b; }
template <int N> inline bool operator<(const Dual<N>& a, const Dual<N>& b) { return a.v < b.v; }
template <int N> inline bool operator>(const Dual<N>& a, const Dual<N>& b) { return a.v > b.v; }
template <int N> inline bool operator<=(const Dual<N>& a, const Dual<N>& b) { return a.v <= b.v; }
template <int N> inline bool operator>=(const Dual<N>& a, const Dual<N>& b) { return a.v >= b.v; }
template <int N> inline bool operator<(const Dual<N>& a, double b) { return a.v < b; }
template <int N> inline bool operator>(const Dual<N>& a, double b) { return a.v > b; }
template <int N> inline bool operator<=(const Dual<N>& a, double b) { return a.v <= b; }
template <int N> inline bool operator>=(const Dual<N>& a, double b) { return a.v >= b; }

template <int N> inline Dual<N> sin(const Dual<N>& a) { return make(std::sin(a.v), a, std::cos(a.v)); }
template <int N> inline Dual<N> cos(const Dual<N>& a) { return make(std::cos(a.v), a, -std::sin(a.v)); }
template <int N> inline Dual<N> tan(const Dual<N>& a) {
  const double t = std::tan(a.v);
  return make(t, a, 1.0 + t * t);
}
template <int N> inline Dual<N> atan(const Dual<N>& a) { return make(std::atan(a.v), a, 1.0 / (1.0 + a.v * a.v)); }
template <int N> inline Dual<N> exp(const Dual<N>& a) {
  const double e = std::exp(a.v);
  return make(e, a, e);
}
template <int N> inline Dual<N> sqrt(const Dual<N>& a) {
  const double s = std::sqrt(a.v);
  return make(s, a, s > 0.0 ? 0.5 / s : 0.0);
}
template <int N> inline Dual<N> tanh(const Dual<N>& a) {
  const double t = std::tanh(a.v);
  return make(t, a, 1.0 - t * t);
}
template <int N> inline Dual<N> abs(const Dual<N>& a) { return a.v < 0.0 ? -a : a; }
template <int N> inline Dual<N> pow(const Dual<N>& a, double p) {
  const double y = std::pow(a.v, p);
  return make(y, a, a.v != 0.0 ? p * y / a.v : (p == 1.0 ? 1.0 : 0.0));
}

// Scalar-generic helpers: value of a double or a Dual, and a sign that carries no
// derivative.
inline double value(double x) { return x; }
template <int N> inline double value(const Dual<N>& x) { return x.v; }
template <class S> inline double sgn(const S& x) {
  const double v = value(x);
  return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0);
}
// Hypotenuse that stays differentiable at the origin (derivative 0 there).
template <class S> inline S hypot2(const S& a, const S& b) {
  using std::sqrt;
  return sqrt(a * a + b * b);
}

}  // namespace twin::tire::detail
