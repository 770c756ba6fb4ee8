#include "services/twinctl/series_input.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "ingest/manifest.hpp"
#include "ingest/session.hpp"
#include "ingest/units.hpp"

namespace twin::services {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string yaml_quote(const std::string& s) { return nlohmann::json(s).dump(); }

std::vector<std::string> csv_header(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw InputProblem(path.string() + ": cannot open the file");
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::vector<std::string> cols;
  std::size_t b = 0;
  for (;;) {
    const std::size_t e = line.find(',', b);
    std::string f = line.substr(b, e == std::string::npos ? std::string::npos : e - b);
    const auto s = f.find_first_not_of(" \t\"");
    const auto t = f.find_last_not_of(" \t\"");
    cols.push_back(s == std::string::npos ? "" : f.substr(s, t - s + 1));
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return cols;
}

// A manifest for a plain file, one channel per column.
ingest::Manifest plain_manifest(const fs::path& path, const std::vector<std::string>& columns,
                                const SeriesInputOptions& o, bool& unit_declared) {
  const std::string ext = lower(path.extension().string());
  std::string type, time_column = o.time_column;
  if (ext == ".csv") {
    type = "csv";
    if (time_column.empty()) {
      const auto header = csv_header(path);
      for (const char* c : {"t", "time", "timestamp", "time_s"}) {
        if (time_column.empty() && std::find(header.begin(), header.end(), c) != header.end()) time_column = c;
      }
      if (time_column.empty() && !header.empty()) time_column = header.front();
    }
  } else if (ext == ".mat") {
    type = "mat";
    if (time_column.empty()) time_column = "t";
  } else if (ext == ".mcap") {
    type = "mcap";
    if (o.topic.empty()) throw InputProblem(path.string() + ": an MCAP file needs --topic (the JSON messages to read)");
  } else {
    throw InputProblem(path.string() + ": unknown file type '" + ext +
                       "' (a session manifest .yaml, or a .csv, .mat or .mcap file)");
  }
  unit_declared = !o.unit.empty();
  std::string unit = o.unit.empty() ? "1" : o.unit;
  std::string quantity = o.quantity;
  if (quantity.empty()) {
    const auto info = ingest::find_unit(unit);
    if (!info) throw InputProblem("--unit '" + unit + "' is not a unit the twin knows");
    quantity = std::string(info->dimension);
  }
  std::string y = "version: 1\nsession: {id: " + yaml_quote(path.stem().string().substr(0, 60)) +
                  ", vehicle_id: offline}\nsources:\n  - name: file\n    type: " + type +
                  "\n    path: " + yaml_quote(fs::absolute(path).string()) + "\n";
  if (type == "mcap") {
    y += "    topic: " + yaml_quote(o.topic) + "\n";
    if (!time_column.empty()) y += "    time: {column: " + yaml_quote(time_column) + ", unit: " + yaml_quote(o.time_unit) + "}\n";
  } else {
    y += "    time: {column: " + yaml_quote(time_column) + ", unit: " + yaml_quote(o.time_unit) + "}\n";
  }
  y += "    channels:\n";
  for (const auto& c : columns) {
    y += "      - {name: " + yaml_quote(c.substr(0, 63)) + ", column: " + yaml_quote(c) + ", quantity: " + yaml_quote(quantity) +
         ", unit: " + yaml_quote(unit) + "}\n";
  }
  try {
    return ingest::Manifest::parse(y, path);
  } catch (const ingest::InputError& e) {
    throw InputProblem(e.what());
  }
}

}  // namespace

std::vector<Series> load_series(const std::string& file, const std::vector<std::string>& columns,
                                const SeriesInputOptions& o) {
  const fs::path path(file);
  if (!fs::exists(path)) throw InputProblem(file + ": file not found");
  const std::string ext = lower(path.extension().string());
  ingest::Manifest manifest;
  bool unit_declared = true;
  try {
    manifest = (ext == ".yaml" || ext == ".yml") ? ingest::Manifest::load(path)
                                                 : plain_manifest(path, columns, o, unit_declared);
  } catch (const ingest::InputError& e) {
    throw InputProblem(e.what());
  }
  // Channel of each column.
  std::vector<Series> out(columns.size());
  std::map<std::uint32_t, std::size_t> slot;  // channel id -> index in out
  std::map<std::string, std::size_t> by_column;  // source column -> index in out (for issues)
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const ingest::ChannelSpec* spec = nullptr;
    for (const auto& ch : manifest.channels) {
      if (ch.name == columns[i]) spec = &ch;
    }
    if (!spec) {
      std::string names;
      for (const auto& ch : manifest.channels) names += (names.empty() ? "" : ", ") + ch.name;
      throw InputProblem(file + ": no channel '" + columns[i] + "' (channels: " + names + ")");
    }
    if (!spec->bywire_role.empty()) throw InputProblem(file + ": channel '" + columns[i] + "' is a by-wire command");
    Series& s = out[i];
    s.file = file;
    s.unit_declared = unit_declared;
    s.meta.name = columns[i];
    s.meta.quantity = unit_declared ? spec->quantity : "";
    s.meta.unit = unit_declared ? spec->si_unit : "";
    s.meta.source_unit = unit_declared ? spec->unit : "";
    s.meta.body = spec->body;
    s.meta.location = spec->location;
    s.meta.axis = spec->axis;
    s.meta.rate_hz = spec->rate_hz;
    s.meta.provenance = manifest.sources.at(spec->source).label() + ":" + spec->column;
    s.rate_hz = spec->rate_hz;
    slot[spec->id] = i;
    by_column[spec->column] = i;
  }

