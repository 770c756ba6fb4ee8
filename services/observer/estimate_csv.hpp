#pragma once
// The estimate as CSV, a row per filter update: t; each state coordinate and its standard
// deviation (z, then v: zd, and a: zdd with force estimation); the force estimate; the
// chassis states; each sensor's innovation and its standard deviation (NaN where it did
// not read); the update's NIS and readings used. twinctl estimate and twin-observer --out
// write the same file, so the two compare column by column.
#include <fstream>
#include <string>
#include <vector>

#include "twin/observer/chassis_states.hpp"
#include "twin/observer/config.hpp"
#include "twin/observer/filter.hpp"

namespace twin::services {

class EstimateCsv {
 public:
  // Throws std::runtime_error when the file cannot be written.
  EstimateCsv(const std::string& path, const observer::Filter& f, const observer::ObserverConfig& cfg,
              const observer::ChassisStates* chassis);
  // readings: the update's (NaN ones were not used, as the filter skips them).
  void row(double t, const observer::Filter& f, const std::vector<observer::Measurement>& readings, const observer::UpdateOutcome& u);

 private:
  void header(const observer::Filter& f);
  std::ofstream out_;
  std::vector<std::string> sensor_names_;
  bool header_ = false;
  const observer::ChassisStates* chassis_;
  std::size_t sensors_;
  bool force_;
};

}  // namespace twin::services
