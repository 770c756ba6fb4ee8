#pragma once
// Human-vibration frequency weightings of ISO 2631-1:1997 (Wk, Wd, Wf, Wc, We, Wj),
// ISO 2631-4:2001 (Wb), with the parameters of ISO 8041:2005 Table 3 (the exact
// values; ISO 2631-4 rounds Wb's Q1), and their digital realisation.
//
// Analog definition (ISO 2631-1 Annex A, ISO 8041 5.4), p = j 2 pi f, w_i = 2 pi f_i:
//   band limiting  Hh(p) = p^2 / (p^2 + p w1/Q1 + w1^2)                high-pass, f1
//                  Hl(p) = w2^2 / (p^2 + p w2/Q2 + w2^2)               low-pass,  f2
//   a-v transition Ht(p) = (1 + p/w3) / (1 + p/(w4 Q4) + p^2/w4^2)
//   upward step    Hs(p) = (p^2 + p w5/Q5 + w5^2) / (p^2 + p w6/Q6 + w6^2)
//                  (-> (f5/f6)^2 at low frequency, -> 1 at high frequency: the
//                  standard's form; Wk(1 Hz) = 0.482 needs it)
//   W(p) = K Hh Hl Ht Hs. A parameter at infinity removes its term (f3 = inf: Ht has no
//   numerator zero; f4 = inf: no Ht; f5 = f6 = inf: no Hs).
//
// Digital realisation: one second-order section (biquad) per analog factor, each by the
// bilinear transform pre-warped at its own characteristic frequency (f1, f2, f4, and
// sqrt(f5 f6) for Hs); the gain K is folded into the first section. Sections run in
// transposed direct form II in double. Why: measured against matched-z and unwarped
// bilinear over the tolerance mask (docs/comfort.md), it needs the lowest sample rate for
// every weighting (Wk: 385 Hz against 558 and 832), and at 1 kHz it stays within 0.024 dB
// of the analog curve up to 31.5 Hz (Wf: up to 10 Hz; above, its f^-4 roll-off turns the
// bilinear frequency compression into -0.11 dB at 31.5 Hz, at -96 dB of gain). Conditioning at high rates (Wf poles at 0.08 Hz at 25.6 kHz,
// 2e-5 rad from z = 1) is checked by a test that runs a sine through the filter.
//
// Tolerance: the digital response is compared with the analog one against the mask of
// ToleranceMask (below); a rate at which a weighting cannot meet it over its nominal
// band is refused (std::invalid_argument naming weighting, rate and minimum rate).
#include <complex>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace twin::metrics {

enum class Weighting { Wb, Wc, Wd, We, Wf, Wj, Wk };
inline constexpr Weighting all_weightings[] = {Weighting::Wb, Weighting::Wc, Weighting::Wd,
                                               Weighting::We, Weighting::Wf, Weighting::Wj,
                                               Weighting::Wk};
std::string to_string(Weighting w);                // "Wk"
Weighting parse_weighting(std::string_view name);  // "Wk" or "wk"; throws std::invalid_argument

// ISO 8041:2005 Table 3 (Wb: ISO 2631-4 Table A.1 with the exact Q1). Frequencies in Hz,
// infinity where the standard says "inf". band_lo/band_hi: the nominal frequency range
// of the application (ISO 2631-1 clause 6.4 / 2631-4: 0.5-80 Hz; Wf: 0.1-0.5 Hz).
struct WeightingParameters {
  double f1, q1, f2, q2;  // band limiting (high-pass f1, low-pass f2), Butterworth Q
  double f3, f4, q4;      // acceleration-velocity transition
  double f5, q5, f6, q6;  // upward step
  double k;               // overall gain
  double band_lo, band_hi;
  const char* use;        // what the standard uses it for
};
const WeightingParameters& parameters(Weighting w);

// Complex gain of the analog weighting at f (Hz, > 0). Dimensionless.
std::complex<double> analog_response(Weighting w, double f);

// A biquad b0 + b1 z^-1 + b2 z^-2 over 1 + a1 z^-1 + a2 z^-2.
struct Biquad {
  double b0 = 1.0, b1 = 0.0, b2 = 0.0, a1 = 0.0, a2 = 0.0;
};

// How each analog factor is mapped to z. bilinear_prewarped is the default (see top).
enum class DesignMethod { bilinear_prewarped, bilinear, matched_z };

// The sections of w at sample rate fs (Hz), gain folded into the first. Throws
// std::invalid_argument if fs is not finite and positive. No tolerance check here.
std::vector<Biquad> design_sections(Weighting w, double fs,
                                     DesignMethod method = DesignMethod::bilinear_prewarped);
// Complex gain of a cascade at f (Hz) for sample rate fs.
std::complex<double> digital_response(std::span<const Biquad> sections, double f, double fs);

