#pragma once
// ISO 2631-1:1997 evaluation of frequency-weighted acceleration a_w (m/s^2), streaming.
//
// ComfortAccumulator is fed weighted samples in chunks and answers at any time:
//   a_w    overall r.m.s. since the start, sqrt(sum a^2 / n)                 (eq. 1)
//   running r.m.s. with integration time tau (default 1 s), two forms:
//          linear      sqrt(1/tau  integral_{t0-tau}^{t0} a^2 dt)            (eq. 2)
//                      sliding rectangular window of N = round(tau fs) samples, O(1)
//                      per sample; before N samples the window is zero-padded (an
//                      underestimate, never a false maximum). The running sum is
//                      recomputed from its ring buffer each time the ring wraps (every
//                      N samples, at absolute sample indices, so chunking cannot change
//                      it): round-off cannot drift (tested over 1e7 samples).
//          exponential sqrt(1/tau integral_-inf^t0 a^2 exp((t - t0)/tau) dt)  (eq. 3)
//                      e_n = b e_{n-1} + (1 - b) a_n^2, b = exp(-1/(tau fs)): unit gain
//                      for a stationary signal.
//   MTVV   maximum of the running r.m.s. (eq. 4); from the linear form by default (the
//          form the standard gives first and ISO 8041 calls "linear integration"), the
//          other one is reported too
//   VDV    (integral a^4 dt)^(1/4), m/s^1.75                                  (eq. 5)
//   MSDV   (integral a^2 dt)^(1/2), m/s^1.5 (motion sickness, Wf-weighted input)
//   peak   max |a|; crest factor = peak / a_w
//   ratios MTVV / a_w (> 1.5) and VDV / (a_w T^(1/4)) (> 1.75) say that the additional
//          methods of 6.3 are to be used besides the basic one (eq. 6, 7); a crest factor
//          above 9 says the basic method alone is not sufficient (6.2.1).
// The sums over the whole record are accumulated in blocks of 4096 samples (at absolute
// indices) and then added, which keeps their relative round-off near 1e-13 for 1e9
// samples.
//
// One implementation: ComfortAccumulator is a one-channel ComfortAccumulatorBank, and
// comfort_metrics() on a whole signal feeds that same accumulator, so live and offline
// results are identical bit for bit whatever the chunking.
//
// Bad input: a chunk with a NaN or Inf is rejected whole before anything is accumulated:
// std::invalid_argument names its index in the chunk, the absolute sample index and the
// value, and the accumulator is exactly as before that chunk.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "twin/metrics/weighting.hpp"

namespace twin::metrics {

enum class RunningRms { linear, exponential };

struct ComfortOptions {
  double tau_s = 1.0;                      // integration time of the running r.m.s., s
  RunningRms mtvv_from = RunningRms::linear;  // which running r.m.s. MTVV is the max of
};

struct ComfortMetrics {
  std::int64_t samples = 0;
  double duration_s = 0;            // T = samples / fs
  double aw = 0;                    // m/s^2
  double running_linear = 0;        // m/s^2, current value (last tau)
  double running_exponential = 0;   // m/s^2, current value
  double mtvv = 0;                  // m/s^2, per ComfortOptions::mtvv_from
  double mtvv_linear = 0, mtvv_exponential = 0;
  double vdv = 0;                   // m/s^1.75
  double msdv = 0;                  // m/s^1.5
  double peak = 0;                  // m/s^2
  double crest_factor = 0;          // peak / aw (0 when aw = 0)
  double mtvv_ratio = 0;            // mtvv / aw (0 when aw = 0)
  double vdv_ratio = 0;             // vdv / (aw T^(1/4)) (0 when aw = 0)
  bool crest_above_9 = false;
  bool mtvv_ratio_above_1_5 = false;
  bool vdv_ratio_above_1_75 = false;
  bool additional_methods_apply = false;  // any of the three
};

inline constexpr double crest_factor_limit = 9.0;
inline constexpr double mtvv_ratio_limit = 1.5;
inline constexpr double vdv_ratio_limit = 1.75;

// Several channels at one rate, interleaved frames x[frame * channels + c], in lock-step
// (the per-sample work vectorises across channels).
class ComfortAccumulatorBank {
 public:
  // fs in Hz. Throws std::invalid_argument when channels = 0, fs or tau_s are not finite
  // and positive, or tau_s fs < 1 (no sample in the running window).
  ComfortAccumulatorBank(std::size_t channels, double fs, ComfortOptions options = {});
  // frames * channels() weighted values, m/s^2. Throws as described at the top (the
  // message names frame and channel); nothing accumulated on throw. No allocation.
  void add(const double* interleaved, std::size_t frames);
  ComfortMetrics metrics(std::size_t channel) const;  // throws std::out_of_range
  void reset();
  std::size_t channels() const { return C_; }
  double sample_rate() const { return fs_; }
  std::size_t window_samples() const { return N_; }  // N = round(tau fs)
  std::int64_t frames() const { return frames_; }
  const ComfortOptions& options() const { return options_; }

 private:
  // Per-channel state, slot-major in a group: state[slot * lanes + lane].
  enum Slot { sum_window, max_window, expo, max_expo, blk2, blk4, tot2, tot4, peak, n_slots };
  // Channels [first, first + lanes) run in lock-step (groups of 4, then 2, then 1).
  struct Group {
    std::size_t first = 0, lanes = 0;
    std::vector<double> state;  // n_slots x lanes
    std::vector<double> ring;   // N x lanes squares
  };
  void recompute_window(Group& g);
  static constexpr std::size_t run_frames = 512;

