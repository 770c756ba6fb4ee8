// SessionReader: k-way merge of the sources by source time, SI conversion, by-wire
// samples, and per-channel batching with uniform-period detection.
//
// Ordering. Each source is in time order (a row earlier than the previous row of the
// same source is dropped and reported). Sources deliver blocks of rows; the reader
// always processes the rows of the source whose next row is earliest, up to the next
// row of any other source (ties: the source listed first), so rows are handled in time
// order, in runs as long as the sources allow (a single source: whole blocks). A
// sensor batch is complete when a row at or past first_time + batch period arrives
// (or when it is full), so its due time (last sample) can be earlier than a by-wire
// event already produced. Events therefore wait in a min-heap on due time and are
// released only when no later event can be due earlier: due <= min(time of the row
// just processed, first time of every open batch).
//
// Live sources. A live source without data does not block the others for ever: once
// it has been quiet for a whole `timeout` it is "stalled" and the merge goes on
// without it; a row it sends later may then be earlier than events already released,
// and its events are released with due_ns raised to the last due released (their
// sample times are unchanged). When no source has data, open batches are flushed.
#include "ingest/session.hpp"

#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <limits>

#include "ingest/source.hpp"

namespace twin::ingest {

std::uint32_t bywire_field(const std::string& role) {
  if (role == "steering_angle") return kSteering;
  if (role == "throttle") return kThrottle;
  if (role == "brake_pressure") return kBrake;
  if (role == "speed_command") return kSpeed;
  return 0;
}


std::int64_t ChannelBatch::last_time_ns() const {
  if (!times_ns.empty()) return times_ns.back();
  if (period_ps > 0 && !values.empty()) {
    return first_time_ns + (static_cast<std::int64_t>(values.size() - 1) * period_ps + 500) / 1000;
  }
  return first_time_ns;
}

std::int64_t ChannelBatch::time_at(std::size_t k) const {
  if (!times_ns.empty()) return times_ns[k];
  return first_time_ns + (static_cast<std::int64_t>(k) * period_ps + 500) / 1000;
}

namespace {

// ceil(a / b) for b > 0.
inline std::int64_t ceil_div(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && a > 0) ? q + 1 : q;
}

}  // namespace

namespace {

// Whether t_k == t_0 + floor((k * p + 500) / 1000) for every k (p > 0, t sorted).
bool fits_period(const std::int64_t* t, std::size_t n, std::int64_t p) {
  const std::int64_t t0 = t[0];
  const auto up = static_cast<std::uint64_t>(p);
  std::uint64_t kp = 500;
  for (std::size_t k = 1; k < n; ++k) {
    kp += up;
    if (static_cast<std::uint64_t>(t[k] - t0) != kp / 1000) return false;
  }
  return true;
}

}  // namespace

