#pragma once
// Samples put back in source-time order: a stream delivers each channel in order, but the
// channels of a vehicle interleave by batch (twin-ingest sends a batch when its last
// sample is due: 20 ms of one channel may arrive after a later sample of another), and a
// network reorders. A sample is held until a sample `window` newer has been seen, then
// released in (time, channel) order; one older than what was already released is late:
// counted, not applied (the filter cannot go back).
#include <cstdint>
#include <queue>
#include <vector>

namespace twin::services {

struct TimedSample {
  std::int64_t t_ns = 0;
  std::uint32_t channel = 0;
  double value = 0.0;
};

struct ReorderCounts {
  long received = 0;
  long out_of_order = 0;  // older than a sample received before it (then reordered)
  long late = 0;          // older than the released horizon: dropped
};

class ReorderBuffer {
 public:
  explicit ReorderBuffer(std::int64_t window_ns) : window_ns_(window_ns) {}
  // False (and counted late) when t is before what was already released.
  bool push(const TimedSample& s);
  // Moves into `out` (appending, in (time, channel) order) every sample at or before the
  // newest time seen minus the window, and at or before `limit`; with `flush`, every sample.
  void release(bool flush, std::vector<TimedSample>& out, std::int64_t limit = INT64_MAX);
  // The released horizon: every sample at or before it has been released.
  std::int64_t released_until() const { return released_until_; }
  std::int64_t newest() const { return newest_; }
  bool empty() const { return heap_.empty(); }
  const ReorderCounts& counts() const { return counts_; }

 private:
  struct Later {  // min-heap on (t, channel, arrival)
    bool operator()(const std::pair<TimedSample, long>& a, const std::pair<TimedSample, long>& b) const {
      if (a.first.t_ns != b.first.t_ns) return a.first.t_ns > b.first.t_ns;
      if (a.first.channel != b.first.channel) return a.first.channel > b.first.channel;
      return a.second > b.second;
    }
  };
  std::int64_t window_ns_;
  std::int64_t newest_ = INT64_MIN;
  std::int64_t released_until_ = INT64_MIN;
  std::priority_queue<std::pair<TimedSample, long>, std::vector<std::pair<TimedSample, long>>, Later> heap_;
  ReorderCounts counts_;
};

}  // namespace twin::services
