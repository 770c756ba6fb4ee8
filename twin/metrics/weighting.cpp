#include "twin/metrics/weighting.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace twin::metrics {
namespace {

constexpr double inf = std::numeric_limits<double>::infinity();
constexpr double pi = std::numbers::pi;
const double third = std::cbrt(2.0);  // one third octave

// ISO 8041:2005 Table 3; Q1 = Q2 = 1/sqrt(2) (the standard writes 1/sqrt 2; ISO 2631-4
// rounds Wb's to 0.71).
const double bw_q = 1.0 / std::numbers::sqrt2;
const WeightingParameters table[] = {
    // f1   Q1    f2     Q2    f3    f4     Q4    f5      Q5    f6    Q6    K      band
    {0.4, bw_q, 100.0, bw_q, 16.0, 16.0, 0.55, 2.5, 0.90, 4.0, 0.95, 1.024, 0.5, 80.0,
     "ISO 2631-4: vertical seated, rail vehicles (comfort)"},  // Wb
    {0.4, bw_q, 100.0, bw_q, 8.0, 8.0, 0.63, inf, 1.0, inf, 1.0, 1.0, 0.5, 80.0,
     "x seat back (health, comfort)"},  // Wc
    {0.4, bw_q, 100.0, bw_q, 2.0, 2.0, 0.63, inf, 1.0, inf, 1.0, 1.0, 0.5, 80.0,
     "x, y horizontal: seated, standing, recumbent; y, z seat back"},  // Wd
    {0.4, bw_q, 100.0, bw_q, 1.0, 1.0, 0.63, inf, 1.0, inf, 1.0, 1.0, 0.5, 80.0,
     "rotational rx, ry, rz seated"},  // We
    {0.08, bw_q, 0.63, bw_q, inf, 0.25, 0.86, 0.0625, 0.80, 0.1, 0.80, 1.0, 0.1, 0.5,
     "vertical, motion sickness"},  // Wf
    {0.4, bw_q, 100.0, bw_q, inf, inf, 1.0, 3.75, 0.91, 5.32, 0.91, 1.0, 0.5, 80.0,
     "x under the head, recumbent"},  // Wj
    {0.4, bw_q, 100.0, bw_q, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0, 0.5, 80.0,
     "z seated, standing, recumbent; x, y, z feet"},  // Wk
};

// One analog factor n(s)/d(s), coefficients of s^0, s^1, s^2 (s in rad/s), and the
// frequency (rad/s) at which the bilinear transform is pre-warped.
struct AnalogSection {
  double n0, n1, n2, d0, d1, d2;
  double warp;
  enum Kind { high_pass, low_pass, transition, step } kind;
};

std::vector<AnalogSection> analog_sections(const WeightingParameters& p) {
  std::vector<AnalogSection> s;
  const double w1 = 2 * pi * p.f1, w2 = 2 * pi * p.f2;
  s.push_back({0, 0, 1, w1 * w1, w1 / p.q1, 1, w1, AnalogSection::high_pass});
  s.push_back({w2 * w2, 0, 0, w2 * w2, w2 / p.q2, 1, w2, AnalogSection::low_pass});
  if (std::isfinite(p.f4)) {
    const double w3 = 2 * pi * p.f3, w4 = 2 * pi * p.f4;
    s.push_back({1, std::isfinite(p.f3) ? 1 / w3 : 0.0, 0, 1, 1 / (w4 * p.q4), 1 / (w4 * w4),
                 w4, AnalogSection::transition});
  }
  if (std::isfinite(p.f5)) {
    const double w5 = 2 * pi * p.f5, w6 = 2 * pi * p.f6;
    s.push_back({w5 * w5, w5 / p.q5, 1, w6 * w6, w6 / p.q6, 1, std::sqrt(w5 * w6),
                 AnalogSection::step});
  }
  return s;
}

std::complex<double> eval(const AnalogSection& a, std::complex<double> s) {
  return (a.n0 + s * (a.n1 + s * a.n2)) / (a.d0 + s * (a.d1 + s * a.d2));
}

Biquad bilinear(const AnalogSection& a, double fs, bool prewarp) {
  // s = K (1 - z^-1) / (1 + z^-1); K = w / tan(w T / 2) maps w exactly.
  double K = 2 * fs;
  if (prewarp && a.warp < 0.9 * pi * fs) K = a.warp / std::tan(a.warp / (2 * fs));
  const double K2 = K * K;
  const double B0 = a.n0 + a.n1 * K + a.n2 * K2, B1 = 2 * (a.n0 - a.n2 * K2),
               B2 = a.n0 - a.n1 * K + a.n2 * K2;
  const double A0 = a.d0 + a.d1 * K + a.d2 * K2, A1 = 2 * (a.d0 - a.d2 * K2),
               A2 = a.d0 - a.d1 * K + a.d2 * K2;
  return {B0 / A0, B1 / A0, B2 / A0, A1 / A0, A2 / A0};
}

// Roots of c0 + c1 s + c2 s^2 (c2 may be 0: one root, or none).
std::vector<std::complex<double>> roots(double c0, double c1, double c2) {
  if (c2 == 0.0) {
    if (c1 == 0.0) return {};
    return {std::complex<double>(-c0 / c1, 0.0)};
  }
  const std::complex<double> d = std::sqrt(std::complex<double>(c1 * c1 - 4 * c0 * c2));
  return {(-c1 + d) / (2 * c2), (-c1 - d) / (2 * c2)};
}

// Matched-z: poles and finite zeros mapped by z = exp(sT), zeros at infinity to z = -1,
// gain matched at DC (low-pass, transition, step) or at Nyquist to the analog gain at
// infinity (high-pass).
Biquad matched_z(const AnalogSection& a, double fs) {
  auto poly = [&](std::vector<std::complex<double>> r, std::size_t order) {
    const double T = 1.0 / fs;
    for (auto& x : r) x = std::exp(x * T);
    while (r.size() < order) r.push_back(-1.0);
    // (1 - r0 z^-1)(1 - r1 z^-1)
    const std::complex<double> c1 = -(r[0] + r[1]), c2 = r[0] * r[1];
    return std::array<double, 3>{1.0, c1.real(), c2.real()};
  };
  const auto num = poly(roots(a.n0, a.n1, a.n2), 2);
  const auto den = poly(roots(a.d0, a.d1, a.d2), 2);
  Biquad q{num[0], num[1], num[2], den[1], den[2]};
  const bool at_dc = a.kind != AnalogSection::high_pass;
  const std::complex<double> z = at_dc ? 1.0 : -1.0;
  const std::complex<double> hd =
      (q.b0 + q.b1 / z + q.b2 / (z * z)) / (1.0 + q.a1 / z + q.a2 / (z * z));
  const double target = at_dc ? a.n0 / a.d0 : a.n2 / a.d2;
  const double g = target / std::abs(hd);
  q.b0 *= g;
  q.b1 *= g;
  q.b2 *= g;
  return q;
}

std::string format_hz(double f) {
  std::ostringstream o;
  o.precision(f < 1 ? 3 : 4);
  o << f;
  return o.str();
}

void check_rate(double fs) {
  if (!std::isfinite(fs) || fs <= 0.0)
    throw std::invalid_argument("sample rate must be finite and positive, got " +
                                format_hz(fs) + " Hz");
}

std::string validity_message(Weighting w, double fs, double valid, bool refused) {
  const auto& p = parameters(w);
  std::ostringstream o;
  o << to_string(w) << " at fs = " << format_hz(fs) << " Hz: digital response ";
  if (valid <= 0.0)
    o << "outside the tolerance mask already at " << format_hz(tolerance_bottom(w)) << " Hz";
  else
    o << "within tolerance only up to " << format_hz(valid) << " Hz";
  if (refused)
    o << ", inside the nominal band " << format_hz(p.band_lo) << "-" << format_hz(p.band_hi)
      << " Hz; minimum sample rate " << format_hz(minimum_sample_rate(w)) << " Hz";
  else
    o << " (mask top " << format_hz(tolerance_top(w)) << " Hz, nominal band top "
      << format_hz(p.band_hi) << " Hz); full mask needs fs >= "
      << format_hz(minimum_sample_rate(w, true)) << " Hz";
  return o.str();
}

// Designs and checks; returns the sections, fills valid and warning, throws if refused.
std::vector<Biquad> checked_design(Weighting w, double fs, BandPolicy policy, double& valid,
                                   std::string& warning) {
  check_rate(fs);
  auto s = design_sections(w, fs);
  valid = valid_up_to(w, fs);
  const auto& p = parameters(w);
  if (valid < p.band_hi) {
    if (policy == BandPolicy::refuse)
      throw std::invalid_argument(validity_message(w, fs, valid, true) +
                                  " (BandPolicy::allow_partial designs it anyway)");
    warning = validity_message(w, fs, valid, false);
  } else if (valid < tolerance_top(w)) {
    warning = validity_message(w, fs, valid, false);
  }
  return s;
}

std::string bad_value_message(std::size_t index, double value, long long before,
                              const char* what) {
  std::ostringstream o;
  o.precision(17);
  o << what << ": non-finite input " << value << " at index " << index
    << " of the chunk (sample " << before + static_cast<long long>(index)
    << " since start); chunk rejected, state unchanged";
  return o.str();
}

}  // namespace

