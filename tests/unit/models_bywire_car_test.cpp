// The 14-DOF by-wire car (twin/models/bywire_car.yaml): static equilibrium, steady-state
// cornering against the linear single-track model of the same parameters, parked on a
// 10 % slope on its brakes, braking deceleration from the brake torques, and the
// automatic gearbox keeping the engine in its band. The powertrain elements
// (twin/models/powertrain.hpp) against their defining equations.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/QR>

#include "twin/mbs/data.hpp"
#include "twin/mbs/force_outputs.hpp"
#include "twin/mbs/integrator.hpp"
#include "twin/models/model_file.hpp"
#include "twin/models/powertrain.hpp"
#include "twin/tire/tmeasy.hpp"
#include "tests/unit/models_test_support.hpp"

namespace twin::models {
namespace {

using mbs::Data;
using mbs::Model;

const std::string kFile = std::string(TWIN_SOURCE_DIR) + "/twin/models/bywire_car.yaml";
const std::string kTire = std::string(TWIN_SOURCE_DIR) + "/twin/models/tires/tmeasy_155_80R13.yaml";
constexpr double kMass = 830 + 4 * 30, kG = 9.81, kL = 2.30;
const char* const kWheels[] = {"fl", "fr", "rl", "rr"};

std::shared_ptr<const Model> car(const std::vector<std::string>& overrides) {
  return std::make_shared<const Model>(load_model(kFile, overrides));
}

Eigen::Vector3d vec(const Model& m, const Eigen::VectorXd& v, const std::string& name) {
  return {v[m.coordinate_index(name + ".x")], v[m.coordinate_index(name + ".y")], v[m.coordinate_index(name + ".z")]};
}

double tire_load(const Model& m, const Data& d, const char* w) {
  return testing::element_force(m, d, std::string("tire_") + w)[2];
}

// Rolling straight at v on the cruise controller (the engine off), inputs from time
// functions: steer as given (a table), no brake.
std::vector<std::string> cruising(double v, const std::string& steer) {
  const std::string V = std::to_string(v), W = std::to_string(v / 0.275);
  return {"forces.engine.enabled=false", "forces.cruise.enabled=true", "forces.cruise.rate=" + std::to_string(v / 0.282),
          "drivers.rack_fl={type: table, times: " + steer + "}", "drivers.rack_fr={type: table, times: " + steer + "}",
          "initial={velocities: {O: [" + V + ", 0, 0], theta_fl: " + W + ", theta_fr: " + W + ", theta_rl: " + W +
              ", theta_rr: " + W + "}}",
          "forces.brake_fl.pressure=0", "forces.brake_fr.pressure=0", "forces.brake_rl.pressure=0",
          "forces.brake_rr.pressure=0"};
}

struct StaticLoads {
  double front = 0, rear = 0;
};

StaticLoads settle() {
  const auto m = car({"forces.engine.throttle=0", "drivers.rack_fl=0", "drivers.rack_fr=0", "forces.brake_fl.pressure=0",
                      "forces.brake_fr.pressure=0", "forces.brake_rl.pressure=0", "forces.brake_rr.pressure=0"});
  const Data d = testing::run_model(m, m->solver.dt, 2.0);
  return {tire_load(*m, d, "fl") + tire_load(*m, d, "fr"), tire_load(*m, d, "rl") + tire_load(*m, d, "rr")};
}

TEST(BywireCarModel, Has14DegreesOfFreedomAndSettlesWithTireLoadsEqualToTheWeight) {
  const auto m = car({});
  // nq minus the rank of Phi_q (the two rack drivers among its rows) = 6 chassis + 4
  // suspensions + 4 wheel spins. Rank, not rows: each strut line's 3 cross-product rows
  // have rank 2. (A wheel and its knuckle share their axle: only one of them holds it at
  // unit length, so 88 rows and rank 86.)
  Data d0(*m);
  mbs::EvalContext x;
  x.q = d0.q.data();
  x.qd = d0.qd.data();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m->nc, m->nq);
  int row = 0;
  for (const auto& c : m->constraints) {
    std::vector<double> phi(static_cast<std::size_t>(c->rows())), jac(static_cast<std::size_t>(c->rows() * c->cols()), 0.0);
    c->evaluate(x, phi.data(), jac.data());
    for (int r = 0; r < c->rows(); ++r, ++row)
      for (int k = 0; k < c->cols(); ++k) J(row, c->dofs()[static_cast<std::size_t>(k)]) += jac[static_cast<std::size_t>(r * c->cols() + k)];
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(J);
  qr.setThreshold(1e-10);
  EXPECT_EQ(m->nq - qr.rank(), 14) << m->nq << " coordinates, " << m->nc << " constraint rows";
  // 70 coordinates (the wheels are rotors: no rim vectors; the tie rods slide on the
  // rack: no rack-end points), 58 rows, none redundant: 14 degrees of freedom less the
  // two driven rack travels.
  EXPECT_EQ(m->nq, 70);
  EXPECT_EQ(m->nc, 58);
  const StaticLoads s = settle();
  const double weight = kMass * kG;
  RecordProperty("front_N", std::to_string(s.front));
  RecordProperty("rear_N", std::to_string(s.rear));
  EXPECT_NEAR((s.front + s.rear) / weight, 1.0, 1e-3) << s.front << " + " << s.rear;
  // 55 % on the front axle by the stated geometry, within what the unsprung masses move.
  EXPECT_NEAR(s.front / (s.front + s.rear), 0.55, 0.01);
}

// What the tires and springs report (twin/state's tire forces and suspension travel):
// settled, each tire's load is the normal force it applies, the loads carry the weight,
// and each spring's deflection is its strut's travel from the design length, its force
// the preload plus the stiffness times it.
TEST(BywireCarModel, ReportedTireLoadsCarryTheWeightAndSpringForcesFollowTheirTravel) {
  const auto m = car({"forces.engine.throttle=0", "drivers.rack_fl=0", "drivers.rack_fr=0", "forces.brake_fl.pressure=0",
                      "forces.brake_fr.pressure=0", "forces.brake_rl.pressure=0", "forces.brake_rr.pressure=0"});
  const Data d = testing::run_model(m, m->solver.dt, 2.0);
  const mbs::ForceOutputs out(*m);
  std::vector<double> v(out.size());
  out.read(d, v.data());
  const auto value = [&](const std::string& name) {
    const auto it = std::find(out.names().begin(), out.names().end(), name);
    EXPECT_NE(it, out.names().end()) << name;
    return it == out.names().end() ? NAN : v[static_cast<std::size_t>(it - out.names().begin())];
  };
  double load = 0.0;
  for (const char* w : kWheels) {
    const std::string t = std::string("tire_") + w;
    EXPECT_NEAR(value(t + ".Fz"), tire_load(*m, d, w), 1e-6) << t;
    load += value(t + ".Fz");
    const std::string sp = std::string("spring_") + w, len = std::string("spring_len_") + w;
    const double travel = d.q[m->coordinate_index(len)] - m->q0[m->coordinate_index(len)];
    EXPECT_NEAR(value(sp + ".deflection"), travel, 1e-12) << sp;
    const bool front = w[0] == 'f';
    EXPECT_NEAR(value(sp + ".force"), (front ? -2285.0 : -1812.0) + (front ? 20000.0 : 18000.0) * travel +
                                          (front ? 1300.0 : 1100.0) * d.qd[m->coordinate_index(len)], 1e-6) << sp;
  }
  EXPECT_NEAR(load / (kMass * kG), 1.0, 1e-3);
  // At rest the tangential forces cancel: each axle's tires push against each other
  // (the linkage's static toe held by the tires' lateral deflection) and nothing drives.
  for (const char* axle : {"f", "r"}) {
    const std::string l = std::string("tire_") + axle + "l", r = std::string("tire_") + axle + "r";
    EXPECT_NEAR(value(l + ".Fy"), -value(r + ".Fy"), 1.0) << axle;
    EXPECT_NEAR(value(l + ".Fx"), value(r + ".Fx"), 1.0) << axle;
    RecordProperty(std::string("static_Fy_") + axle, std::to_string(value(l + ".Fy")) + " N left, " + std::to_string(value(r + ".Fy")) + " N right");
  }
  double fx = 0.0;
  for (const char* w : kWheels) fx += value(std::string("tire_") + w + ".Fx");
  EXPECT_LT(std::abs(fx), 1.0);
}

// r = v (delta_f - delta_r) / (L + K v^2), K = m / L ((b + nf) / Cf - (a - nr) / Cr): the
// axle cornering stiffnesses and pneumatic trails n of the model's tire law at the settled
// axle loads (the aligning torques move each axle's lateral force n behind it: at this
// near-neutral balance they double the understeer gradient, 5 % of the gain at 20 m/s),
// the road-wheel angles measured on the knuckles (the linkage, not the command).
TEST(BywireCarModel, SteadyCorneringYawRateGainMatchesTheSingleTrackModel) {
  const StaticLoads s = settle();
  const double b = kL * s.front / (s.front + s.rear), a = kL - b;  // cog to front / rear axle
  const tire::TmeasyModel tm = tire::load_tmeasy(kTire);
  auto small_slip = [&](double fz) {
    tire::TireInput in;
    in.fz = fz;
    in.vx = 10.0;
    in.slip_given = true;
    in.alpha = 1e-4;
    return tire::tmeasy_steady(tm, in);
  };
  const auto of = small_slip(s.front / 2), orr = small_slip(s.rear / 2);
  const double cf = -2 * of.fy / 1e-4, cr = -2 * orr.fy / 1e-4;
  const double nf = -of.mz / of.fy, nr = -orr.mz / orr.fy;  // trails, m (the force acts n behind the patch)
  RecordProperty("Cf_N_per_rad", std::to_string(cf));
  RecordProperty("Cr_N_per_rad", std::to_string(cr));
  RecordProperty("trails_m", std::to_string(nf) + " front, " + std::to_string(nr) + " rear");
  EXPECT_GT(nf, 0.0);
  EXPECT_GT(nr, 0.0);
  for (const auto& [v, steer] : {std::pair{10.0, 0.02}, std::pair{20.0, 0.006}}) {
    const std::string rack = std::to_string(-0.13 * steer);
    const auto m = car(cruising(v, "[0, 0.5, 1.5], values: [0, 0, " + rack + "]"));
    const Data d = testing::run_model(m, m->solver.dt, 5.0);
    const Eigen::Vector3d ux = vec(*m, d.q, "ux"), uy = vec(*m, d.q, "uy"), uz = vec(*m, d.q, "uz");
    const double r = ux.cross(vec(*m, d.qd, "ux")).dot(uz);
    auto steer_of = [&](const char* w) {
      const Eigen::Vector3d k = vec(*m, d.q, std::string("k_") + w);
      return std::atan2(k.dot(uy), k.dot(ux));
    };
    const double df = (steer_of("fl") + steer_of("fr")) / 2, dr = (steer_of("rl") + steer_of("rr")) / 2;
    const double speed = vec(*m, d.qd, "O").norm();
    const double K = kMass / kL * ((b + nf) / cf - (a - nr) / cr);
    const double ref = speed * (df - dr) / (kL + K * speed * speed);
    const std::string tag = std::to_string(int(v)) + "ms";
    RecordProperty("yaw_rate_" + tag, std::to_string(r) + " ref " + std::to_string(ref));
    RecordProperty("road_wheel_angles_" + tag, std::to_string(df) + " front, " + std::to_string(dr) + " rear");
    EXPECT_NEAR(r / ref, 1.0, 0.05) << "v " << speed << " m/s: yaw rate " << r << " rad/s, single track " << ref;
    // The tires' reported lateral forces hold the car on its circle: sum Fy = m v r.
    const mbs::ForceOutputs out(*m);
    std::vector<double> f(out.size());
    out.read(d, f.data());
    double fy = 0.0;
    for (std::size_t k = 0; k < out.size(); ++k)
      if (out.names()[k].size() > 3 && out.names()[k].substr(out.names()[k].size() - 3) == ".Fy") fy += f[k];
    RecordProperty("lateral_force_" + tag, std::to_string(fy) + " N, m v r " + std::to_string(kMass * speed * r) + " N");
    EXPECT_NEAR(fy / (kMass * speed * r), 1.0, 0.03) << "sum Fy " << fy << " N";
    EXPECT_LT(std::abs(speed * r), 0.15 * kG);  // low lateral acceleration
    EXPECT_LT(std::abs(dr), 0.05 * df);         // the rear barely steers (no bump or roll steer by design)
  }
}

// Parked on a 10 % slope (gravity tilted by atan 0.1 over a flat road) on 30 bar: the
// brakes' stick state and the tires' stand-still state hold it.
TEST(BywireCarModel, ParkedOnA10PercentSlopeCreepsLessThan1mmIn10s) {
  const auto m = car({"gravity=[-9.81*sin(atan(0.1)), 0, -9.81*cos(atan(0.1))]", "forces.engine.throttle=0",
                      "drivers.rack_fl=0", "drivers.rack_fr=0", "forces.brake_fl.pressure=30",
                      "forces.brake_fr.pressure=30", "forces.brake_rl.pressure=30", "forces.brake_rr.pressure=30"});
  double x_settled = 0, creep = 0;
  testing::parked_creep(m, x_settled, creep);
  EXPECT_LT(std::abs(creep), 1e-3);
  EXPECT_LT(std::abs(x_settled), 0.05);  // it did not roll away before it settled
}

// 20 bar from 20 m/s, the engine off: deceleration = (brake torques / lever + rolling
// resistance) / (mass + wheel spin inertias / lever^2), the lever being the wheel centre's
// height (the contact point's distance from the axle).
TEST(BywireCarModel, BrakingDecelerationFollowsFromTheBrakeTorques) {
  const double p = 20;
  std::vector<std::string> o = cruising(20.0, "[0, 1], values: [0, 0]");
  o[1] = "forces.cruise.enabled=false";
  for (const char* w : kWheels) o.push_back(std::string("forces.brake_") + w + ".pressure=" + std::to_string(p));
  const auto m = car(o);
  auto integ = mbs::make_integrator(m, mbs::options_from(m->solver));
  Data d(*m);
  integ->initialize(d);
  auto speed = [&] { return vec(*m, d.qd, "O").x(); };
  double v1 = 0, lever = 0;
  for (int i = 1; i <= 3000; ++i) {
    ASSERT_TRUE(integ->step(d, 1e-3).converged);
    if (i == 1000) {
      v1 = speed();
      for (const char* w : kWheels) lever += vec(*m, d.q, std::string("C_") + w).z() / 4;
    }
  }
  const double decel = (v1 - speed()) / 2.0;
  const tire::TmeasyModel tm = tire::load_tmeasy(kTire);
  const double torque = 2 * 12 * p + 2 * 6 * p;
  const double expected = (torque / lever + tm.rolling_resistance[0] * kMass * kG) / (kMass + 4 * 0.5 / (lever * lever));
  RecordProperty("deceleration", std::to_string(decel) + " expected " + std::to_string(expected));
  EXPECT_NEAR(decel / expected, 1.0, 0.03);
}

// At 20 m/s the wheels spin at 70 rad/s: the rim vectors turn 0.07 rad per step and the
// predictor misses them by (omega dt)^3 / 6. With the car's penalty_ratio (1e3) the
// matrix factorized at a step's first iteration still serves its later iterations: one
// factorization per step; the projections keep the velocity constraints to 1e-8; and the
// path is that of a tightly converged full Newton run (1e-11, penalty 1e6) to 1 mm.
TEST(BywireCarModel, OneFactorizationPerStepWithSpinningWheelsOnTheConvergedPath) {
  const auto m = car(cruising(20.0, "[0, 1], values: [0, 0]"));
  auto run = [&](const mbs::IntegratorOptions& o, long* factorizations, double* velocity_violation) {
    auto integ = mbs::make_integrator(m, o);
    Data d(*m);
    integ->initialize(d);
    for (int i = 0; i < 2000; ++i) {
      const mbs::StepReport r = integ->step(d, 1e-3);
      EXPECT_TRUE(r.converged) << r.message;
      if (!r.converged) break;
      if (factorizations) *factorizations += r.factorizations;
      if (velocity_violation) *velocity_violation = std::max(*velocity_violation, mbs::constraint_violation(*m, d).velocity);
    }
    return d;
  };
  long factorizations = 0;
  double violation = 0.0;
  const Data d = run(mbs::options_from(m->solver), &factorizations, &violation);
  mbs::IntegratorOptions tight = mbs::options_from(m->solver);
  tight.tolerance = 1e-11;
  tight.penalty_ratio = 1e6;
  tight.full_newton = true;
  const Data ref = run(tight, nullptr, nullptr);
  const double gap = (vec(*m, d.q, "O") - vec(*m, ref.q, "O")).norm();
  RecordProperty("factorizations_per_step", std::to_string(factorizations / 2000.0));
  RecordProperty("gap_to_converged_m", std::to_string(gap));
  RecordProperty("velocity_violation", std::to_string(violation));
  EXPECT_LE(factorizations, 2000 + 20);
  EXPECT_LT(violation, 1e-8);
  EXPECT_LT(gap, 1e-3);
}

// Matrix-R with R, the tangents and the Newton matrix held for 5 ms (basis_interval, what
// an errorEKF's estimate steps with): the same trajectory as taking them every step, to the
// Newton tolerance, through a steering ramp at 20 m/s; basis_age() says when they were
// taken; an R asked for another state ends the hold.
TEST(BywireCarModel, MatrixRHoldingItsBasisFollowsTheSameTrajectory) {
  const auto m = car(cruising(20.0, "[0, 0.2, 0.7], values: [0, 0, -0.004]"));
  mbs::IntegratorOptions every = mbs::options_from(m->solver);
  every.formulation = mbs::Formulation::matrix_r;
  mbs::IntegratorOptions held = every;
  held.basis_interval = 0.005;
  auto a = mbs::make_integrator(m, every), b = mbs::make_integrator(m, held);
  Data da(*m), db(*m);
  a->initialize(da);
  b->initialize(db);
  const double dt = 1e-3;
  long iterations_a = 0, iterations_b = 0;
  double violation = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const mbs::StepReport ra = a->step(da, dt), rb = b->step(db, dt);
    ASSERT_TRUE(ra.converged && rb.converged) << ra.message << rb.message;
    iterations_a += ra.iterations;
    iterations_b += rb.iterations;
    EXPECT_EQ(a->basis_age(), 0.0);
    EXPECT_NEAR(b->basis_age(), (i % 5) * dt, 1e-12) << "step " << i;
    violation = std::max(violation, mbs::constraint_violation(*m, db).velocity);
  }
  const double gap = (vec(*m, da.q, "O") - vec(*m, db.q, "O")).norm();
  const double yaw_rate_gap = std::abs(da.qd[m->coordinate_index("ux.y")] - db.qd[m->coordinate_index("ux.y")]);
  RecordProperty("iterations_per_step_every", std::to_string(iterations_a / 1000.0));
  RecordProperty("iterations_per_step_held", std::to_string(iterations_b / 1000.0));
  RecordProperty("gap_nm", std::to_string(gap * 1e9));
  EXPECT_GT(std::abs(da.qd[m->coordinate_index("ux.y")]), 0.05);  // it turns
  EXPECT_LT(gap, 1e-6);
  EXPECT_LT(yaw_rate_gap, 1e-6);
  EXPECT_LT(violation, 1e-8);
  EXPECT_LT(iterations_b, iterations_a * 5 / 4);
  // An R at another state (an observer's): the next step takes them again.
  Eigen::MatrixXd R;
  Data other = db;
  ASSERT_TRUE(b->conform_to_independent(other, &R));
  ASSERT_TRUE(b->step(db, dt).converged);
  EXPECT_EQ(b->basis_age(), 0.0);
}

// Full throttle from rest for 12 s: once moving, the gearbox holds the engine between its
// shift speeds (each upshift lands above the downshift speed); 0-100 km/h takes about
// 12.5 s, in third gear.
TEST(BywireCarModel, AutomaticGearboxKeepsTheEngineInItsBandUnderFullThrottle) {
  const auto m = car({"forces.engine.throttle={type: table, times: [0, 0.5, 0.6], values: [0, 0, 1]}", "drivers.rack_fl=0",
                      "drivers.rack_fr=0", "forces.brake_fl.pressure=0", "forces.brake_fr.pressure=0",
                      "forces.brake_rl.pressure=0", "forces.brake_rr.pressure=0"});
  const mbs::Force* engine = nullptr;
  for (const auto& f : m->forces)
    if (f->label() == "engine") engine = f.get();
  ASSERT_NE(engine, nullptr);
  auto integ = mbs::make_integrator(m, mbs::options_from(m->solver));
  Data d(*m);
  integ->initialize(d);
  const double ratios[] = {3.45, 1.95, 1.30, 0.97, 0.78}, rpm = std::numbers::pi / 30;
  int top_gear = 0;
  double max_engine = 0;
  for (int i = 1; i <= 12000; ++i) {
    ASSERT_TRUE(integ->step(d, 1e-3).converged);
    const int gear = static_cast<int>(d.force_state[engine->state_offset()]);
    top_gear = std::max(top_gear, gear);
    const double w = (d.qd[m->coordinate_index("theta_rl")] + d.qd[m->coordinate_index("theta_rr")]) / 2;
    const double engine_speed = w * ratios[gear] * 4.06;
    max_engine = std::max(max_engine, engine_speed);
    if (i > 3000) {
      EXPECT_GT(engine_speed, 2000 * rpm) << "t " << d.t;
    }
  }
  RecordProperty("top_gear", std::to_string(top_gear + 1));
  RecordProperty("speed_12s", std::to_string(vec(*m, d.qd, "O").x()));
  EXPECT_GE(top_gear + 1, 3);
  EXPECT_LT(max_engine, 5500 * rpm * 1.01);  // an upshift within a step of the upshift speed
}

// Four spheres per tire on a flat two-triangle mesh: the loads still sum to the weight,
// and the car sits lower than on the tangent-plane contact by rho (1 - cos phi), rho =
// R - r_s (the spheres touch the tire's circle at +-phi, not under the centre).
TEST(BywireCarModel, FourSphereContactOnAMeshCarriesTheWeightAndSitsLowerByTheSphereGeometry) {
  const auto mesh = std::filesystem::temp_directory_path() / "twin_test_flat_mesh.obj";
  {
    std::ofstream out(mesh);
    out << "v -5 -3 0\nv 5 -3 0\nv 5 3 0\nv -5 3 0\nf 1 2 3\nf 1 3 4\n";
  }
  auto settled = [&](const std::string& contact) {
    std::vector<std::string> o = {"forces.engine.throttle=0", "drivers.rack_fl=0", "drivers.rack_fr=0",
                                  "road={type: mesh, file: " + mesh.string() + "}"};
    for (const char* w : kWheels) {
      o.push_back(std::string("forces.brake_") + w + ".pressure=0");
      o.push_back(std::string("forces.tire_") + w + ".contact=" + contact);
    }
    const auto m = car(o);
    const Data d = testing::run_model(m, m->solver.dt, 2.0);
    double load = 0, z = 0;
    for (const char* w : kWheels) {
      load += tire_load(*m, d, w);
      z += vec(*m, d.q, std::string("C_") + w).z() / 4;
    }
    return std::pair{load, z};
  };
  const auto [load_ring, z_ring] = settled("ring");
  const auto [load_spheres, z_spheres] = settled("four_spheres");
  const double rho = 0.289 - 0.289 / 2, phi = 10.0 * std::numbers::pi / 180;
  RecordProperty("wheel_centre_drop_mm", std::to_string(1e3 * (z_ring - z_spheres)) + " expected " +
                                             std::to_string(1e3 * rho * (1 - std::cos(phi))));
  EXPECT_NEAR(load_ring / (kMass * kG), 1.0, 1e-3);
  EXPECT_NEAR(load_spheres / (kMass * kG), 1.0, 1e-3);
  EXPECT_NEAR((z_ring - z_spheres) / (rho * (1 - std::cos(phi))), 1.0, 0.05);
  // Not on a road without triangles.
  try {
    car({"forces.tire_fl.contact=four_spheres"});
    ADD_FAILURE() << "four_spheres accepted on a flat road";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("four_spheres contact needs a triangle-mesh road"), std::string::npos) << e.what();
  }
}