std::int64_t uniform_period_ps(const std::int64_t* t, std::size_t n) {
  if (n < 2) return 0;
  const std::int64_t t0 = t[0];
  const std::int64_t span = t[n - 1] - t0;
  if (span <= 0 || span > std::numeric_limits<std::int64_t>::max() / 2000) return 0;
  const auto k_last = static_cast<std::int64_t>(n - 1);
  // Every valid period lies within 1000 / (n - 1) ps of the mean period. Of the valid
  // ones the roundest is returned: a 512-sample batch of a 25.6 kHz clock allows
  // 39062499 to 39062501 ps, a short one more; 39062500 is the one meant.
  // Any uniform series has |d_k - k * span / (n - 1)| < 1 ns: a cheap test that turns
  // irregular batches away before any full pass.
  for (const std::size_t k : {n / 2, n / 4, 3 * n / 4}) {
    const std::int64_t dev = (t[k] - t0) * k_last - static_cast<std::int64_t>(k) * span;
    if (dev >= k_last || dev <= -k_last) return 0;
  }
  const std::int64_t cand = (span * 1000 + k_last / 2) / k_last;
  const auto plausible = [&](std::int64_t r) { return r > 0 && (r > cand ? r - cand : cand - r) * k_last < 1000; };
  std::int64_t tried = 0;
  for (std::int64_t m = 1000000000000LL; m >= 10; m /= 10) {
    const std::int64_t r = (cand + m / 2) / m * m;
    if (r == tried || !plausible(r)) continue;
    tried = r;
    if (fits_period(t, n, r)) return r;
  }
  if (cand > 0 && fits_period(t, n, cand)) return cand;
  // The mean, rounded, can miss where a valid period exists: the range of periods every
  // sample allows, 1000 d_k - 500 <= k P < 1000 d_k + 500.
  std::int64_t lo = 1;
  std::int64_t hi = std::numeric_limits<std::int64_t>::max();
  for (std::size_t k = 1; k < n; ++k) {
    const std::int64_t d = t[k] - t0;
    if (d < 0) return 0;
    const auto kk = static_cast<std::int64_t>(k);
    lo = std::max(lo, ceil_div(1000 * d - 500, kk));
    hi = std::min(hi, ceil_div(1000 * d + 500, kk) - 1);
    if (lo > hi) return 0;
  }
  for (std::int64_t m = 1000000000000LL; m >= 10; m /= 10) {
    const std::int64_t r = (cand + m / 2) / m * m;
    if (r >= lo && r <= hi) return r;
  }
  return std::clamp(cand, lo, hi);
}

std::unique_ptr<Source> open_source(const Manifest& m, std::size_t index, SourceContext& ctx) {
  switch (m.sources.at(index).type) {
    case SourceType::csv: return open_csv_source(m, index, ctx);
    case SourceType::mat: return open_mat_source(m, index, ctx);
    case SourceType::mcap: return open_mcap_source(m, index, ctx);
    case SourceType::udp: return open_udp_source(m, index, ctx);
    case SourceType::pipe: return open_pipe_source(m, index, ctx);
  }
  throw InputError(m.sources.at(index).where, "unknown source type");
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::int64_t kMaxTime = std::numeric_limits<std::int64_t>::max();

// A channel of a source: where its values go.
struct Slot {
  std::size_t column = 0;  // index in RowBlock::columns
  double gain = 1.0;
  double bias = 0.0;
  std::uint32_t role = 0;  // by-wire: ByWireField bit
  std::size_t acc = 0;     // sensor: index of the accumulator
};

struct SourceState {
  std::unique_ptr<Source> source;
  const SourceSpec* spec = nullptr;
  std::string label;
  std::vector<Slot> sensors;
  std::vector<Slot> bywire;
  RowBlock block;
  std::size_t cursor = 0;
  bool ended = false;
  bool live = false;
  bool stalled = false;
  bool has_prev = false;
  std::int64_t prev_ns = 0;
  // A block with rows dropped (time going backwards) is compacted into these.
  std::vector<std::int64_t> own_times;
  std::vector<std::size_t> own_lines;
  std::vector<double> own_values;

  bool has_data() const { return cursor < block.size; }
  std::int64_t head() const { return block.times[cursor]; }
};

// A sensor batch being filled.
struct Accumulator {
  std::uint32_t channel = 0;
  bool open = false;
  std::int64_t first_ns = 0;
  std::int64_t last_ns = 0;
  std::int64_t deadline_ns = 0;  // first_ns + batch period: a row at or past it closes the batch
  std::uint64_t next_index = 0;
  std::size_t reserve = 64;
  std::vector<std::int64_t> times;  // reused from batch to batch
  std::vector<double> values;       // moved out with each batch
};

// Events wait in a pool; the heap orders small keys (due, seq) pointing into it.
struct Pending {
  std::int64_t due_ns = 0;
  std::uint64_t seq = 0;
  std::uint32_t slot = 0;
};

// Min-heap order on (due, seq).
struct Later {
  bool operator()(const Pending& a, const Pending& b) const {
    if (a.due_ns != b.due_ns) return a.due_ns > b.due_ns;
    return a.seq > b.seq;
  }
};

}  // namespace

