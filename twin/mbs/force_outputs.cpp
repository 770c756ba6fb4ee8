#include "twin/mbs/force_outputs.hpp"

namespace twin::mbs {

ForceOutputs::ForceOutputs(const Model& m) : m_(&m) {
  for (std::size_t e = 0; e < m.forces.size(); ++e) {
    const auto q = m.forces[e]->quantities();
    if (q.empty()) continue;
    elements_.push_back(static_cast<int>(e));
    offset_.push_back(names_.size());
    for (const auto& k : q) {
      names_.push_back(m.forces[e]->label() + "." + k.name);
      units_.push_back(k.unit);
    }
  }
}

void ForceOutputs::read(const Data& d, double* out, const std::vector<bool>* wanted) const {
  const EvalContext x = context_of(d);  // outside a step: each element answers for its current state
  for (std::size_t k = 0; k < elements_.size(); ++k) {
    if (wanted) {
      const std::size_t end = k + 1 < elements_.size() ? offset_[k + 1] : names_.size();
      bool any = false;
      for (std::size_t i = offset_[k]; i < end && !any; ++i) any = (*wanted)[i];
      if (!any) continue;
    }
    m_->forces[static_cast<std::size_t>(elements_[k])]->report(x, out + offset_[k]);
  }
}

}  // namespace twin::mbs