std::string to_string(Weighting w) {
  static const char* names[] = {"Wb", "Wc", "Wd", "We", "Wf", "Wj", "Wk"};
  return names[static_cast<int>(w)];
}

Weighting parse_weighting(std::string_view name) {
  for (Weighting w : all_weightings) {
    const std::string n = to_string(w);
    if (name.size() == 2 && (name[0] == 'W' || name[0] == 'w') && name[1] == n[1]) return w;
  }
  throw std::invalid_argument("unknown frequency weighting \"" + std::string(name) +
                              "\" (expected Wb, Wc, Wd, We, Wf, Wj or Wk)");
}

const WeightingParameters& parameters(Weighting w) { return table[static_cast<int>(w)]; }

std::complex<double> analog_response(Weighting w, double f) {
  const auto& p = parameters(w);
  const std::complex<double> s(0.0, 2 * pi * f);
  std::complex<double> h = p.k;
  for (const auto& a : analog_sections(p)) h *= eval(a, s);
  return h;
}

std::vector<Biquad> design_sections(Weighting w, double fs, DesignMethod method) {
  check_rate(fs);
  const auto& p = parameters(w);
  std::vector<Biquad> out;
  for (const auto& a : analog_sections(p)) {
    out.push_back(method == DesignMethod::matched_z
                      ? matched_z(a, fs)
                      : bilinear(a, fs, method == DesignMethod::bilinear_prewarped));
  }
  out.front().b0 *= p.k;
  out.front().b1 *= p.k;
  out.front().b2 *= p.k;
  return out;
}

