#include "twin/metrics/spectrum.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <unsupported/Eigen/FFT>

#include "twin/metrics/validation.hpp"

namespace twin::metrics {

namespace {

[[noreturn]] void fail(std::string_view context, const std::string& what) {
  throw std::invalid_argument(std::string(context) + ": " + what);
}

std::string num(double x) {
  std::ostringstream s;
  s.precision(10);
  s << x;
  return s.str();
}

void check_rate(double fs, std::string_view ctx) {
  if (!(fs > 0.0) || !std::isfinite(fs)) fail(ctx, "sample rate must be finite and > 0 Hz, got " + num(fs));
}

std::vector<double> make_window(Window w, std::size_t n) {
  std::vector<double> v(n, 1.0);
  if (w == Window::hann) {
    for (std::size_t i = 0; i < n; ++i) {
      v[i] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(n)));
    }
  }
  return v;
}

// Largest 2^a 3^b 5^c <= n (n >= 1).
std::size_t fast_length_at_most(std::size_t n) {
  std::size_t best = 1;
  for (std::size_t p2 = 1; p2 <= n; p2 *= 2) {
    for (std::size_t p3 = p2; p3 <= n; p3 *= 3) {
      for (std::size_t p5 = p3; p5 <= n; p5 *= 5) best = std::max(best, p5);
    }
  }
  return best;
}

std::vector<double> bin_frequencies(std::size_t n, double fs) {
  std::vector<double> f(n / 2 + 1);
  for (std::size_t k = 0; k < f.size(); ++k) f[k] = static_cast<double>(k) * fs / static_cast<double>(n);
  return f;
}

// Indices [first, last] of the bins with f_lo <= f <= f_hi; throws if none.
std::pair<std::size_t, std::size_t> band_bins(const Spectrum& s, double f_lo, double f_hi,
                                              std::string_view ctx) {
  if (!std::isfinite(f_lo) || !std::isfinite(f_hi) || !(f_hi >= f_lo)) {
    fail(ctx, "band [" + num(f_lo) + ", " + num(f_hi) + "] Hz is not a finite interval");
  }
  const auto lo = std::lower_bound(s.frequency.begin(), s.frequency.end(), f_lo);
  const auto hi = std::upper_bound(s.frequency.begin(), s.frequency.end(), f_hi);
  if (lo >= hi) {
    fail(ctx, "band [" + num(f_lo) + ", " + num(f_hi) + "] Hz holds no bin (resolution " +
                  num(s.resolution) + " Hz, bins up to " +
                  num(s.frequency.empty() ? 0.0 : s.frequency.back()) + " Hz)");
  }
  return {static_cast<std::size_t>(lo - s.frequency.begin()),
          static_cast<std::size_t>(hi - s.frequency.begin()) - 1};
}

}  // namespace

std::size_t welch_segment_length(double sample_rate, double resolution) {
  constexpr std::string_view ctx = "twin::metrics::welch_segment_length";
  check_rate(sample_rate, ctx);
  if (!(resolution > 0.0) || !std::isfinite(resolution)) {
    fail(ctx, "resolution must be finite and > 0 Hz, got " + num(resolution));
  }
  std::size_t n = 2;
  while (sample_rate / static_cast<double>(n) > resolution) {
    if (n > (std::size_t{1} << 40)) fail(ctx, "resolution " + num(resolution) + " Hz needs more than 2^40 samples");
    n *= 2;
  }
  return n;
}

Spectrum welch_psd(std::span<const double> x, double sample_rate, const WelchOptions& options) {
  constexpr std::string_view ctx = "twin::metrics::welch_psd";
  check_rate(sample_rate, ctx);
  if (!(options.overlap >= 0.0 && options.overlap < 1.0)) {
    fail(ctx, "overlap must be in [0, 1), got " + num(options.overlap));
  }
  const std::size_t n = welch_segment_length(sample_rate, options.resolution);
  if (x.size() < n) {
    fail(ctx, "a resolution of " + num(options.resolution) + " Hz at " + num(sample_rate) +
                  " Hz needs segments of " + std::to_string(n) + " samples; x has " +
                  std::to_string(x.size()));
  }
  check_finite(x, "x", ctx);
  const std::size_t hop = std::max<std::size_t>(
      1, n - static_cast<std::size_t>(std::llround(options.overlap * static_cast<double>(n))));
  const std::size_t segments = 1 + (x.size() - n) / hop;

  const std::vector<double> w = make_window(options.window, n);
  CompensatedSum w2;
  for (double v : w) w2.add(v * v);
  const double scale = 1.0 / (sample_rate * w2.value());

  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  std::vector<double> seg(n);
  std::vector<std::complex<double>> spec;
  std::vector<double> acc(n / 2 + 1, 0.0);
  for (std::size_t s = 0; s < segments; ++s) {
    const double* p = x.data() + s * hop;
    double mean = 0.0;
    if (options.remove_mean) {
      CompensatedSum m;
      for (std::size_t i = 0; i < n; ++i) m.add(p[i]);
      mean = m.value() / static_cast<double>(n);
    }
    for (std::size_t i = 0; i < n; ++i) seg[i] = (p[i] - mean) * w[i];
    fft.fwd(spec, seg);
    for (std::size_t k = 0; k <= n / 2; ++k) acc[k] += std::norm(spec[k]);
  }

  Spectrum r;
  r.kind = SpectrumKind::psd;
  r.window = options.window;
  r.sample_rate = sample_rate;
  r.resolution = sample_rate / static_cast<double>(n);
  r.segment_length = n;
  r.segments = segments;
  r.samples_used = (segments - 1) * hop + n;
  r.frequency = bin_frequencies(n, sample_rate);
  r.value.resize(n / 2 + 1);
  for (std::size_t k = 0; k <= n / 2; ++k) {
    const double one_sided = (k == 0 || k == n / 2) ? 1.0 : 2.0;
    r.value[k] = one_sided * scale * acc[k] / static_cast<double>(segments);
  }
  return r;
}

