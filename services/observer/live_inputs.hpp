#pragma once
// A model's inputs from by-wire samples as they arrive: per input, the samples so far (in
// source time, SI on the wire, converted to the input's unit), evaluated at the filter's
// step times either held (the last sample at or before t) or linearly interpolated (as
// models::InputTable does, which twinctl estimate uses offline: the same values and
// rates). Before an input's first sample and after its last the value is held.
#include <cstdint>
#include <string>
#include <vector>

#include "twin/mbs/data.hpp"
#include "twin/mbs/model.hpp"

namespace twin::services {

// The manifest quantity of a model input's unit ("rad" -> angle, "bar" -> pressure, "1"
// -> dimensionless) and its SI factor and offset (value_SI = factor v + offset). Throws
// std::invalid_argument when sessions do not know the unit.
struct InputUnit {
  std::string quantity;
  double factor = 1.0, offset = 0.0;
};
InputUnit input_unit(const mbs::InputInfo& in, const mbs::Model& m);

enum class InputHold { held, linear };
InputHold parse_input_hold(const std::string& s);  // "held" | "linear"; throws otherwise

class LiveInputs {
 public:
  LiveInputs() = default;
  // Throws std::invalid_argument when an input's unit is one sessions do not know.
  LiveInputs(const mbs::Model& m, InputHold hold);
  // A sample of input i at t_ns (ns, the session's clock) in SI units.
  void add(int input, std::int64_t t_ns, double value_si);
  // Times are seconds from this origin (the session's first sensor sample); samples that
  // came before it are kept.
  void set_origin(std::int64_t origin_ns) { origin_ns_ = origin_ns; }
  bool empty() const { return inputs_.empty(); }
  int size() const { return static_cast<int>(inputs_.size()); }
  // Samples of input i so far, and the time of its newest (INT64_MIN: none).
  std::size_t samples(int input) const { return inputs_[static_cast<std::size_t>(input)].t_ns.size(); }
  std::int64_t newest_ns(int input) const {
    const auto& t = inputs_[static_cast<std::size_t>(input)].t_ns;
    return t.empty() ? INT64_MIN : t.back();
  }
  // d.input_value, input_rate (linear: the slope of the segment that ends at t; held: 0)
  // and input_accel (0) at t s from the origin.
  void evaluate(double t, mbs::Data& d) const;

 private:
  struct Input {
    std::vector<std::int64_t> t_ns;  // increasing
    std::vector<double> value;       // in the input's unit
    double factor = 1.0, offset = 0.0;
  };
  std::vector<Input> inputs_;
  InputHold hold_ = InputHold::linear;
  std::int64_t origin_ns_ = 0;
};

}  // namespace twin::services
