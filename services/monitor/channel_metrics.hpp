#pragma once
// What twin-monitor and `twinctl comfort|validate` compute for one channel, shared so
// that the live service and the offline commands are one code path (docs/monitor.md):
//
//   ComfortChannel   optional causal low-pass (Kaiser FIR, FirFilter), decimation of a
//                    high-rate channel (Decimator, see decimation_factor), then the ISO
//                    2631-1 weighting (WeightingFilter) and the accumulator
//                    (ComfortAccumulator), all chunk-exact: fed in DDS batches or in one
//                    go, the numbers are the same bit for bit.
//   choose_comfort_setup  which weighting, ISO location and axis factor a channel gets,
//                    from its catalog metadata (quantity, location, axis) and overrides.
//   compare_series   a model series against a measured one on the measured instants
//                    (model interpolated linearly, twin::metrics::resample_linear), then
//                    twin::metrics::compare.
// No DDS here: the service converts wire samples into these types.
#include <cstdint>
#include <deque>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "twin/metrics/comfort.hpp"
#include "twin/metrics/preprocess.hpp"
#include "twin/metrics/validation.hpp"
#include "twin/metrics/weighting.hpp"

namespace twin::monitor {

// A channel as the catalog (twin/catalog) or a session manifest describes it.
struct ChannelMeta {
  std::string name;         // e.g. "bar.acc.z"
  std::string quantity;     // acceleration, angular_acceleration, ...
  std::string unit;         // SI unit of the values, e.g. "m/s^2"
  std::string source_unit;  // unit in the source file, e.g. "g"
  std::string body;
  std::string location;     // mounting point, e.g. "seat", "footrest"
  std::string axis;         // "x", "y", "z" or ""
  double rate_hz = 0.0;     // nominal; 0: irregular or unknown
  std::string provenance;   // "file:column" for messages
};

// Overrides of the choice below (monitor config file, twinctl options). Unset: derived.
struct ComfortOverride {
  std::optional<std::string> weighting{};   // "Wk", ...
  std::optional<std::string> location{};    // seat_surface, seat_back, feet, standing_floor, recumbent_pelvis
  std::optional<std::string> assessment{};  // comfort (default), health, motion_sickness
  std::optional<std::string> axis{};        // x, y, z, rx, ry, rz
  std::optional<double> k{};              // axis multiplying factor
  std::optional<double> lowpass_hz{};       // causal pre-filter pass-band edge (0: none)
};

struct ComfortSetup {
  metrics::Weighting weighting = metrics::Weighting::Wk;
  metrics::Assessment assessment = metrics::Assessment::comfort;
  std::optional<metrics::Location> location;  // ISO 2631-1 location; unset: not known (k = 1)
  std::optional<metrics::Axis> axis;
  double k = 1.0;                             // axis factor (clause 8.2 table, or given)
  double lowpass_hz = 0.0;                    // 0: no pre-filter
  double tau_s = 1.0;                         // running r.m.s. integration time
  // Subtract the first sample from every sample before filtering. Every weighting has a
  // high-pass band limit (zero gain at 0 Hz), so this only removes the start transient
  // of a filter started at rest on a signal with an offset (gravity on a z axis: a
  // 9.8 m/s^2 step that would otherwise dominate the first second, and MTVV); it is the
  // same as starting the filters in their steady state for the first value.
  bool settle_offset = true;
  // Decimate a high-rate channel before weighting (decimation_factor). The weightings are
  // band-limited (Hl at 100 Hz at most, mask top 100.8 Hz), so weighting at fs / M gives
  // the same metrics to well inside the tolerance mask at a fraction of the cost
  // (docs/comfort.md section 4). false: weight at the channel's own rate.
  bool decimate = true;
  std::string point;                          // vector-sum group: "body/location"
  std::string reason;                         // how the weighting was chosen, for reports
};

// ISO location from a name: the enum names (seat_surface, ...) or the words a manifest
// uses for a mounting (seat -> seat surface, backrest -> seat back, floor/footrest/deck ->
// standing floor, feet -> feet). nullopt when the word is none of those.
std::optional<metrics::Location> parse_location(std::string_view name);
metrics::Assessment parse_assessment(std::string_view name);  // throws std::invalid_argument
std::optional<metrics::Axis> parse_axis(std::string_view name);
std::string location_key(metrics::Location l);  // "seat_surface"

// Decides a channel's weighting. Rules (docs/monitor.md): quantity acceleration (m/s^2),
// or angular_acceleration (rad/s^2) for rx/ry/rz; the axis from the override or the
// catalog; the ISO location from the override or the catalog location word; the
// weighting and k from ISO 2631-1 clause 8.2 (comfort) / 7.2 (health) for that location
// and axis; at an unknown location z gets Wk and x, y get Wd with k = 1. Throws
// std::invalid_argument with the reason when the channel cannot be weighted (not an
// acceleration, no axis, an axis the location's table has not).
ComfortSetup choose_comfort_setup(const ChannelMeta& meta, const ComfortOverride& over, double tau_s = 1.0);

// Decimation policy of ComfortChannel: the largest power of two M with fs / M >= 1024 Hz
// (25.6 kHz -> 16, 1.6 kHz; 5120 Hz -> 4; 1 below 2048 Hz). The Decimator (two Kaiser
// stages, 60 dB) is alias-free up to decimation_pass_hz = fs / M / 4 (>= 256 Hz, above
// every weighting's mask top, 100.8 Hz). Accuracy and cost: docs/comfort.md sections 4, 5.
inline constexpr double decimated_min_rate_hz = 1024.0;
std::size_t decimation_factor(double fs);
inline double decimation_pass_hz(double fs_out) { return fs_out / 4; }

// The weighting, pre-filter and accumulator of one channel at one rate.
class ComfortChannel {
 public:
  // Throws std::invalid_argument when the rate is too low for the weighting (the
  // library's tolerance mask, BandPolicy::refuse; the message names weighting, rate and
  // minimum rate) or for the pre-filter (lowpass_hz * 1.6 above fs / 2).
  ComfortChannel(const ComfortSetup& setup, double fs);