struct SessionReader::Impl {
  Impl(const Manifest& m, Diagnostics& d, SessionStats& s) : manifest(m), ctx{d}, stats(s) {}

  const Manifest& manifest;
  SourceContext ctx;
  SessionStats& stats;
  std::vector<SourceState> sources;
  std::vector<Accumulator> accs;
  std::vector<Pending> heap;
  std::vector<SessionEvent> pool;
  std::vector<std::uint32_t> free_slots;
  std::uint64_t seq = 0;
  std::int64_t period_ns = 20000000;
  std::size_t max_samples = 4096;
  bool any_live = false;

  std::int64_t watermark = std::numeric_limits<std::int64_t>::min();
  std::int64_t released_due = std::numeric_limits<std::int64_t>::min();
  std::int64_t min_deadline = kMaxTime;
  std::int64_t min_first = kMaxTime;  // first time of the open batches
  bool finished = false;

  // ---- events

  void push(SessionEvent&& ev) {
    std::uint32_t slot = 0;
    if (!free_slots.empty()) {
      slot = free_slots.back();
      free_slots.pop_back();
      pool[slot] = std::move(ev);
    } else {
      slot = static_cast<std::uint32_t>(pool.size());
      pool.push_back(std::move(ev));
    }
    heap.push_back(Pending{pool[slot].due_ns, seq++, slot});
    std::push_heap(heap.begin(), heap.end(), Later{});
  }

  bool release(SessionEvent& out) {
    if (heap.empty() || heap.front().due_ns > watermark) return false;
    std::pop_heap(heap.begin(), heap.end(), Later{});
    const std::uint32_t slot = heap.back().slot;
    heap.pop_back();
    out = std::move(pool[slot]);
    free_slots.push_back(slot);
    if (out.due_ns < released_due) out.due_ns = released_due;  // a late live row, see above
    released_due = out.due_ns;
    if (const auto* b = std::get_if<ChannelBatch>(&out.data)) {
      ++stats.batches;
      stats.samples += b->values.size();
    } else {
      ++stats.bywire;
    }
    return true;
  }

  // ---- batches

  void open(Accumulator& a, std::int64_t t) {
    a.open = true;
    a.first_ns = t;
    a.deadline_ns = t > kMaxTime - period_ns ? kMaxTime : t + period_ns;
    a.values.reserve(a.reserve);
    a.times.reserve(a.reserve);
  }

  void close(Accumulator& a) {
    ChannelBatch b;
    b.channel = a.channel;
    b.first_index = a.next_index;
    b.first_time_ns = a.first_ns;
    const std::size_t n = a.values.size();
    b.period_ps = uniform_period_ps(a.times.data(), n);
    if (b.period_ps == 0) b.times_ns.assign(a.times.begin(), a.times.end());
    b.values = std::move(a.values);
    a.values = {};
    a.next_index += n;
    a.reserve = std::min(max_samples, n + 2);
    a.times.clear();
    a.open = false;
    SessionEvent ev;
    ev.due_ns = a.last_ns;
    ev.data = std::move(b);
    push(std::move(ev));
  }

  void recompute_open_bounds() {
    min_deadline = kMaxTime;
    min_first = kMaxTime;
    for (const Accumulator& a : accs) {
      if (!a.open) continue;
      min_deadline = std::min(min_deadline, a.deadline_ns);
      min_first = std::min(min_first, a.first_ns);
    }
  }

  // Closes the batches whose period has passed at time t. A batch's content does not
  // depend on when this runs (its own next sample, at or past the deadline, would
  // start a new batch anyway); only how soon it is sent does.
  void sweep(std::int64_t t) {
    for (Accumulator& a : accs) {
      if (a.open && a.deadline_ns <= t) close(a);
    }
    recompute_open_bounds();
  }