// A 3 cm step across the road at x = 3 m (a vertical wall in the mesh): the four spheres
// meet its edge ahead of the wheel centre, so the front-left tire's load rises before
// the centre is over the step; the tangent-plane contact feels it only once the centre
// has crossed it (and then all at once).
TEST(BywireCarModel, FourSpheresMeetAStepAheadOfTheWheelCentre) {
  const auto mesh = std::filesystem::temp_directory_path() / "twin_test_step_mesh.obj";
  {
    std::ofstream out(mesh);
    out << "v -5 -3 0\nv 3 -3 0\nv 3 3 0\nv -5 3 0\n"        // lower road
        << "v 3 -3 0.03\nv 20 -3 0.03\nv 20 3 0.03\nv 3 3 0.03\n"  // upper road
        << "f 1 2 3\nf 1 3 4\nf 5 6 7\nf 5 7 8\nf 2 5 8\nf 2 8 3\n";  // (the wall: 2 5 8 3)
  }
  auto first_rise = [&](const std::string& contact) {
    std::vector<std::string> o = cruising(2.0, "[0, 1], values: [0, 0]");
    o.push_back("road={type: mesh, file: " + mesh.string() + "}");
    for (const char* w : kWheels) o.push_back(std::string("forces.tire_") + w + ".contact=" + contact);
    const auto m = car(o);
    auto integ = mbs::make_integrator(m, mbs::options_from(m->solver));
    Data d(*m);
    integ->initialize(d);
    double fz0 = 0;
    for (int i = 1; i <= 2000; ++i) {
      if (!integ->step(d, 1e-3).converged) break;
      const double fz = tire_load(*m, d, "fl"), x = vec(*m, d.q, "C_fl").x();
      if (i == 200) fz0 = fz;
      if (i > 200 && fz > 1.2 * fz0) return x;
    }
    return std::numeric_limits<double>::quiet_NaN();
  };
  const double x_spheres = first_rise("four_spheres"), x_plane = first_rise("ring");
  RecordProperty("load_rise_at_centre_x_m", std::to_string(x_spheres) + " four spheres, " + std::to_string(x_plane) + " tangent plane");
  EXPECT_LT(x_spheres, 3.0 - 0.05);
  EXPECT_GT(x_spheres, 3.0 - 0.289);  // not before the tire itself could reach the edge
  EXPECT_GE(x_plane, 2.999);
}

