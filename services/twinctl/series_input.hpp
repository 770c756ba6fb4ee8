#pragma once
// Channels of a file for `twinctl comfort` and `twinctl validate`, read through the ingest
// library as twin-ingest reads them (so offline and live see the same samples):
//   - a session manifest (.yaml, .yml): the channel named by the column;
//   - a plain CSV (.csv) with a header and a time column, a MATLAB .mat file (variables),
//     or an MCAP file of JSON messages (.mcap, --topic): a manifest is made for it, the
//     column is the CSV column, MAT variable or JSON field, in --unit (default: SI of the
//     quantity, m/s^2 for comfort; for validation undeclared).
// Strict: a value the ingest library skipped (NaN, malformed), a row without a usable time,
// or a gap in time (a step above 1.5 sample periods) is an error naming the file, the
// column, the line or sample index: a number computed over it would be wrong.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "services/monitor/channel_metrics.hpp"

namespace twin::services {

// A problem with what the user gave: exit status 2.
struct InputProblem : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct SeriesInputOptions {
  std::string time_column;        // plain files: "" -> t, time, timestamp, else the first column
  std::string time_unit = "s";    // plain files
  std::string unit;               // plain files: unit of the values ("" : undeclared)
  std::string quantity;           // plain files: "" -> from the unit (acceleration for m/s^2, g)
  std::string topic;              // .mcap: topic of the JSON messages
  bool allow_gaps = false;        // do not refuse gaps in time (repeated runs, irregular model output)
};

struct Series {
  std::string file;
  monitor::ChannelMeta meta;       // name = the column asked for; provenance "file:column"
  bool unit_declared = true;       // false for a plain file without --unit
  std::vector<std::int64_t> t_ns;  // source time of each sample
  std::vector<double> v;           // SI
  double rate_hz = 0.0;            // nominal (manifest) or from the times; 0: irregular
  std::int64_t period_ps = 0;      // > 0 when every batch was uniform with this period (ps)
  double time_s(std::size_t i) const { return static_cast<double>(t_ns[i] - t_ns.front()) * 1e-9; }
};

// Reads the columns of one file (one pass). Throws InputProblem.
std::vector<Series> load_series(const std::string& file, const std::vector<std::string>& columns,
                                const SeriesInputOptions& options);

// Sample rate of a series: `requested` when > 0 (checked against the times: within 0.1 %),
// else the nominal rate, else the mean step of a uniform time base. Throws InputProblem
// for irregular times.
double series_rate(const Series& s, double requested);

}  // namespace twin::services
