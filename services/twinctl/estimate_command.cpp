#include "services/twinctl/estimate_command.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "ingest/manifest.hpp"
#include "ingest/session.hpp"
#include "services/observer/estimate_csv.hpp"
#include "services/observer/twin_engine.hpp"
#include "services/twinctl/command_output.hpp"
#include "ingest/units.hpp"
#include "twin/models/input_table.hpp"
#include "twin/models/model_file.hpp"
#include "twin/observer/state_outputs.hpp"
#include "twin/observer/config.hpp"
#include "twin/observer/scenario.hpp"

namespace twin::services {

namespace {

struct EstimateOptions {
  std::string model, session, observer, out, summary_json, filter;
  std::vector<std::string> overrides;
  bool force_estimation = false, quiet = false;
};

struct SessionOptions {
  std::string model, observer, out, inputs;
  std::vector<std::string> overrides;
  double duration = 0.0, dt = 0.0, process_psd = 0.0;
  int every = 1;
  unsigned long long seed = 1;
};

std::string quantity_of(observer::SensorKind k) {
  switch (k) {
    case observer::SensorKind::encoder: return "angle";
    case observer::SensorKind::gyroscope: return "angular_velocity";
    case observer::SensorKind::accelerometer: return "acceleration";
    case observer::SensorKind::position: return "position";
    case observer::SensorKind::wheel_speed: return "angular_velocity";
    case observer::SensorKind::distance: return "position";
    case observer::SensorKind::odometer: return "velocity";
  }
  return "?";
}

std::string unit_of_coordinate(const mbs::Model& m, int c, bool rate) {
  const bool angle = m.coords[static_cast<size_t>(c)].kind == mbs::CoordinateKind::angle;
  if (rate) return angle ? "rad/s" : "m/s";
  return angle ? "rad" : "m";
}

std::string quantity_of_coordinate(const mbs::Model& m, int c, bool rate) {
  const bool angle = m.coords[static_cast<size_t>(c)].kind == mbs::CoordinateKind::angle;
  if (rate) return angle ? "angular_velocity" : "velocity";
  return angle ? "angle" : "position";
}

// The session channel of the truth of output k: truth.chassis.forward_velocity,
// truth.out.tire_fl.Fz (its CSV column with the colon a dot).
std::string truth_channel(const observer::StateOutputs& outputs, std::size_t k) {
  std::string n = "truth." + outputs.csv_names()[k];
  n[n.find(':')] = '.';
  return n;
}

// twinctl observer-session
int run_observer_session(const SessionOptions& o) {
  namespace fs = std::filesystem;
  const observer::ObserverConfig cfg = observer::load_observer_config(o.observer);
  auto model = load_filter_model(o.model, o.overrides, cfg);
  std::vector<observer::SensorSpec> specs;
  for (const auto& s : cfg.sensors) specs.push_back(s.spec);
  const double dt = o.dt > 0.0 ? o.dt : (cfg.dt > 0.0 ? cfg.dt : model->solver.dt);
  observer::ProcessNoise pn;
  pn.acceleration_psd = o.process_psd;
  models::InputTable inputs;
  if (!o.inputs.empty()) {
    inputs = models::InputTable::load_csv(o.inputs, *model);
  } else if (!model->inputs.empty()) {
    throw std::invalid_argument(model->where() + " has inputs: give their values with --inputs FILE.csv (as twinctl simulate takes them)");
  }
  observer::InputFunction input_fn;
  if (!inputs.empty()) input_fn = [&inputs](double t, mbs::Data& d) { inputs.evaluate(t, d); };
  const observer::StateOutputs outputs(*model, cfg.chassis);
  // The truth of each output whose unit a session names (not unit-vector rates, 1/s).
  std::vector<std::size_t> truth_outputs;
  for (std::size_t k = 0; k < outputs.size(); ++k)
    if (ingest::find_unit(outputs.units()[k])) truth_outputs.push_back(k);
  const auto truth_name = [&outputs](std::size_t k) { return truth_channel(outputs, k); };
  const observer::TruthRun tr = observer::simulate_truth(model, specs, observer::filter_options(cfg, *model).integrator, dt, o.duration, o.every, o.seed, pn, input_fn);
  fs::create_directories(o.out);
  const std::vector<std::string> in_channels = observer::input_channels(cfg, *model);
  if (!inputs.empty()) {
    // The by-wire commands as a vehicle sends them, at 100 Hz (and at each row of the inputs
    // file, so that they interpolate to the truth's inputs exactly), over the session: a
    // live twin interpolating them needs the next command within its reorder window.
    std::ofstream f(fs::path(o.out) / "bywire.csv");
    f << "t";
    for (const auto& c : in_channels) f << "," << c;
    f << "\n";
    std::vector<double> times;
    for (long k = 0; k * 0.01 <= o.duration + 1e-9; ++k) times.push_back(0.01 * static_cast<double>(k));
    for (double t : inputs.times())
      if (t <= o.duration) times.push_back(t);
    std::sort(times.begin(), times.end());
    times.erase(std::unique(times.begin(), times.end(), [](double a, double b) { return std::abs(a - b) < 1e-9; }), times.end());
    char buf[64];
    mbs::Data at(*model);
    for (double t : times) {
      inputs.evaluate(t, at);
      std::snprintf(buf, sizeof buf, "%.9f", t);
      f << buf;
      for (size_t i = 0; i < in_channels.size(); ++i) {
        std::snprintf(buf, sizeof buf, ",%.17g", at.input_value[static_cast<Eigen::Index>(i)]);
        f << buf;
      }
      f << "\n";
    }
    if (!f) throw std::runtime_error("cannot write " + (fs::path(o.out) / "bywire.csv").string());
  }
  // The independent coordinates of the matrix-R truth, in the order the filter uses.
  const std::vector<int>& z = tr.independent;
  // One readings file per schedule: readings.csv for the sensors read every `every` steps,
  // readings_<rate>hz.csv for each sensor rate.
  struct ReadingsFile {
    double rate = 0.0;
    std::string file;
    std::vector<size_t> sensors;
  };
  std::vector<ReadingsFile> files;
  for (size_t k = 0; k < cfg.sensors.size(); ++k) {
    const double rate = cfg.sensors[k].spec.rate;
    auto it = std::find_if(files.begin(), files.end(), [&](const ReadingsFile& r) { return r.rate == rate; });
    if (it == files.end()) {
      char name[64];
      if (rate > 0.0) std::snprintf(name, sizeof name, "readings_%ghz.csv", rate);
      files.push_back({rate, rate > 0.0 ? name : "readings.csv", {}});
      it = files.end() - 1;
    }
    it->sensors.push_back(k);
  }
  for (const auto& rf : files) {
    std::ofstream f(fs::path(o.out) / rf.file);
    f << "t";
    for (size_t k : rf.sensors) f << "," << cfg.sensors[k].channel;
    f << "\n";
    char buf[64];
    std::vector<double> row(cfg.sensors.size());
    std::vector<bool> read(cfg.sensors.size());
    for (size_t i = 0; i < tr.t.size(); ++i) {
      std::fill(read.begin(), read.end(), false);
      for (const auto& r : tr.readings[i]) {
        row[static_cast<size_t>(r.sensor)] = r.value;
        read[static_cast<size_t>(r.sensor)] = true;
      }
      if (!read[rf.sensors.front()]) continue;  // (a file's sensors read together)
      std::snprintf(buf, sizeof buf, "%.9f", tr.t[i]);
      f << buf;
      for (size_t k : rf.sensors) {
        std::snprintf(buf, sizeof buf, ",%.17g", row[k]);
        f << buf;
      }
      f << "\n";
    }
    if (!f) throw std::runtime_error("cannot write " + (fs::path(o.out) / rf.file).string());
  }
  {
    std::ofstream f(fs::path(o.out) / "truth.csv");
    f << "t";
    for (int c : z) f << ",truth." << model->coords[static_cast<size_t>(c)].name << ",truth." << model->coords[static_cast<size_t>(c)].name << ".rate";
    for (std::size_t k : truth_outputs) f << "," << truth_name(k);
    f << "\n";
    char buf[64];
    mbs::Data state(*model);
    for (size_t i = 0; i < tr.t.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.9f", tr.t[i]);
      f << buf;
      for (int c : z) {
        std::snprintf(buf, sizeof buf, ",%.17g,%.17g", tr.q[i][c], tr.qd[i][c]);
        f << buf;
      }
      if (!truth_outputs.empty()) {
        tr.state_at(i, state);
        const std::vector<double> v = outputs.read(state);
        for (std::size_t k : truth_outputs) {
          std::snprintf(buf, sizeof buf, ",%.17g", v[k]);
          f << buf;
        }
      }
      f << "\n";
    }
    if (!f) throw std::runtime_error("cannot write " + (fs::path(o.out) / "truth.csv").string());
  }
  {
    std::ofstream f(fs::path(o.out) / "session.yaml");
    f << "# Generated by twinctl observer-session from " << o.model << " and " << o.observer << "\n"
      << "# (dt " << dt << " s, " << o.duration << " s, readings every " << o.every << " steps, seed " << o.seed
      << ", process noise " << o.process_psd << ").\n"
      << "version: 1\nsession:\n  id: " << model->name << "-synthetic\n  vehicle_id: sim-1\n  vehicle_model: " << model->name
      << "\n  description: \"synthetic: the readings of " << o.observer << " on the truth of " << o.model << "\"\n"
      << "sources:\n";
    for (const auto& rf : files) {
      f << "  - name: " << rf.file.substr(0, rf.file.size() - 4) << "\n    type: csv\n    path: " << rf.file
        << "\n    time: {column: t}\n    channels:\n";
      for (size_t k : rf.sensors) {
        const auto& s = cfg.sensors[k];
        const std::string q = quantity_of(s.spec.kind);
        const std::string u = q == "angle" ? "rad" : q == "angular_velocity" ? "rad/s" : q == "acceleration" ? "m/s^2" : q == "velocity" ? "m/s" : "m";
        f << "      - {name: " << s.channel << ", column: " << s.channel << ", quantity: " << q << ", unit: " << u;
        if (s.spec.rate > 0.0) f << ", rate_hz: " << s.spec.rate;
        f << "}\n";
      }
    }
    f << "  - name: truth\n    type: csv\n    path: truth.csv\n    time: {column: t}\n    channels:\n";
    for (int c : z)
      for (bool rate : {false, true}) {
        const std::string n = "truth." + model->coords[static_cast<size_t>(c)].name + (rate ? ".rate" : "");
        f << "      - {name: " << n << ", column: " << n << ", quantity: " << quantity_of_coordinate(*model, c, rate)
          << ", unit: " << unit_of_coordinate(*model, c, rate) << ", note: \"the simulated truth\"}\n";
      }
    for (std::size_t k : truth_outputs) {
      const std::string& u = outputs.units()[k];
      const std::string n = truth_name(k);
      // (Every unit's dimension is also a quantity's name: velocity, angle, force, length...)
      f << "      - {name: " << n << ", column: " << n << ", quantity: " << ingest::find_unit(u)->dimension << ", unit: \"" << u << "\"";
      if (outputs.chassis() && k < outputs.chassis()->names().size()) f << ", body: " << outputs.chassis()->body();
      f << ", note: \"the simulated truth\"}\n";
    }
    if (!inputs.empty()) {
      f << "  - name: bywire\n    type: csv\n    path: bywire.csv\n    time: {column: t}\n    channels:\n";
      for (size_t i = 0; i < in_channels.size(); ++i) {
        const auto& info = model->inputs[i];
        f << "      - {name: " << in_channels[i] << ", column: " << in_channels[i] << ", quantity: " << input_unit(info, *model).quantity
          << ", unit: \"" << (info.unit.empty() ? "1" : info.unit) << "\", note: \"the by-wire command of input " << info.name << "\"}\n";
      }
    }
  }
  std::cerr << "twinctl observer-session: " << tr.t.size() - 1 << " steps of " << dt << " s; wrote " << o.out
            << "/session.yaml (readings.csv, truth.csv)\n";
  return 0;
}

// twinctl estimate: the session read whole, then run through the twin's engine (the same
// ordering, inputs and updates as twin-observer live), with the open-loop model beside it.
int run_estimate(const EstimateOptions& o) {
  const observer::ObserverConfig cfg = observer::load_observer_config(o.observer);
  auto model = load_filter_model(o.model, o.overrides, cfg);
  const ingest::Manifest manifest = ingest::Manifest::load(o.session);
  EngineOptions eo;
  eo.reorder_window_s = 0.0;  // (all samples are in before the first update: flushed in order)
  eo.filter = o.filter;
  eo.force_estimation = o.force_estimation;
  TwinEngine engine(model, cfg, eo);
  std::map<std::string, std::uint32_t> channel_id;
  {
    std::map<std::uint32_t, std::string> names, roles;
    for (std::uint32_t i = 0; i < manifest.channels.size(); ++i) {
      names[i] = manifest.channels[i].name;
      channel_id[manifest.channels[i].name] = i;
      if (!manifest.channels[i].bywire_role.empty()) roles[i] = manifest.channels[i].bywire_role;
    }
    engine.set_channels(names, o.session, roles);
  }
  auto find_channel = [&](const std::string& name, const std::string& who) {
    const auto it = channel_id.find(name);
    if (it != channel_id.end()) return it->second;
    std::string list;
    for (const auto& c : manifest.channels) list += (list.empty() ? "" : ", ") + c.name;
    throw std::invalid_argument(cfg.source + ": " + who + " reads channel '" + name + "', which session " + o.session +
                                " does not have (channels: " + list + ")");
  };
  std::set<std::uint32_t> sensor_channels;
  for (const auto& sc : cfg.sensors) sensor_channels.insert(channel_id.at(sc.channel));  // (resolved by the engine)
  struct Truth {
    int coord;
    std::uint32_t pos = UINT32_MAX, vel = UINT32_MAX;
  };
  std::vector<Truth> truth;
  for (const auto& t : cfg.truth) {
    Truth tt{model->coordinate_index(t.coordinate)};
    if (tt.coord < 0) throw std::invalid_argument(cfg.source + ": truth of unknown coordinate '" + t.coordinate + "' in " + model->where());
    if (!t.position.empty()) tt.pos = find_channel(t.position, "the truth of '" + t.coordinate + "'");
    if (!t.velocity.empty()) tt.vel = find_channel(t.velocity, "the truth of '" + t.coordinate + "'");
    truth.push_back(tt);
  }
  // The state's outputs (chassis states, model outputs, tire forces, spring travel), and
  // their truth channels when the session has them.
  const observer::StateOutputs outputs(engine.model(), cfg.chassis, cfg.output_select);
  const std::size_t n_chassis = outputs.chassis() ? outputs.chassis()->names().size() : 0;
  std::map<std::uint32_t, size_t> output_truth;  // channel -> index in outputs.names()
  std::uint32_t chassis_forward = UINT32_MAX;      // the truth of the forward velocity
  std::vector<bool> while_moving(outputs.size());  // slips: compared while the truth moves
  for (size_t k = 0; k < outputs.size(); ++k) {
    const std::string& name = outputs.names()[k];
    const auto ends = [&name](const std::string& tail) {
      return name.size() >= tail.size() && name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
    };
    while_moving[k] = (k < n_chassis && name == "sideslip") || ends(".slip_ratio") || ends(".slip_angle");
    const auto it = channel_id.find(truth_channel(outputs, k));
    if (it == channel_id.end()) continue;
    output_truth[it->second] = k;
    if (k < n_chassis && outputs.names()[k] == "forward_velocity") chassis_forward = it->second;
  }
  // The whole session, in source time, into the engine.
  ingest::Diagnostics diagnostics;
  std::map<std::uint32_t, std::map<std::int64_t, double>> truth_values;
  std::int64_t first_ns = INT64_MAX, last_ns = INT64_MIN;  // of the sensors' samples
  {
    ingest::SessionReader reader(manifest, diagnostics);
    ingest::SessionEvent ev;
    while (reader.next(ev) == ingest::SessionReader::Status::event) {
      if (const auto* c = std::get_if<ingest::ByWireSample>(&ev.data)) {
        engine.add_bywire(*c);
        continue;
      }
      const auto& b = std::get<ingest::ChannelBatch>(ev.data);
      const bool sensor = sensor_channels.count(b.channel) > 0;
      bool is_truth = output_truth.count(b.channel) > 0;
      for (const auto& t : truth) is_truth = is_truth || t.pos == b.channel || t.vel == b.channel;
      for (size_t k = 0; k < b.values.size(); ++k) {
        const std::int64_t t = b.time_at(k);
        if (is_truth) truth_values[b.channel][t] = b.values[k];
        if (!sensor && is_truth) continue;
        engine.add(b.channel, t, b.values[k]);  // (a sensor's or an input's; others counted)
        if (sensor) first_ns = std::min(first_ns, t), last_ns = std::max(last_ns, t);
      }
    }
  }
  if (diagnostics.count() > 0) {
    // (Errors and warnings print even with --quiet.)
    std::cerr << "twinctl estimate: " << diagnostics.count() << " samples or rows of the session rejected:";
    for (const auto& [reason, n] : diagnostics.by_reason()) std::cerr << " " << n << " x " << reason << ";";
    std::cerr << " first: " << diagnostics.issues().front().str() << "\n";
  }
  if (first_ns == INT64_MAX) throw std::invalid_argument(o.session + ": no samples of the sensors' channels");
  for (int i = 0; i < engine.inputs().size(); ++i)
    if (engine.inputs().samples(i) == 0)
      throw std::invalid_argument(o.session + ": no samples of the channel that drives model input '" + model->inputs[static_cast<size_t>(i)].name + "'");
  const LiveInputs& live_inputs = engine.inputs();
  const auto apply_inputs = [&live_inputs](double t, mbs::Data& d) { live_inputs.evaluate(t, d); };

  const observer::FilterOptions fo = observer::filter_options(cfg, *model);
  auto open = mbs::make_integrator(model, fo.integrator);
  mbs::Data od(*model);
  // (The open loop starts when the engine does, at its origin: the first sensor sample.)
  bool open_started = false, open_stalled = false;
  double open_stalled_at = 0.0;
  std::string open_problem;
  std::unique_ptr<EstimateCsv> csv;

  // Squared errors of the estimate and of the open loop against a truth channel.
  // (The open loop's stop when its model's step fails.)
  struct Errors {
    double filter = 0.0, open = 0.0;
    long n = 0, n_open = 0;
  };
  std::map<int, Errors> pos_errors, vel_errors;  // by coordinate
  std::vector<Errors> output_errors(outputs.size());
  observer::StateOutputs::Values values;
  auto accumulate = [&](std::uint32_t channel, std::int64_t t, double estimate, double open_loop, Errors& e) {
    if (channel == UINT32_MAX) return;
    const auto& m = truth_values[channel];
    const auto it = m.find(t);
    if (it == m.end()) return;
    e.filter += std::pow(estimate - it->second, 2);
    ++e.n;
    if (open_stalled) return;
    e.open += std::pow(open_loop - it->second, 2);
    ++e.n_open;
  };
  double nis_sum = 0.0, output_seconds = 0.0;
  long nis_dof = 0, rows = 0;
  const auto start = std::chrono::steady_clock::now();
  int last_percent = -1;
  engine.advance(true, [&](const EngineUpdate& up) {
    observer::Filter& filter = engine.filter();
    if (!open_started) {
      od = engine.initial_state();
      apply_inputs(od.t, od);
      open->initialize(od);
      csv = std::make_unique<EstimateCsv>(o.out, filter, cfg, &outputs);
      open_started = true;
    }
    while (!open_stalled && up.t - od.t > 1e-9) {
      const double h = std::min(fo.dt, up.t - od.t);
      long open_steps = 0, open_retries = 0;
      const mbs::StepReport rep = observer::step_with_retries(*open, od, h, apply_inputs, open_steps, open_retries);
      if (!rep.converged) {
        // The open-loop reference stops here; its errors are taken up to this time only.
        open_stalled = true;
        open_stalled_at = od.t;
        open_problem = rep.message;
        std::cerr << "twinctl estimate: warning: the open-loop model's step from t = " << od.t
                  << " s failed (" << rep.message << "); its RMSE covers the time before\n";
      }
    }
    const observer::UpdateOutcome& u = up.outcome;
    nis_sum += u.nis;
    nis_dof += u.used;
    const auto t_outputs = std::chrono::steady_clock::now();
    outputs.evaluate(filter, values, cfg.output_std_rate > 0.0 ? 1.0 / cfg.output_std_rate : 0.0);
    output_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t_outputs).count();
    csv->row(up, filter, &values);
    const auto& e = filter.estimate();
    if (!output_truth.empty()) {
      const std::vector<double>& est = values.value;
      const std::vector<double> open_loop = outputs.read(od);
      // Against the truth; the sideslip and the tires' slips only while the truth moves at
      // more than 1 m/s (at rest they are not defined).
      for (const auto& [channel, k] : output_truth) {
        if (while_moving[k]) {
          if (chassis_forward == UINT32_MAX) continue;
          const auto& forward = truth_values[chassis_forward];
          const auto it = forward.find(up.t_ns);
          if (it == forward.end() || std::abs(it->second) < 1.0) continue;
        }
        accumulate(channel, up.t_ns, est[k], open_loop[k], output_errors[k]);
      }
    }
    ++rows;
    for (const auto& tt : truth) {
      accumulate(tt.pos, up.t_ns, e.q[tt.coord], od.q[tt.coord], pos_errors[tt.coord]);
      accumulate(tt.vel, up.t_ns, e.qd[tt.coord], od.qd[tt.coord], vel_errors[tt.coord]);
    }
    const int percent = static_cast<int>(100.0 * static_cast<double>(up.t_ns - first_ns) /
                                         std::max<double>(1.0, static_cast<double>(last_ns - first_ns)));
    if (!o.quiet && percent / 10 != last_percent / 10) {
      std::cerr << "twinctl estimate: " << filter.name() << " t = " << up.t << " s (" << percent << " %)\n";
      last_percent = percent;
    }
  });
  if (!csv) throw std::invalid_argument(o.session + ": no sample of the sensors' channels at or after the model's start");
  const observer::Filter* filter = &engine.filter();
  const double filter_seconds = engine.counts().filter_seconds;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto& cnt = filter->counts();
  nlohmann::json j;
  j["filter"] = filter->name();
  j["model"] = o.model;
  j["session"] = o.session;
  j["observer"] = o.observer;
  j["force_estimation"] = filter->force_estimation();
  j["updates"] = cnt.updates;
  j["measurements"] = cnt.measurements;
  j["gated"] = cnt.gated;
  j["not_finite"] = cnt.not_finite;
  j["failed"] = cnt.failed;
  j["covariance_bad"] = cnt.covariance_bad;
  j["retried_steps"] = cnt.retried;  // multibody steps that failed and were taken again in halves
  if (!filter->last_problem().empty()) j["last_problem"] = filter->last_problem();
  if (engine.counts().prediction_failed > 0) {
    j["predictions_failed"] = engine.counts().prediction_failed;  // (their readings skipped)
    j["last_prediction_problem"] = engine.last_problem();
  }
  j["bywire_commands"] = engine.counts().bywire;
  j["rows"] = rows;
  j["multibody_steps_per_update"] = rows ? static_cast<double>(cnt.steps) / static_cast<double>(rows) : 0.0;
  // The filter's own time (prediction and correction; not the open loop, the output).
  j["us_per_update"] = rows ? 1e6 * filter_seconds / static_cast<double>(rows) : 0.0;
  // The named outputs and their standard deviations (StateOutputs::evaluate), per update.
  j["outputs"] = outputs.size();
  j["output_us_per_update"] = rows ? 1e6 * output_seconds / static_cast<double>(rows) : 0.0;
  j["wall_seconds"] = seconds;
  if (last_ns > first_ns)
    j["filter_real_time_factor"] = 1e-9 * static_cast<double>(last_ns - first_ns) / std::max(1e-12, filter_seconds);
  j["mean_nis_per_measurement"] = nis_dof ? nis_sum / static_cast<double>(nis_dof) : 0.0;
  j["rejected_samples"] = diagnostics.count();
  const std::pair<const std::map<int, Errors>*, const char*> kinds[] = {{&pos_errors, "position"}, {&vel_errors, "velocity"}};
  for (const auto& [errors, key] : kinds)
    for (const auto& [c, e] : *errors) {
      if (e.n == 0) continue;
      const std::string name = model->coords[static_cast<size_t>(c)].name;
      j["rmse"][name][key] = std::sqrt(e.filter / static_cast<double>(e.n));
      if (e.n_open > 0) j["open_loop_rmse"][name][key] = std::sqrt(e.open / static_cast<double>(e.n_open));
    }
  for (size_t k = 0; k < output_errors.size(); ++k) {
    const Errors& e = output_errors[k];
    if (e.n == 0) continue;
    const std::string group = k < n_chassis ? "chassis" : "output";
    j[group + "_rmse"][outputs.names()[k]] = std::sqrt(e.filter / static_cast<double>(e.n));
    if (e.n_open > 0) j[group + "_open_loop_rmse"][outputs.names()[k]] = std::sqrt(e.open / static_cast<double>(e.n_open));
  }
  if (open_stalled) {
    j["open_loop_stopped_at"] = open_stalled_at;
    j["open_loop_problem"] = open_problem;
  }
  if (!o.summary_json.empty()) write_json_report(j, o.summary_json);
  if (!o.quiet) std::cerr << "twinctl estimate: " << j.dump() << "\n";
  return cnt.covariance_bad > 0 ? 1 : 0;
}

}  // namespace