TEST(Powertrain, EngineTorqueFollowsTheFullLoadAndDragCurvesWithTheLaunchClutch) {
  EngineGearboxSpec s;
  const double rpm = std::numbers::pi / 30;
  s.full_load = {{1000 * rpm, 3000 * rpm, 6000 * rpm}, {60, 90, 70}};
  s.drag = {{1000 * rpm, 6000 * rpm}, {10, 30}};
  s.idle_speed = 1000 * rpm;
  s.gear_ratios = {3.0, 1.5};
  s.final_drive = 4.0;
  // First gear, 2000 rpm at the engine: the wheels turn at 2000 rpm / 12.
  const double w2000 = 2000 * rpm / 12;
  EXPECT_NEAR(engine_state(s, 0, w2000, 1.0).torque, 75.0, 1e-9);
  EXPECT_NEAR(engine_state(s, 0, w2000, 0.0).torque, -14.0, 1e-9);
  EXPECT_NEAR(engine_state(s, 0, w2000, 0.5).torque, 0.5 * 75.0 - 0.5 * 14.0, 1e-9);
  EXPECT_NEAR(engine_state(s, 0, w2000, 1.0).speed, 2000 * rpm, 1e-9);
  // Below idle the clutch slips: full-load torque at idle, drag faded towards stand-still.
  EXPECT_NEAR(engine_state(s, 0, 0.0, 1.0).torque, 60.0, 1e-9);
  EXPECT_NEAR(engine_state(s, 0, 0.0, 0.0).torque, 0.0, 1e-12);
  EXPECT_NEAR(engine_state(s, 0, 500 * rpm / 12, 0.0).torque, -10.0 * 0.5, 1e-9);
  // Held beyond the map's ends; the throttle clamped to [0, 1].
  EXPECT_NEAR(engine_state(s, 0, 8000 * rpm / 12, 1.0).torque, 70.0, 1e-9);
  EXPECT_NEAR(engine_state(s, 0, w2000, 2.0).torque, 75.0, 1e-9);
  // Second gear: half the engine speed for the same wheels.
  EXPECT_NEAR(engine_state(s, 1, 2 * w2000, 1.0).speed, 2000 * rpm, 1e-9);
}

TEST(Powertrain, SpecsThatCannotWorkAreRefusedNamingTheProblem) {
  mbs::ModelBuilder b("p", 2);
  EngineGearboxSpec s;
  s.full_load = {{0, 1}, {1, 1}};
  s.drag = {{0, 1}, {0, 0}};
  s.idle_speed = 50;
  s.gear_ratios = {3.0, 1.0};
  s.final_drive = 4;
  s.upshift_speed = 500;
  s.downshift_speed = 200;  // 500 x 1/3 = 167 < 200: the box would hunt
  EXPECT_THROW(
      {
        try {
          add_engine_gearbox(b, "engine", {mbs::CoordId{0}}, s);
        } catch (const mbs::ModelError& e) {
          EXPECT_NE(std::string(e.what()).find("hunt"), std::string::npos) << e.what();
          throw;
        }
      },
      mbs::ModelError);
  BrakeSpec br;
  br.gain = 0;
  br.stiffness = 1e4;
  EXPECT_THROW(add_brake(b, "brake", mbs::CoordId{0}, br), mbs::ModelError);
}

}  // namespace
}  // namespace twin::models