  // Adds samples (m/s^2, finite: the caller skips NaN). weighted, when given, receives
  // the weighted samples (appended). Throws std::invalid_argument on a NaN (nothing added).
  // With decimation the weighted samples are at output_rate(); weighted sample k is the
  // signal at input index k M - decimator_delay() (before the pre-filter delay).
  void add(std::span<const double> x, std::vector<double>* weighted = nullptr);
  metrics::ComfortMetrics metrics() const { return accumulator_.metrics(); }
  const ComfortSetup& setup() const { return setup_; }
  double sample_rate() const { return fs_; }          // of the input
  double output_rate() const { return fs_out_; }      // of the weighting and the metrics
  std::size_t decimation() const { return decimation_; }
  // Delay of the decimator, input samples (0 without one).
  std::size_t decimator_delay() const { return decimator_ ? decimator_->delay_input_samples() : 0; }
  const std::optional<metrics::Decimator>& decimator() const { return decimator_; }
  const metrics::WeightingFilter& filter() const { return filter_; }
  // Delay of the causal pre-filter, samples (0 without one).
  std::size_t prefilter_delay() const { return fir_ ? fir_->delay_samples() : 0; }
  std::int64_t samples() const { return accumulator_.samples(); }  // at output_rate()

 private:
  ComfortSetup setup_;
  double fs_;
  std::size_t decimation_;
  double fs_out_;
  std::optional<metrics::FirFilter> fir_;
  std::optional<metrics::Decimator> decimator_;
  std::vector<double> decimated_;
  metrics::WeightingFilter filter_;
  metrics::ComfortAccumulator accumulator_;
  std::vector<double> scratch_;
  std::optional<double> offset_;  // the first sample, when settle_offset
};

// The Kaiser low-pass of the pre-filter: pass band to f_pass, stop band from 1.6 f_pass
// (the ratio of the scooter study's 250 -> 400 Hz), 60 dB.
metrics::FirDesign prefilter_design(double fs, double f_pass);

// The JSON fields of one channel's comfort metrics, as twin-monitor's summary and
// `twinctl comfort` both print them (same names, same numbers). k_aw = k a_w; band: the
// Annex C band of k a_w, or of the vector sum when given.
nlohmann::json comfort_json(const metrics::ComfortMetrics& m, const ComfortSetup& setup, double vector_sum_value);

// Annex C band of a_v (m/s^2); "" for a non-finite value.
std::string comfort_band(double av);

// ---- validation ----

// Samples at integer source times (ns), finite values.
struct TimedSeries {
  std::vector<std::int64_t> t_ns;
  std::vector<double> v;
};

struct PairResult {
  metrics::ValidationMetrics metrics;
  std::int64_t from_ns = 0, to_ns = 0;  // measured instants compared, source time
  std::int64_t reference_ns = 0;        // time 0 of t_s: the first measured sample
  std::vector<double> t_s;              // measured instants compared, s from reference_ns
  std::vector<double> measured, model;  // values at those instants (model interpolated)
  std::size_t outside_model = 0;        // measured instants left out: beyond the model's span (clip_to_model)
};

// Compares `model` with `measured` on the measured instants with from_ns <= t <= to_ns
// (unset: the whole measured series). complete = true: those instants must lie inside the
// model's span within one mean model step (else std::invalid_argument naming the measured
// index and the gap: the series do not match in length). complete = false (running
// values while a session is live): only the instants the model already covers are used.
// Throws std::invalid_argument as twin::metrics::compare, and when fewer than 2 instants
// remain.
PairResult compare_series(const TimedSeries& measured, const TimedSeries& model, std::optional<std::int64_t> from_ns,
                          std::optional<std::int64_t> to_ns, bool complete, const metrics::CompareOptions& options);

// compare_series in streaming form, what twin-monitor keeps per pair (and what
// compare_series runs on whole series, so live and offline are one code path): measured
// and model samples arrive in time order each (interleaved in any way); a measured sample
// is interpolated and added to a ValidationAccumulator as soon as the model covers it,
// so running() and complete() are O(1) in the session length, and memory holds only what
// the other side has not caught up with (measured samples newer than the last model
// sample; model samples from the one before the newest measured instant; measured samples
// before the model's first, which only the final result may use). Time 0 of the relative
// times is the first measured sample, as in compare_series, so the doubles are the same.
class PairAccumulator {
 public:
  // Measured samples outside [from_ns, to_ns] are ignored. keep_series: also keep the
  // compared instants and values (PairResult t_s, measured, model) for plots.
  explicit PairAccumulator(std::optional<std::int64_t> from_ns = std::nullopt,
                           std::optional<std::int64_t> to_ns = std::nullopt, bool keep_series = false);
  void add_measured(std::int64_t t_ns, double v);  // finite (the caller skips NaN)
  // A model time not after the last one is dropped and counted; running() and complete()
  // then refuse (the model time base is broken), as resample_linear does.
  void add_model(std::int64_t t_ns, double v);
  std::size_t measured_count() const { return measured_count_; }  // all added, before from/to
  std::size_t model_count() const { return model_count_; }
  std::optional<std::int64_t> model_last_ns() const;
  // Running: the measured instants the model covers so far (compare_series with
  // complete = false). Throws std::invalid_argument as compare_series.
  PairResult running(const metrics::CompareOptions& options) const;
  // Complete (final summary): all measured instants; those outside the model's span within one mean model
  // step take the end value, farther ones are refused (compare_series, complete = true). With
  // clip_to_model they are left out and counted instead: a live twin's states end at its last
  // sensor sample, and a measured channel of the session may go on a little longer.
  PairResult complete(const metrics::CompareOptions& options, bool clip_to_model = false) const;
  // Samples held until the other side catches up (memory bound check).
  std::size_t held_samples() const { return pending_.size() + before_.size() + model_.size(); }