std::complex<double> digital_response(std::span<const Biquad> sections, double f, double fs) {
  const double th = 2 * pi * f / fs;
  // z^-1 - 1 and z^-2 - 1 computed without cancellation near z = 1 (Wf at high rates):
  // e^{-j th} - 1 = -2 sin^2(th/2) - j sin th.
  const std::complex<double> e1(-2 * std::pow(std::sin(th / 2), 2), -std::sin(th));
  const std::complex<double> e2(-2 * std::pow(std::sin(th), 2), -std::sin(2 * th));
  std::complex<double> h = 1.0;
  for (const auto& q : sections) {
    // b0 + b1 z^-1 + b2 z^-2 = (b0 + b1 + b2) + b1 (z^-1 - 1) + b2 (z^-2 - 1)
    const std::complex<double> num = (q.b0 + q.b1 + q.b2) + q.b1 * e1 + q.b2 * e2;
    const std::complex<double> den = (1.0 + q.a1 + q.a2) + q.a1 * e1 + q.a2 * e2;
    h *= num / den;
  }
  return h;
}

bool Tolerance::applies() const { return std::isfinite(lower_db) || std::isfinite(upper_db); }

Tolerance tolerance(Weighting w, double f) {
  const auto& p = parameters(w);
  const double fa = p.band_lo, fb = p.band_hi;
  // Frequencies on the preferred grid sit a hair off the exact third-octave edges:
  // compare with a relative slack of 1e-9.
  const double e = 1 + 1e-9;
  if (f >= fa * third / e && f <= fb / third * e) return {0.5, 0.5};
  if (f >= fa / e && f <= fb * e) return {1.0, 1.0};
  if (f >= fa / third / e && f <= fb * third * e) return {2.0, 2.0};
  return {inf, inf};
}

