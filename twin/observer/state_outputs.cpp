#include "twin/observer/state_outputs.hpp"

#include <fnmatch.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

namespace twin::observer {

StateOutputs::StateOutputs(const mbs::Model& m, const std::string& chassis_body, const std::vector<std::string>& select)
    : m_(&m), forces_(m) {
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
  n_all_ = names_.size();
  if (select.empty()) return;
  std::vector<bool> kept(n_all_, false);
  for (const auto& pattern : select) {
    bool any = false;
    for (std::size_t k = 0; k < n_all_; ++k)
      if (fnmatch(pattern.c_str(), names_[k].c_str(), 0) == 0) kept[k] = any = true;
    if (!any) {
      std::string known;
      for (const auto& n : names_) known += (known.empty() ? "" : ", ") + n;
      throw std::invalid_argument("outputs.select: '" + pattern + "' matches none of the outputs of " + m.where() + " (" + known + ")");
    }
  }
  const auto filter = [&](auto& v) {
    std::size_t j = 0;
    for (std::size_t k = 0; k < n_all_; ++k)
      if (kept[k]) v[j++] = v[k];
    v.resize(j);
  };
  for (std::size_t k = 0; k < n_all_; ++k)
    if (kept[k]) keep_.push_back(k);
  // What need not be evaluated at all (the std's 2n + 1 evaluations of every output).
  need_chassis_ = std::find(kept.begin(), kept.begin() + static_cast<std::ptrdiff_t>(n_chassis_), true) != kept.begin() + static_cast<std::ptrdiff_t>(n_chassis_);
  need_model_ = std::find(kept.begin() + static_cast<std::ptrdiff_t>(n_chassis_), kept.begin() + static_cast<std::ptrdiff_t>(n_chassis_ + n_model_), true) !=
                kept.begin() + static_cast<std::ptrdiff_t>(n_chassis_ + n_model_);
  force_wanted_.assign(kept.begin() + static_cast<std::ptrdiff_t>(n_chassis_ + n_model_), kept.end());
  filter(names_);
  filter(csv_names_);
  filter(units_);
  filter(has_std_);
}

std::vector<double> StateOutputs::read(const mbs::Data& d) const {
  std::vector<double> out(n_all_);
  if (chassis_ && need_chassis_) {
    const std::vector<double> c = chassis_->read(d);
    std::copy(c.begin(), c.end(), out.begin());
  }
  if (n_model_ && need_model_) mbs::evaluate_outputs(*m_, d, out.data() + n_chassis_);
  if (forces_.size()) forces_.read(d, out.data() + n_chassis_ + n_model_, force_wanted_.empty() ? nullptr : &force_wanted_);
  if (keep_.empty()) return out;
  for (std::size_t j = 0; j < keep_.size(); ++j) out[j] = out[keep_[j]];
  out.resize(keep_.size());
  return out;
}

void StateOutputs::evaluate(Filter& f, Values& out, double std_period_s) const {
  out.value = read(f.estimate());
  const double t = f.estimate().t, since = t - out.std_time;
  // (Half a microsecond short of the period: source times in ns, a rate's period in s.)
  if (out.std.size() == names_.size() && out.q_std.size() == m_->nq && since >= 0.0 && since < std_period_s - 5e-7) return;
  out.std_time = t;
  f.coordinate_std(out.q_std, out.qd_std);
  out.std = f.std_of([this](const mbs::Data& x) { return read(x); });
  for (std::size_t k = 0; k < out.std.size(); ++k)
    if (!has_std_[k]) out.std[k] = std::numeric_limits<double>::quiet_NaN();
}

}  // namespace twin::observer
