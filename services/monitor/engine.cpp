#include "services/monitor/engine.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace twin::monitor {

namespace m = twin::metrics;

namespace {

constexpr std::size_t kMaxPending = 100000;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

struct MonitorEngine::Session {
  SessionCatalog catalog;
  struct Channel {
    CatalogChannel meta;
    bool comfort_wanted = false;
    std::optional<ComfortSetup> setup;
    std::optional<ComfortChannel> comfort;
    std::string refused;           // why no comfort metrics ("" : none refused)
    std::int64_t first_ns = -1, last_ns = -1;
    double period_ns = 0.0;        // nominal, from the catalog or the first uniform batch
    std::uint64_t samples = 0, nan_skipped = 0, gaps = 0, gap_samples = 0;
    bool rate_warned = false;
    std::vector<std::size_t> pairs_measured, pairs_model;  // indices into pairs
  };
  struct Pair {
    PairConfig config;
    std::string refused;
    std::string state_signal;       // model from twin/state ("" : from a channel)
    bool state_unit_checked = false;
    PairAccumulator acc;            // running sums, O(1) per publish (channel_metrics.hpp)
    std::string last_error;         // of the last running evaluation, logged once
  };
  std::map<std::uint32_t, Channel> channels;
  std::vector<Pair> pairs;
  std::int64_t next_tick_ns = 0;
  std::int64_t latest_ns = std::numeric_limits<std::int64_t>::min();
  std::uint64_t last_sequence = 0;
  std::chrono::steady_clock::time_point last_data = std::chrono::steady_clock::now();
  EngineCounters counters;
  std::vector<double> scratch;
};

MonitorEngine::MonitorEngine(MonitorConfig config, Logger log) : config_(std::move(config)), log_(std::move(log)) {
  if (!log_) log_ = [](Level, const std::string&) {};
}

MonitorEngine::~MonitorEngine() = default;

void MonitorEngine::on_catalog(const SessionCatalog& catalog) {
  if (auto it = sessions_.find(catalog.vehicle_id); it != sessions_.end()) {
    if (it->second->catalog.session_id == catalog.session_id) return;  // the same catalog again (latched)
    end_session(*it->second, "a new session '" + catalog.session_id + "' began");
    sessions_.erase(it);
  }
  auto s = std::make_unique<Session>();
  s->catalog = catalog;
  const std::int64_t period_ns = std::llround(config_.publish_period_s * 1e9);
  s->next_tick_ns = catalog.start_ns + period_ns;
  const auto refuse = [&](Session::Channel& ch, const std::string& why) {
    ch.refused = why;
    const std::string text = ch.meta.name + ": " + why;
    s->counters.refused.push_back(text);
    log_(Level::warn, "vehicle '" + catalog.vehicle_id + "' session '" + catalog.session_id + "': channel " + text +
                          " (refused; its samples are counted)");
  };
  for (const auto& info : catalog.channels) {
    auto& ch = s->channels[info.id];
    ch.meta = info;
    if (info.rate_hz > 0) ch.period_ns = 1e9 / info.rate_hz;
    if (!info.bywire_role.empty()) continue;
    const ChannelConfig* cc = config_.channel(info.name);
    if (cc && cc->ignore) continue;
    const std::string q = lower(info.quantity);
    ch.comfort_wanted = cc != nullptr || (config_.all_accelerations && q == "acceleration");
    if (!ch.comfort_wanted) continue;
    ComfortOverride over = cc ? cc->comfort : ComfortOverride{};
    if (!over.assessment) over.assessment = config_.assessment;
    try {
      ch.setup = choose_comfort_setup(info, over, config_.tau_s);
      ch.setup->settle_offset = config_.settle_offset;
      ch.setup->decimate = config_.decimate;
      if (info.rate_hz > 0) ch.comfort.emplace(*ch.setup, info.rate_hz);
    } catch (const std::invalid_argument& e) {
      refuse(ch, e.what());
    }
  }
  for (const auto& cc : config_.channels) {
    bool found = false;
    for (const auto& info : catalog.channels) found = found || info.name == cc.name;
    if (!found) {
      log_(Level::warn, config_.path.string() + ":" + std::to_string(cc.line) + ": channel '" + cc.name +
                            "' is not in the catalog of session '" + catalog.session_id + "'");
    }
  }
  // Pairs.
  const auto by_name = [&](const std::string& name) -> Session::Channel* {
    for (auto& [id, ch] : s->channels) {
      if (ch.meta.name == name) return &ch;
    }
    return nullptr;
  };
  for (const auto& pc : config_.pairs) {
    Session::Pair p;
    p.config = pc;
    const std::size_t index = s->pairs.size();
    Session::Channel* meas = by_name(pc.measured);
    if (!meas) {
      p.refused = "measured channel '" + pc.measured + "' is not in the catalog";
    } else if (pc.model.rfind("state:", 0) == 0) {
      p.state_signal = pc.model.substr(6);
      meas->pairs_measured.push_back(index);
    } else if (Session::Channel* model = by_name(pc.model); !model) {
      p.refused = "model channel '" + pc.model + "' is not in the catalog (a twin/state signal is written state:NAME)";
    } else if (const std::string why = unit_mismatch(meas->meta, model->meta, pc.convert_units); !why.empty()) {
      p.refused = why;
    } else {
      meas->pairs_measured.push_back(index);
      model->pairs_model.push_back(index);
    }
    if (!p.refused.empty()) {
      const std::string text = "pair " + pc.measured + "=" + pc.model + ": " + p.refused;
      s->counters.refused.push_back(text);
      log_(Level::warn, config_.path.string() + ":" + std::to_string(pc.line) + ": " + text);
    }
    s->pairs.push_back(std::move(p));
  }
  log_(Level::info, "session '" + catalog.session_id + "' of vehicle '" + catalog.vehicle_id + "': " +
                        std::to_string(catalog.channels.size()) + " channels, " +
                        std::to_string(std::count_if(s->channels.begin(), s->channels.end(),
                                                     [](const auto& kv) { return kv.second.setup.has_value(); })) +
                        " weighted, " + std::to_string(s->pairs.size()) + " pairs");
  Session& ref = *s;
  sessions_[catalog.vehicle_id] = std::move(s);
  // Batches that came before the catalog.
  if (auto it = pending_.find(catalog.vehicle_id); it != pending_.end()) {
    for (auto& p : it->second) {
      if (p.view.session_id != catalog.session_id) continue;
      p.view.times_ns = p.times;
      p.view.values = p.values;
      feed(ref, p.view);
    }
    pending_.erase(it);
  }
}

void MonitorEngine::on_batch(const BatchView& b) {
  auto it = sessions_.find(b.vehicle_id);
  if (it == sessions_.end() || it->second->catalog.session_id != b.session_id) {
    auto& q = pending_[b.vehicle_id];
    if (q.size() >= kMaxPending) {
      totals_.refused_samples += b.values.size();
      return;
    }
    Pending p{b, {b.times_ns.begin(), b.times_ns.end()}, {b.values.begin(), b.values.end()}};
    q.push_back(std::move(p));
    return;
  }
  feed(*it->second, b);
}

void MonitorEngine::feed(Session& s, const BatchView& b) {
  s.last_data = std::chrono::steady_clock::now();
  auto& c = s.counters;
  ++c.batches;
  if (s.last_sequence != 0 && b.sequence > s.last_sequence + 1) c.missing_batches += b.sequence - s.last_sequence - 1;
  if (b.sequence > s.last_sequence) s.last_sequence = b.sequence;
  auto it = s.channels.find(b.channel);
  if (it == s.channels.end()) {
    c.refused_samples += b.values.size();
    return;
  }
  auto& ch = it->second;
  const std::size_t n = b.values.size();
  if (n == 0) return;
  const auto time_at = [&](std::size_t k) -> std::int64_t {
    if (b.period_ps > 0) return b.first_time_ns + (static_cast<std::int64_t>(k) * b.period_ps + 500) / 1000;
    return k < b.times_ns.size() ? b.times_ns[k] : b.first_time_ns;
  };
  // Rate: the catalog's, else the first uniform batch's.
  if (ch.period_ns <= 0 && b.period_ps > 0) ch.period_ns = static_cast<double>(b.period_ps) * 1e-3;
  if (b.period_ps > 0 && ch.meta.rate_hz > 0 && !ch.rate_warned &&
      std::abs(static_cast<double>(b.period_ps) * 1e-3 - 1e9 / ch.meta.rate_hz) > 1e-6 * (1e9 / ch.meta.rate_hz)) {
    ch.rate_warned = true;
    log_(Level::warn, "channel " + ch.meta.name + ": batches sampled at " + std::to_string(1e12 / b.period_ps) +
                          " Hz, the catalog says " + std::to_string(ch.meta.rate_hz) +
                          " Hz; the weighting uses the catalog rate");
  }
  if (ch.setup && !ch.comfort && ch.refused.empty()) {
    if (ch.period_ns > 0) {
      try {
        ch.comfort.emplace(*ch.setup, 1e9 / ch.period_ns);
      } catch (const std::invalid_argument& e) {
        ch.refused = e.what();
      }
    } else {
      ch.refused = "irregular sample times and no nominal rate in the catalog";
    }
    if (!ch.refused.empty()) {
      c.refused.push_back(ch.meta.name + ": " + ch.refused);
      log_(Level::warn, "channel " + ch.meta.name + ": " + ch.refused + " (refused; its samples are counted)");
    }
  }
  // Gaps: against the previous sample and inside the batch (irregular batches).
  const std::int64_t t_first = time_at(0);
  if (ch.period_ns > 0) {
    const auto gap = [&](std::int64_t dt) {
      if (static_cast<double>(dt) > 1.5 * ch.period_ns) {
        ++ch.gaps;
        ch.gap_samples += static_cast<std::uint64_t>(std::llround(static_cast<double>(dt) / ch.period_ns)) - 1;
      }
    };
    if (ch.last_ns >= 0) gap(t_first - ch.last_ns);
    if (b.period_ps == 0) {
      for (std::size_t k = 1; k < n && k < b.times_ns.size(); ++k) gap(b.times_ns[k] - b.times_ns[k - 1]);
    }
  }
  // Finite samples only.
  s.scratch.clear();
  std::size_t nan = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (std::isfinite(b.values[k])) {
      s.scratch.push_back(b.values[k]);
      for (std::size_t p : ch.pairs_measured) s.pairs[p].acc.add_measured(time_at(k), b.values[k]);
      for (std::size_t p : ch.pairs_model) s.pairs[p].acc.add_model(time_at(k), b.values[k]);
    } else {
      ++nan;
    }
  }
  if (nan > 0 && ch.nan_skipped == 0) {
    log_(Level::warn, "channel " + ch.meta.name + ": NaN/Inf samples skipped (first in the batch at " +
                          std::to_string(b.first_time_ns) + " ns); counted from now on");
  }
  ch.nan_skipped += nan;
  if (ch.first_ns < 0) ch.first_ns = t_first;
  ch.last_ns = time_at(n - 1);
  ch.samples += n - nan;
  c.samples += n - nan;
  c.nan_skipped += nan;
  if (ch.comfort) {
    ch.comfort->add(s.scratch);
  } else {
    c.refused_samples += n - nan;
  }
  s.latest_ns = std::max(s.latest_ns, ch.last_ns);
  if (s.latest_ns >= s.next_tick_ns) tick(s, false);
}

