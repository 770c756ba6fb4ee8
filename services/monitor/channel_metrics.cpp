#include "services/monitor/channel_metrics.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace twin::monitor {

namespace m = twin::metrics;

namespace {

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

bool contains(const std::string& s, std::string_view word) { return s.find(word) != std::string::npos; }


// JSON number or null.
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

std::optional<m::Location> parse_location(std::string_view name) {
  const std::string s = lower(name);
  if (s.empty()) return std::nullopt;
  if (s == "seat_surface" || s == "seat surface") return m::Location::seat_surface;
  if (s == "seat_back" || s == "seat back") return m::Location::seat_back;
  if (s == "feet") return m::Location::feet;
  if (s == "standing_floor" || s == "standing floor") return m::Location::standing_floor;
  if (s == "recumbent_pelvis" || s == "recumbent pelvis") return m::Location::recumbent_pelvis;
  // Mounting words of a manifest.
  if (contains(s, "backrest") || contains(s, "seat_back") || contains(s, "seatback")) return m::Location::seat_back;
  if (contains(s, "seat")) return m::Location::seat_surface;
  if (contains(s, "floor") || contains(s, "footrest") || contains(s, "deck") || contains(s, "standing")) {
    return m::Location::standing_floor;
  }
  if (contains(s, "feet") || contains(s, "foot")) return m::Location::feet;
  return std::nullopt;
}

std::string location_key(m::Location l) {
  switch (l) {
    case m::Location::seat_surface: return "seat_surface";
    case m::Location::seat_back: return "seat_back";
    case m::Location::feet: return "feet";
    case m::Location::standing_floor: return "standing_floor";
    case m::Location::recumbent_pelvis: return "recumbent_pelvis";
  }
  return "?";
}

m::Assessment parse_assessment(std::string_view name) {
  const std::string s = lower(name);
  if (s == "comfort") return m::Assessment::comfort;
  if (s == "health") return m::Assessment::health;
  if (s == "motion_sickness" || s == "motion sickness") return m::Assessment::motion_sickness;
  throw std::invalid_argument("unknown assessment '" + std::string(name) + "' (comfort, health, motion_sickness)");
}

std::optional<m::Axis> parse_axis(std::string_view name) {
  const std::string s = lower(name);
  if (s == "x") return m::Axis::x;
  if (s == "y") return m::Axis::y;
  if (s == "z") return m::Axis::z;
  if (s == "rx") return m::Axis::rx;
  if (s == "ry") return m::Axis::ry;
  if (s == "rz") return m::Axis::rz;
  return std::nullopt;
}

ComfortSetup choose_comfort_setup(const ChannelMeta& meta, const ComfortOverride& over, double tau_s) {
  ComfortSetup s;
  s.tau_s = tau_s;
  s.lowpass_hz = over.lowpass_hz.value_or(0.0);
  s.assessment = over.assessment ? parse_assessment(*over.assessment) : m::Assessment::comfort;
  const std::string axis_name = over.axis.value_or(meta.axis);
  s.axis = parse_axis(axis_name);
  if (!axis_name.empty() && !s.axis) {
    throw std::invalid_argument("axis '" + axis_name + "' is none of x, y, z, rx, ry, rz");
  }
  const bool rotational = s.axis && (*s.axis == m::Axis::rx || *s.axis == m::Axis::ry || *s.axis == m::Axis::rz);
  const std::string quantity = lower(meta.quantity);
  if (!quantity.empty()) {
    if (rotational ? quantity != "angular_acceleration" : quantity != "acceleration") {
      throw std::invalid_argument("quantity '" + meta.quantity + "' is not " +
                                  (rotational ? "an angular_acceleration" : "an acceleration") +
                                  ": ISO 2631-1 weights accelerations");
    }
  }
  if (!meta.unit.empty() && meta.unit != (rotational ? "rad/s^2" : "m/s^2")) {
    throw std::invalid_argument("unit '" + meta.unit + "' is not " + (rotational ? "rad/s^2" : "m/s^2"));
  }
  if (over.location) {
    s.location = parse_location(*over.location);
    if (!s.location) throw std::invalid_argument("unknown ISO 2631-1 location '" + *over.location + "'");
  } else {
    s.location = parse_location(meta.location);
  }
  s.point = meta.body + "/" + meta.location;

  std::optional<m::AxisWeighting> table_entry;
  if (s.location && s.axis) {
    try {
      for (const auto& e : m::axis_weightings(s.assessment, *s.location)) {
        if (e.axis == *s.axis) table_entry = e;
      }
    } catch (const std::invalid_argument&) {
      // (assessment, location) not tabulated: fall through to the explicit weighting or refuse.
    }
  }
  if (over.weighting) {
    s.weighting = m::parse_weighting(*over.weighting);
    s.k = over.k.value_or(table_entry ? table_entry->k : 1.0);
    s.reason = "configured";
  } else if (table_entry) {
    s.weighting = table_entry->weighting;
    s.k = over.k.value_or(table_entry->k);
    s.reason = "ISO 2631-1 " + m::to_string(s.assessment) + ", " + location_key(*s.location) + ", axis " +
               m::to_string(*s.axis);
  } else if (s.location && s.axis) {
    throw std::invalid_argument("ISO 2631-1 gives no weighting for axis " + m::to_string(*s.axis) + " at " +
                                location_key(*s.location) + " (" + m::to_string(s.assessment) +
                                "); set one in the config");
  } else if (s.axis && !rotational) {
    // Unknown location: the seat-surface / standing convention, k = 1.
    s.weighting = *s.axis == m::Axis::z ? m::Weighting::Wk : m::Weighting::Wd;
    s.k = over.k.value_or(1.0);
    s.reason = "location '" + meta.location + "' not an ISO 2631-1 location: " + m::to_string(s.weighting) +
               " for axis " + m::to_string(*s.axis) + ", k = 1";
  } else if (s.axis) {
    throw std::invalid_argument("rotational axis " + m::to_string(*s.axis) +
                                " needs an ISO location (seat_surface) or a configured weighting");
  } else {
    throw std::invalid_argument("no axis (x, y, z) in the catalog; set axis or weighting in the config");
  }
  return s;
}

m::FirDesign prefilter_design(double fs, double f_pass) {
  return m::design_lowpass_kaiser(fs, f_pass, 1.6 * f_pass, 60.0);
}

std::size_t decimation_factor(double fs) {
  std::size_t M = 1;
  if (!std::isfinite(fs)) return M;
  while (fs / static_cast<double>(2 * M) >= decimated_min_rate_hz) M *= 2;
  return M;
}

ComfortChannel::ComfortChannel(const ComfortSetup& setup, double fs)
    : setup_(setup),
      fs_(fs),
      decimation_(setup.decimate ? decimation_factor(fs) : 1),
      fs_out_(fs / static_cast<double>(decimation_)),
      filter_(setup.weighting, fs_out_, m::BandPolicy::refuse),
      accumulator_(fs_out_, m::ComfortOptions{setup.tau_s, m::RunningRms::linear}) {
  if (decimation_ > 1) decimator_.emplace(fs, decimation_, decimation_pass_hz(fs_out_), 60.0);
  if (setup.lowpass_hz > 0) {
    if (1.6 * setup.lowpass_hz > fs / 2) {
      throw std::invalid_argument("low-pass at " + std::to_string(setup.lowpass_hz) + " Hz needs a stop band (1.6 x) below fs/2 = " +
                                  std::to_string(fs / 2) + " Hz");
    }
    fir_.emplace(prefilter_design(fs, setup.lowpass_hz), 1);
  }
}

void ComfortChannel::add(std::span<const double> x, std::vector<double>* weighted) {
  if (x.empty()) return;
  // The offset is taken out after the FIR stages, on their 1/M as many outputs: the
  // stages start in their steady state for it (reset(offset)), their DC gain is 1 to
  // round-off, so this equals subtracting it from every input up to a constant of order
  // 1e-16 x offset, which the weighting's high-pass removes. Non-finite input is caught
  // by the first stage (on its outputs) or by the weighting, and reported here by index.
  const bool first = setup_.settle_offset && !offset_;
  if (first && !std::isfinite(x.front())) throw std::invalid_argument("sample 0 of the chunk is not finite");
  const double off = first ? x.front() : offset_.value_or(0.0);
  if (first) {
    if (fir_) fir_->reset(off);
    if (decimator_) decimator_->reset(fir_ ? fir_->steady_output(off) : off);
  }
  std::size_t n = x.size();
  double* p = nullptr;
  try {
    if (fir_) {
      if (scratch_.size() < n + 1) scratch_.resize(n + 1);
      n = fir_->process(x.data(), n, scratch_.data());
      p = scratch_.data();
    }
    if (decimator_) {
      if (decimated_.size() < n / decimation_ + 1) decimated_.resize(n / decimation_ + 1);
      n = decimator_->process(p ? p : x.data(), n, decimated_.data());
      p = decimated_.data();
    }
    if (!p) {
      if (scratch_.size() < n) scratch_.resize(n);
      p = scratch_.data();
      for (std::size_t i = 0; i < n; ++i) p[i] = x[i] - off;
    } else if (off != 0.0) {
      for (std::size_t i = 0; i < n; ++i) p[i] -= off;
    }
    if (n > 0) filter_.process(p, p, n);
  } catch (const std::invalid_argument& e) {
    const std::size_t bad = m::first_non_finite(x);
    if (bad < x.size()) throw std::invalid_argument("sample " + std::to_string(bad) + " of the chunk is not finite");
    throw;
  }
  if (first) offset_ = off;
  if (n == 0) return;
  accumulator_.add(p, n);
  if (weighted) weighted->insert(weighted->end(), p, p + n);
}

std::string comfort_band(double av) {
  if (!std::isfinite(av) || av < 0) return "";
  return m::to_string(m::comfort_reaction(av));
}

nlohmann::json comfort_json(const m::ComfortMetrics& c, const ComfortSetup& setup, double vector_sum_value) {
  const double kaw = setup.k * c.aw;
  return {
      {"weighting", m::to_string(setup.weighting)},
      {"assessment", m::to_string(setup.assessment)},
      {"location", setup.location ? nlohmann::json(location_key(*setup.location)) : nlohmann::json(nullptr)},
      {"axis", setup.axis ? nlohmann::json(m::to_string(*setup.axis)) : nlohmann::json(nullptr)},
      {"axis_factor", setup.k},
      {"weighting_choice", setup.reason},
      {"settle_offset", setup.settle_offset},
      {"decimate", setup.decimate},
      {"samples", c.samples},
      {"duration_s", c.duration_s},
      {"a_w", c.aw},
      {"k_a_w", kaw},
      {"running_rms", {{"tau_s", setup.tau_s},
                       {"last_linear", c.running_linear},
                       {"last_exponential", c.running_exponential},
                       {"max_linear", c.mtvv_linear},
                       {"max_exponential", c.mtvv_exponential}}},
      {"mtvv", c.mtvv},
      {"vdv", c.vdv},
      {"msdv", c.msdv},
      {"peak", c.peak},
      {"crest_factor", c.crest_factor},
      {"mtvv_ratio", c.mtvv_ratio},
      {"vdv_ratio", c.vdv_ratio},
      {"crest_above_9", c.crest_above_9},
      {"mtvv_ratio_above_1_5", c.mtvv_ratio_above_1_5},
      {"vdv_ratio_above_1_75", c.vdv_ratio_above_1_75},
      {"additional_methods_apply", c.additional_methods_apply},
      {"vector_sum", num(vector_sum_value)},
      {"comfort_band", comfort_band(std::isfinite(vector_sum_value) ? vector_sum_value : kaw)},
  };
}

// ---- validation ----

PairAccumulator::PairAccumulator(std::optional<std::int64_t> from_ns, std::optional<std::int64_t> to_ns,
                                 bool keep_series)
    : from_ns_(from_ns), to_ns_(to_ns), keep_(keep_series) {}

std::optional<std::int64_t> PairAccumulator::model_last_ns() const {
  if (model_.empty()) return std::nullopt;
  return model_.back().t_ns;
}

// Interpolation exactly as resample_linear on the whole model series: t at or before
// the first model instant takes its value, at or after the last the last value, else
// v[j-1] + w (v[j] - v[j-1]) on the bracketing pair (j: first model instant > t), w from
// the times relative to the first measured sample. A sample consumed when it equals the
// newest model instant takes that value; with the later model samples known it would be
// v[j-1] + 0 (v[j] - v[j-1]), the same double.
void PairAccumulator::consume(const Sample& s) {
  const double t = rel(s.t_ns);
  double c;
  if (s.t_ns == model_first_ns_ || t <= rel(model_first_ns_)) {
    c = model_first_v_;
  } else if (t >= rel(model_.back().t_ns)) {
    c = model_.back().v;
  } else {
    auto it = std::upper_bound(model_.begin(), model_.end(), t,
                               [&](double x, const Sample& q) { return x < rel(q.t_ns); });
    if (it == model_.begin()) ++it;  // cannot happen for non-decreasing measured instants
    const Sample& a = *(it - 1);
    const Sample& b = *it;
    const double ta = rel(a.t_ns), tb = rel(b.t_ns);
    const double w = (t - ta) / (tb - ta);
    c = a.v + w * (b.v - a.v);
  }
  acc_.add(s.v, c);
  if (!any_) lo_ns_ = s.t_ns, any_ = true;
  lo_ns_ = std::min(lo_ns_, s.t_ns);
  hi_ns_ = std::max(hi_ns_, s.t_ns);
  if (keep_) t_s_.push_back(t), mv_.push_back(s.v), cv_.push_back(c);
  // Model samples before the bracket of this instant are never needed again (measured
  // instants do not go back).
  while (model_.size() >= 2 && model_[1].t_ns <= s.t_ns) model_.pop_front();
}

void PairAccumulator::add_measured(std::int64_t t_ns, double v) {
  if (!have_reference_) reference_ns_ = t_ns, have_reference_ = true;
  const std::size_t index = measured_count_++;
  if ((from_ns_ && t_ns < *from_ns_) || (to_ns_ && t_ns > *to_ns_)) return;
  latest_measured_ns_ = t_ns;
  const Sample s{t_ns, v, index};
  if (model_count_ == 0) {
    pending_.push_back(s);
  } else if (t_ns < model_first_ns_ && rel(t_ns) < rel(model_first_ns_)) {
    before_.push_back(s);
  } else if (pending_.empty() && t_ns <= model_.back().t_ns) {
    consume(s);
  } else {
    pending_.push_back(s);
  }
}

void PairAccumulator::add_model(std::int64_t t_ns, double v) {
  if (model_count_ > 0 && t_ns <= model_.back().t_ns) {
    ++model_dropped_;
    return;
  }
  if (model_count_ == 0) model_first_ns_ = t_ns, model_first_v_ = v;
  ++model_count_;
  model_.push_back({t_ns, v, 0});
  if (!have_reference_) {
    // No measured sample yet: nothing to interpolate, keep only what a later measured
    // instant may need (all of it: they may come from before this model sample).
    return;
  }
  while (!pending_.empty() && pending_.front().t_ns <= t_ns) {
    const Sample s = pending_.front();
    pending_.pop_front();
    if (s.t_ns < model_first_ns_ && rel(s.t_ns) < rel(model_first_ns_)) {
      before_.push_back(s);
    } else {
      consume(s);
    }
  }
  // Nothing pending: model samples before the newest measured instant's bracket go.
  if (pending_.empty()) {
    while (model_.size() >= 2 && model_[1].t_ns <= latest_measured_ns_) model_.pop_front();
  }
}

PairResult PairAccumulator::result(const m::ValidationAccumulator& acc, std::int64_t lo, std::int64_t hi, bool any,
                                   const m::CompareOptions& options, std::vector<double> t_s, std::vector<double> mv,
                                   std::vector<double> cv) const {
  if (!any || acc.samples() < 2) throw std::invalid_argument("fewer than 2 measured samples in the compared span");
  PairResult r;
  r.reference_ns = reference_ns_;
  r.from_ns = lo;
  r.to_ns = hi;
  r.metrics = acc.metrics(options);
  r.t_s = std::move(t_s);
  r.measured = std::move(mv);
  r.model = std::move(cv);
  return r;
}

PairResult PairAccumulator::running(const m::CompareOptions& options) const {
  if (measured_count_ < 2) throw std::invalid_argument("measured series has fewer than 2 samples");
  if (model_count_ < 2) throw std::invalid_argument("model series has fewer than 2 samples");
  if (model_dropped_ > 0) {
    throw std::invalid_argument("model time is not strictly increasing (" + std::to_string(model_dropped_) +
                                " samples at or before their predecessor)");
  }
  return result(acc_, lo_ns_, hi_ns_, any_, options, t_s_, mv_, cv_);
}

PairResult PairAccumulator::complete(const m::CompareOptions& options, bool clip_to_model) const {
  if (measured_count_ < 2) throw std::invalid_argument("measured series has fewer than 2 samples");
  if (model_count_ < 2) throw std::invalid_argument("model series has fewer than 2 samples");
  if (model_dropped_ > 0) {
    throw std::invalid_argument("model time is not strictly increasing (" + std::to_string(model_dropped_) +
                                " samples at or before their predecessor)");
  }
  // One mean model step, as compare_series: the end values are held that far.
  const double t0 = rel(model_first_ns_), t1 = rel(model_.back().t_ns);
  const double tol = (t1 - t0) / static_cast<double>(model_count_ - 1);
  m::ValidationAccumulator acc = acc_;
  std::int64_t lo = lo_ns_, hi = hi_ns_;
  bool any = any_;
  std::vector<double> bt, bm, bc, at, am, ac;
  const auto take = [&](const Sample& s, double c, std::vector<double>& tv, std::vector<double>& mvv,
                        std::vector<double>& cvv) {
    acc.add(s.v, c);
    if (!any) lo = hi = s.t_ns, any = true;
    lo = std::min(lo, s.t_ns);
    hi = std::max(hi, s.t_ns);
    if (keep_) tv.push_back(rel(s.t_ns)), mvv.push_back(s.v), cvv.push_back(c);
  };
  const auto refuse = [&](const Sample& s, double gap) {
    throw std::invalid_argument("model does not cover the measured span: measured index " + std::to_string(s.index) +
                                " at " + std::to_string(rel(s.t_ns)) + " s lies " + std::to_string(gap) +
                                " s outside the model span [" + std::to_string(t0) + ", " + std::to_string(t1) +
                                "], beyond one mean model step " + std::to_string(tol) + " s");
  };
  std::size_t outside = 0;
  for (const auto& s : before_) {
    const double t = rel(s.t_ns);
    if (t < t0 - tol) {
      if (!clip_to_model) refuse(s, t0 - t);
      ++outside;
      continue;
    }
    take(s, model_first_v_, bt, bm, bc);
  }
  for (const auto& s : pending_) {
    const double t = rel(s.t_ns);
    if (t > t1 + tol) {
      if (!clip_to_model) refuse(s, t - t1);
      ++outside;
      continue;
    }
    take(s, model_.back().v, at, am, ac);
  }
  std::vector<double> t_s, mv, cv;
  if (keep_) {
    t_s = bt, mv = bm, cv = bc;
    t_s.insert(t_s.end(), t_s_.begin(), t_s_.end());
    mv.insert(mv.end(), mv_.begin(), mv_.end());
    cv.insert(cv.end(), cv_.begin(), cv_.end());
    t_s.insert(t_s.end(), at.begin(), at.end());
    mv.insert(mv.end(), am.begin(), am.end());
    cv.insert(cv.end(), ac.begin(), ac.end());
  }
  PairResult r = result(acc, lo, hi, any, options, std::move(t_s), std::move(mv), std::move(cv));
  r.outside_model = outside;
  return r;
}

PairResult compare_series(const TimedSeries& measured, const TimedSeries& model, std::optional<std::int64_t> from_ns,
                          std::optional<std::int64_t> to_ns, bool complete, const m::CompareOptions& options) {
  if (measured.t_ns.size() < 2) throw std::invalid_argument("measured series has fewer than 2 samples");
  if (model.t_ns.size() < 2) throw std::invalid_argument("model series has fewer than 2 samples");
  PairAccumulator acc(from_ns, to_ns, /*keep_series=*/true);
  for (std::size_t i = 0; i < measured.t_ns.size(); ++i) acc.add_measured(measured.t_ns[i], measured.v[i]);
  for (std::size_t i = 0; i < model.t_ns.size(); ++i) acc.add_model(model.t_ns[i], model.v[i]);
  return complete ? acc.complete(options) : acc.running(options);
}

nlohmann::json validation_json(const PairResult& r) {
  const auto& v = r.metrics;
  return {
      {"samples", v.samples},
      {"from_ns", r.from_ns},
      {"to_ns", r.to_ns},
      {"span_s", static_cast<double>(r.to_ns - r.from_ns) * 1e-9},
      {"mean_error", num(v.mean_error)},
      {"max_abs_error", num(v.max_abs_error)},
      {"rmse", num(v.rmse)},
      {"nrmse", num(v.nrmse)},
      {"nrmse_normaliser", m::to_string(v.normaliser)},
      {"nrmse_normaliser_value", num(v.normaliser_value)},
      {"theil_u", num(v.theil_u)},
      {"theil_um", num(v.theil_um)},
      {"theil_us", num(v.theil_us)},
      {"theil_uc", num(v.theil_uc)},
      {"sprague_geers_m", num(v.sg_magnitude)},
      {"sprague_geers_p", num(v.sg_phase)},
      {"sprague_geers_c", num(v.sg_combined)},
      {"russell_rm", num(v.russell_magnitude)},
      {"russell_rp", num(v.russell_phase)},
      {"russell_rc", num(v.russell_comprehensive)},
      {"correlation", num(v.pearson_r)},
      {"undefined", v.undefined},
  };
}

std::string unit_mismatch(const ChannelMeta& measured, const ChannelMeta& model, bool convert) {
  const auto who = [](const ChannelMeta& c) { return "'" + c.name + "' (" + c.provenance + ")"; };
  if (!measured.unit.empty() && !model.unit.empty() && measured.unit != model.unit) {
    return "measured " + who(measured) + " is in " + measured.unit + " (SI), model " + who(model) + " in " + model.unit +
           ": different quantities cannot be compared";
  }
  if (!measured.quantity.empty() && !model.quantity.empty() && lower(measured.quantity) != lower(model.quantity)) {
    return "measured " + who(measured) + " is a " + measured.quantity + ", model " + who(model) + " a " + model.quantity;
  }
  const std::string mu = measured.source_unit.empty() ? measured.unit : measured.source_unit;
  const std::string cu = model.source_unit.empty() ? model.unit : model.source_unit;
  if (!convert && !mu.empty() && !cu.empty() && mu != cu) {
    return "measured " + who(measured) + " is declared in " + mu + ", model " + who(model) + " in " + cu +
           ": declare the same unit, or pass --convert-units to compare both in SI (" + measured.unit + ")";
  }
  return "";
}

}  // namespace twin::monitor
