#pragma once
// twin/state (EstimatedState) read straight from its serialized bytes: the names are
// views into the bytes, the values copied. A reader of every state (twin-monitor at the
// twin's 1 kHz) decodes 6 kB with 130 strings per message through the generated type;
// this is a fifth of that monitor's CPU less (the strings are neither copied nor
// searched for their end).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace twin::dds {

struct StateView {
  struct Output {
    std::string_view name, unit;
    double value = 0.0, std_dev = 0.0;
  };
  std::string_view vehicle_id, session_id, model, filter;
  std::uint64_t sequence_number = 0;
  std::int64_t source_time_ns = 0;
  std::vector<std::string_view> coordinate_names;
  std::vector<double> q, qd, q_std, qd_std;
  std::vector<Output> outputs;
  double real_time_factor = 0.0, latency_ms = 0.0;
};

// Fills `out` (its vectors keep their storage) from the bytes of a twin/state sample
// (encapsulation + XCDR1 body, as RawSample holds them); false when they are not one
// (truncated, another encapsulation). The views are valid while `payload` is.
bool read_state_view(std::span<const std::byte> payload, StateView& out);

}  // namespace twin::dds
