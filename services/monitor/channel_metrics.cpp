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

ComfortChannel::ComfortChannel(const ComfortSetup& setup, double fs)
    : setup_(setup),
      fs_(fs),
      filter_(setup.weighting, fs, m::BandPolicy::refuse),
      accumulator_(fs, m::ComfortOptions{setup.tau_s, m::RunningRms::linear}) {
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
  const std::size_t bad = m::first_non_finite(x);
  if (bad < x.size()) throw std::invalid_argument("sample " + std::to_string(bad) + " of the chunk is not finite");
  if (setup_.settle_offset && !offset_) offset_ = x.front();
  const double off = offset_.value_or(0.0);
  std::size_t n = x.size();
  if (fir_) {
    shifted_.resize(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) shifted_[i] = x[i] - off;
    scratch_.resize(x.size() + 1);
    n = fir_->process(shifted_.data(), x.size(), scratch_.data());
  } else {
    scratch_.resize(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) scratch_[i] = x[i] - off;
  }
  filter_.process(scratch_.data(), scratch_.data(), n);
  accumulator_.add(scratch_.data(), n);
  if (weighted) weighted->insert(weighted->end(), scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(n));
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

PairResult compare_series(const TimedSeries& measured, const TimedSeries& model, std::optional<std::int64_t> from_ns,
                          std::optional<std::int64_t> to_ns, bool complete, const m::CompareOptions& options) {
  if (measured.t_ns.size() < 2) throw std::invalid_argument("measured series has fewer than 2 samples");
  if (model.t_ns.size() < 2) throw std::invalid_argument("model series has fewer than 2 samples");
  PairResult r;
  r.reference_ns = measured.t_ns.front();
  const auto rel = [&](std::int64_t t) { return static_cast<double>(t - r.reference_ns) * 1e-9; };
  std::vector<double> tm(model.t_ns.size());
  for (std::size_t i = 0; i < tm.size(); ++i) tm[i] = rel(model.t_ns[i]);
  const double model_step = (tm.back() - tm.front()) / static_cast<double>(tm.size() - 1);
  std::int64_t lo = from_ns.value_or(std::numeric_limits<std::int64_t>::min());
  std::int64_t hi = to_ns.value_or(std::numeric_limits<std::int64_t>::max());
  if (!complete) {
    lo = std::max(lo, model.t_ns.front());
    hi = std::min(hi, model.t_ns.back());
  }
  const auto b = std::lower_bound(measured.t_ns.begin(), measured.t_ns.end(), lo) - measured.t_ns.begin();
  const auto e = std::upper_bound(measured.t_ns.begin(), measured.t_ns.end(), hi) - measured.t_ns.begin();
  if (e - b < 2) throw std::invalid_argument("fewer than 2 measured samples in the compared span");
  r.t_s.reserve(static_cast<std::size_t>(e - b));
  for (auto i = b; i < e; ++i) r.t_s.push_back(rel(measured.t_ns[static_cast<std::size_t>(i)]));
  r.measured.assign(measured.v.begin() + b, measured.v.begin() + e);
  try {
    r.model = m::resample_linear(tm, model.v, r.t_s, complete ? model_step : 0.0);
  } catch (const std::invalid_argument& ex) {
    throw std::invalid_argument(std::string("model does not cover the measured span (measured index offset ") +
                                std::to_string(b) + "): " + ex.what());
  }
  r.from_ns = measured.t_ns[static_cast<std::size_t>(b)];
  r.to_ns = measured.t_ns[static_cast<std::size_t>(e - 1)];
  r.metrics = m::compare(r.measured, r.model, options);
  return r;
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
