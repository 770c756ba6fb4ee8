#pragma once
// Pre-processing of accelerometer records before weighting (DESIGN.md: the scooter's
// 25.6 kHz records were low-pass filtered at 250 and 50 Hz).
//
// Low-pass: linear-phase FIR, windowed sinc with a Kaiser window (Kaiser 1974 design
// formulas): stop-band attenuation A dB and pass-band ripple +-delta with
// delta = 10^(-A/20) (60 dB: +-0.0087 dB); length N odd (type I), so the delay is exactly
// D = (N - 1) / 2 samples, no fractional part (Kaiser's formulas are approximate: measured
// ripple +-0.011 dB and >= 59.4 dB for the 60 dB designs below). N multiply-adds per output:
// at 25.6 kHz, 250 -> 400 Hz at 60 dB is 621 taps and 50 -> 80 Hz is 3095 taps, so full-rate
// output on 9 channels is expensive; FirFilter with a decimation factor M computes only
// every M-th output (N / M per input sample), which is the cheap way when the weighting
// runs at the lower rate anyway (tests/bench/bench_metrics.cpp measures both).
//
// Phase: streaming FirFilter outputs y[m] = sum_j h[j] x[m - j], which describes the
// signal at input index m - D (shift time stamps by -D / fs). lowpass() on a whole record
// compensates D, giving a zero-phase result of magnitude |H|; Phase::forward_backward
// filters forward and backward (zero phase, magnitude |H|^2: attenuation 2A, ripple
// doubled). Record ends are extended with the end values (constant extension), so a
// signal with an offset does not step at the edges.
#include <complex>
#include <cstddef>
#include <span>
#include <vector>

namespace twin::metrics {

struct FirDesign {
  std::vector<double> taps;  // N, odd, symmetric, sum 1 (unit gain at 0 Hz)
  double fs = 0;             // Hz
  double f_pass = 0, f_stop = 0;  // Hz: pass-band and stop-band edges
  double attenuation_db = 0;
  double beta = 0;           // Kaiser window parameter
  std::size_t delay_samples() const { return (taps.size() - 1) / 2; }
  double delay_s() const { return static_cast<double>(delay_samples()) / fs; }
  double ripple_db() const;  // design pass-band ripple, +-dB
};

// Throws std::invalid_argument unless 0 < f_pass < f_stop <= fs / 2 and 20 <= A <= 150.
FirDesign design_lowpass_kaiser(double fs, double f_pass, double f_stop,
                                double attenuation_db = 60.0);
std::complex<double> fir_response(const FirDesign& d, double f);  // f in Hz

// Streaming FIR, one channel; decimation M >= 1 keeps the outputs at input indices
// 0, M, 2M, ... (counted from the first sample since construction/reset), computing only
// those (N / M multiply-adds per input). Outputs are computed straight from the caller's
// chunk (only the first N - 1 outputs of a chunk, whose window reaches into the previous
// one, read a small stitch buffer), so a chunk is read once and never copied; no
// allocation after the first calls. Chunked output equals one-shot output bit for bit.
class FirFilter {
 public:
  explicit FirFilter(const FirDesign& d, std::size_t decimation = 1);
  // Consumes n samples and writes the outputs due into out (room for n / M + 1 needed);
  // returns how many were written. NaN/Inf: std::invalid_argument naming the index,
  // state untouched.
  std::size_t process(const double* in, std::size_t n, double* out);
  // Back to the state after construction. With a value: as if the input had held that
  // value forever (the filter in its steady state for it), which starts a filter on a
  // signal with an offset without a start transient.
  void reset(double steady_input = 0.0);
  double steady_output(double v) const;  // the output once the input has held v forever
  std::size_t delay_samples() const { return (taps_.size() - 1) / 2; }  // input samples
  std::size_t decimation() const { return decimation_; }
  double output_rate() const { return fs_ / static_cast<double>(decimation_); }