  void flush_all() {
    for (Accumulator& a : accs) {
      if (a.open) close(a);
    }
    recompute_open_bounds();
  }

  // Rows [r, b) of one channel (times T sorted) into its batches.
  void append(Accumulator& a, const Slot& slot, const double* col, const std::int64_t* T, std::size_t r,
              std::size_t b) {
    while (r < b) {
      if (!a.open) {
        while (r < b && std::isnan(col[r])) ++r;
        if (r == b) return;
        open(a, T[r]);
      }
      std::size_t e = std::min(b, r + (max_samples - a.values.size()));
      if (T[e - 1] >= a.deadline_ns) e = static_cast<std::size_t>(std::lower_bound(T + r, T + e, a.deadline_ns) - T);
      const std::size_t n0 = a.values.size();
      a.values.resize(n0 + (e - r));
      a.times.resize(n0 + (e - r));
      double* vo = a.values.data() + n0;
      std::int64_t* to = a.times.data() + n0;
      std::size_t k = 0;
      const double gain = slot.gain;
      const double bias = slot.bias;
      for (std::size_t x = r; x < e; ++x) {
        const double v = col[x];
        vo[k] = gain * v + bias;
        to[k] = T[x];
        k += v == v;  // NaN: no value
      }
      a.values.resize(n0 + k);
      a.times.resize(n0 + k);
      if (k > 0) a.last_ns = to[k - 1];
      r = e;
      if (a.values.size() >= max_samples || r < b) {
        if (!a.values.empty()) close(a);
        else a.open = false;
      }
    }
  }

  // Rows [a, b) of a source, all of them in time order before any other source's next row.
  void process(SourceState& s, std::size_t a, std::size_t b) {
    const RowBlock& blk = s.block;
    const std::int64_t* T = blk.times;
    if (!s.bywire.empty()) {
      for (std::size_t r = a; r < b; ++r) {
        ByWireSample bw;
        bw.time_ns = T[r];
        for (const Slot& slot : s.bywire) {
          const double raw = blk.columns[slot.column][r];
          if (std::isnan(raw)) continue;
          const double v = slot.gain * raw + slot.bias;
          bw.present |= slot.role;
          switch (slot.role) {
            case kSteering: bw.steering_angle_rad = v; break;
            case kThrottle: bw.throttle = v; break;
            case kBrake: bw.brake_pressure_pa = v; break;
            case kSpeed: bw.speed_command_mps = v; break;
            default: break;
          }
        }
        if (bw.present != 0) {
          SessionEvent ev;
          ev.due_ns = bw.time_ns;
          ev.data = bw;
          push(std::move(ev));
        }
      }
    }
    for (const Slot& slot : s.sensors) append(accs[slot.acc], slot, blk.columns[slot.column], T, a, b);
    const std::int64_t t_last = T[b - 1];
    recompute_open_bounds();
    if (t_last >= min_deadline) sweep(t_last);
    watermark = std::min(t_last, min_first);
  }

  // ---- sources

