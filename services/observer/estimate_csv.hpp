#pragma once
// The estimate as CSV, a row per filter update: t; each state coordinate and its standard
// deviation (z, then v: zd, and a: zdd with force estimation); the force estimate; the
// state's named outputs (observer::StateOutputs: chassis:<state>, out:<output>, each with
// its standard deviation); each sensor's innovation and its
// standard deviation (NaN where it did not read); the update's NIS and readings used; the source time (ns, the session's clock,
// for comparisons against the session's other channels). twinctl estimate and twin-observer --out
// write the same file, so the two compare column by column.
#include <fstream>
#include <string>
#include <vector>

#include "services/observer/twin_engine.hpp"
#include "twin/observer/state_outputs.hpp"
#include "twin/observer/config.hpp"
#include "twin/observer/filter.hpp"

namespace twin::services {

class EstimateCsv {
 public:
  // Throws std::runtime_error when the file cannot be written.
  EstimateCsv(const std::string& path, const observer::Filter& f, const observer::ObserverConfig& cfg,
              const observer::StateOutputs* outputs);
  // The update's row (its NaN readings were not used, as the filter skips them), with the
  // outputs' values at the update (null: none, when the file was made without outputs).
  void row(const EngineUpdate& up, observer::Filter& f, const observer::StateOutputs::Values* outputs);

 private:
  void header(const observer::Filter& f);
  std::ofstream out_;
  std::vector<std::string> sensor_names_;
  bool header_ = false;
  const observer::StateOutputs* outputs_;
  std::size_t sensors_;
  bool force_;
};

}  // namespace twin::services
