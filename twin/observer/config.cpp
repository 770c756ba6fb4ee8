#include "twin/observer/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "twin/models/model_file.hpp"

namespace twin::observer {

namespace {

struct Reader {
  std::string source;
  [[noreturn]] void fail(const YAML::Node& n, const std::string& what) const {
    const int line = n.Mark().line >= 0 ? n.Mark().line + 1 : 1;
    throw std::invalid_argument(source + ":" + std::to_string(line) + ": " + what);
  }
  void keys(const YAML::Node& map, const std::set<std::string>& allowed, const std::string& where) const {
    if (!map.IsMap()) fail(map, where + " must be a mapping");
    for (const auto& kv : map) {
      const std::string k = kv.first.as<std::string>();
      if (!allowed.count(k)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(kv.first, "unknown key '" + k + "' in " + where + " (allowed: " + list + ")");
      }
    }
  }
  double number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, "field '" + key + "': expected a number");
    double v = 0.0;
    std::string err;
    if (!models::evaluate_number(n.as<std::string>(), v, err)) fail(n, "field '" + key + "': " + err);
    return v;
  }
  std::string text(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, "field '" + key + "': expected a name");
    return n.as<std::string>();
  }
  bool flag(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, "field '" + key + "': expected true or false");
    const std::string s = n.as<std::string>();
    if (s == "true") return true;
    if (s == "false") return false;
    fail(n, "field '" + key + "': expected true or false, got '" + s + "'");
  }
};

}  // namespace