 private:
  friend class Decimator;
  // process() without the input check (Decimator's later stages read checked values).
  std::size_t run(const double* in, std::size_t n, double* out);
  std::size_t compute(const double* in, std::size_t n, double* out);  // outputs; state kept
  void commit(const double* in, std::size_t n);                       // history and count
  std::size_t first_output() const;  // chunk index of the next chunk's first output
  std::vector<double> taps_;     // as designed, N
  std::vector<double> padded_;   // Np = N rounded up to a multiple of 4: zeros, then taps
  std::vector<double> history_;  // the last Np - 1 inputs
  std::vector<double> stitch_;   // history_ then the first Np - 1 inputs of a chunk
  std::size_t decimation_;
  double fs_;
  long long count_ = 0;          // samples consumed
};

// Decimation by `factor` in up to two Kaiser FIR stages, alias-free up to f_pass: stage 1
// by factor / 2 (stop band from fs / (factor / 2) - f_pass: a short filter), stage 2 by 2
// (stop band from fs / factor - f_pass); a single stage when factor is odd or < 4. At
// 25.6 kHz, factor 16, f_pass 250 Hz, 60 dB: 37 + 13 taps, about 5 multiply-adds per
// input sample, against 39 for a one-stage 621-tap decimating filter. Output k is the
// filtered signal at input index k factor - delay_input_samples() (an integer).
class Decimator {
 public:
  // Throws std::invalid_argument when factor = 0, or f_pass >= fs / factor / 2 (nothing
  // alias-free would be left), or as design_lowpass_kaiser.
  Decimator(double fs, std::size_t factor, double f_pass, double attenuation_db = 60.0);
  // out needs n / factor + 1 values; returns how many were written. NaN/Inf as FirFilter.
  std::size_t process(const double* in, std::size_t n, double* out);
  void reset(double steady_input = 0.0);  // as FirFilter::reset (both stages)
  double output_rate() const { return fs_ / static_cast<double>(factor_); }
  std::size_t delay_input_samples() const;
  double delay_s() const { return static_cast<double>(delay_input_samples()) / fs_; }
  const std::vector<FirDesign>& stages() const { return designs_; }

 private:
  double fs_;
  std::size_t factor_;
  std::vector<FirDesign> designs_;
  std::vector<FirFilter> stages_;
  std::vector<double> mid_;  // stage-1 output of one call (grows to the largest chunk / M1)
};

enum class Phase { delay_compensated, forward_backward };
// Whole record, same length out; throws std::invalid_argument on an empty record or a
// NaN/Inf (naming the index).
std::vector<double> lowpass(std::span<const double> x, const FirDesign& d,
                            Phase phase = Phase::delay_compensated);

// Subtracts the mean (two passes, so offsets much larger than the signal cancel to
// round-off); returns it. Throws std::invalid_argument on an empty span.
double remove_mean(std::span<double> x);

// [begin, end) sample indices.
struct SampleRange {
  std::size_t begin = 0, end = 0;
  std::size_t size() const { return end - begin; }
};
// Samples with t0 <= t_k < t1, t_k = t_start + k / fs (s). Throws std::invalid_argument on
// a bad rate, t1 <= t0, non-finite times, or a window that holds no sample.
SampleRange select_time(std::size_t n, double fs, double t0, double t1, double t_start = 0);
// Samples whose travelled distance s_k lies in [s0, s1) m; s_k = trapezoidal integral of
// |speed| (m/s, sampled with the record at fs) from sample 0. Throws as select_time, and
// on a non-finite speed (naming its index).
SampleRange select_distance_by_speed(std::span<const double> speed, double fs, double s0,
                                     double s1);
// Same with the travelled distance given per sample (m, non-decreasing: throws naming the
// first index where it decreases).
SampleRange select_distance_by_position(std::span<const double> position, double s0, double s1);

}  // namespace twin::metrics
