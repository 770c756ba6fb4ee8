// The 1/10-scale car (twin/models/f1tenth.yaml) on the spatial wheel element: static
// equilibrium (tire loads = weight, 35 % on the front axle) and steady-state cornering
// against the linear single-track model computed from the same parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "twin/mbs/integrator.hpp"
#include "twin/models/model_file.hpp"
#include "twin/tire/tmeasy.hpp"
#include "tests/unit/models_test_support.hpp"

namespace twin::models {
namespace {

using mbs::Data;
using mbs::Model;

const std::string kDir = std::string(TWIN_SOURCE_DIR) + "/twin/models/";
constexpr double kMass = 3.3325, kL = 0.32, kA = 0.208, kB = 0.112, kG = 9.81;  // a: cog-front, b: cog-rear

std::shared_ptr<const Model> car(std::vector<std::string> overrides) {
  return std::make_shared<const Model>(load_model(kDir + "f1tenth.yaml", overrides));
}

Data run(const std::shared_ptr<const Model>& m, double t_end) { return testing::run_model(m, m->solver.dt, t_end); }

// World force of a wheel element on its wheel (its centre's generalized forces).
Eigen::Vector3d wheel_force(const Model& m, const Data& d, const std::string& label) {
  const auto Q = testing::element_force(m, d, label);
  return {Q[0], Q[1], Q[2]};
}

Eigen::Vector3d vec(const Model& m, const Eigen::VectorXd& v, const std::string& name) {
  return {v[m.coordinate_index(name + ".x")], v[m.coordinate_index(name + ".y")], v[m.coordinate_index(name + ".z")]};
}

TEST(F1tenthModel, SettlesWithTireLoadsEqualToTheWeightAnd35PercentInFront) {
  const auto m = car({"forces.drive.rate=0", "initial={}"});
  const Data d = run(m, 1.5);
  double front = 0, rear = 0;
  for (const char* w : {"tire_fl", "tire_fr"}) front += wheel_force(*m, d, w).z();
  for (const char* w : {"tire_rl", "tire_rr"}) rear += wheel_force(*m, d, w).z();
  const double weight = kMass * kG;
  RecordProperty("front_share", std::to_string(front / (front + rear)));
  EXPECT_NEAR((front + rear) / weight, 1.0, 1e-3) << front << " + " << rear;
  EXPECT_NEAR(front / (front + rear), kB / kL, 2e-3);
}

// Linear single-track: r / delta = v / (L + K v^2), K = m / L (b / Cf - a / Cr), with the
// axle cornering stiffnesses of the model's own tire law at the static axle loads.
TEST(F1tenthModel, SteadyCorneringYawRateGainMatchesTheSingleTrackModel) {
  const tire::TmeasyModel tm = tire::load_tmeasy(kDir + "tires/f1tenth_tmeasy.yaml");
  auto cornering_stiffness = [&](double fz) {
    tire::TireInput in;
    in.fz = fz;
    in.vx = 2.0;
    in.slip_given = true;
    in.alpha = 1e-4;
    return -tire::tmeasy_steady(tm, in).fy / in.alpha;
  };
  const double cf = 2 * cornering_stiffness(kMass * kG * kB / kL / 2);
  const double cr = 2 * cornering_stiffness(kMass * kG * kA / kL / 2);
  RecordProperty("Cf_N_per_rad", std::to_string(cf));
  RecordProperty("Cr_N_per_rad", std::to_string(cr));
  for (double v : {1.0, 2.0}) {
    // Straight at t = 0 (the file's consistent rolling start, at speed v), then the steer
    // ramps to delta over 0.5 s and holds.
    const double delta = 0.02;
    const std::string V = std::to_string(v), W = std::to_string(v / 0.0508);
    const std::string steer = "{type: table, times: [0, 0.5, 1.0], values: [0, 0, " + std::to_string(delta) + "]}";
    std::vector<std::string> o = {"drivers.delta_fl=" + steer, "drivers.delta_fr=" + steer, "forces.drive.rate=" + W};
    for (const char* p : {"O", "FL", "RL", "RR"}) o.push_back(std::string("initial.velocities.") + p + "=[" + V + ", 0, 0]");
    for (const char* w : {"fl", "fr", "rl", "rr"}) o.push_back(std::string("initial.velocities.theta_") + w + "=" + W);
    const auto m = car(o);
    const Data d = run(m, 4.0);
    const Eigen::Vector3d ux = vec(*m, d.q, "ux"), dux = vec(*m, d.qd, "ux"), uz = vec(*m, d.q, "uz");
    const double r = ux.cross(dux).dot(uz);
    const double speed = vec(*m, d.qd, "O").norm();
    const double K = kMass / kL * (kB / cf - kA / cr);
    const double ref = speed * delta / (kL + K * speed * speed);
    RecordProperty("yaw_rate_" + std::to_string(int(v)) + "ms", std::to_string(r) + " ref " + std::to_string(ref));
    EXPECT_NEAR(r / ref, 1.0, 0.05) << "v " << speed << " m/s: yaw rate " << r << " rad/s, single track " << ref;
    EXPECT_LT(std::abs(speed * r), 0.05 * kG);  // low lateral acceleration
  }
}

// Parked on a 10 % slope with the rear wheels locked (the parking brake), front wheels
// free: the rear tires' stand-still stick (TMeasy deflection state) holds the car. The
// slope is gravity tilted by atan(0.1) over a flat road (the same load on a rigid road).
TEST(F1tenthModel, ParkedOnA10PercentSlopeCreepsLessThan1mmIn10s) {
  const auto m = car({"gravity=[-9.81*sin(atan(0.1)), 0, -9.81*cos(atan(0.1))]",
                      "drivers.theta_rl={type: constant, value: 0}", "drivers.theta_rr={type: constant, value: 0}",
                      "drivers.delta_fl=0", "drivers.delta_fr=0", "forces.drive.rate=0", "initial={}"});
  ASSERT_EQ(m->force_state_size, 8);  // (xe, ye) of four TMeasy tires
  double x_settled = 0, creep = 0;
  const Data d = testing::parked_creep(m, x_settled, creep);
  EXPECT_LT(std::abs(creep), 1e-3);
  // Held by the tires' deflection: the rear patches' tread springs (cx = 2000 N/m in the
  // tire file) carry the downhill force m g sin(atan 0.1); the free front wheels nothing.
  const tire::TmeasyModel tm = tire::load_tmeasy(kDir + "tires/f1tenth_tmeasy.yaml");
  auto xe = [&](const char* label) {
    for (const auto& f : m->forces)
      if (f->label() == label) return d.force_state[f->state_offset()];
    ADD_FAILURE() << label;
    return 0.0;
  };
  const double held = tm.cx * std::abs(xe("tire_rl") + xe("tire_rr"));
  RecordProperty("rear_patch_force_N", std::to_string(held));
  EXPECT_NEAR(held / (kMass * kG * std::sin(std::atan(0.1))), 1.0, 0.05);
  EXPECT_LT(tm.cx * std::abs(xe("tire_fl") + xe("tire_fr")), 0.05 * held);
}

}  // namespace
}  // namespace twin::models
