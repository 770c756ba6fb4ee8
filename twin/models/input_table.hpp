#pragma once
// Model inputs over time (by-wire commands: steer, throttle, brake, ...): rows of
// (t, value per input), linearly interpolated. twinctl simulate reads them from a CSV
// file; the observers rebuild them from a session's by-wire channels.
#include <string>
#include <vector>

#include "twin/mbs/data.hpp"
#include "twin/mbs/model.hpp"

namespace twin::models {

class InputTable {
 public:
  InputTable() = default;
  // Reads t,<input>,... rows (header first; '#' lines and blank lines skipped). Every
  // model input needs a column, every column must be an input, values within the inputs'
  // declared ranges, t strictly increasing. Throws std::invalid_argument naming the file,
  // line and column.
  static InputTable load_csv(const std::string& path, const mbs::Model& m);
  // From samples: t strictly increasing, values[i] the samples of model input i (as many
  // as t). Throws std::invalid_argument (naming `source`) otherwise.
  InputTable(std::vector<double> t, std::vector<std::vector<double>> values, const std::string& source);

  bool empty() const { return t_.empty(); }
  double first() const { return t_.front(); }
  double last() const { return t_.back(); }
  const std::vector<double>& times() const { return t_; }
  const std::vector<double>& values(int input) const { return values_[static_cast<size_t>(input)]; }

  // Sets d.input_value (the interpolant at t), d.input_rate (the slope of the segment that
  // ends at t; at the first row the first segment's) and d.input_accel (0). Before the
  // first and after the last row the values are held (rate 0). No-op when empty.
  void evaluate(double t, mbs::Data& d) const;

 private:
  std::vector<double> t_;
  std::vector<std::vector<double>> values_;  // per model input
};

}  // namespace twin::models