void MonitorEngine::on_state(const StateView& st) {
  auto it = sessions_.find(st.vehicle_id);
  if (it == sessions_.end()) return;  // the state of a vehicle without a session: nothing to pair
  Session& s = *it->second;
  s.last_data = std::chrono::steady_clock::now();
  ++s.counters.states;
  for (auto& p : s.pairs) {
    if (p.state_signal.empty() || !p.refused.empty()) continue;
    const auto v = st.lookup(p.state_signal);
    if (!v) continue;
    if (!p.state_unit_checked) {
      p.state_unit_checked = true;
      for (const auto& [id, ch] : s.channels) {
        if (ch.meta.name == p.config.measured && !v->second.empty() && v->second != ch.meta.unit) {
          p.refused = "model " + p.config.model + " is in " + v->second + ", measured " + ch.meta.name + " in " +
                      ch.meta.unit;
          s.counters.refused.push_back("pair " + p.config.measured + "=" + p.config.model + ": " + p.refused);
          log_(Level::warn, "pair " + p.config.measured + "=" + p.config.model + ": " + p.refused + " (refused)");
        }
      }
      if (!p.refused.empty()) continue;
    }
    if (!std::isfinite(v->first)) {
      ++s.counters.nan_skipped;
      continue;
    }
    if (const auto last = p.acc.model_last_ns(); last && st.time_ns <= *last) continue;  // out of order: dropped
    p.acc.add_model(st.time_ns, v->first);
  }
  s.latest_ns = std::max(s.latest_ns, st.time_ns);
  if (s.latest_ns >= s.next_tick_ns) tick(s, false);
}