  // Drops the rows of a new block whose time goes backwards (reported); compacts it.
  void check_order(SourceState& s) {
    RowBlock& blk = s.block;
    const std::int64_t* T = blk.times;
    std::int64_t prev = s.has_prev ? s.prev_ns : T[0];
    std::size_t first_bad = blk.size;
    for (std::size_t i = 0; i < blk.size; ++i) {
      if (T[i] < prev) {
        first_bad = i;
        break;
      }
      prev = T[i];
    }
    if (first_bad == blk.size) {
      s.prev_ns = prev;
      s.has_prev = true;
      return;
    }
    const std::size_t n = blk.size;
    const std::size_t nc = blk.columns.size();
    std::vector<std::int64_t> times(n);
    std::vector<std::size_t> lines(n);
    std::vector<double> values(nc * n);
    std::size_t w = 0;
    prev = s.has_prev ? s.prev_ns : T[0];
    for (std::size_t i = 0; i < n; ++i) {
      if (T[i] < prev) {
        // Text sources have lines; MAT rows and MCAP messages are numbered in the reason.
        const bool text = s.spec->type == SourceType::csv || s.spec->type == SourceType::udp ||
                          s.spec->type == SourceType::pipe;
        const char* what = s.spec->type == SourceType::mcap ? " (message " : " (row ";
        ctx.diagnostics.report(Location{s.label, text ? blk.line(i) : 0, s.spec->time.columns.at(0)},
                               "time goes backwards: " + format_duration(prev - T[i]) + " before the previous row" +
                                   (text ? std::string() : what + std::to_string(blk.line(i)) + ")"));
        ++ctx.rejected;
        continue;
      }
      prev = T[i];
      times[w] = T[i];
      lines[w] = blk.line(i);
      for (std::size_t c = 0; c < nc; ++c) values[c * n + w] = blk.columns[c][i];
      ++w;
    }
    s.own_times = std::move(times);
    s.own_lines = std::move(lines);
    s.own_values = std::move(values);
    blk.size = w;
    blk.times = s.own_times.data();
    blk.lines = s.own_lines.data();
    for (std::size_t c = 0; c < nc; ++c) blk.columns[c] = s.own_values.data() + c * n;
    s.prev_ns = prev;
    s.has_prev = true;
  }

  // Reads the next block of a source; false when it has none now.
  bool fetch(SourceState& s, std::chrono::milliseconds timeout) {
    while (!s.ended) {
      s.cursor = 0;
      s.block.size = 0;
      const Source::Result r = s.source->next(s.block, timeout);
      if (r == Source::Result::end) {
        s.ended = true;
        return false;
      }
      if (r == Source::Result::idle || s.block.size == 0) return false;
      check_order(s);
      stats.rows += s.block.size;
      if (s.block.size == 0) {
        timeout = std::chrono::milliseconds(0);
        continue;
      }
      s.stalled = false;
      return true;
    }
    return false;
  }

  // Index of the source whose next row comes first; -1: none has data now (live
  // sources idle); -2: every source has ended.
  int pick(Clock::time_point deadline) {
    for (SourceState& s : sources) {
      if (!s.has_data() && !s.ended) fetch(s, std::chrono::milliseconds(0));
    }
    // Wait for live sources that have nothing yet, unless they are known to be quiet
    // and another source has rows; when none has, wait for every live source.
    while (any_live) {
      bool any_data = false;
      for (const SourceState& s : sources) any_data |= s.has_data();
      std::vector<pollfd> fds;
      std::vector<std::size_t> which;
      for (std::size_t i = 0; i < sources.size(); ++i) {
        const SourceState& s = sources[i];
        if (s.live && !s.has_data() && !s.ended && (!s.stalled || !any_data)) {
          fds.push_back(pollfd{s.source->poll_fd(), POLLIN, 0});
          which.push_back(i);
        }
      }
      if (fds.empty()) break;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      const int r = left > 0 ? ::poll(fds.data(), fds.size(), static_cast<int>(left)) : 0;
      if (r < 0 && errno == EINTR) continue;
      if (r > 0) {
        for (std::size_t j = 0; j < fds.size(); ++j) {
          if (fds[j].revents != 0) fetch(sources[which[j]], std::chrono::milliseconds(0));
        }
        continue;
      }
      for (std::size_t i : which) sources[i].stalled = true;
      break;
    }
    int best = -1;
    bool all_ended = true;
    for (std::size_t i = 0; i < sources.size(); ++i) {
      const SourceState& s = sources[i];
      if (!s.ended || s.has_data()) all_ended = false;
      if (!s.has_data()) continue;
      if (best < 0 || s.head() < sources[static_cast<std::size_t>(best)].head()) best = static_cast<int>(i);
    }
    if (best >= 0) return best;
    return all_ended ? -2 : -1;
  }

