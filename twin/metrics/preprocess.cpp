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

// Dot product in 8 interleaved partial sums (two 4-double GCC vectors: a fixed order, so
// deterministic, and vectorised without -ffast-math; AVX2 clone where the CPU has it).
typedef double v4d __attribute__((vector_size(32)));
[[gnu::target_clones("avx2", "default")]] double dot(const double* __restrict a,
                                                     const double* __restrict b,
                                                     std::size_t n) {
  v4d s0{}, s1{};
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    v4d a0, a1, b0, b1;
    std::memcpy(&a0, a + i, 32);
    std::memcpy(&a1, a + i + 4, 32);
    std::memcpy(&b0, b + i, 32);
    std::memcpy(&b1, b + i + 4, 32);
    s0 += a0 * b0;
    s1 += a1 * b1;
  }
  double t = 0;
  for (; i < n; ++i) t += a[i] * b[i];
  const v4d s = s0 + s1;
  return ((s[0] + s[1]) + (s[2] + s[3])) + t;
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
  std::vector<double> p(n + 2 * D);
  for (std::size_t i = 0; i < D; ++i) p[i] = x.front(), p[n + D + i] = x.back();
  std::copy(x.begin(), x.end(), p.begin() + static_cast<std::ptrdiff_t>(D));
  std::vector<double> y(n);
  // h is symmetric: sum_j h[j] p[n + 2D - j] = sum_j h[j] p[n + j].
  for (std::size_t k = 0; k < n; ++k) y[k] = dot(h.data(), p.data() + k, N);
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
  d.beta = A > 50 ? 0.1102 * (A - 8.7) : 0.5842 * std::pow(A - 21, 0.4) + 0.07886 * (A - 21);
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
  buffer_.assign(taps_.size() - 1, 0.0);
}

void FirFilter::reset() {
  buffer_.assign(taps_.size() - 1, 0.0);
  count_ = 0;
}

std::size_t FirFilter::process(const double* in, std::size_t n, double* out) {
  const std::size_t bad = first_non_finite({in, n});
  if (bad != n)
    throw std::invalid_argument("FirFilter: non-finite value " + num(in[bad]) + " at index " +
                                std::to_string(bad) + " of the chunk (sample " +
                                std::to_string(count_ + static_cast<long long>(bad)) +
                                " since start); chunk rejected, state unchanged");
  // buffer_ = the last N - 1 inputs, then this chunk: output for input i of the chunk is
  // the dot product of h with buffer_[i .. i + N - 1] (h symmetric, so no reversal).
  const std::size_t N = taps_.size(), M = decimation_, H = N - 1;
  // buffer_ keeps its size (the largest H + chunk seen): growing it back from H on every
  // call would value-initialise the chunk (a memset as costly as the copy).
  if (buffer_.size() < H + n) buffer_.resize(H + n);
  std::copy(in, in + n, buffer_.begin() + static_cast<std::ptrdiff_t>(H));
  const std::size_t phase = static_cast<std::size_t>(count_ % static_cast<long long>(M));
  std::size_t written = 0;
  for (std::size_t i = phase == 0 ? 0 : M - phase; i < n; i += M)
    out[written++] = dot(taps_.data(), buffer_.data() + i, N);
  // The last H inputs, [n, n + H), to the front (std::copy: the ranges may overlap, the
  // destination is to the left).
  std::copy(buffer_.begin() + static_cast<std::ptrdiff_t>(n), buffer_.begin() + static_cast<std::ptrdiff_t>(n + H),
            buffer_.begin());
  count_ += static_cast<long long>(n);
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
  return stages_[1].process(mid_.data(), k, out);
}

void Decimator::reset() {
  for (auto& s : stages_) s.reset();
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