 private:
  struct Sample {
    std::int64_t t_ns;
    double v;
    std::size_t index = 0;  // measured: its index in the measured series
  };
  double rel(std::int64_t t) const { return static_cast<double>(t - reference_ns_) * 1e-9; }
  void consume(const Sample& s);     // the model covers s.t_ns
  PairResult result(const metrics::ValidationAccumulator& acc, std::int64_t lo, std::int64_t hi, bool any,
                    const metrics::CompareOptions& options, std::vector<double> t_s, std::vector<double> mv,
                    std::vector<double> cv) const;

  std::optional<std::int64_t> from_ns_, to_ns_;
  bool keep_;
  bool have_reference_ = false;
  std::int64_t reference_ns_ = 0;
  std::size_t measured_count_ = 0, model_count_ = 0, model_dropped_ = 0;
  std::int64_t model_first_ns_ = 0;
  double model_first_v_ = 0.0;
  std::int64_t latest_measured_ns_ = 0;
  std::deque<Sample> model_;    // from the last one at or before the newest consumed instant
  std::deque<Sample> pending_;  // measured, newer than the last model sample
  std::vector<Sample> before_;  // measured, before the first model sample
  metrics::ValidationAccumulator acc_;
  bool any_ = false;
  std::int64_t lo_ns_ = 0, hi_ns_ = 0;  // first and last consumed measured instants
  std::vector<double> t_s_, mv_, cv_;   // keep_series: consumed ones
};

// The JSON fields of a validation result (twinctl validate and the monitor summary).
nlohmann::json validation_json(const PairResult& r);

// Checks that measured and model carry the same quantity in the same unit. Units are
// compared as declared in the source (manifest unit, catalog source_unit): g against
// m/s^2 is refused unless convert is set, in which case both compare in SI. A different
// SI unit (m/s^2 against rad/s) is always refused. Returns "" when they match, else the
// message.
std::string unit_mismatch(const ChannelMeta& measured, const ChannelMeta& model, bool convert);

}  // namespace twin::monitor
