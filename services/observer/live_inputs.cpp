#include "services/observer/live_inputs.hpp"

#include <algorithm>
#include <stdexcept>

#include "ingest/units.hpp"

namespace twin::services {

InputHold parse_input_hold(const std::string& s) {
  if (s == "held") return InputHold::held;
  if (s == "linear") return InputHold::linear;
  throw std::invalid_argument("input hold '" + s + "': expected held or linear");
}

InputUnit input_unit(const mbs::InputInfo& in, const mbs::Model& m) {
  const std::string unit = in.unit.empty() ? "1" : in.unit;
  const auto u = ingest::find_unit(unit);
  if (!u) throw std::invalid_argument(m.where() + ": input '" + in.name + "' has unit '" + unit + "', which sessions do not know");
  return {std::string(u->dimension), u->factor, u->offset};
}

LiveInputs::LiveInputs(const mbs::Model& m, InputHold hold) : hold_(hold) {
  for (const auto& in : m.inputs) {
    const InputUnit u = input_unit(in, m);
    Input i;
    i.factor = u.factor;
    i.offset = u.offset;
    inputs_.push_back(std::move(i));
  }
}

void LiveInputs::add(int input, std::int64_t t_ns, double value_si) {
  Input& in = inputs_.at(static_cast<std::size_t>(input));
  const double v = (value_si - in.offset) / in.factor;  // SI on the wire -> the input's unit
  // (In order, mostly: appended; a sample older than the last is put in its place, and one
  // at a time already seen replaces it.)
  const auto it = std::lower_bound(in.t_ns.begin(), in.t_ns.end(), t_ns);
  const auto k = it - in.t_ns.begin();
  if (it != in.t_ns.end() && *it == t_ns) {
    in.value[static_cast<std::size_t>(k)] = v;
    return;
  }
  in.t_ns.insert(it, t_ns);
  in.value.insert(in.value.begin() + k, v);
}

void LiveInputs::evaluate(double t, mbs::Data& d) const {
  for (std::size_t i = 0; i < inputs_.size(); ++i) {
    const Input& in = inputs_[i];
    const auto e = static_cast<Eigen::Index>(i);
    d.input_accel[e] = 0.0;
    if (in.t_ns.empty()) continue;  // (no command yet: the model's initial input)
    auto time = [&](std::size_t k) { return 1e-9 * static_cast<double>(in.t_ns[k] - origin_ns_); };
    const std::size_t n = in.t_ns.size();
    // The first sample at or after t (as InputTable: the segment that ends there).
    const auto at = std::partition_point(in.t_ns.begin(), in.t_ns.end(),
                                         [&](std::int64_t s) { return 1e-9 * static_cast<double>(s - origin_ns_) < t; });
    const auto k1 = static_cast<std::size_t>(at - in.t_ns.begin());
    if (k1 == 0 || n == 1) {
      d.input_value[e] = in.value.front();
      d.input_rate[e] = 0.0;
    } else if (k1 == n) {
      d.input_value[e] = in.value.back();
      d.input_rate[e] = 0.0;
    } else if (hold_ == InputHold::held) {
      d.input_value[e] = time(k1) == t ? in.value[k1] : in.value[k1 - 1];
      d.input_rate[e] = 0.0;
    } else {
      const std::size_t k0 = k1 - 1;
      const double s = (in.value[k1] - in.value[k0]) / (time(k1) - time(k0));
      d.input_value[e] = in.value[k0] + s * (t - time(k0));
      d.input_rate[e] = s;
    }
  }
}

}  // namespace twin::services
