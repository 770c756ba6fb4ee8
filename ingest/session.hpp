#pragma once
// A session read from its sources, as a time-ordered stream of events: sensor
// batches (one channel each) and by-wire commands, in SI units.
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "ingest/diagnostics.hpp"
#include "ingest/manifest.hpp"

namespace twin::ingest {

// Samples of one channel. Uniform when period_ps > 0: t_k = first_time_ns +
// round(k * period_ps / 1000); otherwise times_ns holds one time per value.
struct ChannelBatch {
  std::uint32_t channel = 0;
  std::uint64_t first_index = 0;  // index of values[0] in the channel since the start
  std::int64_t first_time_ns = 0;
  std::int64_t period_ps = 0;
  std::vector<std::int64_t> times_ns;
  std::vector<double> values;
  std::int64_t last_time_ns() const;
  // Time of values[k]: times_ns[k], or first_time_ns + (k * period_ps + 500) / 1000
  // (round half up) when uniform.
  std::int64_t time_at(std::size_t k) const;
};

// Bits of ByWireSample::present (and of the IDL's ByWireCommand.present).
enum ByWireField : std::uint32_t { kSteering = 1, kThrottle = 2, kBrake = 4, kSpeed = 8 };
// The field of a manifest's or catalog's by-wire role (steering_angle, throttle,
// brake_pressure, speed_command); 0 for any other string.
std::uint32_t bywire_field(const std::string& role);

struct ByWireSample {
  std::int64_t time_ns = 0;
  std::uint32_t present = 0;
  double steering_angle_rad = 0.0;
  double throttle = 0.0;
  double brake_pressure_pa = 0.0;
  double speed_command_mps = 0.0;
};

struct SessionEvent {
  // Source time at which the event is complete (its last sample); non-decreasing
  // along the stream. A replay clock paces on it.
  std::int64_t due_ns = 0;
  std::variant<ChannelBatch, ByWireSample> data;
};

struct SessionStats {
  std::uint64_t rows = 0;      // rows read from all sources with a usable, non-decreasing time
  std::uint64_t samples = 0;   // sensor samples emitted
  std::uint64_t batches = 0;
  std::uint64_t bywire = 0;
  std::uint64_t rejected = 0;  // samples or rows skipped (see Diagnostics)
};

class Source;  // one input (file or live), defined in source.hpp

class SessionReader {
 public:
  // Opens every source of the manifest; throws InputError (naming file, line, field)
  // when one cannot be used at all. Per-sample problems go to `diagnostics`.
  SessionReader(const Manifest& manifest, Diagnostics& diagnostics);
  ~SessionReader();
  SessionReader(const SessionReader&) = delete;
  SessionReader& operator=(const SessionReader&) = delete;

  enum class Status { event, idle, end };
  // The next event. File sources never return idle; live sources return idle after
  // `timeout` without data, so the caller can check for shutdown. end: all sources done.
  Status next(SessionEvent& out, std::chrono::milliseconds timeout = std::chrono::milliseconds(100));

  const Manifest& manifest() const { return manifest_; }
  const SessionStats& stats() const { return stats_; }

 private:
  struct Impl;
  const Manifest& manifest_;
  Diagnostics& diagnostics_;
  SessionStats stats_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace twin::ingest