void add_estimate_commands(CLI::App& app, int& exit_code) {
  auto eo = std::make_shared<EstimateOptions>();
  auto* est = app.add_subcommand("estimate", "run an observer (errorEKF, EKF, CD-EKF, UKF, SSUKF) over a session; write estimates, innovations, NIS and a summary");
  est->add_option("--model", eo->model, "the filter's model file (YAML, format twin-model/1)")->required();
  est->add_option("--set", eo->overrides, "PATH=VALUE: change the model file before it is compiled (as in simulate; repeatable)")
      ->type_name("PATH=VALUE");
  est->add_option("--session", eo->session, "session manifest (docs/session-format.md)")->required();
  est->add_option("--observer", eo->observer, "observer file (YAML, format twin-observer/1, docs/observers.md): sensors, channels, noises")->required();
  est->add_option("--filter", eo->filter, "errorekf | ekf | cdekf | ukf | ssukf (default: the observer file's, else errorekf)")
      ->check(CLI::IsMember({"errorekf", "ekf", "cdekf", "ukf", "ssukf"}));
  est->add_flag("--fe", eo->force_estimation, "force estimation: the accelerations join the state, their corrections become generalized forces");
  est->add_option("--out", eo->out, "CSV of the estimates, one row per measurement time")->required();
  est->add_option("--summary-json", eo->summary_json, "also write the summary as JSON to this file");
  est->add_flag("--quiet,-q", eo->quiet, "no progress lines");
  est->footer(R"(Output columns:
  t                          s, the measurement time (the session's own, or from its first sample)
  <z>, <z>.std               each coordinate of the filter's state and its standard deviation: the
                             independent ones (every coordinate with the UKF or SSUKF and
                             `filter.formulation: penalty`, dependent coordinates)
  v:<z>, v:<z>.std           its velocity
  a:<z>, a:<z>.std, force:<z>   with --fe: its acceleration, and the estimated generalized force on it
  chassis:<state>, .std      with `chassis:` in the observer file: forward, lateral, vertical velocity
                             (m/s), roll, pitch, yaw rate (rad/s), sideslip (rad); planar: forward and
                             vertical velocity, pitch rate; each with its standard deviation (J P J^T)
  out:<output>, .std         the model file's outputs (outputs:; accelerations have no .std: NaN) and
                             what its force elements report: out:<tire>.Fx, Fy, Fz (N, contact frame),
                             Mz (N*m), slip_ratio, slip_angle (rad); out:<spring>.deflection (m, from
                             the free length: suspension travel), rate (m/s), force (N)
  innovation:<sensor>, innovation_std:<sensor>   reading minus prediction, and sqrt(S_ii) (empty: no reading)
  nis, used                  NIS of the update and the measurements it applied
  source_time_ns             the update's time on the session's source clock (ns; for twinctl validate
                             against the session's channels: --time-column source_time_ns --time-unit ns)
Summary (stderr, and --summary-json): counts (updates, measurements, gated, not_finite, failed,
covariance_bad, retried_steps), us_per_update (the filter alone) and filter_real_time_factor,
multibody_steps_per_update, mean NIS per measurement, and the RMSE of the estimate and of the
open-loop model against the truth channels of the observer file and of the outputs
(chassis_rmse and chassis_open_loop_rmse against truth.chassis.*, output_rmse and
output_open_loop_rmse against truth.out.*, as twinctl observer-session writes them). The model's inputs follow the session's
by-wire channels (the observer file's `inputs:`, else bywire.<input>).
Exit status: 0 done, 1 the filter failed or its covariance stopped being one, 2 bad input.)");
  est->callback([eo, &exit_code] {
    try {
      exit_code = run_estimate(*eo);
    } catch (...) {
      exit_code = exit_status_of_current_exception("twinctl estimate: ");
    }
  });

  auto so = std::make_shared<SessionOptions>();
  auto* ses = app.add_subcommand("observer-session", "simulate a model and write a session of the readings of an observer file's sensors (with their noise) and the truth");
  ses->add_option("model", so->model, "the truth's model file")->required();
  ses->add_option("--set", so->overrides, "PATH=VALUE: change the model file (as in simulate; repeatable)")->type_name("PATH=VALUE");
  ses->add_option("--observer", so->observer, "observer file: its sensors, channels and sigmas make the readings")->required();
  ses->add_option("--duration", so->duration, "simulated time, s")->required()->check(CLI::PositiveNumber);
  ses->add_option("--dt", so->dt, "step, s (default: the observer file's filter.dt, else the model's solver.dt)");
  ses->add_option("--every", so->every, "readings every N steps")->check(CLI::PositiveNumber)->capture_default_str();
  ses->add_option("--seed", so->seed, "seed of the noise")->capture_default_str();
  ses->add_option("--process-noise", so->process_psd, "white acceleration on the independent coordinates, (unit/s^2)^2 s (default 0)");
  ses->add_option("--inputs", so->inputs, "CSV of the model inputs over time (t,<input>,...; as twinctl simulate), written to the session as by-wire channels");
  ses->add_option("--out", so->out, "folder for session.yaml, readings.csv, truth.csv (and bywire.csv with --inputs)")->required();
  ses->callback([so, &exit_code] {
    try {
      exit_code = run_observer_session(*so);
    } catch (...) {
      exit_code = exit_status_of_current_exception("twinctl observer-session: ");
    }
  });
}

}  // namespace twin::services