double tolerance_top(Weighting w) { return parameters(w).band_hi * third; }
double tolerance_bottom(Weighting w) { return parameters(w).band_lo / third; }

double valid_up_to(Weighting w, double fs, DesignMethod method) {
  const auto s = design_sections(w, fs, method);
  const double lo = tolerance_bottom(w), hi = tolerance_top(w);
  const int steps = static_cast<int>(std::ceil(48 * std::log2(hi / lo)));
  double last_ok = 0.0;
  for (int i = 0; i <= steps; ++i) {
    const double f = i == steps ? hi : lo * std::exp2(i / 48.0);
    if (f >= fs / 2) return last_ok;
    const double dev =
        20 * std::log10(std::abs(digital_response(s, f, fs)) / std::abs(analog_response(w, f)));
    const Tolerance t = tolerance(w, f);
    if (!(dev <= t.upper_db && dev >= -t.lower_db)) return last_ok;
    last_ok = f;
  }
  return hi;
}

double minimum_sample_rate(Weighting w, bool full_mask, DesignMethod method) {
  const double need = full_mask ? tolerance_top(w) : parameters(w).band_hi;
  auto ok = [&](double fs) { return valid_up_to(w, fs, method) >= need * (1 - 1e-12); };
  double lo = 2 * need, hi = 2 * need;
  while (!ok(hi)) {
    lo = hi;
    hi *= 2;
    if (hi > 1e7) return inf;
  }
  while (hi - lo > 0.5) {
    const double mid = 0.5 * (lo + hi);
    (ok(mid) ? hi : lo) = mid;
  }
  return std::ceil(hi);
}

std::size_t first_non_finite(std::span<const double> x) {
  // v - v is +0 for a finite v and NaN for NaN or +-Inf, so the sum of all of them is 0
  // exactly when every value is finite (IEEE arithmetic: no -ffast-math here). In two
  // 4-double GCC vectors: three operations per 4 values; the index is looked for only
  // when something was found.
  typedef double v4d __attribute__((vector_size(32)));
  const double* p = x.data();
  const std::size_t n = x.size();
  v4d a{}, b{};
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    v4d u, v;
    std::memcpy(&u, p + i, sizeof u);
    std::memcpy(&v, p + i + 4, sizeof v);
    a += u - u;
    b += v - v;
  }
  double t = 0;
  for (; i < n; ++i) t += p[i] - p[i];
  const v4d s = a + b;
  if ((s[0] + s[1]) + (s[2] + s[3]) + t == 0) return n;
  for (i = 0; i < n; ++i)
    if (!std::isfinite(p[i])) return i;
  return n;
}