void MonitorEngine::tick(Session& s, bool final_summary) {
  const std::int64_t period_ns = std::llround(config_.publish_period_s * 1e9);
  if (!final_summary) {
    // The next boundary after the newest sample: a late batch never causes a burst.
    const std::int64_t k = (s.latest_ns - s.catalog.start_ns) / period_ns + 1;
    s.next_tick_ns = s.catalog.start_ns + k * period_ns;
  }
  // Vector sums per point: x, y, z of one point all weighted.
  std::map<std::string, std::vector<const Session::Channel*>> points;
  for (const auto& [id, ch] : s.channels) {
    if (ch.comfort && ch.samples > 0 && ch.setup->axis &&
        (*ch.setup->axis == m::Axis::x || *ch.setup->axis == m::Axis::y || *ch.setup->axis == m::Axis::z)) {
      points[ch.setup->point].push_back(&ch);
    }
  }
  std::map<std::string, double> point_sum;
  for (const auto& [point, chans] : points) {
    bool x = false, y = false, z = false;
    std::vector<double> k, aw;
    for (const auto* ch : chans) {
      x = x || *ch->setup->axis == m::Axis::x;
      y = y || *ch->setup->axis == m::Axis::y;
      z = z || *ch->setup->axis == m::Axis::z;
      k.push_back(ch->setup->k);
      aw.push_back(ch->comfort->metrics().aw);
    }
    if (x && y && z && chans.size() == 3) point_sum[point] = m::vector_sum(k, aw);
  }
  for (const auto& [id, ch] : s.channels) {
    if (!ch.comfort || ch.samples == 0) continue;
    ComfortReport r;
    r.vehicle_id = s.catalog.vehicle_id;
    r.session_id = s.catalog.session_id;
    r.channel = ch.meta.name;
    r.from_ns = ch.first_ns;
    r.to_ns = ch.last_ns;
    r.setup = *ch.setup;
    r.metrics = ch.comfort->metrics();
    if (auto p = point_sum.find(ch.setup->point); p != point_sum.end()) r.vector_sum = p->second;
    r.valid_up_to_hz = ch.comfort->filter().valid_up_to();
    r.weighting_rate_hz = ch.comfort->output_rate();
    r.decimation = ch.comfort->decimation();
    r.nan_skipped = ch.nan_skipped;
    r.gaps = ch.gaps;
    r.final_summary = final_summary;
    comfort_out_.push_back(std::move(r));
    ++s.counters.comfort_reports;
  }
  for (auto& p : s.pairs) {
    if (!p.refused.empty() || p.acc.measured_count() < 2 || p.acc.model_count() < 2) continue;
    try {
      const m::CompareOptions opt{p.config.normaliser};
      // (A twin/state model is live: its states end at the twin's last sensor sample, so
      // measured instants beyond them are left out and counted, not refused.)
      const PairResult res = final_summary ? p.acc.complete(opt, !p.state_signal.empty()) : p.acc.running(opt);
      ValidationReport r;
      r.vehicle_id = s.catalog.vehicle_id;
      r.session_id = s.catalog.session_id;
      r.channel = p.config.measured;
      r.model_signal = p.config.model;
      r.from_ns = res.from_ns;
      r.to_ns = res.to_ns;
      r.metrics = res.metrics;
      r.final_summary = final_summary;
      r.outside_model = res.outside_model;
      validation_out_.push_back(std::move(r));
      ++s.counters.validation_reports;
      p.last_error.clear();
    } catch (const std::invalid_argument& e) {
      if (p.last_error != e.what()) {
        p.last_error = e.what();
        log_(Level::warn, "pair " + p.config.measured + "=" + p.config.model + ": " + e.what());
      }
    }
  }
}

