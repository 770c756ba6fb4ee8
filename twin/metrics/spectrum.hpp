#pragma once
// Frequency-domain views of one uniformly sampled channel, to compare a model with a
// measurement where the time traces do not line up (ride vibration, bump passages):
//
//   Welch PSD (Welch 1967): the record is cut into segments of N samples (N a power of
//   two: the smallest with fs / N <= the requested resolution), overlapping by 50 %,
//   each detrended by its mean, windowed by a periodic Hann window w, transformed
//   (X_k = sum_i w_i x_i e^{-2 pi j k i / N}) and averaged:
//     P_k = c_k |X_k|^2 / (fs sum_i w_i^2),   c_0 = c_{N/2} = 1, else c_k = 2 (one-sided)
//   in unit^2/Hz at f_k = k fs / N, k = 0..N/2. Samples after the last whole segment are
//   not used (Spectrum::samples_used says how many were). Parseval: sum_k P_k fs / N
//   equals the mean square of the windowed, detrended segments, so it estimates the
//   variance of the signal (exactly the mean square with a rectangular window, no
//   overlap and no detrending: tests/unit/metrics_spectrum_test.cpp).
//
//   Amplitude spectrum: one transform of the whole record (the first N samples, N the
//   largest 2^a 3^b 5^c <= the record, so the FFT stays fast for any length), window w
//   (Hann by default) corrected for its coherent gain sum_i w_i:
//     A_0 = |X_0| / sum w,   A_k = 2 |X_k| / sum w (0 < k < N/2),   A_{N/2} = |X_{N/2}| / sum w
//   so a sine of amplitude A on a bin reads A there (with Hann, a sine between bins reads
//   down to 0.85 A: scalloping; its energy spreads over the neighbouring bins).
//
//   Band comparison of two PSDs on the same bins, over the bins f_lo <= f_k <= f_hi:
//     band r.m.s.  = sqrt(sum_k P_k df)                 (unit)
//     rms_ratio    = rms(other) / rms(reference)
//     log-spectral distance LSD = sqrt(mean_k (10 log10(P_other,k / P_ref,k))^2)  (dB)
//
// Errors (std::invalid_argument): NaN/Inf (named "x" and the index), sample rate or
// resolution not finite and > 0, a record shorter than one segment (the message gives
// the length needed), an empty band, spectra on different bins, a zero PSD bin in the
// log-spectral distance (named by its frequency).
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace twin::metrics {

enum class Window { hann, rectangular };       // periodic Hann: w_i = (1 - cos(2 pi i / N)) / 2
enum class SpectrumKind { psd, amplitude };

struct Spectrum {
  SpectrumKind kind = SpectrumKind::psd;
  Window window = Window::hann;
  double sample_rate = 0.0;        // fs, Hz
  double resolution = 0.0;         // bin spacing fs / N, Hz
  std::size_t segment_length = 0;  // N
  std::size_t segments = 0;        // segments averaged (1 for the amplitude spectrum)
  std::size_t samples_used = 0;    // samples of the record that entered the estimate
  std::vector<double> frequency;   // N/2 + 1 bins, 0 .. fs/2, Hz
  std::vector<double> value;       // psd: unit^2/Hz; amplitude: unit
};

struct WelchOptions {
  double resolution = 1.0;      // requested bin spacing, Hz (the result is <= this)
  Window window = Window::hann;
  double overlap = 0.5;         // fraction of a segment shared with the next, [0, 1)
  bool remove_mean = true;      // subtract each segment's mean before windowing
};

// Smallest power of two N with sample_rate / N <= resolution.
std::size_t welch_segment_length(double sample_rate, double resolution);

// One-sided Welch PSD of x (unit) sampled at sample_rate (Hz): unit^2/Hz.
Spectrum welch_psd(std::span<const double> x, double sample_rate, const WelchOptions& options = {});

// Single-sided amplitude spectrum of x (unit): unit, coherent-gain corrected.
Spectrum amplitude_spectrum(std::span<const double> x, double sample_rate,
                            Window window = Window::hann);

// sqrt(sum P_k df) over the bins f_lo <= f_k <= f_hi of a PSD (unit).
double band_rms(const Spectrum& psd, double f_lo, double f_hi);

struct BandComparison {
  double f_lo = 0.0, f_hi = 0.0;  // Hz, as requested
  std::size_t bins = 0;           // bins in the band
  double rms_reference = 0.0;     // unit
  double rms_other = 0.0;         // unit
  double rms_ratio = 0.0;         // rms_other / rms_reference
  double log_spectral_distance = 0.0;  // dB
};

// Compares two PSDs with the same sample rate and segment length over [f_lo, f_hi].
BandComparison compare_spectra(const Spectrum& reference, const Spectrum& other, double f_lo,
                               double f_hi);

}  // namespace twin::metrics