// ---------------------------------------------------------------------------------------
// Filter kernel: L channels in lock-step over a chunk, transposed direct form II, state
// and coefficients in locals for the whole chunk. WeightingFilter is L = 1; the bank
// groups channels of equal section count by 4, 2 and 1. Lanes do not interact and each
// lane's arithmetic is the same sequence of IEEE operations for every L, so a bank
// channel equals its single filter bit for bit. The AVX2 clone (picked at run time on
// CPUs that have it) has no FMA, so it rounds exactly as the SSE2 baseline does.
namespace {

// L doubles as one GCC vector (element-wise IEEE operations, as the scalar code does).
template <std::size_t L>
struct Lanes {
  typedef double type __attribute__((vector_size(L * sizeof(double))));
};
template <>
struct Lanes<1> {
  using type = double;
};

template <std::size_t L, std::size_t S>
[[gnu::always_inline]] inline void cascade_kernel(const double* __restrict coef,
                                                  double* __restrict state, const double* in,
                                                  double* out, std::size_t frames) {
  using V = typename Lanes<L>::type;
  V k[S][5], s1[S], s2[S];
  for (std::size_t s = 0; s < S; ++s) {
    for (std::size_t j = 0; j < 5; ++j) std::memcpy(&k[s][j], coef + (s * 5 + j) * L, sizeof(V));
    std::memcpy(&s1[s], state + (s * 2) * L, sizeof(V));
    std::memcpy(&s2[s], state + (s * 2 + 1) * L, sizeof(V));
  }
  for (std::size_t n = 0; n < frames; ++n) {
    V v;
    std::memcpy(&v, in + n * L, sizeof(V));
    for (std::size_t s = 0; s < S; ++s) {
      const V y = k[s][0] * v + s1[s];
      s1[s] = k[s][1] * v - k[s][3] * y + s2[s];
      s2[s] = k[s][2] * v - k[s][4] * y;
      v = y;
    }
    std::memcpy(out + n * L, &v, sizeof(V));
  }
  for (std::size_t s = 0; s < S; ++s) {
    std::memcpy(state + (s * 2) * L, &s1[s], sizeof(V));
    std::memcpy(state + (s * 2 + 1) * L, &s2[s], sizeof(V));
  }
}

template <std::size_t L>
[[gnu::always_inline]] inline void cascade_lanes(std::size_t S, const double* coef,
                                                 double* state, const double* in, double* out,
                                                 std::size_t frames) {
  switch (S) {
    case 1: cascade_kernel<L, 1>(coef, state, in, out, frames); break;
    case 2: cascade_kernel<L, 2>(coef, state, in, out, frames); break;
    case 3: cascade_kernel<L, 3>(coef, state, in, out, frames); break;
    case 4: cascade_kernel<L, 4>(coef, state, in, out, frames); break;
    default: throw std::logic_error("cascade: more than 4 sections");
  }
}

[[gnu::target_clones("avx2", "default")]] void run_cascade(std::size_t L, std::size_t S,
                                                          const double* coef, double* state,
                                                          const double* in, double* out,
                                                          std::size_t frames) {
  switch (L) {
    case 1: cascade_lanes<1>(S, coef, state, in, out, frames); break;
    case 2: cascade_lanes<2>(S, coef, state, in, out, frames); break;
    case 4: cascade_lanes<4>(S, coef, state, in, out, frames); break;
    default: throw std::logic_error("cascade: lanes must be 1, 2 or 4");
  }
}

// Coefficients of one group, (s * 5 + j) * L + l.
std::vector<double> pack(const std::vector<const std::vector<Biquad>*>& lanes) {
  const std::size_t L = lanes.size(), S = lanes.front()->size();
  std::vector<double> coef(S * 5 * L);
  for (std::size_t l = 0; l < L; ++l)
    for (std::size_t s = 0; s < S; ++s) {
      const Biquad& q = (*lanes[l])[s];
      const double k[5] = {q.b0, q.b1, q.b2, q.a1, q.a2};
      for (std::size_t j = 0; j < 5; ++j) coef[(s * 5 + j) * L + l] = k[j];
    }
  return coef;
}

}  // namespace

WeightingFilter::WeightingFilter(Weighting w, double fs, BandPolicy policy)
    : weighting_(w), fs_(fs) {
  sections_ = checked_design(w, fs, policy, valid_up_to_, warning_);
  coef_ = pack({&sections_});
  state_.assign(2 * sections_.size(), 0.0);
}

