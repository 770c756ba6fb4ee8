#pragma once
// What vehicle engineers read off an estimate: the chassis's velocities, angular rates and
// sideslip, from any state of the model. Spatial models: the velocity of the chassis
// frame's origin point and the angular velocity, both in the chassis axes (the world axes
// of the model file's reference configuration, turned with the body: x forward, y left,
// z up for the cars), and the sideslip
// atan2(v_y, v_x) at that point. Planar models (x forward, y up): the origin's velocity in
// world axes and the angular rate about z.
#include <string>
#include <vector>

#include "twin/mbs/data.hpp"
#include "twin/mbs/model.hpp"

namespace twin::observer {

class ChassisStates {
 public:
  // Throws std::invalid_argument naming the body when the model has no such body, or a
  // spatial one without three basis vectors.
  ChassisStates(const mbs::Model& m, const std::string& body);
  const std::string& body() const { return body_->name; }
  // forward_velocity, lateral_velocity, vertical_velocity, roll_rate, pitch_rate,
  // yaw_rate, sideslip (spatial); forward_velocity, vertical_velocity, pitch_rate (planar).
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<std::string>& units() const { return units_; }
  // names().size() values of the state d.
  std::vector<double> read(const mbs::Data& d) const;

 private:
  const mbs::Model* m_;
  const mbs::BodyInfo* body_ = nullptr;
  std::vector<std::string> names_, units_;
  mbs::Mat3 ref_inverse_ = mbs::Mat3::Identity();  // of the body's reference basis
};

}  // namespace twin::observer
