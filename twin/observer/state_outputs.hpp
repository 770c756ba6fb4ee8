#pragma once
// The named outputs of an estimate, as twin/state publishes them and the estimate CSV
// writes them, each with its standard deviation from the filter's covariance
// (Filter::std_of):
//  - the chassis states (ChassisStates), when the observer file names a chassis body;
//  - the model file's outputs (outputs: points, coordinates, their rates);
//  - what the force elements report (mbs::ForceOutputs): the tires' forces and slips,
//    the springs' deflections (suspension travel), rates and forces.
// Outputs of accelerations have no standard deviation (NaN): the filter's state is
// positions and velocities, and the acceleration its model gives is not re-solved for
// each perturbation of them.
#include <memory>
#include <string>
#include <vector>

#include "twin/mbs/data.hpp"
#include "twin/mbs/force_outputs.hpp"
#include "twin/mbs/model.hpp"
#include "twin/observer/chassis_states.hpp"
#include "twin/observer/filter.hpp"

namespace twin::observer {

class StateOutputs {
 public:
  // chassis_body "": no chassis states. select: the names or shell patterns (tire_*.Fz) of
  // the outputs to keep, empty: all. Throws std::invalid_argument on an unknown chassis
  // body, a pattern that matches no output (naming the outputs there are), or when two
  // outputs would share a name.
  StateOutputs(const mbs::Model& m, const std::string& chassis_body, const std::vector<std::string>& select = {});
  std::size_t size() const { return names_.size(); }
  bool empty() const { return names_.empty(); }
  // Names on twin/state: "forward_velocity", "cog.x", "tire_fl.Fz".
  const std::vector<std::string>& names() const { return names_; }
  // Column names of the estimate CSV: "chassis:forward_velocity", "out:cog.x",
  // "out:tire_fl.Fz" (twinctl simulate writes the model's outputs as out: too).
  const std::vector<std::string>& csv_names() const { return csv_names_; }
  const std::vector<std::string>& units() const { return units_; }
  const ChassisStates* chassis() const { return chassis_.get(); }

  // size() values at the state d.
  std::vector<double> read(const mbs::Data& d) const;
  // The values at the filter's estimate, and their standard deviations, computed again
  // when std_period_s of source time has passed since out's last (0: every time; out's
  // first, or when time went back); in between out keeps the last. The coordinates' and
  // velocities' standard deviations (Filter::coordinate_std, twin/state's q_std, qd_std)
  // follow the same schedule.
  struct Values {
    std::vector<double> value, std;
    Eigen::VectorXd q_std, qd_std;
    double std_time = 0.0;  // s, the estimate's time of std
  };
  void evaluate(Filter& f, Values& out, double std_period_s) const;

 private:
  const mbs::Model* m_;
  std::unique_ptr<ChassisStates> chassis_;
  mbs::ForceOutputs forces_;
  std::size_t n_chassis_ = 0, n_model_ = 0;
  std::vector<std::string> names_, csv_names_, units_;
  std::vector<bool> has_std_;
  std::vector<std::size_t> keep_;  // of all outputs, the selected (empty: all)
  std::size_t n_all_ = 0;
  bool need_chassis_ = true, need_model_ = true;
  std::vector<bool> force_wanted_;  // by force output (empty: all)
};

}  // namespace twin::observer