void MonitorEngine::end_session(Session& s, const std::string& reason) {
  const std::size_t comfort_begin = comfort_out_.size();
  const std::size_t validation_begin = validation_out_.size();
  tick(s, true);
  nlohmann::json channels = nlohmann::json::object();
  for (const auto& [id, ch] : s.channels) {
    if (!ch.meta.bywire_role.empty()) continue;
    nlohmann::json j = {{"samples", ch.samples}, {"nan_skipped", ch.nan_skipped}, {"gaps", ch.gaps},
                        {"gap_samples", ch.gap_samples}, {"unit", ch.meta.unit}};
    if (!ch.refused.empty()) j["refused"] = ch.refused;
    channels[ch.meta.name] = j;
  }
  for (std::size_t i = comfort_begin; i < comfort_out_.size(); ++i) {
    const auto& r = comfort_out_[i];
    auto& j = channels[r.channel];
    j["comfort"] = comfort_json(r.metrics, r.setup, r.vector_sum);
    j["comfort"]["from_ns"] = r.from_ns;
    j["comfort"]["to_ns"] = r.to_ns;
    j["comfort"]["valid_up_to_hz"] = r.valid_up_to_hz;
    j["comfort"]["decimation"] = r.decimation;
    j["comfort"]["weighting_rate_hz"] = r.weighting_rate_hz;
  }
  nlohmann::json pairs = nlohmann::json::array();
  for (const auto& p : s.pairs) {
    nlohmann::json j = {{"measured", p.config.measured}, {"model", p.config.model}};
    if (!p.refused.empty()) j["refused"] = p.refused;
    for (std::size_t i = validation_begin; i < validation_out_.size(); ++i) {
      const auto& r = validation_out_[i];
      if (r.channel != p.config.measured || r.model_signal != p.config.model) continue;
      PairResult pr;
      pr.metrics = r.metrics;
      pr.from_ns = r.from_ns;
      pr.to_ns = r.to_ns;
      j["validation"] = validation_json(pr);
      if (r.outside_model > 0) j["validation"]["outside_model_span"] = r.outside_model;
    }
    if (!j.contains("validation") && !j.contains("refused")) {
      j["error"] = p.last_error.empty() ? "no data" : p.last_error;
    }
    pairs.push_back(j);
  }
  const auto& c = s.counters;
  summaries_.push_back({
      {"vehicle_id", s.catalog.vehicle_id},
      {"session_id", s.catalog.session_id},
      {"end_reason", reason},
      {"start_ns", s.catalog.start_ns},
      {"latest_ns", s.latest_ns},
      {"publish_period_s", config_.publish_period_s},
      {"counters",
       {{"batches", c.batches},
        {"samples", c.samples},
        {"nan_skipped", c.nan_skipped},
        {"missing_batches", c.missing_batches},
        {"refused_samples", c.refused_samples},
        {"states", c.states},
        {"comfort_reports", c.comfort_reports},
        {"validation_reports", c.validation_reports}}},
      {"refused", c.refused},
      {"channels", channels},
      {"pairs", pairs},
  });
  // Totals keep what the finished session counted.
  add_counts(totals_, s);
  ++totals_.sessions_finished;
  log_(Level::info, "session '" + s.catalog.session_id + "' of vehicle '" + s.catalog.vehicle_id + "' ended (" +
                        reason + "): final summary of " + std::to_string(comfort_out_.size() - comfort_begin) +
                        " channels and " + std::to_string(validation_out_.size() - validation_begin) + " pairs");
}