  // Processes the rows of source `which` that come before every other source's next row.
  void step(std::size_t which) {
    SourceState& s = sources[which];
    std::int64_t limit = kMaxTime;
    std::size_t limit_source = sources.size();
    for (std::size_t i = 0; i < sources.size(); ++i) {
      if (i == which || !sources[i].has_data()) continue;
      if (sources[i].head() < limit) {
        limit = sources[i].head();
        limit_source = i;
      }
    }
    const std::int64_t* T = s.block.times;
    std::size_t end = s.block.size;
    if (limit_source < sources.size() && T[end - 1] >= limit) {
      // Ties go to the source listed first.
      end = static_cast<std::size_t>((which < limit_source ? std::upper_bound(T + s.cursor, T + end, limit)
                                                            : std::lower_bound(T + s.cursor, T + end, limit)) -
                                     T);
      end = std::max(end, s.cursor + 1);
    }
    process(s, s.cursor, end);
    s.cursor = end;
  }
};

SessionReader::SessionReader(const Manifest& manifest, Diagnostics& diagnostics)
    : manifest_(manifest), diagnostics_(diagnostics), impl_(std::make_unique<Impl>(manifest, diagnostics, stats_)) {
  Impl& im = *impl_;
  im.period_ns = std::max<std::int64_t>(1, std::llround(manifest.batch_period_s * 1e9));
  im.max_samples = std::clamp<std::size_t>(manifest.max_batch_samples, 1, 4096);
  std::vector<std::size_t> acc_of(manifest.channels.size(), 0);
  for (const ChannelSpec& c : manifest.channels) {
    if (!c.bywire_role.empty()) continue;
    Accumulator a;
    a.channel = c.id;
    if (c.rate_hz > 0) {
      const double per_batch = c.rate_hz * manifest.batch_period_s + 2.0;
      a.reserve = std::min(im.max_samples, static_cast<std::size_t>(std::min(per_batch, 4096.0)));
    }
    acc_of[c.id] = im.accs.size();
    im.accs.push_back(std::move(a));
  }
  for (std::size_t i = 0; i < manifest.sources.size(); ++i) {
    SourceState s;
    s.spec = &manifest.sources[i];
    s.label = s.spec->label();
    s.source = open_source(manifest, i, im.ctx);
    s.live = s.source->live();
    im.any_live |= s.live;
    for (std::size_t k = 0; k < s.spec->channels.size(); ++k) {
      const ChannelSpec& c = manifest.channels.at(s.spec->channels[k]);
      Slot slot;
      slot.column = k;
      slot.gain = c.gain;
      slot.bias = c.bias;
      slot.role = bywire_field(c.bywire_role);
      if (slot.role != 0) {
        s.bywire.push_back(slot);
      } else {
        slot.acc = acc_of[c.id];
        s.sensors.push_back(slot);
      }
    }
    im.sources.push_back(std::move(s));
  }
}

SessionReader::~SessionReader() = default;

SessionReader::Status SessionReader::next(SessionEvent& out, std::chrono::milliseconds timeout) {
  Impl& im = *impl_;
  // Only live sources wait, so only they need the clock.
  const auto deadline = im.any_live ? Clock::now() + timeout : Clock::time_point{};
  Status status = Status::event;
  for (;;) {
    if (im.release(out)) break;
    if (im.finished) {
      status = Status::end;
      break;
    }
    const int which = im.pick(deadline);
    if (which == -2) {
      im.flush_all();
      im.watermark = kMaxTime;
      im.finished = true;
      continue;
    }
    if (which == -1) {
      // Nothing from any source within the timeout: send what is open, then report idle.
      im.flush_all();
      im.watermark = kMaxTime;
      if (im.release(out)) break;
      status = Status::idle;
      break;
    }
    im.step(static_cast<std::size_t>(which));
  }
  stats_.rejected = im.ctx.rejected;
  return status;
}

}  // namespace twin::ingest
