#include "twin/observer/state_outputs.hpp"

#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

namespace twin::observer {

StateOutputs::StateOutputs(const mbs::Model& m, const std::string& chassis_body) : m_(&m), forces_(m) {
  const auto add = [&](const std::string& name, const std::string& csv, const std::string& unit, bool has_std) {
    names_.push_back(name);
    csv_names_.push_back(csv);
    units_.push_back(unit);
    has_std_.push_back(has_std);
  };
  if (!chassis_body.empty()) {
    chassis_ = std::make_unique<ChassisStates>(m, chassis_body);
    n_chassis_ = chassis_->names().size();
    for (std::size_t k = 0; k < n_chassis_; ++k) add(chassis_->names()[k], "chassis:" + chassis_->names()[k], chassis_->units()[k], true);
  }
  const auto names = mbs::output_names(m);
  const auto units = mbs::output_units(m);
  const auto order = mbs::output_derivatives(m);
  n_model_ = names.size();
  for (std::size_t k = 0; k < n_model_; ++k) add(names[k], "out:" + names[k], units[k], order[k] < 2);
  for (std::size_t k = 0; k < forces_.size(); ++k) add(forces_.names()[k], "out:" + forces_.names()[k], forces_.units()[k], true);
  std::set<std::string> seen;
  for (const auto& n : names_)
    if (!seen.insert(n).second)
      throw std::invalid_argument("two outputs of " + m.where() + " are named '" + n +
                                  "' (the chassis states, the model's outputs: and its force elements' '<label>.<quantity>' share one list): rename one");
}

std::vector<double> StateOutputs::read(const mbs::Data& d) const {
  std::vector<double> out(names_.size());
  if (chassis_) {
    const std::vector<double> c = chassis_->read(d);
    std::copy(c.begin(), c.end(), out.begin());
  }
  if (n_model_) mbs::evaluate_outputs(*m_, d, out.data() + n_chassis_);
  if (forces_.size()) forces_.read(d, out.data() + n_chassis_ + n_model_);
  return out;
}

void StateOutputs::evaluate(Filter& f, Values& out) const {
  out.value = read(f.estimate());
  out.std = f.std_of([this](const mbs::Data& x) { return read(x); });
  for (std::size_t k = 0; k < out.std.size(); ++k)
    if (!has_std_[k]) out.std[k] = std::numeric_limits<double>::quiet_NaN();
}

}  // namespace twin::observer
