// The scooter model file (twin/models/scooter.yaml) and the planar wheel element:
// static equilibrium (tire loads = weight), front suspension sag against the hand
// calculation, the ring-contact geometry over a step, and the messages for bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "twin/mbs/integrator.hpp"
#include "twin/models/model_file.hpp"
#include "twin/models/wheel.hpp"
#include "tests/unit/models_test_support.hpp"
#include "twin/road/profile.hpp"

namespace twin::models {
namespace {

using mbs::Data;
using mbs::Model;

const std::string kScooter = std::string(TWIN_SOURCE_DIR) + "/twin/models/scooter.yaml";

std::shared_ptr<const Model> scooter(std::vector<std::string> overrides) {
  return std::make_shared<const Model>(load_model(kScooter, overrides));
}

// At rest on flat ground: no drive, no initial speed.
std::vector<std::string> at_rest(std::vector<std::string> more = {}) {
  std::vector<std::string> o = {"road={type: flat}", "drivers.theta_r={type: constant, value: 0}", "initial={}"};
  o.insert(o.end(), more.begin(), more.end());
  return o;
}

Data settle(const std::shared_ptr<const Model>& m, double dt, double t_end) {
  return testing::run_model(m, dt, t_end);
}

// Vertical force of each wheel element on its wheel: the y components of its generalized
// force summed over the wheel body's two points (a rigid body's resultant).
double wheel_vertical_force(const Model& m, const Data& d, const std::string& label) {
  const auto Q = testing::element_force(m, d, label);
  return Q[1] + Q[3];
}

double total_mass(const Model& m) {
  // Gravity force on the y coordinates sums to -M g.
  double fy = 0;
  for (int i = 0; i < m.nq; ++i)
    if (m.coords[static_cast<std::size_t>(i)].name.ends_with(".y")) fy += m.gravity_force[i];
  return -fy / 9.81;
}

TEST(ScooterModel, SettlesWithTireLoadsEqualToTheWeight) {
  for (bool suspension : {false, true}) {
    std::vector<std::string> more;
    if (suspension) more = {"drivers.s.enabled=false", "forces.fork_spring.stiffness=120e3"};
    const auto m = scooter(at_rest(more));
    EXPECT_NEAR(total_mass(*m), 99.5, 1e-9);  // 14 + 80 + 3 + 1 + 1.5 kg, as the file says
    const Data d = settle(m, 1e-3, 3.0);
    const double rear = wheel_vertical_force(*m, d, "rear_tyres");
    const double front = wheel_vertical_force(*m, d, "front_tyre");
    const double weight = 99.5 * 9.81;
    RecordProperty(suspension ? "loads_suspension" : "loads_rigid", std::to_string(rear) + " + " + std::to_string(front));
    EXPECT_NEAR((rear + front) / weight, 1.0, 1e-3) << "rear " << rear << " front " << front;
    EXPECT_GT(rear, 0.3 * weight);
    EXPECT_GT(front, 0.3 * weight);
  }
}

// Hand calculation: the front tire load from the moments about the rear contact (the
// cogs at their file positions), minus the unsprung weight (fork and front wheel), along
// the raked steering axis (the joint takes the part normal to it): sag = (N - W_u) cos(rake) / k.
TEST(ScooterModel, FrontSuspensionSagMatchesTheHandCalculation) {
  const double k = 120e3, g = 9.81, L = 0.80, rake = 15 * std::numbers::pi / 180;
  const auto m = scooter(at_rest({"drivers.s.enabled=false", "forces.fork_spring.stiffness=120e3"}));
  const Data d = settle(m, 1e-3, 3.0);
  const double x_frame = 0.40, m_frame = 94, x_fork = 0.80 - 0.125 * std::sin(rake), m_fork = 1.0, m_fw = 1.5;
  const double N = g * (m_frame * x_frame + m_fork * x_fork + m_fw * L) / L;
  const double hand = (N - (m_fork + m_fw) * g) * std::cos(rake) / k;
  const double sag = d.q[m->coordinate_index("s")] - 0.05;
  RecordProperty("sag_mm", std::to_string(sag * 1e3));
  RecordProperty("hand_mm", std::to_string(hand * 1e3));
  EXPECT_NEAR(sag / hand, 1.0, 0.10) << "sag " << sag * 1e3 << " mm, hand " << hand * 1e3 << " mm";
  // And it is the measured front load that the hand calculation predicts, to 2 %:
  EXPECT_NEAR(wheel_vertical_force(*m, d, "front_tyre") / N, 1.0, 0.02);
}

// A rigid ring meets a step's edge before its centre is over it: with the corner at
// (xs, h), contact starts where (xs - xc)^2 + (R - h)^2 = R^2.
TEST(WheelContact, RingMeetsAStepEdgeAheadOfItsCentre) {
  const double R = 0.1, h = 0.002, xs = 1.0;
  const road::ProfileSurface step({0.0, xs - 1e-4, xs, 2.0}, {0.0, 0.0, h, h});
  const double onset = xs - std::sqrt(2 * R * h - h * h);
  const auto before = ring_contact(step, 0.0, onset - 1e-4, R, R, "w");
  const auto after = ring_contact(step, 0.0, onset + 1e-4, R, R, "w");
  // Resting on the flat: distance R exactly, not touching (no penetration).
  EXPECT_FALSE(before.touching);
  ASSERT_TRUE(after.touching);
  EXPECT_NEAR(after.px, xs, 1e-12);  // the corner
  EXPECT_NEAR(after.pz, h, 1e-12);
  EXPECT_LT(after.nx, 0.0);  // pushed back and up
  // On the plateau: straight up, penetration h.
  const auto on = ring_contact(step, 0.0, xs + 0.5, R, R, "w");
  ASSERT_TRUE(on.touching);
  EXPECT_NEAR(on.distance, R - h, 1e-12);
  EXPECT_NEAR(on.nz, 1.0, 1e-12);
}

// The point follower feels the step only when the centre is over it, and straight up.
TEST(WheelContact, PointFollowerTakesTheHeightUnderTheCentre) {
  const double R = 0.1, h = 0.002, xs = 1.0;
  const road::ProfileSurface step({0.0, xs - 1e-4, xs, 2.0}, {0.0, 0.0, h, h});
  const double onset = xs - std::sqrt(2 * R * h - h * h);
  EXPECT_FALSE(ring_contact(step, 0.0, onset + 1e-4, R, R, "w", Contact::point).touching);
  const auto on = ring_contact(step, 0.0, xs + 1e-3, R, R, "w", Contact::point);
  ASSERT_TRUE(on.touching);
  EXPECT_NEAR(on.distance, R - h, 1e-12);
  EXPECT_EQ(on.nx, 0.0);
  EXPECT_EQ(on.nz, 1.0);
}

TEST(WheelContact, NoRoadUnderTheWheelNamesItAndWhere) {
  try {
    scooter({"road={type: profile, x: [0.5, 12], z: [0, 0]}"});
    FAIL();
  } catch (const mbs::ModelError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("scooter.yaml:"), std::string::npos) << w;
    EXPECT_NE(w.find("rear_tyres"), std::string::npos) << w;
    EXPECT_NE(w.find("no road under the wheel at x = 0"), std::string::npos) << w;
  }
  // During a run: the road ends under the scooter.
  const auto m = scooter({"road={type: profile, x: [-1, 2], z: [0, 0]}"});
  auto integ = mbs::make_integrator(m, mbs::options_from(m->solver));
  Data d(*m);
  integ->initialize(d);
  try {
    for (int i = 0; i < 40000; ++i) integ->step(d, 1e-3);
    FAIL() << "the scooter left the road without an error";
  } catch (const std::runtime_error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("wheel 'front_tyre': no road under the wheel at x = 2"), std::string::npos) << w;
  }
}

TEST(WheelContact, BadTireAndWheelEntriesAreRefusedWithTheirLine) {
  auto message = [](std::vector<std::string> o) {
    try {
      scooter(std::move(o));
    } catch (const mbs::ModelError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(message({"forces.front_tyre.tire=slick"}).find("unknown tire 'slick' (tires: solid)"), std::string::npos);
  EXPECT_NE(message({"tires.solid.file=missing.tir"}).find("tire 'solid'"), std::string::npos);
  EXPECT_NE(message({"forces.front_tyre.radius=-0.1"}).find("'radius' of force 'front_tyre'"), std::string::npos);
  EXPECT_NE(message({"forces.front_tyre.stifness=1"}).find("unknown key 'stifness'"), std::string::npos);
  EXPECT_NE(message({"drivers.s.enabled=maybe"}).find("'enabled' must be true or false"), std::string::npos);
  EXPECT_NE(message({"road={type: crg, file: nowhere.crg}"}).find("road: "), std::string::npos);
  EXPECT_NE(message({"nothing.here=1"}).find("no mapping 'nothing'"), std::string::npos);
}

}  // namespace
}  // namespace twin::models