void WeightingFilter::process(const double* in, double* out, std::size_t n) {
  const std::size_t bad = first_non_finite({in, n});
  if (bad != n)
    throw std::invalid_argument(bad_value_message(
        bad, in[bad], processed_, ("WeightingFilter " + to_string(weighting_)).c_str()));
  run_cascade(1, sections_.size(), coef_.data(), state_.data(), in, out, n);
  processed_ += static_cast<long long>(n);
}

void WeightingFilter::process(std::span<const double> in, std::span<double> out) {
  if (out.size() < in.size())
    throw std::invalid_argument("WeightingFilter::process: output span shorter than input (" +
                                std::to_string(out.size()) + " < " +
                                std::to_string(in.size()) + ")");
  process(in.data(), out.data(), in.size());
}

void WeightingFilter::reset() {
  std::fill(state_.begin(), state_.end(), 0.0);
  processed_ = 0;
}

std::complex<double> WeightingFilter::response(double f) const {
  return digital_response(sections_, f, fs_);
}

WeightingFilterBank::WeightingFilterBank(std::vector<Weighting> weightings, double fs,
                                         BandPolicy policy)
    : weightings_(std::move(weightings)), fs_(fs) {
  if (weightings_.empty()) throw std::invalid_argument("WeightingFilterBank: no channels");
  std::vector<std::vector<Biquad>> per;
  for (Weighting w : weightings_) {
    double valid = 0;
    std::string warning;
    per.push_back(checked_design(w, fs, policy, valid, warning));
    warnings_.push_back(warning);
    n_sections_ = std::max(n_sections_, per.back().size());
  }
  // Group channels of equal section count, 4 at a time, then 2, then 1.
  for (std::size_t S = 1; S <= n_sections_; ++S) {
    std::vector<std::size_t> chans;
    for (std::size_t c = 0; c < per.size(); ++c)
      if (per[c].size() == S) chans.push_back(c);
    std::size_t i = 0;
    for (std::size_t L : {std::size_t{4}, std::size_t{2}, std::size_t{1}})
      for (; chans.size() - i >= L; i += L) {
        Group g;
        g.lanes = L;
        g.sections = S;
        std::vector<const std::vector<Biquad>*> lanes;
        for (std::size_t l = 0; l < L; ++l) {
          g.channel[l] = chans[i + l];
          lanes.push_back(&per[chans[i + l]]);
        }
        g.coef = pack(lanes);
        g.state.assign(S * 2 * L, 0.0);
        groups_.push_back(std::move(g));
      }
  }
  scratch_.assign(block_frames * 4, 0.0);
}

void WeightingFilterBank::process(const double* in, double* out, std::size_t frames) {
  const std::size_t C = channels();
  const std::size_t bad = first_non_finite({in, frames * C});
  if (bad != frames * C) {
    std::ostringstream o;
    o.precision(17);
    o << "WeightingFilterBank: non-finite input " << in[bad] << " at frame " << bad / C
      << ", channel " << bad % C << " of the chunk; chunk rejected, state unchanged";
    throw std::invalid_argument(o.str());
  }
  double* x = scratch_.data();
  for (std::size_t n0 = 0; n0 < frames; n0 += block_frames) {
    const std::size_t nb = std::min(block_frames, frames - n0);
    for (Group& g : groups_) {
      const std::size_t L = g.lanes;
      for (std::size_t n = 0; n < nb; ++n)
        for (std::size_t l = 0; l < L; ++l) x[n * L + l] = in[(n0 + n) * C + g.channel[l]];
      run_cascade(L, g.sections, g.coef.data(), g.state.data(), x, x, nb);
      for (std::size_t n = 0; n < nb; ++n)
        for (std::size_t l = 0; l < L; ++l) out[(n0 + n) * C + g.channel[l]] = x[n * L + l];
    }
  }
}

void WeightingFilterBank::reset() {
  for (Group& g : groups_) std::fill(g.state.begin(), g.state.end(), 0.0);
}

}  // namespace twin::metrics