  std::size_t C_;
  double fs_;
  ComfortOptions options_;
  std::size_t N_;
  double beta_, gain_;
  std::vector<Group> groups_;
  std::vector<double> scratch_;  // run_frames x 4: one group's lanes of a run
  std::size_t pos_ = 0;        // next ring slot
  std::size_t in_block_ = 0;   // samples in the current block sums
  std::int64_t frames_ = 0;
};

class ComfortAccumulator {
 public:
  explicit ComfortAccumulator(double fs, ComfortOptions options = {}) : bank_(1, fs, options) {}
  void add(const double* aw, std::size_t n) { bank_.add(aw, n); }
  void add(std::span<const double> aw) { bank_.add(aw.data(), aw.size()); }
  ComfortMetrics metrics() const { return bank_.metrics(0); }
  void reset() { bank_.reset(); }
  double sample_rate() const { return bank_.sample_rate(); }
  std::int64_t samples() const { return bank_.frames(); }

 private:
  ComfortAccumulatorBank bank_;
};

// Offline, on a whole weighted signal: the same accumulator, one chunk. Throws
// std::invalid_argument on an empty signal, a bad rate, or a NaN/Inf (naming its index).
ComfortMetrics comfort_metrics(std::span<const double> aw, double fs,
                               const ComfortOptions& options = {});
// Weights an unweighted acceleration record (m/s^2) with w (WeightingFilter from rest,
// chunks of 8192) and evaluates it. The filter's start transient is part of the record,
// as it is for a live instrument; trim or pre-roll the signal if that matters.
ComfortMetrics weighted_comfort_metrics(std::span<const double> acceleration, Weighting w,
                                        double fs, const ComfortOptions& options = {},
                                        BandPolicy policy = BandPolicy::refuse);

// ------------------------------------------------------------------------------------
// Combining axes: a_v = sqrt(sum_i k_i^2 a_wi^2) (ISO 2631-1 eq. 10), with the weightings
// and multiplying factors of clause 7.2 (health) and 8.2 (comfort, which perception,
// clause 9, uses too). Rotational factors in m/rad (rotational a_w in rad/s^2).
enum class Assessment { health, comfort, motion_sickness };
enum class Location {
  seat_surface,     // seated, on the seat pan (translational and, comfort, rotational)
  seat_back,        // seated, at the backrest
  feet,             // seated, at the floor under the feet
  standing_floor,   // standing, at the floor
  recumbent_pelvis  // lying, under the pelvis; body x is vertical
};
enum class Axis { x, y, z, rx, ry, rz };
std::string to_string(Assessment a);
std::string to_string(Location l);
std::string to_string(Axis a);

struct AxisWeighting {
  Axis axis;
  Weighting weighting;
  double k;
};
// The table for (assessment, location): health: seat surface (x, y 1.4 Wd; z 1.0 Wk) and
// seat back (x 0.8 Wc); comfort: seat surface (x, y 1 Wd; z 1 Wk; rx 0.63, ry 0.4,
// rz 0.2 We), seat back (x 0.8 Wc; y 0.5 Wd; z 0.4 Wd), feet (x 0.25, y 0.25, z 0.4 Wk),
// standing floor (x, y 1 Wd; z 1 Wk), recumbent pelvis (x vertical 1 Wk; y, z 1 Wd);
// motion sickness: seat surface and standing floor (z 1 Wf). Throws std::invalid_argument
// for a pair the standard does not tabulate.
std::span<const AxisWeighting> axis_weightings(Assessment a, Location l);

// a_w per axis, each weighted with the weighting axis_weightings() gives it; axes that
// are not in the table must be 0 (else std::invalid_argument).
struct AxisValues {
  double x = 0, y = 0, z = 0, rx = 0, ry = 0, rz = 0;
  double operator[](Axis a) const;
};
double vector_sum(Assessment a, Location l, const AxisValues& aw);
// Generic: k.size() == aw.size(), all finite, aw >= 0 (else std::invalid_argument).
double vector_sum(std::span<const double> k, std::span<const double> aw);
// Overall vibration total value over locations, sqrt(sum a_v^2) (8.2.3).
double overall_total(std::span<const double> point_values);

// ------------------------------------------------------------------------------------
// Annex C: likely reactions to a_v in public transport. The standard's ranges overlap
// (< 0.315 not uncomfortable; 0.315-0.63 a little; 0.5-1 fairly; 0.8-1.6 uncomfortable;
// 1.25-2.5 very; > 2 extremely uncomfortable); this library cuts each overlap at the
// geometric mean of its ends, and a value on a cut point belongs to the upper band:
//   0.315 | sqrt(0.5 x 0.63) = 0.5612 | sqrt(0.8 x 1) = 0.8944 |
//   sqrt(1.25 x 1.6) = 1.4142 | sqrt(2 x 2.5) = 2.2361   (m/s^2)
enum class ComfortReaction {
  not_uncomfortable,
  a_little_uncomfortable,
  fairly_uncomfortable,
  uncomfortable,
  very_uncomfortable,
  extremely_uncomfortable
};
std::string to_string(ComfortReaction r);  // "a little uncomfortable"
const std::array<double, 5>& comfort_cut_points();  // m/s^2, increasing
// a_v in m/s^2, finite and >= 0 (else std::invalid_argument).
ComfortReaction comfort_reaction(double av);

}  // namespace twin::metrics
