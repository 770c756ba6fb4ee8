#include "twin/models/input_table.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string_view>

namespace twin::models {

namespace {

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return std::string(s.substr(b, e - b + 1));
}

std::string join_names(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "'" : ", '") + x + "'";
  return s;
}

std::string fmt_g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

InputTable::InputTable(std::vector<double> t, std::vector<std::vector<double>> values, const std::string& source)
    : t_(std::move(t)), values_(std::move(values)) {
  for (size_t k = 1; k < t_.size(); ++k)
    if (!(t_[k] > t_[k - 1]))
      throw std::invalid_argument(source + ": input sample at t = " + fmt_g(t_[k]) + " s does not come after t = " +
                                  fmt_g(t_[k - 1]) + " s (time must increase)");
  for (const auto& v : values_)
    if (v.size() != t_.size()) throw std::invalid_argument(source + ": an input has " + std::to_string(v.size()) +
                                                           " samples for " + std::to_string(t_.size()) + " times");
}

InputTable InputTable::load_csv(const std::string& path, const mbs::Model& m) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot open the inputs file");
  std::string line;
  int lineno = 0, header_line = 0;
  std::vector<std::string> header;
  std::vector<double> t;
  std::vector<std::vector<double>> columns;
  std::vector<int> lines;  // file line of each row
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string stripped = trim(line);
    if (stripped.empty() || stripped[0] == '#') continue;
    std::vector<std::string> fields;
    std::size_t start = 0;
    while (true) {
      const auto comma = line.find(',', start);
      fields.push_back(trim(std::string_view(line).substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    if (header.empty()) {
      header = fields;
      header_line = lineno;
      if (header[0] != "t")
        throw std::invalid_argument(where + "the header must start with the time column 't' (s), got '" + header[0] +
                                    "' (expected: t,<input name>,...)");
      std::set<std::string> seen;
      for (std::size_t k = 0; k < header.size(); ++k) {
        if (header[k].empty()) throw std::invalid_argument(where + "column " + std::to_string(k + 1) + " has no name");
        if (!seen.insert(header[k]).second) throw std::invalid_argument(where + "column '" + header[k] + "' appears twice");
      }
      columns.resize(header.size() - 1);
      continue;
    }
    if (fields.size() != header.size())
      throw std::invalid_argument(where + std::to_string(fields.size()) + " fields, the header has " + std::to_string(header.size()));
    double row_t = 0.0;
    for (std::size_t k = 0; k < fields.size(); ++k) {
      const std::string& f = fields[k];
      double v = 0.0;
      const auto r = std::from_chars(f.data(), f.data() + f.size(), v);
      if (f.empty() || r.ec != std::errc() || r.ptr != f.data() + f.size())
        throw std::invalid_argument(where + "column '" + header[k] + "': '" + f + "' is not a number");
      if (!std::isfinite(v)) throw std::invalid_argument(where + "column '" + header[k] + "': " + f + " is not a finite number");
      if (k == 0) {
        row_t = v;
      } else {
        columns[k - 1].push_back(v);
      }
    }
    if (!t.empty() && !(row_t > t.back())) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "t = %.17g s does not come after the previous row's t = %.17g s (time must increase)",
                    row_t, t.back());
      throw std::invalid_argument(where + buf);
    }
    t.push_back(row_t);
    lines.push_back(lineno);
  }
  if (header.empty()) throw std::invalid_argument(path + ": empty inputs file (expected a header t,<input name>,... and rows)");
  if (t.empty()) throw std::invalid_argument(path + ": no data rows after the header");

  // Columns <-> model inputs.
  std::vector<std::string> known;
  for (const auto& i : m.inputs) known.push_back(i.name + (i.unit.empty() ? "" : " [" + i.unit + "]"));
  const std::string inputs_are = m.inputs.empty() ? "the model has no inputs" : "the model's inputs: " + join_names(known);
  std::vector<std::string> unknown;
  for (std::size_t k = 1; k < header.size(); ++k)
    if (m.input_index(header[k]) < 0) unknown.push_back(header[k]);
  if (!unknown.empty())
    throw std::invalid_argument(path + ":" + std::to_string(header_line) + ": column" + (unknown.size() > 1 ? "s " : " ") +
                                join_names(unknown) + (unknown.size() > 1 ? " are not inputs" : " is not an input") + " of " +
                                m.where() + " (" + inputs_are + ")");
  std::vector<std::vector<double>> values(m.inputs.size());
  std::vector<std::string> missing;
  for (std::size_t i = 0; i < m.inputs.size(); ++i) {
    const auto it = std::find(header.begin() + 1, header.end(), m.inputs[i].name);
    if (it == header.end()) {
      missing.push_back(m.inputs[i].name);
      continue;
    }
    values[i] = std::move(columns[static_cast<size_t>(it - header.begin()) - 1]);
    // Declared ranges (the model file's inputs: {range: [min, max]}).
    const auto& info = m.inputs[i];
    for (std::size_t r = 0; r < values[i].size(); ++r)
      if (values[i][r] < info.min || values[i][r] > info.max)
        throw std::invalid_argument(path + ":" + std::to_string(lines[r]) + ": column '" + info.name + "': " + fmt_g(values[i][r]) +
                                    (info.unit.empty() || info.unit == "1" ? "" : " " + info.unit) +
                                    " is outside the input's declared range [" + fmt_g(info.min) + ", " + fmt_g(info.max) +
                                    "] (" + m.where() + ")");
  }
  if (!missing.empty())
    throw std::invalid_argument(path + ":" + std::to_string(header_line) + ": no column for model input" +
                                (missing.size() > 1 ? "s " : " ") + join_names(missing) + " of " + m.where() +
                                " (every input needs a column; " + inputs_are + ")");
  return InputTable(std::move(t), std::move(values), path);
}

void InputTable::evaluate(double t, mbs::Data& d) const {
  if (t_.empty()) return;
  const std::size_t n = t_.size();
  std::size_t k0 = 0, k1 = 0;
  bool hold = false;
  if (n == 1 || t < t_.front()) {
    hold = true;
  } else if (t > t_.back()) {
    hold = true;
    k0 = n - 1;
  } else {
    k1 = static_cast<std::size_t>(std::lower_bound(t_.begin(), t_.end(), t) - t_.begin());
    if (k1 == 0) k1 = 1;
    k0 = k1 - 1;
  }
  for (std::size_t i = 0; i < values_.size(); ++i) {
    const auto& v = values_[i];
    const auto e = static_cast<Eigen::Index>(i);
    if (hold) {
      d.input_value[e] = v[k0];
      d.input_rate[e] = 0.0;
    } else {
      const double h = t_[k1] - t_[k0];
      const double s = (v[k1] - v[k0]) / h;
      d.input_value[e] = v[k0] + s * (t - t_[k0]);
      d.input_rate[e] = s;
    }
    d.input_accel[e] = 0.0;
  }
}

}  // namespace twin::models
