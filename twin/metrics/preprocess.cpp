#include "twin/metrics/preprocess.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

#include "twin/metrics/weighting.hpp"  // first_non_finite

namespace twin::metrics {
namespace {

constexpr double pi = std::numbers::pi;

std::string num(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

// Modified Bessel function I0 by its power series (converges for all x; beta <= 15 here).
double bessel_i0(double x) {
  double sum = 1, term = 1;
  const double q = x * x / 4;
  for (int k = 1; k < 500; ++k) {
    term *= q / (static_cast<double>(k) * k);
    sum += term;
    if (term < 1e-17 * sum) break;
  }
  return sum;
}

// FIR outputs out[k] = sum_{i < 4B} h[i] x[k step + i], k < count, taps padded to a
// multiple of 4 (leading zeros). Each output sums its taps in two 4-double GCC vectors
// (even and odd blocks of 4), then (s0 + s1) pairwise: a fixed order of IEEE operations,
// so the result does not depend on the CPU. Vectorised without -ffast-math; the AVX2
// clone (picked at run time) has no FMA, so it rounds exactly as the SSE2 baseline does.
// The tap blocks stay in registers for the common short filters (B <= 12: the decimator
// stages), and the clone is chosen once per call, not once per output.
typedef double v4d __attribute__((vector_size(32)));

[[gnu::always_inline]] inline v4d load4(const double* p) {
  v4d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

[[gnu::always_inline]] inline double sum4(v4d s) { return (s[0] + s[1]) + (s[2] + s[3]); }

// B > 0: B blocks known at compile time, taps held in registers; B = 0: nb blocks, taps
// loaded per output. The same order of operations either way.
template <std::size_t B>
[[gnu::always_inline]] inline void fir_blocks(const double* __restrict h, std::size_t nb, const double* __restrict x,
                                              std::size_t step, std::size_t count, double* __restrict out) {
  if constexpr (B > 0) nb = B;
  v4d hb[B > 0 ? B : 1];
  if constexpr (B > 0)
    for (std::size_t b = 0; b < B; ++b) hb[b] = load4(h + 4 * b);
  auto tap = [&](std::size_t b) {
    if constexpr (B > 0) return hb[b];
    else return load4(h + 4 * b);
  };
  for (std::size_t k = 0; k < count; ++k) {
    const double* p = x + k * step;
    v4d s0{}, s1{};
    std::size_t b = 0;
    for (; b + 1 < nb; b += 2) {
      s0 += load4(p + 4 * b) * tap(b);
      s1 += load4(p + 4 * b + 4) * tap(b + 1);
    }
    if (b < nb) s0 += load4(p + 4 * b) * tap(b);
    out[k] = sum4(s0 + s1);
  }
}

[[gnu::target_clones("avx2", "default")]] void fir_outputs(const double* h, std::size_t B, const double* x,
                                                          std::size_t step, std::size_t count, double* out) {
  switch (B) {
    case 1: return fir_blocks<1>(h, B, x, step, count, out);
    case 2: return fir_blocks<2>(h, B, x, step, count, out);
    case 3: return fir_blocks<3>(h, B, x, step, count, out);
    case 4: return fir_blocks<4>(h, B, x, step, count, out);
    case 5: return fir_blocks<5>(h, B, x, step, count, out);
    case 6: return fir_blocks<6>(h, B, x, step, count, out);
    case 7: return fir_blocks<7>(h, B, x, step, count, out);
    case 8: return fir_blocks<8>(h, B, x, step, count, out);
    case 9: return fir_blocks<9>(h, B, x, step, count, out);
    case 10: return fir_blocks<10>(h, B, x, step, count, out);
    case 11: return fir_blocks<11>(h, B, x, step, count, out);
    case 12: return fir_blocks<12>(h, B, x, step, count, out);
    default: return fir_blocks<0>(h, B, x, step, count, out);
  }
}

// Taps with leading zeros up to a multiple of 4.
std::vector<double> pad_taps(const std::vector<double>& h) {
  const std::size_t Np = (h.size() + 3) / 4 * 4;
  std::vector<double> p(Np - h.size(), 0.0);
  p.insert(p.end(), h.begin(), h.end());
  return p;
}

void check_finite(std::span<const double> x, const char* what) {
  const std::size_t bad = first_non_finite(x);
  if (bad != x.size())
    throw std::invalid_argument(std::string(what) + ": non-finite value " + num(x[bad]) +
                                " at index " + std::to_string(bad));
}

// Centred filtering with constant end extension: y[n] = sum_j h[j] x[clamp(n + D - j)].
std::vector<double> centred(std::span<const double> x, const std::vector<double>& h) {
  const std::size_t N = h.size(), D = (N - 1) / 2, n = x.size();
  const std::vector<double> hp = pad_taps(h);
  const std::size_t P = hp.size() - N;  // leading zero taps: P more samples in front
  std::vector<double> p(n + 2 * D + P);
  for (std::size_t i = 0; i < D + P; ++i) p[i] = x.front();
  for (std::size_t i = 0; i < D; ++i) p[P + n + D + i] = x.back();
  std::copy(x.begin(), x.end(), p.begin() + static_cast<std::ptrdiff_t>(P + D));
  std::vector<double> y(n);
  // h is symmetric: sum_j h[j] p[n + 2D - j] = sum_j h[j] p[n + j].
  fir_outputs(hp.data(), hp.size() / 4, p.data(), 1, n, y.data());
  return y;
}

void check_window(double a, double b, const char* what) {
  if (!std::isfinite(a) || !std::isfinite(b) || !(b > a))
    throw std::invalid_argument(std::string(what) + ": need finite bounds with start < end, got [" +
                                num(a) + ", " + num(b) + ")");
}

SampleRange nonempty(SampleRange r, const char* what, double a, double b) {
  if (r.end <= r.begin)
    throw std::invalid_argument(std::string(what) + ": [" + num(a) + ", " + num(b) +
                                ") selects no sample of the record");
  return r;
}

}  // namespace

double FirDesign::ripple_db() const {
  return 20 * std::log10(1 + std::pow(10.0, -attenuation_db / 20));
}

FirDesign design_lowpass_kaiser(double fs, double f_pass, double f_stop, double attenuation_db) {
  if (!std::isfinite(fs) || fs <= 0)
    throw std::invalid_argument("design_lowpass_kaiser: sample rate must be finite and positive, got " +
                                num(fs) + " Hz");
  if (!(f_pass > 0 && f_stop > f_pass && f_stop <= fs / 2))
    throw std::invalid_argument("design_lowpass_kaiser: need 0 < f_pass < f_stop <= fs/2, got " +
                                num(f_pass) + ", " + num(f_stop) + " Hz at fs = " + num(fs) + " Hz");
  if (!(attenuation_db >= 20 && attenuation_db <= 150))
    throw std::invalid_argument("design_lowpass_kaiser: attenuation must be 20-150 dB, got " +
                                num(attenuation_db));
  const double A = attenuation_db;
  FirDesign d;
  d.fs = fs, d.f_pass = f_pass, d.f_stop = f_stop, d.attenuation_db = A;
  // Kaiser's beta: 0 (a rectangular window) below 21 dB, where his formula has no value.
  d.beta = A > 50 ? 0.1102 * (A - 8.7) : A >= 21 ? 0.5842 * std::pow(A - 21, 0.4) + 0.07886 * (A - 21) : 0.0;
  const double dw = 2 * pi * (f_stop - f_pass) / fs;
  std::size_t N = static_cast<std::size_t>(std::ceil((A - 7.95) / (2.285 * dw))) + 1;
  if (N % 2 == 0) ++N;
  const double fc = 0.5 * (f_pass + f_stop) / fs;  // cycles per sample
  const double D = static_cast<double>(N - 1) / 2;
  d.taps.resize(N);
  const double i0b = bessel_i0(d.beta);
  for (std::size_t k = 0; k < N; ++k) {
    const double m = static_cast<double>(k) - D;
    const double sinc = m == 0 ? 2 * fc : std::sin(2 * pi * fc * m) / (pi * m);
    const double r = m / D;
    d.taps[k] = sinc * bessel_i0(d.beta * std::sqrt(std::max(0.0, 1 - r * r))) / i0b;
  }
  // Exactly symmetric (the formula is, up to round-off in sin), then unit DC gain.
  for (std::size_t k = 0; k < N / 2; ++k) d.taps[N - 1 - k] = d.taps[k];
  double s = 0;
  for (double t : d.taps) s += t;
  for (double& t : d.taps) t /= s;
  return d;
}

std::complex<double> fir_response(const FirDesign& d, double f) {
  // Linear phase: H = e^{-j w D} sum_k h[k] cos(w (k - D)).
  const double w = 2 * pi * f / d.fs;
  const double D = static_cast<double>(d.delay_samples());
  double a = 0;
  for (std::size_t k = 0; k < d.taps.size(); ++k)
    a += d.taps[k] * std::cos(w * (static_cast<double>(k) - D));
  return std::polar(a, -w * D);
}

FirFilter::FirFilter(const FirDesign& d, std::size_t decimation)
    : taps_(d.taps), decimation_(decimation), fs_(d.fs) {
  if (taps_.empty()) throw std::invalid_argument("FirFilter: no taps");
  if (decimation_ == 0) throw std::invalid_argument("FirFilter: decimation must be >= 1");
  padded_ = pad_taps(taps_);
  stitch_.assign(2 * (padded_.size() - 1), 0.0);
  reset();
}

void FirFilter::reset(double steady_input) {
  history_.assign(padded_.size() - 1, steady_input);
  count_ = 0;
}

std::size_t FirFilter::compute(const double* in, std::size_t n, double* out) {
  const std::size_t Np = padded_.size(), H = Np - 1, M = decimation_, B = Np / 4;
  const std::size_t first = first_output();
  if (first >= n) return 0;
  const std::size_t count = (n - 1 - first) / M + 1;
  // Output k is at chunk index i = first + k M and reads the Np inputs [i - H, i]: from
  // the stitch buffer (history, then the chunk's first inputs) while i < H, else from
  // the chunk itself.
  const std::size_t stitched = std::min(count, H > first ? (H - first + M - 1) / M : 0);
  if (stitched > 0) {
    std::copy(history_.begin(), history_.end(), stitch_.begin());
    std::copy(in, in + std::min(n, H), stitch_.begin() + static_cast<std::ptrdiff_t>(H));
    fir_outputs(padded_.data(), B, stitch_.data() + first, M, stitched, out);
  }
  if (count > stitched)
    fir_outputs(padded_.data(), B, in + first + stitched * M - H, M, count - stitched, out + stitched);
  return count;
}

void FirFilter::commit(const double* in, std::size_t n) {
  const std::size_t H = history_.size();
  if (n >= H) {
    std::copy(in + n - H, in + n, history_.begin());
  } else {
    std::copy(history_.begin() + static_cast<std::ptrdiff_t>(n), history_.end(), history_.begin());
    std::copy(in, in + n, history_.end() - static_cast<std::ptrdiff_t>(n));
  }
  count_ += static_cast<long long>(n);
}

double FirFilter::steady_output(double v) const {
  const std::vector<double> x(padded_.size(), v);
  double y = 0;
  fir_outputs(padded_.data(), padded_.size() / 4, x.data(), 1, 1, &y);
  return y;
}

std::size_t FirFilter::first_output() const {
  const auto M = static_cast<long long>(decimation_);
  return static_cast<std::size_t>((M - count_ % M) % M);
}

std::size_t FirFilter::run(const double* in, std::size_t n, double* out) {
  const std::size_t written = compute(in, n, out);
  commit(in, n);
  return written;
}

std::size_t FirFilter::process(const double* in, std::size_t n, double* out) {
  // The outputs are checked instead of the inputs (a fraction 1/M of the values): NaN and
  // Inf propagate through every multiply-add (h x is NaN or +-Inf for any tap, zero taps
  // included), so an output is finite only if every input of its window is. The windows
  // of consecutive outputs touch when M <= Np; the inputs after the last output are
  // checked directly, and so is the whole chunk when M > Np.
  const std::size_t written = compute(in, n, out);
  const std::size_t M = decimation_;
  const std::size_t covered = M > padded_.size() || written == 0 ? 0 : first_output() + (written - 1) * M + 1;
  if (first_non_finite({out, written}) != written || first_non_finite({in + covered, n - covered}) != n - covered) {
    const std::size_t bad = first_non_finite({in, n});
    if (bad == n)
      throw std::invalid_argument("FirFilter: an output overflowed (inputs near the largest double) in the chunk at sample " +
                                  std::to_string(count_) + " since start; chunk rejected, state unchanged");
    throw std::invalid_argument("FirFilter: non-finite value " + num(in[bad]) + " at index " +
                                std::to_string(bad) + " of the chunk (sample " +
                                std::to_string(count_ + static_cast<long long>(bad)) +
                                " since start); chunk rejected, state unchanged");
  }
  commit(in, n);
  return written;
}

Decimator::Decimator(double fs, std::size_t factor, double f_pass, double attenuation_db)
    : fs_(fs), factor_(factor) {
  if (factor == 0) throw std::invalid_argument("Decimator: factor must be >= 1");
  if (!(f_pass > 0 && f_pass < fs / static_cast<double>(factor) / 2))
    throw std::invalid_argument("Decimator: f_pass " + num(f_pass) + " Hz must be below half the output rate (" +
                                num(fs / static_cast<double>(factor) / 2) + " Hz)");
  if (factor >= 4 && factor % 2 == 0) {
    const std::size_t m1 = factor / 2;
    const double fs1 = fs / static_cast<double>(m1);
    designs_.push_back(design_lowpass_kaiser(fs, f_pass, std::min(fs / 2, fs1 - f_pass), attenuation_db));
    designs_.push_back(design_lowpass_kaiser(fs1, f_pass, std::min(fs1 / 2, fs1 / 2 - f_pass), attenuation_db));
    stages_.emplace_back(designs_[0], m1);
    stages_.emplace_back(designs_[1], 2);
  } else {
    const double fo = fs / static_cast<double>(factor);
    designs_.push_back(design_lowpass_kaiser(fs, f_pass, std::min(fs / 2, fo - f_pass), attenuation_db));
    stages_.emplace_back(designs_[0], factor);
  }
}

std::size_t Decimator::process(const double* in, std::size_t n, double* out) {
  if (stages_.size() == 1) return stages_[0].process(in, n, out);
  const std::size_t m1 = stages_[0].decimation();
  if (mid_.size() < n / m1 + 1) mid_.resize(n / m1 + 1);  // first calls only
  const std::size_t k = stages_[0].process(in, n, mid_.data());
  return stages_[1].run(mid_.data(), k, out);  // stage-1 outputs are finite (checked)
}

void Decimator::reset(double steady_input) {
  double v = steady_input;
  for (auto& s : stages_) {
    s.reset(v);
    v = s.steady_output(v);
  }
}

std::size_t Decimator::delay_input_samples() const {
  std::size_t d = 0, scale = 1;
  for (const auto& s : stages_) {
    d += s.delay_samples() * scale;
    scale *= s.decimation();
  }
  return d;
}

std::vector<double> lowpass(std::span<const double> x, const FirDesign& d, Phase phase) {
  if (x.empty()) throw std::invalid_argument("lowpass: empty signal");
  check_finite(x, "lowpass");
  auto y = centred(x, d.taps);
  // With a symmetric h, filtering forward then backward (each causal, then the result
  // shifted back by 2D) equals the centred filter applied twice.
  if (phase == Phase::forward_backward) y = centred(y, d.taps);
  return y;
}

double remove_mean(std::span<double> x) {
  if (x.empty()) throw std::invalid_argument("remove_mean: empty signal");
  check_finite(x, "remove_mean");
  const double n = static_cast<double>(x.size());
  double s = 0;
  for (double v : x) s += v;
  double m = s / n, r = 0;
  for (double v : x) r += v - m;
  m += r / n;
  for (double& v : x) v -= m;
  return m;
}

SampleRange select_time(std::size_t n, double fs, double t0, double t1, double t_start) {
  if (!std::isfinite(fs) || fs <= 0)
    throw std::invalid_argument("select_time: sample rate must be finite and positive, got " +
                                num(fs) + " Hz");
  check_window(t0, t1, "select_time");
  if (!std::isfinite(t_start)) throw std::invalid_argument("select_time: non-finite start time");
  // First k with t_start + k/fs >= t0, and first k with t_start + k/fs >= t1; a relative
  // slack of 1e-9 sample keeps k/fs == t exactly on the boundary where it belongs.
  auto first_at = [&](double t) {
    const double k = std::ceil((t - t_start) * fs - 1e-9);
    return static_cast<std::size_t>(std::clamp(k, 0.0, static_cast<double>(n)));
  };
  return nonempty({first_at(t0), first_at(t1)}, "select_time", t0, t1);
}

SampleRange select_distance_by_position(std::span<const double> position, double s0, double s1) {
  check_window(s0, s1, "select_distance_by_position");
  check_finite(position, "select_distance_by_position");
  for (std::size_t k = 1; k < position.size(); ++k)
    if (position[k] < position[k - 1])
      throw std::invalid_argument("select_distance_by_position: travelled distance decreases at index " +
                                  std::to_string(k) + " (" + num(position[k - 1]) + " -> " +
                                  num(position[k]) + " m)");
  const auto b = std::lower_bound(position.begin(), position.end(), s0) - position.begin();
  const auto e = std::lower_bound(position.begin(), position.end(), s1) - position.begin();
  return nonempty({static_cast<std::size_t>(b), static_cast<std::size_t>(e)},
                  "select_distance_by_position", s0, s1);
}

SampleRange select_distance_by_speed(std::span<const double> speed, double fs, double s0,
                                     double s1) {
  if (!std::isfinite(fs) || fs <= 0)
    throw std::invalid_argument("select_distance_by_speed: sample rate must be finite and positive, got " +
                                num(fs) + " Hz");
  check_window(s0, s1, "select_distance_by_speed");
  check_finite(speed, "select_distance_by_speed");
  std::vector<double> s(speed.size());
  double acc = 0;
  for (std::size_t k = 0; k < speed.size(); ++k) {
    if (k > 0) acc += 0.5 * (std::abs(speed[k - 1]) + std::abs(speed[k])) / fs;
    s[k] = acc;
  }
  try {
    return select_distance_by_position(s, s0, s1);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("select_distance_by_speed") +
                                (std::string(e.what()).substr(std::string("select_distance_by_position").size())));
  }
}

}  // namespace twin::metrics