ObserverConfig parse_observer_config(const std::string& yaml_text, const std::string& source_name) {
  Reader r{source_name};
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(source_name + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg);
  }
  ObserverConfig c;
  c.source = source_name;
  r.keys(root, {"format", "description", "filter", "initial_sigma", "sensors", "truth", "inputs", "chassis", "outputs", "model_changes"},
         "the observer file");
  if (!root["format"] || root["format"].as<std::string>() != kObserverFormat)
    r.fail(root["format"] ? root["format"] : root, std::string("field 'format': expected ") + kObserverFormat);
  if (const auto f = root["filter"]) {
    r.keys(f, {"kind", "dt", "acceleration_psd", "gate", "gate_probability", "force_estimation", "force_psd", "transition", "transition_interval", "independent", "formulation",
                "step_tolerance", "settle"},
           "'filter'");
    if (f["kind"]) {
      try {
        c.kind = parse_filter_kind(r.text(f["kind"], "kind"));
      } catch (const std::invalid_argument& e) {
        r.fail(f["kind"], std::string("field 'kind': ") + e.what());
      }
    }
    if (f["dt"]) c.dt = r.number(f["dt"], "dt");
    if (const auto a = f["acceleration_psd"]) {
      // A number, or {default: q, <coordinate>: q, ...}.
      if (a.IsMap()) {
        for (const auto& kv : a) {
          const std::string k = kv.first.as<std::string>();
          const double q = r.number(kv.second, "acceleration_psd." + k);
          if (!(q >= 0.0)) r.fail(kv.second, "field 'acceleration_psd." + k + "': must be >= 0");
          if (k == "default")
            c.acceleration_psd = q;
          else
            c.acceleration_psd_of[k] = q;
        }
      } else {
        c.acceleration_psd = r.number(a, "acceleration_psd");
      }
    }
    if (f["gate"] && f["gate_probability"]) r.fail(f["gate"], "give 'gate' or 'gate_probability', not both");
    if (f["gate"]) c.gate = r.number(f["gate"], "gate");
    if (f["gate_probability"]) {
      const double p = r.number(f["gate_probability"], "gate_probability");
      if (!(p > 0.0 && p < 1.0)) r.fail(f["gate_probability"], "field 'gate_probability': must lie in (0, 1)");
      c.gate = chi_square_quantile(p, 1);
    }
    if (f["force_estimation"]) c.force_estimation = r.flag(f["force_estimation"], "force_estimation");
    if (f["force_psd"]) c.force_psd = r.number(f["force_psd"], "force_psd");
    if (const auto ind = f["independent"]) {
      if (!ind.IsSequence() || ind.size() == 0) r.fail(ind, "field 'independent': expected a list of coordinate names");
      for (const auto& item : ind) c.independent.push_back(r.text(item, "independent"));
    }
    if (f["formulation"]) {
      const std::string t = r.text(f["formulation"], "formulation");
      if (t == "matrixr" || t == "matrix_r")
        c.formulation = mbs::Formulation::matrix_r;
      else if (t == "penalty")
        c.formulation = mbs::Formulation::penalty;
      else
        r.fail(f["formulation"], "field 'formulation': expected matrixr (independent coordinates) or penalty (dependent coordinates, UKF and SSUKF), got '" + t + "'");
    }
    if (f["transition_interval"]) {
      c.transition_interval = r.number(f["transition_interval"], "transition_interval");
      if (!(c.transition_interval >= 0.0)) r.fail(f["transition_interval"], "field 'transition_interval': must be >= 0 s (0: every step)");
    }
    if (f["settle"]) {
      c.settle = r.number(f["settle"], "settle");
      if (!(c.settle >= 0.0) || !std::isfinite(c.settle)) r.fail(f["settle"], "field 'settle': must be >= 0 s (the model's run before the filter starts)");
    }
    if (const auto st = f["step_tolerance"]) {
      r.keys(st, {"position", "acceleration"}, "'filter.step_tolerance'");
      if (st["position"]) c.step_tolerance = r.number(st["position"], "step_tolerance.position");
      if (st["acceleration"]) c.step_acceleration_tolerance = r.number(st["acceleration"], "step_tolerance.acceleration");
      if (!(c.step_tolerance > 0.0 && c.step_acceleration_tolerance > 0.0))
        r.fail(st, "field 'step_tolerance': position and acceleration must be positive");
    }
    if (f["transition"]) {
      const std::string t = r.text(f["transition"], "transition");
      if (t == "constant_velocity")
        c.transition = FilterOptions::Transition::constant_velocity;
      else if (t == "tangent")
        c.transition = FilterOptions::Transition::tangent;
      else
        r.fail(f["transition"], "field 'transition': expected constant_velocity or tangent, got '" + t + "'");
    }
    if (!(c.dt >= 0.0)) r.fail(f["dt"], "field 'dt': must be positive");
    if (!(c.acceleration_psd >= 0.0)) r.fail(f["acceleration_psd"], "field 'acceleration_psd': must be >= 0");
    if (!(c.gate >= 0.0)) r.fail(f, "field 'gate': must be >= 0");
    if (!(c.force_psd > 0.0)) r.fail(f["force_psd"], "field 'force_psd': must be positive");
  }
  if (const auto s = root["initial_sigma"]) {
    r.keys(s, {"position", "velocity", "acceleration"}, "'initial_sigma'");
    if (s["position"]) c.sigma_position = r.number(s["position"], "position");
    if (s["velocity"]) c.sigma_velocity = r.number(s["velocity"], "velocity");
    if (s["acceleration"]) c.sigma_acceleration = r.number(s["acceleration"], "acceleration");
    if (!(c.sigma_position > 0.0 && c.sigma_velocity > 0.0 && c.sigma_acceleration > 0.0))
      r.fail(s, "'initial_sigma': every standard deviation must be positive");
  }
  const auto sensors = root["sensors"];
  if (!sensors || !sensors.IsMap() || sensors.size() == 0) r.fail(sensors ? sensors : root, "'sensors': a mapping of at least one sensor is required");
  std::set<std::string> channels;
  for (const auto& kv : sensors) {
    const std::string name = kv.first.as<std::string>();
    const YAML::Node& n = kv.second;
    r.keys(n, {"channel", "kind", "coordinate", "body", "at", "axis", "sigma", "model_sigma", "rate", "gravity", "relative_to", "to", "site", "direction", "coordinates", "radius"}, "sensor '" + name + "'");
    ObserverSensor os;
    os.spec.name = name;
    if (!n["channel"]) r.fail(n, "sensor '" + name + "': missing key 'channel' (the session channel it reads)");
    os.channel = r.text(n["channel"], "channel");
    if (!channels.insert(os.channel).second) r.fail(n["channel"], "sensor '" + name + "': channel '" + os.channel + "' is read by another sensor");
    if (!n["kind"]) r.fail(n, "sensor '" + name + "': missing key 'kind' (encoder, gyroscope, accelerometer, position, wheel_speed, distance or odometer)");
    try {
      os.spec.kind = parse_sensor_kind(r.text(n["kind"], "kind"));
    } catch (const std::invalid_argument& e) {
      r.fail(n["kind"], "sensor '" + name + "': " + e.what());
    }
    if (n["coordinate"]) os.spec.coordinate = r.text(n["coordinate"], "coordinate");
    if (const auto cs = n["coordinates"]) {
      if (!cs.IsSequence() || cs.size() == 0) r.fail(cs, "sensor '" + name + "': field 'coordinates': expected a list of coordinate names");
      for (const auto& c : cs) os.spec.coordinates.push_back(r.text(c, "coordinates"));
    }
    if (n["radius"]) os.spec.radius = r.number(n["radius"], "radius");
    if (n["body"]) os.spec.body = r.text(n["body"], "body");
    if (n["relative_to"]) os.spec.relative_to = r.text(n["relative_to"], "relative_to");
    auto vec = [&](const YAML::Node& v, const char* key) {
      if (!v.IsSequence() || v.size() < 1 || v.size() > 3) r.fail(v, "sensor '" + name + "': field '" + key + "': expected [x, y] or [x, y, z]");
      mbs::Vec3 out = mbs::Vec3::Zero();
      for (size_t k = 0; k < v.size(); ++k) out[static_cast<Eigen::Index>(k)] = r.number(v[k], key);
      return out;
    };
    if (n["at"]) os.spec.at = vec(n["at"], "at");
    if (n["gravity"]) os.spec.gravity = vec(n["gravity"], "gravity");
    if (n["to"]) os.spec.to = vec(n["to"], "to");
    if (n["site"] && n["at"]) r.fail(n["site"], "sensor '" + name + "': give 'site' (reference world coordinates) or 'at' (body coordinates), not both");
    if (n["direction"] && n["axis"]) r.fail(n["direction"], "sensor '" + name + "': give 'direction' or 'axis', not both");
    if (n["site"]) os.spec.site = vec(n["site"], "site");
    if (n["direction"]) os.spec.direction = vec(n["direction"], "direction");
    if (n["axis"]) os.spec.axis = static_cast<int>(r.number(n["axis"], "axis"));
    if (!n["sigma"]) r.fail(n, "sensor '" + name + "': missing key 'sigma' (standard deviation of its noise, SI units)");
    os.spec.sigma = r.number(n["sigma"], "sigma");
    if (n["model_sigma"]) os.spec.model_sigma = r.number(n["model_sigma"], "model_sigma");
    if (n["rate"]) os.spec.rate = r.number(n["rate"], "rate");
    c.sensors.push_back(os);
  }
  if (const auto t = root["truth"]) {
    if (!t.IsMap()) r.fail(t, "'truth' must map coordinates to {position: CHANNEL, velocity: CHANNEL}");
    for (const auto& kv : t) {
      TruthChannels tc;
      tc.coordinate = kv.first.as<std::string>();
      r.keys(kv.second, {"position", "velocity"}, "truth of '" + tc.coordinate + "'");
      if (kv.second["position"]) tc.position = r.text(kv.second["position"], "position");
      if (kv.second["velocity"]) tc.velocity = r.text(kv.second["velocity"], "velocity");
      c.truth.push_back(tc);
    }
  }
  if (const auto in = root["inputs"]) {
    if (!in.IsMap()) r.fail(in, "'inputs' must map model inputs to {channel: CHANNEL}");
    for (const auto& kv : in) {
      InputChannel ic;
      ic.input = kv.first.as<std::string>();
      r.keys(kv.second, {"channel"}, "input '" + ic.input + "'");
      if (!kv.second["channel"]) r.fail(kv.second, "input '" + ic.input + "': missing key 'channel' (the session channel that drives it)");
      ic.channel = r.text(kv.second["channel"], "channel");
      c.inputs.push_back(ic);
    }
  }
  if (root["chassis"]) c.chassis = r.text(root["chassis"], "chassis");
  if (const auto out = root["outputs"]) {
    r.keys(out, {"std_rate", "select", "state_rate"}, "'outputs'");
    if (const auto sel = out["select"]) {
      if (!sel.IsSequence()) r.fail(sel, "field 'select': expected a list of output names or patterns (tire_*.Fz, spring_*, forward_velocity)");
      for (const auto& item : sel) c.output_select.push_back(r.text(item, "select"));
    }
    const auto rate = [&](const char* key, const char* zero, double& value) {
      if (!out[key]) return;
      value = r.number(out[key], key);
      if (!(value >= 0.0) || !std::isfinite(value))
        r.fail(out[key], std::string("field '") + key + "': must be >= 0 Hz (0: " + zero + ")");
    };
    rate("std_rate", "at every state", c.output_std_rate);
    rate("state_rate", "at every update", c.state_rate);
  }
  if (const auto mc = root["model_changes"]) {
    if (!mc.IsSequence()) r.fail(mc, "'model_changes': expected a list of PATH=VALUE (as twinctl --set takes them)");
    for (const auto& item : mc) {
      const std::string change = r.text(item, "model_changes");
      if (change.find('=') == std::string::npos) r.fail(item, "'model_changes': '" + change + "' is not PATH=VALUE");
      c.model_changes.push_back(change);
    }
  }
  return c;
}

