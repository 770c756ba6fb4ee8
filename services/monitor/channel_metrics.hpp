#pragma once
// What twin-monitor and `twinctl comfort|validate` compute for one channel, shared so
// that the live service and the offline commands are one code path (docs/monitor.md):
//
//   ComfortChannel   optional causal low-pass (Kaiser FIR, FirFilter), then the ISO 2631-1
//                    weighting (WeightingFilter) and the accumulator (ComfortAccumulator),
//                    all three chunk-exact: fed in DDS batches or in one go, the numbers
//                    are the same bit for bit.
//   choose_comfort_setup  which weighting, ISO location and axis factor a channel gets,
//                    from its catalog metadata (quantity, location, axis) and overrides.
//   compare_series   a model series against a measured one on the measured instants
//                    (model interpolated linearly, twin::metrics::resample_linear), then
//                    twin::metrics::compare.
// No DDS here: the service converts wire samples into these types.
#include <cstdint>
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

// The weighting, pre-filter and accumulator of one channel at one rate.
class ComfortChannel {
 public:
  // Throws std::invalid_argument when the rate is too low for the weighting (the
  // library's tolerance mask, BandPolicy::refuse; the message names weighting, rate and
  // minimum rate) or for the pre-filter (lowpass_hz * 1.6 above fs / 2).
  ComfortChannel(const ComfortSetup& setup, double fs);

  // Adds samples (m/s^2, finite: the caller skips NaN). weighted, when given, receives
  // the weighted samples (appended). Throws std::invalid_argument on a NaN (nothing added).
  void add(std::span<const double> x, std::vector<double>* weighted = nullptr);
  metrics::ComfortMetrics metrics() const { return accumulator_.metrics(); }
  const ComfortSetup& setup() const { return setup_; }
  double sample_rate() const { return fs_; }
  const metrics::WeightingFilter& filter() const { return filter_; }
  // Delay of the causal pre-filter, samples (0 without one).
  std::size_t prefilter_delay() const { return fir_ ? fir_->delay_samples() : 0; }
  std::int64_t samples() const { return accumulator_.samples(); }

 private:
  ComfortSetup setup_;
  double fs_;
  std::optional<metrics::FirFilter> fir_;
  metrics::WeightingFilter filter_;
  metrics::ComfortAccumulator accumulator_;
  std::vector<double> scratch_;
  std::optional<double> offset_;  // the first sample, when settle_offset
  std::vector<double> shifted_;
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

// The JSON fields of a validation result (twinctl validate and the monitor summary).
nlohmann::json validation_json(const PairResult& r);

// Checks that measured and model carry the same quantity in the same unit. Units are
// compared as declared in the source (manifest unit, catalog source_unit): g against
// m/s^2 is refused unless convert is set, in which case both compare in SI. A different
// SI unit (m/s^2 against rad/s) is always refused. Returns "" when they match, else the
// message.
std::string unit_mismatch(const ChannelMeta& measured, const ChannelMeta& model, bool convert);

}  // namespace twin::monitor
