#pragma once
// The quantities a Model's force elements report (Force::report): a tire's forces and
// slips, a spring's deflection and force. Named "<element label>.<quantity>"
// ("tire_fl.Fz", "spring_fl.deflection"), in the model's element order, so the twin's
// estimate and twinctl simulate write the same names.
#include <string>
#include <vector>

#include "twin/mbs/data.hpp"
#include "twin/mbs/model.hpp"

namespace twin::mbs {

class ForceOutputs {
 public:
  explicit ForceOutputs(const Model& m);
  std::size_t size() const { return names_.size(); }
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<std::string>& units() const { return units_; }
  // size() values at the state d (its time, coordinates, velocities, inputs and the force
  // elements' own states, as the last step left them), written to out. With `wanted`
  // (size(), by output), an element none of whose outputs is wanted is not evaluated (its
  // entries of out are left as they are).
  void read(const Data& d, double* out, const std::vector<bool>* wanted = nullptr) const;

 private:
  const Model* m_;
  std::vector<int> elements_;       // forces that report
  std::vector<std::size_t> offset_;  // their first value in the output
  std::vector<std::string> names_, units_;
};

}  // namespace twin::mbs