FilterOptions filter_options(const ObserverConfig& c, const mbs::Model& m) {
  FilterOptions fo;
  fo.integrator = mbs::options_from(m.solver);
  fo.integrator.formulation = c.formulation;
  fo.dt = c.dt > 0.0 ? c.dt : m.solver.dt;
  fo.acceleration_psd = c.acceleration_psd;
  fo.acceleration_psd_of = c.acceleration_psd_of;
  fo.gate = c.gate;
  fo.force_estimation = c.force_estimation;
  fo.force_psd = c.force_psd;
  fo.transition = c.transition;
  fo.transition_interval = c.transition_interval;
  fo.step_tolerance = c.step_tolerance;
  fo.step_acceleration_tolerance = c.step_acceleration_tolerance;
  return fo;
}

std::vector<std::string> model_overrides(const ObserverConfig& c) {
  std::vector<std::string> out = c.model_changes;
  if (c.independent.empty()) return out;
  std::string list;
  for (const auto& name : c.independent) list += (list.empty() ? "" : ", ") + name;
  out.push_back("solver.independent=[" + list + "]");
  return out;
}

std::vector<std::string> input_channels(const ObserverConfig& c, const mbs::Model& m) {
  std::vector<std::string> out;
  for (const auto& in : m.inputs) {
    std::string ch = "bywire." + in.name;
    for (const auto& ic : c.inputs)
      if (ic.input == in.name) ch = ic.channel;
    out.push_back(ch);
  }
  return out;
}

std::vector<SensorSpec> sensor_specs(const ObserverConfig& c) {
  std::vector<SensorSpec> out;
  for (const auto& s : c.sensors) out.push_back(s.spec);
  return out;
}

ObserverConfig load_observer_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot read the observer file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_observer_config(ss.str(), path);
}

}  // namespace twin::observer
