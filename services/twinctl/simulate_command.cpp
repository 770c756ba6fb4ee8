#include "services/twinctl/simulate_command.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <span>
#include <stdexcept>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "ingest/mcap/writer.hpp"
#include "twin/mbs/data.hpp"
#include "twin/mbs/force_outputs.hpp"
#include "twin/mbs/integrator.hpp"
#include "twin/mbs/model.hpp"
#include "twin/models/input_table.hpp"
#include "twin/models/model_file.hpp"

namespace twin::services {

namespace {

using twin::mbs::Data;
using twin::mbs::Model;

constexpr const char* kPrefix = "twinctl simulate: ";
constexpr const char* kTopic = "twin/simulation";

// A problem with what the user gave (exit 2).
struct InputProblem : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Shortest text that reads back to the same double; non-finite values as `nan`/`inf`
// (CSV) or `null` (JSON).
void append_number(std::string& out, double v, bool json) {
  if (!std::isfinite(v)) {
    out += json ? "null" : (std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf"));
    return;
  }
  if (v == 0.0) v = 0.0;  // no "-0"
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

std::string join_names(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "'" : ", '") + x + "'";
  return s;
}

std::string fmt_g(double v, int prec = 6);  // (defined below)

// ---- output ---------------------------------------------------------------------------------

// The columns of a written step, in order: t, coordinates, velocities, outputs, energies
// and violations, iterations.
struct Layout {
  std::vector<std::string> csv_names;
  // For JSON: the group ("" top level, "q", "v", "out") and the name inside it.
  std::vector<std::pair<std::string, std::string>> json_names;
  std::vector<std::string> units;
  int nq = 0, nout = 0, nforce = 0;  // nout: the model file's outputs; nforce: the force elements' (out: too)
  std::vector<std::size_t> keep;  // --columns: the full row's entries written (empty: all)
};

// The layout of the --columns selection (t first, always): throws InputProblem naming an
// unknown column and the model's columns.
Layout select_columns(const Layout& full, const std::vector<std::string>& columns) {
  Layout l;
  l.nq = full.nq;
  l.nout = full.nout;
  l.nforce = full.nforce;
  auto take = [&](std::size_t k) {
    l.keep.push_back(k);
    l.csv_names.push_back(full.csv_names[k]);
    l.json_names.push_back(full.json_names[k]);
    l.units.push_back(full.units[k]);
  };
  take(0);
  for (const auto& c : columns) {
    const auto it = std::find(full.csv_names.begin(), full.csv_names.end(), c);
    if (it == full.csv_names.end()) {
      std::string known;
      for (std::size_t k = 1; k < full.csv_names.size(); ++k) known += (k > 1 ? ", " : "") + full.csv_names[k];
      throw InputProblem("--columns: no column '" + c + "' (the model's columns: " + known + ")");
    }
    const auto k = static_cast<std::size_t>(it - full.csv_names.begin());
    if (k != 0 && std::find(l.keep.begin(), l.keep.end(), k) == l.keep.end()) take(k);
  }
  return l;
}

Layout make_layout(const Model& m, const twin::mbs::ForceOutputs& forces) {
  Layout l;
  l.nq = m.nq;
  l.nout = twin::mbs::output_size(m);
  l.nforce = static_cast<int>(forces.size());
  auto add = [&](const std::string& csv, const std::string& group, const std::string& name, const std::string& unit) {
    l.csv_names.push_back(csv);
    l.json_names.emplace_back(group, name);
    l.units.push_back(unit);
  };
  add("t", "", "t", "s");
  for (const auto& c : m.coords) add(c.name, "q", c.name, twin::mbs::coordinate_unit(c.kind, 0));
  for (const auto& c : m.coords) add("v:" + c.name, "v", c.name, twin::mbs::coordinate_unit(c.kind, 1));
  const auto onames = twin::mbs::output_names(m);
  const auto ounits = twin::mbs::output_units(m);
  for (std::size_t k = 0; k < onames.size(); ++k) add("out:" + onames[k], "out", onames[k], k < ounits.size() ? ounits[k] : "");
  for (std::size_t k = 0; k < forces.size(); ++k) add("out:" + forces.names()[k], "out", forces.names()[k], forces.units()[k]);
  add("kinetic_energy", "", "kinetic_energy", "J");
  add("potential_energy", "", "potential_energy", "J");
  add("total_energy", "", "total_energy", "J");
  add("constraint_violation", "", "constraint_violation", "max |Phi|");
  add("velocity_violation", "", "velocity_violation", "max |Phi_q qd + Phi_t|");
  add("iterations", "", "iterations", "Newton iterations");
  return l;
}

class Sink {
 public:
  virtual ~Sink() = default;
  virtual void write(const std::vector<double>& row) = 0;
  virtual void flush() = 0;   // everything so far on disk, the file valid as it is
  virtual void close() = 0;   // final
  std::uint64_t rows = 0;
};

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

class CsvSink : public Sink {
 public:
  CsvSink(const std::string& path, const Layout& l) : path_(path) {
    f_ = std::fopen(path.c_str(), "wb");
    if (!f_) throw InputProblem(path + ": cannot create the output file");
    std::setvbuf(f_, nullptr, _IOFBF, 1 << 20);
    std::string h;
    for (const auto& n : l.csv_names) h += (h.empty() ? "" : ",") + csv_field(n);
    h += '\n';
    put(h);
  }
  ~CsvSink() override {
    if (f_) std::fclose(f_);
  }
  void write(const std::vector<double>& row) override {
    line_.clear();
    for (std::size_t k = 0; k < row.size(); ++k) {
      if (k) line_ += ',';
      append_number(line_, row[k], false);
    }
    line_ += '\n';
    put(line_);
    ++rows;
  }
  void flush() override {
    if (f_ && std::fflush(f_) != 0) throw std::runtime_error(path_ + ": write failed");
  }
  void close() override {
    if (!f_) return;
    const bool ok = std::fflush(f_) == 0 && !std::ferror(f_);
    std::fclose(f_);
    f_ = nullptr;
    if (!ok) throw std::runtime_error(path_ + ": write failed");
  }

 private:
  void put(const std::string& s) {
    if (std::fwrite(s.data(), 1, s.size(), f_) != s.size()) throw std::runtime_error(path_ + ": write failed");
  }
  std::string path_;
  std::FILE* f_ = nullptr;
  std::string line_;
};

// The JSON message: top-level fields, and groups q, v, out whose names are nested at
// their dots ("P1.x" -> {"P1": {"x": ...}}), so a Foxglove message path reads
// /twin/simulation.q.P1.x. A name that would clash with another's nesting stays whole.
struct JsonNode {
  std::vector<std::pair<std::string, JsonNode>> children;
  int value = -1;  // leaf: index in the row
  JsonNode* child(const std::string& k) {
    for (auto& [n, c] : children)
      if (n == k) return &c;
    return nullptr;
  }
};

void insert_json(JsonNode& group, const std::string& name, int index) {
  std::vector<std::string> parts;
  std::size_t s = 0;
  while (true) {
    const auto dot = name.find('.', s);
    parts.push_back(name.substr(s, dot == std::string::npos ? std::string::npos : dot - s));
    if (dot == std::string::npos) break;
    s = dot + 1;
  }
  bool ok = std::none_of(parts.begin(), parts.end(), [](const std::string& p) { return p.empty(); });
  if (ok) {
    // Check the path first: no leaf on the way, nothing at the end.
    JsonNode* n = &group;
    for (std::size_t k = 0; k < parts.size() && ok; ++k) {
      JsonNode* c = n->child(parts[k]);
      if (!c) break;
      if (c->value >= 0 || k + 1 == parts.size()) ok = false;
      n = c;
    }
  }
  if (ok) {
    JsonNode* n = &group;
    for (const auto& p : parts) {
      JsonNode* c = n->child(p);
      if (!c) {
        n->children.emplace_back(p, JsonNode{});
        c = &n->children.back().second;
      }
      n = c;
    }
    n->value = index;
    return;
  }
  std::string key = name;
  for (int k = 2; group.child(key); ++k) key = name + "#" + std::to_string(k);
  group.children.emplace_back(key, JsonNode{});
  group.children.back().second.value = index;
}

// A message is literal text and values: pieces_[k].first, then value pieces_[k].second, ...
struct JsonTemplate {
  std::vector<std::pair<std::string, int>> pieces;
  std::string tail;
};

void compile_json(const JsonNode& n, JsonTemplate& t, std::string& pending) {
  pending += '{';
  bool first = true;
  for (const auto& [k, c] : n.children) {
    if (!first) pending += ',';
    first = false;
    pending += nlohmann::json(k).dump() + ":";
    if (c.value >= 0) {
      t.pieces.emplace_back(pending, c.value);
      pending.clear();
    } else {
      compile_json(c, t, pending);
    }
  }
  pending += '}';
}

nlohmann::json schema_of(const JsonNode& n, const Layout& l) {
  nlohmann::json props = nlohmann::json::object();
  for (const auto& [k, c] : n.children) {
    if (c.value >= 0) {
      nlohmann::json p = {{"type", "number"}};
      const auto& u = l.units[static_cast<std::size_t>(c.value)];
      const auto& csv = l.csv_names[static_cast<std::size_t>(c.value)];
      p["description"] = u.empty() ? "CSV column " + csv : "CSV column " + csv + ", " + u;
      props[k] = p;
    } else {
      props[k] = schema_of(c, l);
    }
  }
  return {{"type", "object"}, {"properties", props}};
}

class McapSink : public Sink {
 public:
  McapSink(const std::string& path, const Layout& l, const Model& m, const std::map<std::string, std::string>& meta) {
    JsonNode root;
    for (std::size_t k = 0; k < l.json_names.size(); ++k) {
      const auto& [group, name] = l.json_names[k];
      if (group.empty()) {
        root.children.emplace_back(name, JsonNode{});
        root.children.back().second.value = static_cast<int>(k);
        continue;
      }
      if (!root.child(group)) root.children.emplace_back(group, JsonNode{});
      insert_json(*root.child(group), name, static_cast<int>(k));
    }
    std::string pending;
    compile_json(root, tmpl_, pending);
    tmpl_.tail = pending;

    nlohmann::json schema = schema_of(root, l);
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema";
    schema["title"] = "twin simulation of " + m.name;
    schema["description"] =
        "One integration step of twinctl simulate: t (s), q (coordinates), v (velocities), out (model outputs), "
        "energies (J), constraint violations, Newton iterations";

    mcap::WriterOptions wo;
    wo.profile = "";
    wo.library = std::string("twinctl simulate ") + TWIN_VERSION;
    wo.compression = mcap::Compression::zstd;
    try {
      writer_.open(path, wo);
    } catch (const std::exception& e) {
      throw InputProblem(e.what());
    }
    const auto schema_id = writer_.add_schema("twin.Simulation", "jsonschema", schema.dump());
    channel_ = writer_.add_channel(schema_id, kTopic, "json", meta);
    writer_.add_metadata("twinctl simulate", meta);
  }
  ~McapSink() override = default;  // the writer closes itself if still open

  void write(const std::vector<double>& row) override {
    msg_.clear();
    for (const auto& [lit, idx] : tmpl_.pieces) {
      msg_ += lit;
      append_number(msg_, row[static_cast<std::size_t>(idx)], true);
    }
    msg_ += tmpl_.tail;
    const double t = row[0];
    const auto ns = static_cast<std::uint64_t>(std::llround(std::max(0.0, t) * 1e9));
    mcap::Message m;
    m.channel_id = channel_;
    m.sequence = static_cast<std::uint32_t>(rows);
    m.log_time = ns;
    m.publish_time = ns;
    m.data = std::as_bytes(std::span(msg_.data(), msg_.size()));
    writer_.write(m);
    ++rows;
  }
  void flush() override { writer_.flush(); }
  void close() override {
    if (writer_.is_open()) writer_.close();
  }

 private:
  mcap::Writer writer_;
  std::uint16_t channel_ = 0;
  JsonTemplate tmpl_;
  std::string msg_;
};

// ---- the run --------------------------------------------------------------------------------

std::atomic<int> g_signal{0};
extern "C" void simulate_on_signal(int s) { g_signal.store(s); }

// Installs SIGINT/SIGTERM handlers for the run, so an interrupted simulation still closes
// its output; restores the previous ones.
struct SignalGuard {
  using Handler = void (*)(int);
  Handler old_int, old_term;
  SignalGuard() {
    g_signal.store(0);
    old_int = std::signal(SIGINT, simulate_on_signal);
    old_term = std::signal(SIGTERM, simulate_on_signal);
  }
  ~SignalGuard() {
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
  }
};

std::string fmt_g(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v);
  return buf;
}

twin::mbs::LinearSolverKind parse_solver(const std::string& s) {
  if (s == "auto") return twin::mbs::LinearSolverKind::automatic;
  if (s == "sparse") return twin::mbs::LinearSolverKind::sparse;
  if (s == "cholmod") return twin::mbs::LinearSolverKind::cholmod;
  if (s == "dense") return twin::mbs::LinearSolverKind::dense;
  throw InputProblem("--solver: unknown linear solver '" + s + "' (expected auto, sparse, cholmod or dense)");
}

int fail2(const std::string& msg) {
  std::fprintf(stderr, "%s%s\n", kPrefix, msg.c_str());
  return 2;
}

}  // namespace

int run_simulate(const SimulateOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto wall0 = clock::now();

  // Options that do not need the model.
  const std::string ext = lower(std::filesystem::path(o.out).extension().string());
  if (ext != ".csv" && ext != ".mcap") return fail2("--out " + o.out + ": the file name must end in .csv or .mcap");
  if (!(o.duration > 0.0) || !std::isfinite(o.duration)) return fail2("--duration must be a positive number of seconds");
  if (o.every < 1) return fail2("--every must be >= 1");
  if (o.max_halvings < 0 || o.max_halvings > 30) return fail2("--max-halvings must be between 0 and 30");

  // The model.
  std::shared_ptr<const Model> model;
  try {
    model = std::make_shared<const Model>(twin::models::load_model(o.model, o.overrides));
  } catch (const twin::mbs::ModelError& e) {
    return fail2(e.what());
  } catch (const std::exception& e) {
    return fail2(o.model + ": " + e.what());
  }
  const Model& m = *model;

  // Integrator settings: the model file's, then the flags.
  twin::mbs::IntegratorOptions io;
  double dt = m.solver.dt;
  try {
    io = twin::mbs::options_from(m.solver);
    if (o.formulation) io.formulation = twin::mbs::parse_formulation(*o.formulation);
    if (o.alpha) io.alpha = *o.alpha;
    if (o.tolerance) io.tolerance = *o.tolerance;
    if (o.max_iterations) io.max_iterations = *o.max_iterations;
    if (o.penalty_xi) io.penalty_xi = *o.penalty_xi;
    if (o.penalty_omega) io.penalty_omega = *o.penalty_omega;
    io.solver = parse_solver(o.solver);
    if (o.full_newton) io.full_newton = true;
    if (o.dt) dt = *o.dt;
  } catch (const std::exception& e) {
    return fail2(e.what());
  }
  if (!(dt > 0.0) || !std::isfinite(dt)) return fail2("the step (--dt or solver.dt of the model) must be positive");
  if (!(io.tolerance > 0.0)) return fail2("--tolerance must be positive");
  if (io.max_iterations < 1) return fail2("--max-iterations must be >= 1");
  if (!(io.alpha >= 0.0)) return fail2("--alpha must be >= 0 (0: chosen from the mass matrix)");

  // Inputs.
  twin::models::InputTable inputs;
  if (!o.inputs.empty()) {
    try {
      inputs = twin::models::InputTable::load_csv(o.inputs, m);
    } catch (const std::invalid_argument& e) {
      return fail2(e.what());
    }
  } else if (!m.inputs.empty()) {
    std::vector<std::string> names;
    for (const auto& i : m.inputs) names.push_back(i.name);
    std::string header = "t";
    for (const auto& n : names) header += "," + n;
    return fail2(m.where() + " has input" + (names.size() > 1 ? "s " : " ") + join_names(names) +
                 ": give their values with --inputs FILE.csv (header " + header + ")");
  }

  // Integrator and a consistent initial state.
  Data d(m);
  const double t0 = d.t;
  const double t_end = t0 + o.duration;
  std::unique_ptr<twin::mbs::Integrator> integ;
  try {
    integ = twin::mbs::make_integrator(model, io);
    inputs.evaluate(t0, d);
    integ->initialize(d);
    if (!integ->initial_warning().empty()) std::fprintf(stderr, "%swarning: %s\n", kPrefix, integ->initial_warning().c_str());
  } catch (const twin::mbs::KinematicsError& e) {
    return fail2(std::string("inconsistent initial state: ") + e.what());
  } catch (const twin::mbs::ModelError& e) {
    return fail2(e.what());
  } catch (const std::exception& e) {
    return fail2(m.where() + ": " + e.what());
  }
  if (!inputs.empty() && !o.quiet && (inputs.first() > t0 || inputs.last() < t_end))
    std::fprintf(stderr, "%swarning: %s covers t = %s .. %s s, the simulation %s .. %s s; outside, the values are held\n",
                 kPrefix, o.inputs.c_str(), fmt_g(inputs.first()).c_str(), fmt_g(inputs.last()).c_str(),
                 fmt_g(t0).c_str(), fmt_g(t_end).c_str());

  // Output.
  const twin::mbs::ForceOutputs force_outputs(m);
  const Layout full_layout = make_layout(m, force_outputs);
  Layout layout;
  try {
    layout = o.columns.empty() ? full_layout : select_columns(full_layout, o.columns);
  } catch (const std::exception& e) {
    return fail2(e.what());
  }
  std::unique_ptr<Sink> sink;
  try {
    if (ext == ".csv") {
      sink = std::make_unique<CsvSink>(o.out, layout);
    } else {
      sink = std::make_unique<McapSink>(
          o.out, layout, m,
          std::map<std::string, std::string>{{"model", m.name},
                                             {"model_file", o.model},
                                             {"inputs_file", o.inputs},
                                             {"formulation", twin::mbs::to_string(io.formulation)},
                                             {"linear_solver", integ->solver_name()},
                                             {"dt", fmt_g(dt, 17)},
                                             {"duration", fmt_g(o.duration, 17)},
                                             {"every", std::to_string(o.every)},
                                             {"version", TWIN_VERSION}});
    }
  } catch (const std::exception& e) {
    return fail2(e.what());
  }

  std::vector<double> row(full_layout.csv_names.size(), 0.0), selected(layout.keep.size(), 0.0);
  auto write_row = [&] {
    if (layout.keep.empty()) return sink->write(row);
    for (std::size_t k = 0; k < layout.keep.size(); ++k) selected[k] = row[layout.keep[k]];
    sink->write(selected);
  };
  double e0 = 0.0, max_cv = 0.0, max_vv = 0.0, max_drift = 0.0;
  auto fill_row = [&](int iterations) {
    std::size_t k = 0;
    row[k++] = d.t;
    for (int i = 0; i < m.nq; ++i) row[k++] = d.q[i];
    for (int i = 0; i < m.nq; ++i) row[k++] = d.qd[i];
    if (layout.nout > 0) twin::mbs::evaluate_outputs(m, d, row.data() + k);
    k += static_cast<std::size_t>(layout.nout);
    if (layout.nforce > 0) force_outputs.read(d, row.data() + k);
    k += static_cast<std::size_t>(layout.nforce);
    const double ke = twin::mbs::kinetic_energy(m, d), pe = twin::mbs::potential_energy(m, d);
    const auto cv = twin::mbs::constraint_violation(m, d);
    row[k++] = ke;
    row[k++] = pe;
    row[k++] = ke + pe;
    row[k++] = cv.position;
    row[k++] = cv.velocity;
    row[k++] = iterations;
    return std::pair{ke + pe, cv};
  };

  // Summary, written at every exit once the run has begun.
  const long long nominal_steps =
      std::max<long long>(1, static_cast<long long>(std::ceil(o.duration / dt - 1e-9)));
  long long steps_done = 0, accepted = 0, retries = 0, stalled = 0;
  long long newton_accepted = 0;
  std::string error;
  auto loop0 = clock::now();  // start of the integration
  auto finish = [&](int status) {
    try {
      sink->close();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s%s\n", kPrefix, e.what());
      if (status == 0) status = 1;
      if (error.empty()) error = e.what();
    }
    const auto end = clock::now();
    const double wall = std::chrono::duration<double>(end - loop0).count();
    const double setup = std::chrono::duration<double>(loop0 - wall0).count();
    const double sim = d.t - t0;
    const double rtf = wall > 0 ? sim / wall : 0.0;
    const double mean_it = accepted > 0 ? static_cast<double>(newton_accepted) / static_cast<double>(accepted) : 0.0;
    std::fprintf(stderr,
                 "%s%s: %lld steps (%lld accepted incl. sub-steps), %s s simulated in %s s wall (%sx real time), "
                 "%s iterations/step, %lld retries%s, max |Phi| %s, max |Phi_q qd + Phi_t| %s, energy drift %s J "
                 "(E0 %s J), %llu rows -> %s\n",
                 kPrefix, status == 0 ? "done" : "stopped", steps_done, accepted, fmt_g(sim).c_str(),
                 fmt_g(wall, 3).c_str(), fmt_g(rtf, 3).c_str(), fmt_g(mean_it, 3).c_str(), retries,
                 stalled > 0 ? (", " + std::to_string(stalled) + " steps accepted on a stalled update (within 100 x tolerance)").c_str() : "",
                 fmt_g(max_cv, 3).c_str(), fmt_g(max_vv, 3).c_str(), fmt_g(max_drift, 3).c_str(),
                 fmt_g(e0, 10).c_str(), static_cast<unsigned long long>(sink->rows), o.out.c_str());
    if (!o.summary_json.empty()) {
      nlohmann::json j = {{"model", o.model},
                          {"model_name", m.name},
                          {"out", o.out},
                          {"inputs", o.inputs},
                          {"formulation", twin::mbs::to_string(io.formulation)},
                          {"linear_solver", integ->solver_name()},
                          {"dt", dt},
                          {"duration", o.duration},
                          {"completed", status == 0},
                          {"exit_status", status},
                          {"error", error},
                          {"steps", steps_done},
                          {"nominal_steps", nominal_steps},
                          {"accepted_steps", accepted},
                          {"retries", retries},
                          {"stalled_steps", stalled},
                          {"rows", sink->rows},
                          {"simulated_time", sim},
                          {"final_time", d.t},
                          {"wall_time", wall},
                          {"setup_time", setup},
                          {"real_time_factor", rtf},
                          {"mean_iterations", mean_it},
                          {"max_constraint_violation", max_cv},
                          {"max_velocity_violation", max_vv},
                          {"initial_energy", e0},
                          {"energy_drift", max_drift}};
      std::ofstream f(o.summary_json);
      f << j.dump(2) << "\n";
      if (!f) {
        std::fprintf(stderr, "%s%s: cannot write the summary\n", kPrefix, o.summary_json.c_str());
        if (status == 0) status = 1;
      }
    }
    return status;
  };

  SignalGuard signals;
  loop0 = clock::now();
  try {
    {
      const auto [e, cv] = fill_row(0);
      e0 = e;
      max_cv = cv.position;
      max_vv = cv.velocity;
      write_row();
    }
    auto last_progress = clock::now();
    auto last_flush = last_progress;
    constexpr int kRetryLines = 20;  // retries logged one by one; the rest are counted
    for (long long k = 1; k <= nominal_steps; ++k) {
      const double a = d.t;
      const double b = k == nominal_steps ? t_end : t0 + static_cast<double>(k) * dt;
      int level = 0;
      long long j = 0;  // sub-steps done at this level
      int interval_iterations = 0;
      while (true) {
        const long long n = 1LL << level;
        const double target = j + 1 == n ? b : a + (b - a) * static_cast<double>(j + 1) / static_cast<double>(n);
        const double h = target - d.t;
        inputs.evaluate(target, d);
        const twin::mbs::StepReport rep = integ->step(d, h);
        if (rep.converged) {
          d.t = target;  // exactly on the grid
          ++accepted;
          newton_accepted += rep.iterations;
          if (rep.stagnated) ++stalled;
          interval_iterations += rep.iterations;
          if (++j == n) break;
          continue;
        }
        if (level >= o.max_halvings) {
          char buf[256];
          std::snprintf(buf, sizeof buf,
                        "no convergence in the step from t = %.9g s with h = %.6g s (the nominal %.6g s halved %d "
                        "times): %d Newton iterations, residual %.3g: ",
                        d.t, h, dt, level, rep.iterations, rep.residual);
          error = buf + rep.message;
          std::fprintf(stderr, "%s%s; the output up to t = %.9g s is kept in %s\n", kPrefix, error.c_str(), d.t,
                       o.out.c_str());
          return finish(1);
        }
        ++retries;
        if (!o.quiet && retries <= kRetryLines) {
          std::fprintf(stderr, "%sretry: step from t = %.9g s with h = %.6g s did not converge (%d iterations, "
                       "residual %.3g); trying h = %.6g s%s\n",
                       kPrefix, d.t, h, rep.iterations, rep.residual, h / 2,
                       retries == kRetryLines ? " (further retries are only counted)" : "");
        }
        ++level;
        j *= 2;
      }
      ++steps_done;
      const bool write = k % o.every == 0 || k == nominal_steps;
      double e = 0.0;
      twin::mbs::ConstraintViolation cv;
      if (write) {
        std::tie(e, cv) = fill_row(interval_iterations);
        write_row();
      } else {
        e = twin::mbs::kinetic_energy(m, d) + twin::mbs::potential_energy(m, d);
        cv = twin::mbs::constraint_violation(m, d);
      }
      max_cv = std::max(max_cv, cv.position);
      max_vv = std::max(max_vv, cv.velocity);
      max_drift = std::max(max_drift, std::abs(e - e0));

      const auto now = clock::now();
      if (now - last_flush >= std::chrono::seconds(1)) {
        sink->flush();
        last_flush = now;
      }
      if (!o.quiet && now - last_progress >= std::chrono::seconds(2)) {
        const double wall = std::chrono::duration<double>(now - loop0).count();
        std::fprintf(stderr, "%st = %s s of %s s (%.1f %%), %sx real time\n", kPrefix, fmt_g(d.t).c_str(),
                     fmt_g(t_end).c_str(), 100.0 * (d.t - t0) / o.duration, fmt_g((d.t - t0) / wall, 3).c_str());
        last_progress = now;
      }
      if (const int s = g_signal.load()) {
        error = std::string("interrupted (") + (s == SIGINT ? "SIGINT" : "SIGTERM") + ") at t = " + fmt_g(d.t, 9) + " s";
        std::fprintf(stderr, "%s%s; the output so far is kept in %s\n", kPrefix, error.c_str(), o.out.c_str());
        return finish(130);
      }
    }
  } catch (const std::exception& e) {
    error = e.what();
    std::fprintf(stderr, "%s%s at t = %.9g s; the output so far is kept in %s\n", kPrefix, e.what(), d.t,
                 o.out.c_str());
    return finish(1);
  }
  return finish(0);
}

void add_simulate_command(CLI::App& app, int& exit_code) {
  auto opts = std::make_shared<SimulateOptions>();
  // The settings a model file may give: bound to plain values, taken only when given.
  struct Given {
    double dt = 0, alpha = 0, tolerance = 0, xi = 0, omega = 0;
    int max_iterations = 0;
    std::string formulation;
  };
  auto given = std::make_shared<Given>();
  auto* sim = app.add_subcommand("simulate", "integrate a model file over time, write the steps to CSV or MCAP");
  sim->add_option("model", opts->model, "model file (YAML, format twin-model/1; examples/models/)")->required();
  sim->add_option("--duration", opts->duration, "simulated time, s (from t = 0)")->required();
  auto* dt = sim->add_option("--dt", given->dt, "step, s (default: solver.dt of the model file, else 1e-3)");
  auto* form = sim->add_option("--formulation", given->formulation,
                               "ali3p | matrixr | penalty (default: the model file's, else ali3p)")
                   ->check(CLI::IsMember({"ali3p", "matrixr", "penalty"}));
  sim->add_option("--inputs", opts->inputs,
                  "CSV of the model inputs: header t,<input name>,... (SI units, t in s, strictly increasing)");
  sim->add_option("--out", opts->out, "output file: FILE.csv or FILE.mcap (by the extension)")->required();
  auto* alpha = sim->add_option("--alpha", given->alpha,
                                "penalty factor of ali3p and penalty, uniform over the constraint rows (default 0: per row, scaled by the mass and the row's Jacobian: ali3p dt^2/4 alpha |Phi_q row|^2 = 1e6 M, penalty alpha |Phi_q row|^2 = 1e8 M at dt >= 1 ms, rising as 1 ms / dt to 1e9 M at dt <= 0.1 ms)");
  auto* tol = sim->add_option("--tolerance", given->tolerance,
                              "Newton stop on the inf-norm of the coordinate update (default 1e-10), over max(1, the mechanism's extent: the largest spread of its moving points along an axis) for ali3p, over max(1, inf-norm of q) for penalty and matrixr; penalty also requires 4/dt^2 x update < 1e-6 max(1, |qdd|); matrixr applies both to the estimated error left, theta/(1-theta) x update, theta the ratio of the last two updates");
  auto* maxit = sim->add_option("--max-iterations", given->max_iterations,
                                "Newton iterations per step before it counts as failed (default 25)");
  auto* xi = sim->add_option("--penalty-xi", given->xi, "penalty formulation: damping ratio (default 1)");
  auto* om = sim->add_option("--penalty-omega", given->omega,
                             "penalty formulation: natural frequency, rad/s (default 10)");
  sim->add_option("--solver", opts->solver, "linear solver: auto (dense up to 16 coordinates, else sparse) | sparse (CHOLMOD ordering and symbolic analysis, Cholesky over them, in dense blocks where L's columns share their patterns) | cholmod (CHOLMOD's numeric factorization too) | dense")
      ->check(CLI::IsMember({"auto", "sparse", "cholmod", "dense"}))
      ->capture_default_str();
  sim->add_option("--set", opts->overrides,
                  "PATH=VALUE: change the model file before it is compiled, e.g. --set forces.fork_spring.stiffness=120e3 "
                  "--set drivers.s.enabled=false --set 'road={type: flat}' (dotted key path of a mapping entry; VALUE is YAML; "
                  "repeatable)")
      ->type_name("PATH=VALUE");
  sim->add_option("--columns", opts->columns,
                  "write only t and these columns (names as in the header below, e.g. out:handlebar_acc.y,v:R.x; "
                  "comma separated or repeated)")
      ->delimiter(',');
  sim->add_option("--every", opts->every, "write every Nth step (the initial state and the last step always)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sim->add_option("--max-halvings", opts->max_halvings, "times a failing step is halved before giving up")
      ->check(CLI::Range(0, 30))
      ->capture_default_str();
  sim->add_flag("--full-newton", opts->full_newton,
                "refactorize the leading matrix at every Newton iteration (default: modified Newton)");
  sim->add_option("--summary-json", opts->summary_json, "also write the summary as JSON to this file");
  sim->add_flag("--quiet,-q", opts->quiet, "no progress lines and no per-retry lines (errors and the summary remain)");
  sim->footer(R"(Output columns (CSV header; the same values in each MCAP message):
  t                      simulated time, s
  <coordinate>           every coordinate of the model: P1.x, P1.y, theta1, u.z, ... (m, rad, -)
  v:<coordinate>         its velocity: v:P1.x, v:theta1, ... (m/s, rad/s, 1/s)
  out:<output>           the model outputs (outputs: in the file): out:tip.x, out:theta1, ...
  out:<element>.<q>      what the force elements report: tires Fx, Fy, Fz (N, contact frame:
                         x forward, y left, z the road normal), Mz (N m), slip_ratio, slip_angle
                         (rad); springs deflection (m, from the free length), rate, force (N)
  kinetic_energy, potential_energy, total_energy
                         J (potential: gravity + stored spring energy, up to a constant)
  constraint_violation   max |Phi| of the positions
  velocity_violation     max |Phi_q qd + Phi_t|
  iterations             Newton iterations of the step that ended at this row (summed over its
                         sub-steps when it was split; 0 for the initial state)
Numbers are written in full precision (shortest text that reads back exactly).
Rows: the initial state (after assembly and velocity projection), then every Nth step
(--every) and always the last step at t = --duration.

MCAP: one channel 'twin/simulation', message encoding json, a jsonschema schema, one
message per written row, log_time = publish_time = simulated time in ns. Fields: t, the
energies, violations and iterations at the top level; coordinates under q, velocities
under v, outputs under out, nested at the dots of their names, so Foxglove plots
/twin/simulation.q.P1.x, /twin/simulation.v.theta1, /twin/simulation.out.tip.y,
/twin/simulation.total_energy.

Inputs (--inputs FILE.csv): header t,<input>,...; one column per model input (a missing
column or a column that is not an input of the model is an error), SI units, t in s
strictly increasing; '#' lines and blank lines are skipped. Values are interpolated
linearly at the end time of each step; the rate is the slope of the segment ending there
and the second derivative is taken as 0 (inputs driving coordinates should be smooth
enough for that). Before the first and after the last row the values are held (rate 0).

Settings: the model file's solver section gives the defaults (formulation, dt, alpha,
tolerance, max_iterations, penalty_xi, penalty_omega); the flags override them.
A step that does not converge is retried over the same interval with the step halved,
up to --max-halvings times; the next interval starts again at the nominal step. If it
still fails, the run stops with the time, iterations and residual, and the output written
so far stays a valid file. Ctrl-C (SIGINT) or SIGTERM also stops cleanly.

Progress on stderr every ~2 s (simulated time, % done, real-time factor) unless --quiet;
at the end one summary line: steps, simulated time, wall time of the integration (model
loading and assembly excluded), real-time factor, mean Newton iterations per accepted step,
retries, max constraint violation, energy drift max |E - E0| (over every step, not only
the written ones); --summary-json FILE writes the same as JSON.

Exit status: 0 done; 1 the integration stopped (no convergence, I/O error, interrupted:
130); 2 bad input (model file: 'twinctl simulate: FILE:LINE: ...', inputs file, options,
inconsistent initial state).)");
  sim->callback([opts, given, &exit_code, dt, form, alpha, tol, maxit, xi, om] {
    SimulateOptions o = *opts;
    if (dt->count()) o.dt = given->dt;
    if (form->count()) o.formulation = given->formulation;
    if (alpha->count()) o.alpha = given->alpha;
    if (tol->count()) o.tolerance = given->tolerance;
    if (maxit->count()) o.max_iterations = given->max_iterations;
    if (xi->count()) o.penalty_xi = given->xi;
    if (om->count()) o.penalty_omega = given->omega;
    exit_code = run_simulate(o);
  });
}

}  // namespace twin::services
