#pragma once
// Drivetrain force elements.
//
// Speed control through an open differential: the coordinates (wheel spin angles, rad)
// get equal torques tau = -gain (mean of their rates - commanded rate), so the mean wheel
// speed follows the command (time constant ~ wheel inertia / gain) while each wheel is
// free to turn faster or slower than the other in a curve, as an open differential lets
// it. A speed-controlled motor (an ESC holding the commanded speed) behind a differential.
#include <string>
#include <vector>

#include "twin/mbs/model_builder.hpp"
#include "twin/mbs/time_function.hpp"

namespace twin::models {

// The coordinates' indices, refusing an empty list or one named twice (ModelError
// naming `what`): the check every drivetrain element makes of its spin coordinates.
std::vector<int> coordinate_dofs(const std::vector<mbs::CoordId>& coords, const std::string& what);

// gain in N m s/rad (> 0); rate: the commanded spin rate, rad/s (a time function or an
// input). Throws ModelError on an empty or repeated coordinate list or a bad gain.
void add_speed_control(mbs::ModelBuilder& b, const std::string& label, const std::vector<mbs::CoordId>& coords,
                       const mbs::TimeFunction& rate, double gain);

}  // namespace twin::models