Spectrum amplitude_spectrum(std::span<const double> x, double sample_rate, Window window) {
  constexpr std::string_view ctx = "twin::metrics::amplitude_spectrum";
  check_rate(sample_rate, ctx);
  if (x.size() < 2) fail(ctx, "x has " + std::to_string(x.size()) + " samples; at least 2 are needed");
  check_finite(x, "x", ctx);
  const std::size_t n = fast_length_at_most(x.size());
  const std::vector<double> w = make_window(window, n);
  CompensatedSum gain;
  for (double v : w) gain.add(v);
  std::vector<double> seg(n);
  for (std::size_t i = 0; i < n; ++i) seg[i] = x[i] * w[i];
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  std::vector<std::complex<double>> spec;
  fft.fwd(spec, seg);

  Spectrum r;
  r.kind = SpectrumKind::amplitude;
  r.window = window;
  r.sample_rate = sample_rate;
  r.resolution = sample_rate / static_cast<double>(n);
  r.segment_length = n;
  r.segments = 1;
  r.samples_used = n;
  r.frequency = bin_frequencies(n, sample_rate);
  r.value.resize(n / 2 + 1);
  for (std::size_t k = 0; k <= n / 2; ++k) {
    const bool single = k == 0 || (n % 2 == 0 && k == n / 2);
    r.value[k] = (single ? 1.0 : 2.0) * std::abs(spec[k]) / gain.value();
  }
  return r;
}

double band_rms(const Spectrum& psd, double f_lo, double f_hi) {
  constexpr std::string_view ctx = "twin::metrics::band_rms";
  if (psd.kind != SpectrumKind::psd) fail(ctx, "needs a PSD (welch_psd), got an amplitude spectrum");
  const auto [a, b] = band_bins(psd, f_lo, f_hi, ctx);
  CompensatedSum s;
  for (std::size_t k = a; k <= b; ++k) s.add(psd.value[k]);
  return std::sqrt(s.value() * psd.resolution);
}

BandComparison compare_spectra(const Spectrum& reference, const Spectrum& other, double f_lo,
                               double f_hi) {
  constexpr std::string_view ctx = "twin::metrics::compare_spectra";
  if (reference.kind != SpectrumKind::psd || other.kind != SpectrumKind::psd) {
    fail(ctx, "needs two PSDs (welch_psd); amplitude spectra have no band r.m.s. without "
              "the window's noise bandwidth");
  }
  if (reference.segment_length != other.segment_length ||
      std::abs(reference.sample_rate - other.sample_rate) > 1e-9 * reference.sample_rate ||
      reference.value.size() != other.value.size()) {
    fail(ctx, "the spectra are on different bins (reference: fs " + num(reference.sample_rate) +
                  " Hz, N " + std::to_string(reference.segment_length) + "; other: fs " +
                  num(other.sample_rate) + " Hz, N " + std::to_string(other.segment_length) +
                  "); compute both with the same sample rate and resolution");
  }
  const auto [a, b] = band_bins(reference, f_lo, f_hi, ctx);
  BandComparison r;
  r.f_lo = f_lo;
  r.f_hi = f_hi;
  r.bins = b - a + 1;
  r.rms_reference = band_rms(reference, f_lo, f_hi);
  r.rms_other = band_rms(other, f_lo, f_hi);
  if (!(r.rms_reference > 0.0)) {
    fail(ctx, "the reference has zero power in [" + num(f_lo) + ", " + num(f_hi) +
                  "] Hz: the r.m.s. ratio is undefined");
  }
  r.rms_ratio = r.rms_other / r.rms_reference;
  CompensatedSum d2;
  for (std::size_t k = a; k <= b; ++k) {
    if (!(reference.value[k] > 0.0) || !(other.value[k] > 0.0)) {
      fail(ctx, std::string(reference.value[k] > 0.0 ? "other" : "reference") +
                    " PSD is zero at " + num(reference.frequency[k]) +
                    " Hz: the log-spectral distance is undefined there; narrow the band");
    }
    const double db = 10.0 * std::log10(other.value[k] / reference.value[k]);
    d2.add(db * db);
  }
  r.log_spectral_distance = std::sqrt(d2.value() / static_cast<double>(r.bins));
  return r;
}

}  // namespace twin::metrics
