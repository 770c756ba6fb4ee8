// TMeasy: characteristic, combined slip, trail, rolling resistance, deflection dynamics.
// The force path is written once over a scalar type S (double, or Dual<3> for the exact
// partials with respect to vx, vy, omega or kappa, alpha).
#include "twin/tire/tmeasy.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "twin/tire/dual.hpp"

namespace twin::tire {

double load_quadratic(const std::array<double, 2>& x, double fz, double fz_nominal) {
  const double r = fz / fz_nominal;
  return r * ((2.0 * x[0] - 0.5 * x[1]) - (x[0] - 0.5 * x[1]) * r);
}

double load_linear(const std::array<double, 2>& x, double fz, double fz_nominal) {
  return x[0] + (x[1] - x[0]) * (fz / fz_nominal - 1.0);
}

TmeasyCurveAtLoad curve_at_load(const TmeasyCurve& c, double fz, double fz_nominal,
                                double mu_scale) {
  TmeasyCurveAtLoad k;
  k.df0 = load_quadratic(c.df0, fz, fz_nominal);
  k.f_max = mu_scale * load_quadratic(c.f_max, fz, fz_nominal);
  k.f_slide = mu_scale * load_quadratic(c.f_slide, fz, fz_nominal);
  k.s_max = mu_scale * load_linear(c.s_max, fz, fz_nominal);
  k.s_slide = mu_scale * load_linear(c.s_slide, fz, fz_nominal);
  return k;
}

namespace {

using detail::Dual;
using D3 = Dual<3>;

// F(s), s >= 0, over scalar S; the parameters (combined) are S as well: in combined slip
// they depend on the slip direction.
template <class S>
struct CurveS {
  S f, f_over_s;
};

template <class S>
CurveS<S> curve(const S& s, S df0, const S& sm, const S& fm, const S& ss, const S& fs) {
  using detail::value;
  // dF0 >= 2 FM / sM keeps the rational part monotone below sM ([R1] 3.4.2).
  if (value(df0) < value(2.0 * fm / sm)) df0 = 2.0 * fm / sm;
  if (value(s) <= value(sm)) {
    const S sig = s / sm;
    const S den = 1.0 + sig * (sig + df0 * sm / fm - 2.0);
    return {df0 * sm * sig / den, df0 / den};
  }
  if (value(s) < value(ss)) {
    const S lam = (s - sm) / (ss - sm);
    const S f = fm - (fm - fs) * lam * lam * (3.0 - 2.0 * lam);
    return {f, f / s};
  }
  return {fs, fs / s};
}

// Pneumatic trail n/L over |sy| ([R1] 3.4.4, the TMeasy 5 form with two approximations
// weighted by w = sy0 / syE).
template <class S>
S trail_ratio(const S& sy_abs, double n0, double sy0, double sye) {
  using detail::value;
  sye = std::max(sye, sy0);
  if (value(sy_abs) >= sye) return S(0.0);
  const double w = sy0 / sye;
  if (value(sy_abs) <= sy0) {
    const S sn = sy_abs / sy0;
    return n0 * ((1.0 - w) * (1.0 - sn) + w * (1.0 - (3.0 - 2.0 * sn) * sn * sn));
  }
  const S sn = (sye - sy_abs) / (sye - sy0);
  return -n0 * (1.0 - w) * (sy_abs - sy0) / sy0 * sn * sn;
}

// Everything that depends on the load only.
struct Loaded {
  TmeasyCurveAtLoad x, y;
  double sxn = 1.0, syn = 1.0;  // normalising factors s_hat_xN, s_hat_yN
  double r_dyn = 0.0, r_static = 0.0, length = 0.0;
  double n0 = 0.0, sy0 = 0.0, sye = 0.0, fr = 0.0;
};

Loaded loaded(const TmeasyModel& m, double fz, double mu) {
  Loaded l;
  l.x = curve_at_load(m.longitudinal, fz, m.fz_nominal, mu);
  l.y = curve_at_load(m.lateral, fz, m.fz_nominal, mu);
  const double ax = l.x.f_max / l.x.df0, ay = l.y.f_max / l.y.df0;
  l.sxn = l.x.s_max / (l.x.s_max + l.y.s_max) + ax / (ax + ay);
  l.syn = l.y.s_max / (l.x.s_max + l.y.s_max) + ay / (ax + ay);
  const double dz = fz / m.vertical_stiffness;
  l.r_static = m.unloaded_radius - dz;
  l.r_dyn = m.unloaded_radius - dz / 3.0;
  l.length = 2.0 * std::sqrt(m.unloaded_radius * dz);
  l.n0 = load_linear(m.trail_n0, fz, m.fz_nominal);
  l.sy0 = load_linear(m.trail_sy0, fz, m.fz_nominal);
  l.sye = load_linear(m.trail_sye, fz, m.fz_nominal);
  l.fr = load_linear(m.rolling_resistance, fz, m.fz_nominal);
  return l;
}

// Steady-state slip forces for slips (sx, sy), with the global derivatives kx, ky of the
// slip force with respect to the slip velocities (for the deflection dynamics).
template <class S>
struct SlipForces {
  S fx, fy, mz, fos;
};

template <class S>
SlipForces<S> slip_forces(const Loaded& l, const S& sx, const S& sy) {
  using detail::value;
  using std::abs;
  using std::sqrt;
  using detail::abs;
  using detail::sqrt;
  SlipForces<S> r;
  const S xn = sx / l.sxn, yn = sy / l.syn;
  const double s0 = std::hypot(value(xn), value(yn));
  if (s0 < 1e-14) {
    // At zero slip the combined characteristic has direction-dependent slope: use the
    // per-axis linearisation (the pure-slip slopes, exact partials along the axes).
    r.fx = l.x.df0 * sx;
    r.fy = l.y.df0 * sy;
    r.fos = S(l.x.df0 * l.sxn);
  } else {
    const S s = sqrt(xn * xn + yn * yn);
    const S c = xn / s, sn = yn / s;
    const S df0 = sqrt((l.x.df0 * l.sxn * c) * (l.x.df0 * l.sxn * c) +
                       (l.y.df0 * l.syn * sn) * (l.y.df0 * l.syn * sn));
    const S sm = sqrt((l.x.s_max / l.sxn * c) * (l.x.s_max / l.sxn * c) +
                      (l.y.s_max / l.syn * sn) * (l.y.s_max / l.syn * sn));
    const S fm = sqrt((l.x.f_max * c) * (l.x.f_max * c) + (l.y.f_max * sn) * (l.y.f_max * sn));
    const S ss = sqrt((l.x.s_slide / l.sxn * c) * (l.x.s_slide / l.sxn * c) +
                      (l.y.s_slide / l.syn * sn) * (l.y.s_slide / l.syn * sn));
    const S fs = sqrt((l.x.f_slide * c) * (l.x.f_slide * c) + (l.y.f_slide * sn) * (l.y.f_slide * sn));
    const CurveS<S> f = curve(s, df0, sm, fm, ss, fs);
    r.fx = f.f_over_s * xn;  // F cos(phi)
    r.fy = f.f_over_s * yn;  // F sin(phi)
    r.fos = f.f_over_s;
  }
  const S n_over_l = trail_ratio(abs(sy), l.n0, l.sy0, l.sye);
  r.mz = -l.length * n_over_l * r.fy;
  return r;
}

template <class S>
S rolling_moment(const Loaded& l, double fz, const S& omega, double v_smooth) {
  using std::tanh;
  using detail::tanh;
  const S sign = v_smooth > 0.0 ? tanh(l.r_dyn * omega / v_smooth) : S(detail::sgn(omega));
  return -l.fr * l.r_static * fz * sign;
}

void fill(TirePartials& p, const D3& fx, const D3& fy, const D3& mz, int i) {
  p.fx = fx.d[i];
  p.fy = fy.d[i];
  p.mz = mz.d[i];
}

// The three seeded inputs: (vx, vy, omega), or (kappa, alpha, -) when the slip is given.
struct Seeded {
  D3 sx, sy, omega, vsx, vsy, vta;
};

Seeded seed(const Loaded& l, const TmeasyModel& m, const TireInput& in) {
  Seeded z;
  if (in.slip_given) {
    z.sx = D3::seed(in.kappa, 0);
    z.sy = -detail::tan(D3::seed(in.alpha, 1));
    z.omega = D3(in.omega);
    z.vta = D3(l.r_dyn * std::abs(in.omega) + m.v_normalizing);
    z.vsx = -z.sx * z.vta;
    z.vsy = -z.sy * z.vta;
    return z;
  }
  const D3 vx = D3::seed(in.vx, 0), vy = D3::seed(in.vy, 1);
  z.omega = D3::seed(in.omega, 2);
  z.vta = l.r_dyn * detail::abs(z.omega) + m.v_normalizing;
  z.vsx = vx - l.r_dyn * z.omega;
  z.vsy = vy;
  z.sx = -z.vsx / z.vta;
  z.sy = -z.vsy / z.vta;
  return z;
}

void finish(TireOutput& o, const TireInput& in, const D3& fx, const D3& fy, const D3& mz,
            const D3& my, const Seeded& z) {
  o.fx = fx.v;
  o.fy = fy.v;
  o.mz = mz.v;
  o.my = my.v;
  o.mx = 0.0;
  o.kappa = z.sx.v;
  o.alpha = std::atan(-z.sy.v);
  if (in.slip_given) {
    fill(o.d_dkappa, fx, fy, mz, 0);
    fill(o.d_dalpha, fx, fy, mz, 1);
  } else {
    fill(o.d_dvx, fx, fy, mz, 0);
    fill(o.d_dvy, fx, fy, mz, 1);
    fill(o.d_domega, fx, fy, mz, 2);
  }
}

bool standstill(const TmeasyModel& m, const Loaded& l, const TireInput& in) {
  return m.v_standstill > 0.0 &&
         std::max({l.r_dyn * std::abs(in.omega), std::abs(in.vx), std::abs(in.vy)}) <
             m.v_standstill;
}

// The stick state holds while the spring-damper force stays inside the peak-force ellipse.
bool inside_ellipse(const Loaded& l, double fx, double fy) {
  const double a = fx / l.x.f_max, b = fy / l.y.f_max;
  return a * a + b * b <= 1.0;
}

}  // namespace

CurveValue characteristic(const TmeasyCurveAtLoad& c, double s) {
  const Dual<1> sd = Dual<1>::seed(s, 0);
  const CurveS<Dual<1>> r = curve(sd, Dual<1>(c.df0), Dual<1>(c.s_max), Dual<1>(c.f_max),
                                  Dual<1>(c.s_slide), Dual<1>(c.f_slide));
  return {r.f.v, r.f.d[0], r.f_over_s.v};
}

TireOutput tmeasy_steady(const TmeasyModel& m, const TireInput& in) {
  TireOutput o;
  if (!(in.fz > 0.0)) return o;
  const Loaded l = loaded(m, in.fz, in.mu_scale);
  const Seeded z = seed(l, m, in);
  const SlipForces<D3> f = slip_forces(l, z.sx, z.sy);
  const D3 my = rolling_moment(l, in.fz, z.omega, m.v_standstill);
  finish(o, in, f.fx, f.fy, f.mz, my, z);
  return o;
}

namespace {

// Forces from the deflection state; `dt` > 0: after one semi-implicit step (the state is
// advanced into `next`), dt == 0: at the current state with the rates in `next`.
TireOutput deflection_forces(const TmeasyModel& m, const TireInput& in, const TmeasyState& s,
                             double dt, TmeasyState& next, bool& stick) {
  if (in.slip_given) {
    throw std::invalid_argument(
        "twin::tire::tmeasy deflection dynamics need the slip from velocities (slip_given)");
  }
  TireOutput o;
  if (!(in.fz > 0.0)) {
    next = TmeasyState{};  // off the ground: the deflection is gone (state or rate 0)
    stick = false;
    return o;
  }
  const Loaded l = loaded(m, in.fz, in.mu_scale);
  const Seeded z = seed(l, m, in);
  const SlipForces<D3> f = slip_forces(l, z.sx, z.sy);
  const D3 my = rolling_moment(l, in.fz, z.omega, m.v_standstill);

  D3 ex_dot, ey_dot, ex1 = D3(s.xe), ey1 = D3(s.ye);
  stick = false;
  if (standstill(m, l, in)) {
    // Stick candidate: the patch does not slide, de/dt = -vs.
    const D3 ex = dt > 0.0 ? s.xe - dt * z.vsx : D3(s.xe);
    const D3 ey = dt > 0.0 ? s.ye - dt * z.vsy : D3(s.ye);
    const D3 fx = m.cx * ex - m.dx * z.vsx, fy = m.cy * ey - m.dy * z.vsy;
    if (inside_ellipse(l, fx.v, fy.v)) {
      stick = true;
      ex_dot = -z.vsx;
      ey_dot = -z.vsy;
      ex1 = ex;
      ey1 = ey;
    }
  }
  if (!stick) {
    // Global derivatives of the slip force with respect to the slip velocities.
    const D3 kx = f.fos / (l.sxn * z.vta), ky = f.fos / (l.syn * z.vta);
    const D3 ax = m.dx + kx, ay = m.dy + ky;
    if (dt > 0.0) {
      ex1 = (s.xe + dt * f.fx / ax) / (1.0 + dt * m.cx / ax);
      ey1 = (s.ye + dt * f.fy / ay) / (1.0 + dt * m.cy / ay);
      ex_dot = (ex1 - s.xe) / dt;
      ey_dot = (ey1 - s.ye) / dt;
    } else {
      ex_dot = (f.fx - m.cx * s.xe) / ax;
      ey_dot = (f.fy - m.cy * s.ye) / ay;
    }
  }
  const D3 fx = m.cx * ex1 + m.dx * ex_dot;
  const D3 fy = m.cy * ey1 + m.dy * ey_dot;
  // The aligning torque follows the dynamic lateral force with the steady trail.
  const D3 n_over_l = trail_ratio(detail::abs(z.sy), l.n0, l.sy0, l.sye);
  const D3 mz = -l.length * n_over_l * fy;
  finish(o, in, fx, fy, mz, my, z);
  next = dt > 0.0 ? TmeasyState{ex1.v, ey1.v} : TmeasyState{ex_dot.v, ey_dot.v};
  return o;
}

}  // namespace

TmeasyRates tmeasy_dynamic(const TmeasyModel& m, const TireInput& in, const TmeasyState& s) {
  TmeasyRates r;
  r.out = deflection_forces(m, in, s, 0.0, r.rate, r.stick);
  return r;
}

TireOutput tmeasy_step(const TmeasyModel& m, const TireInput& in, TmeasyState& s, double dt,
                       bool* stick) {
  if (!(dt > 0.0)) throw std::invalid_argument("twin::tire::tmeasy_step: dt must be > 0");
  TmeasyState next;
  bool st = false;
  const TireOutput o = deflection_forces(m, in, s, dt, next, st);
  s = next;
  if (stick) *stick = st;
  return o;
}

}  // namespace twin::tire