void MonitorEngine::add_counts(EngineCounters& t, const Session& s) {
  const auto& c = s.counters;
  t.batches += c.batches;
  t.samples += c.samples;
  t.nan_skipped += c.nan_skipped;
  t.missing_batches += c.missing_batches;
  t.refused_samples += c.refused_samples;
  t.states += c.states;
  t.comfort_reports += c.comfort_reports;
  t.validation_reports += c.validation_reports;
  for (const auto& [id, ch] : s.channels) t.gaps += ch.gaps, t.gap_samples += ch.gap_samples;
  t.refused.insert(t.refused.end(), c.refused.begin(), c.refused.end());
}

void MonitorEngine::finish(const std::string& vehicle_id, const std::string& reason) {
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (vehicle_id.empty() || it->first == vehicle_id) {
      end_session(*it->second, reason);
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
}

void MonitorEngine::finish_idle(std::chrono::steady_clock::time_point now) {
  if (config_.idle_timeout_s <= 0) return;
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (std::chrono::duration<double>(now - it->second->last_data).count() >= config_.idle_timeout_s) {
      end_session(*it->second, "idle for " + std::to_string(config_.idle_timeout_s) + " s");
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
}

std::vector<ComfortReport> MonitorEngine::take_comfort() { return std::exchange(comfort_out_, {}); }
std::vector<ValidationReport> MonitorEngine::take_validation() { return std::exchange(validation_out_, {}); }
std::vector<nlohmann::json> MonitorEngine::take_summaries() { return std::exchange(summaries_, {}); }

EngineCounters MonitorEngine::counters() const {
  EngineCounters t = totals_;
  for (const auto& [v, s] : sessions_) add_counts(t, *s);
  return t;
}

}  // namespace twin::monitor