  // Per-sample problems of our columns, or of whole rows, are errors here.
  std::string first_problem;
  ingest::Diagnostics diagnostics;
  diagnostics.set_sink([&](const ingest::Issue& issue) {
    if (!first_problem.empty()) return;
    const bool ours = issue.where.field.empty() || by_column.count(issue.where.field) > 0;
    const bool time_field = issue.reason.find("time") != std::string::npos;
    if (ours || time_field) first_problem = issue.str();
  });
  try {
    ingest::SessionReader reader(manifest, diagnostics);
    ingest::SessionEvent ev;
    while (reader.next(ev) == ingest::SessionReader::Status::event) {
      const auto* b = std::get_if<ingest::ChannelBatch>(&ev.data);
      if (!b) continue;
      const auto it = slot.find(b->channel);
      if (it == slot.end()) continue;
      Series& s = out[it->second];
      if (s.t_ns.empty()) s.period_ps = b->period_ps;
      if (b->values.size() > 1 && b->period_ps != s.period_ps) s.period_ps = 0;
      for (std::size_t k = 0; k < b->values.size(); ++k) {
        s.t_ns.push_back(b->time_at(k));
        s.v.push_back(b->values[k]);
      }
    }
  } catch (const ingest::InputError& e) {
    throw InputProblem(e.what());
  }
  if (!first_problem.empty()) {
    throw InputProblem(first_problem + " (the sample is skipped by the ingest, so a metric over this span would be "
                                       "wrong; fix the file or choose a span without it)");
  }
  for (auto& s : out) {
    if (s.v.size() < 2) throw InputProblem(file + ": column '" + s.meta.name + "' has fewer than 2 samples");
    for (std::size_t i = 0; i < s.v.size(); ++i) {
      if (!std::isfinite(s.v[i])) {
        throw InputProblem(file + ": column '" + s.meta.name + "': sample " + std::to_string(i) + " is not finite");
      }
    }
    // Gaps: a step above 1.5 nominal (or median) periods.
    double period_ns = s.rate_hz > 0 ? 1e9 / s.rate_hz : 0.0;
    if (period_ns <= 0) {
      std::vector<std::int64_t> steps(s.t_ns.size() - 1);
      for (std::size_t i = 1; i < s.t_ns.size(); ++i) steps[i - 1] = s.t_ns[i] - s.t_ns[i - 1];
      std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2), steps.end());
      period_ns = static_cast<double>(steps[steps.size() / 2]);
    }
    if (!o.allow_gaps && period_ns > 0) {
      for (std::size_t i = 1; i < s.t_ns.size(); ++i) {
        const double dt = static_cast<double>(s.t_ns[i] - s.t_ns[i - 1]);
        if (dt > 1.5 * period_ns) {
          char buf[256];
          std::snprintf(buf, sizeof buf, "gap in time before sample %zu (t = %.6f s): %.6f s since the previous "
                                         "sample, the sample period is %.6f s",
                        i, s.time_s(i), dt * 1e-9, period_ns * 1e-9);
          throw InputProblem(file + ": column '" + s.meta.name + "': " + buf);
        }
      }
    }
  }
  return out;
}

double series_rate(const Series& s, double requested) {
  const double n = static_cast<double>(s.t_ns.size() - 1);
  const double mean_step = static_cast<double>(s.t_ns.back() - s.t_ns.front()) * 1e-9 / n;
  const double from_times = mean_step > 0 ? 1.0 / mean_step : 0.0;
  if (requested > 0) {
    if (from_times > 0 && std::abs(from_times - requested) > 1e-3 * requested) {
      throw InputProblem(s.file + ": column '" + s.meta.name + "': --fs " + std::to_string(requested) +
                         " Hz, but its times give " + std::to_string(from_times) + " Hz");
    }
    return requested;
  }
  if (s.rate_hz > 0) return s.rate_hz;
  if (s.period_ps > 0) return 1e12 / static_cast<double>(s.period_ps);  // uniform batches: the exact period
  // Uniform within 1 % of the mean step.
  for (std::size_t i = 1; i < s.t_ns.size(); ++i) {
    const double dt = static_cast<double>(s.t_ns[i] - s.t_ns[i - 1]) * 1e-9;
    if (std::abs(dt - mean_step) > 0.01 * mean_step) {
      throw InputProblem(s.file + ": column '" + s.meta.name + "': irregular sample times (step " +
                         std::to_string(dt) + " s before sample " + std::to_string(i) + ", mean " +
                         std::to_string(mean_step) + " s); give --fs or resample");
    }
  }
  return from_times;
}

}  // namespace twin::services