// The tolerance mask this library implements for |digital| / |analog|, in dB, around the
// nominal band [fa, fb] of the weighting, with t = 2^(1/3) (one third octave):
//   [fa t, fb / t]           +-0.5 dB
//   [fa, fa t), (fb / t, fb] +-1 dB
//   [fa / t, fa), (fb, fb t] +-2 dB
//   elsewhere                no requirement
// It is modelled on ISO 8041:2005 5.5 (tolerances tighter in the band than at its ends,
// a third octave of skirt) but is stricter than the standard's instrument tolerances and
// spends none of the budget on the transducer; the standard's own table was not at hand
// to quote, so treat the numbers as this library's contract (docs/comfort.md).
struct Tolerance {
  double lower_db = 0.0, upper_db = 0.0;  // allowed deviation below / above; inf: none
  bool applies() const;
};
Tolerance tolerance(Weighting w, double f);
double tolerance_top(Weighting w);     // fb t: top of the mask, Hz
double tolerance_bottom(Weighting w);  // fa / t: bottom of the mask, Hz

// Highest frequency (Hz) up to which the cascade for (w, fs) stays inside the mask,
// scanning up from tolerance_bottom(w) on a 1/48-octave grid; tolerance_top(w) when it
// never leaves it, 0 when it fails at the bottom. Frequencies at or above fs/2 fail.
double valid_up_to(Weighting w, double fs,
                   DesignMethod method = DesignMethod::bilinear_prewarped);
// Lowest sample rate (Hz, rounded up to 1 Hz) at which the mask is met over the whole
// nominal band [fa, fb]; full_mask: over [fa/t, fb t] instead.
double minimum_sample_rate(Weighting w, bool full_mask = false,
                           DesignMethod method = DesignMethod::bilinear_prewarped);

// What to do with a rate at which the mask is not met over the nominal band.
enum class BandPolicy {
  refuse,        // throw std::invalid_argument (default)
  allow_partial  // design anyway; design_warning() says up to where it is valid
};

// Stateful weighting filter for one channel at a fixed rate. Streaming: the state
// persists between process() calls, so any chunking gives the same output, bit for bit,
// as one call over the whole signal. Does not allocate after construction.
class WeightingFilter {
 public:
  // fs in Hz. Throws std::invalid_argument when fs is not finite and positive, or (with
  // BandPolicy::refuse) when the digital response leaves the mask inside the nominal
  // band; the message names the weighting, the rate and the minimum rate.
  WeightingFilter(Weighting w, double fs, BandPolicy policy = BandPolicy::refuse);

  // Filters n samples (m/s^2 in, weighted m/s^2 out); in == out is allowed. Throws
  // std::invalid_argument naming the index and value of the first NaN/Inf in the chunk,
  // before touching the state (the filter is as it was before the call).
  void process(const double* in, double* out, std::size_t n);
  void process(std::span<const double> in, std::span<double> out);
  void reset();  // state to zero (as constructed)

  Weighting weighting() const { return weighting_; }
  double sample_rate() const { return fs_; }
  std::span<const Biquad> sections() const { return sections_; }
  std::complex<double> response(double f) const;  // of the digital filter, f in Hz
  double valid_up_to() const { return valid_up_to_; }  // Hz, see valid_up_to()
  // Empty when the mask is met up to tolerance_top(); else says up to where, e.g.
  // "Wk at fs = 400 Hz: within tolerance only up to 88.3 Hz (mask top 100.8 Hz) ...".
  const std::string& design_warning() const { return warning_; }
  long long samples_processed() const { return processed_; }

 private:
  Weighting weighting_;
  double fs_;
  std::vector<Biquad> sections_;
  std::vector<double> coef_;   // (s * 5 + j): b0 b1 b2 a1 a2 of section s
  std::vector<double> state_;  // (s * 2 + j): s1, s2 of section s
  double valid_up_to_ = 0.0;
  std::string warning_;
  long long processed_ = 0;
};

// Several channels at one rate in lock-step (interleaved frames: x[frame * channels + c]),
// each with its own weighting: the inner loop runs across channels so the compiler
// vectorises it on plain x86-64 (and an AVX2 clone, without FMA, runs where the CPU has
// it). Channels with the same number of sections run together in groups of 4, 2 and 1
// lanes, in blocks of 512 frames. Channel c's output is bit-identical to a
// WeightingFilter of the same weighting (a test checks it).
class WeightingFilterBank {
 public:
  WeightingFilterBank(std::vector<Weighting> channels, double fs,
                      BandPolicy policy = BandPolicy::refuse);
  // frames * channels() values; in == out allowed. Bad input as WeightingFilter::process
  // (the message names frame and channel); state untouched on throw.
  void process(const double* in, double* out, std::size_t frames);
  void reset();
  std::size_t channels() const { return weightings_.size(); }
  std::size_t sections() const { return n_sections_; }
  double sample_rate() const { return fs_; }
  const std::vector<std::string>& design_warnings() const { return warnings_; }  // per channel

 private:
  std::vector<Weighting> weightings_;
  double fs_;
  std::size_t n_sections_ = 0;  // of the longest cascade
  static constexpr std::size_t block_frames = 512;
  struct Group {
    std::size_t lanes = 0, sections = 0;
    std::size_t channel[4] = {};  // bank channel of each lane
    std::vector<double> coef;     // (s * 5 + j) * lanes + l
    std::vector<double> state;    // (s * 2 + j) * lanes + l
  };
  std::vector<Group> groups_;
  std::vector<double> scratch_;  // block_frames x 4
  std::vector<std::string> warnings_;
};

// Index of the first value in x that is NaN or +-Inf, or x.size() when all are finite.
std::size_t first_non_finite(std::span<const double> x);

}  // namespace twin::metrics
