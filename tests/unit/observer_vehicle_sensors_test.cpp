// Sensors of vehicles (wheel speed, distance, sites and directions in the model file's
// reference configuration), the chassis states read off an estimate, and sensors at their
// own rates in a synthetic run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "twin/models/input_table.hpp"
#include "twin/models/model_file.hpp"
#include "twin/observer/chassis_states.hpp"
#include "twin/observer/scenario.hpp"
#include "twin/observer/sensor.hpp"
#include "twin/observer/state_outputs.hpp"

namespace {

using namespace twin;

std::shared_ptr<const mbs::Model> load(const std::string& rel) {
  return std::make_shared<const mbs::Model>(models::load_model(std::string(TWIN_SOURCE_DIR) + "/" + rel));
}

// The scooter assembled at its initial state, rolling at 6 km/h.
struct Scooter {
  std::shared_ptr<const mbs::Model> m = load("twin/models/scooter.yaml");
  mbs::Data d{*m};
  Scooter() {
    auto integ = mbs::make_integrator(m, mbs::options_from(m->solver));
    integ->initialize(d);
  }
};

observer::SensorSpec spec(observer::SensorKind k, const std::string& body) {
  observer::SensorSpec s;
  s.name = "s";
  s.kind = k;
  s.body = body;
  s.sigma = 1.0;
  return s;
}

TEST(VehicleSensors, SiteAndDirectionAreTheModelFilesPointAndAxis) {
  Scooter sc;
  const double pi = std::acos(-1.0), deg = pi / 180.0;
  // The handlebar (a frame point the model file writes in world coordinates).
  observer::SensorSpec p = spec(observer::SensorKind::position, "frame_and_rider");
  p.site = mbs::Vec3(0.80 - 0.95 * std::sin(15 * deg), 0.1 + 0.95 * std::cos(15 * deg), 0.0);
  p.axis = 1;
  EXPECT_NEAR(observer::Sensor(*sc.m, p).measure(sc.d), p.site.y(), 1e-9);
  p.axis = 0;
  EXPECT_NEAR(observer::Sensor(*sc.m, p).measure(sc.d), p.site.x(), 1e-9);
  // At zero acceleration an accelerometer reads -g along its direction: 9.81 up, 0 forward,
  // wherever the frame's basis vectors point (the first runs up the steering head).
  sc.d.qdd.setZero();
  observer::SensorSpec a = spec(observer::SensorKind::accelerometer, "frame_and_rider");
  a.site = p.site;
  a.direction = mbs::Vec3(0, 1, 0);
  EXPECT_NEAR(observer::Sensor(*sc.m, a).measure(sc.d), 9.81, 1e-12);
  a.direction = mbs::Vec3(1, 0, 0);
  EXPECT_NEAR(observer::Sensor(*sc.m, a).measure(sc.d), 0.0, 1e-12);
  a.direction = mbs::Vec3(0, 0, 0);
  EXPECT_THROW(observer::Sensor(*sc.m, a), std::invalid_argument);
}

TEST(VehicleSensors, WheelSpeedReadsTheSpinRelativeToTheFork) {
  Scooter sc;
  // Rolling at v = 6 km/h on r = 0.1 m: the front wheel turns at -v / r relative to the
  // fork (which translates); clockwise, seen with x forward and y up.
  observer::SensorSpec w = spec(observer::SensorKind::wheel_speed, "front_wheel");
  w.relative_to = "fork";
  const observer::Sensor ws(*sc.m, w);
  EXPECT_NEAR(ws.measure(sc.d), -(6.0 / 3.6) / 0.1, 1e-9);
  // Its velocity gradient: the reading changes with the wheel's own velocities only
  // through its support (a central difference against the closed form).
  Eigen::VectorXd hq(sc.m->nq), hqd(sc.m->nq), hqdd(sc.m->nq);
  ws.gradients(sc.d, hq.data(), hqd.data(), hqdd.data());
  for (int i = 0; i < sc.m->nq; ++i) {
    mbs::Data up = sc.d;
    up.qd[i] += 1e-6;
    EXPECT_NEAR(hqd[i], (ws.measure(up) - ws.measure(sc.d)) / 1e-6, 1e-5) << sc.m->coords[static_cast<size_t>(i)].name;
  }
  // A spatial wheel speed reads a rotor's spin coordinate.
  auto car = load("twin/models/bywire_car.yaml");
  mbs::Data d(*car);
  d.qd[car->coordinate_index("theta_rl")] = 12.5;
  observer::SensorSpec c = spec(observer::SensorKind::wheel_speed, "");
  c.coordinate = "theta_rl";
  EXPECT_EQ(observer::Sensor(*car, c).measure(d), 12.5);
  c.coordinate.clear();
  c.body = "knuckle_rl";
  try {
    observer::Sensor bad(*car, c);
    FAIL() << "accepted a spatial wheel speed on a body";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("give 'coordinate'"), std::string::npos) << e.what();
  }
}

TEST(VehicleSensors, DistanceAlongTheSteeringHead) {
  Scooter sc;
  const double pi = std::acos(-1.0), deg = pi / 180.0;
  // From the fork top G to the steering head's top St: 0.45 - 0.25 = 0.20 m.
  observer::SensorSpec s = spec(observer::SensorKind::distance, "fork");
  s.site = mbs::Vec3(0.80 - 0.25 * std::sin(15 * deg), 0.1 + 0.25 * std::cos(15 * deg), 0);
  s.relative_to = "frame_and_rider";
  s.to = mbs::Vec3(0.80 - 0.45 * std::sin(15 * deg), 0.1 + 0.45 * std::cos(15 * deg), 0);
  EXPECT_NEAR(observer::Sensor(*sc.m, s).measure(sc.d), 0.20, 1e-9);
  // To a world point: the front wheel centre's height over the floor.
  s.body = "front_wheel";
  s.site = mbs::Vec3(0.80, 0.1, 0);
  s.relative_to.clear();
  s.to = mbs::Vec3(0.80, 0.0, 0);
  EXPECT_NEAR(observer::Sensor(*sc.m, s).measure(sc.d), 0.1, 1e-9);
}

// The closed-form gradients of every kind of reading against central differences, at a
// state with velocities and accelerations of no particular motion (the gradients are those
// of the reading as a function, whatever the state), spatial and planar, with sites and
// directions off the bodies' axes.
void expect_gradients_match(const mbs::Model& m, const mbs::Data& d, const observer::SensorSpec& s) {
  SCOPED_TRACE(s.name + " (" + observer::to_string(s.kind) + ") on " + m.name);
  const observer::Sensor sensor(m, s);
  Eigen::VectorXd hq(m.nq), hqd(m.nq), hqdd(m.nq), nq(m.nq), nqd(m.nq), nqdd(m.nq);
  sensor.gradients(d, hq.data(), hqd.data(), hqdd.data());
  sensor.numeric_gradients(d, nq.data(), nqd.data(), nqdd.data());
  const double scale = std::max({1.0, nq.lpNorm<Eigen::Infinity>(), nqd.lpNorm<Eigen::Infinity>(), nqdd.lpNorm<Eigen::Infinity>()});
  EXPECT_GT(hq.lpNorm<Eigen::Infinity>() + hqd.lpNorm<Eigen::Infinity>() + hqdd.lpNorm<Eigen::Infinity>(), 0.0);
  EXPECT_LT((hq - nq).lpNorm<Eigen::Infinity>(), 1e-7 * scale);
  EXPECT_LT((hqd - nqd).lpNorm<Eigen::Infinity>(), 1e-7 * scale);
  EXPECT_LT((hqdd - nqdd).lpNorm<Eigen::Infinity>(), 1e-7 * scale);
}

TEST(VehicleSensors, ClosedFormGradientsAgreeWithCentralDifferences) {
  using K = observer::SensorKind;
  auto car = load("twin/models/bywire_car.yaml");
  mbs::Data d(*car);
  auto integ = mbs::make_integrator(car, mbs::options_from(car->solver));
  integ->initialize(d);
  srand(3);
  d.qd.setRandom();
  d.qdd = 5.0 * Eigen::VectorXd::Random(car->nq);
  for (int axis = 0; axis < 3; ++axis) {
    observer::SensorSpec g = spec(K::gyroscope, "chassis");
    g.axis = axis;
    expect_gradients_match(*car, d, g);
    observer::SensorSpec a = spec(K::accelerometer, "chassis");
    a.axis = axis;
    a.at = mbs::Vec3(0.3, -0.2, 0.5);
    expect_gradients_match(*car, d, a);
    observer::SensorSpec p = spec(K::position, "knuckle_fl");
    p.axis = axis;
    p.at = mbs::Vec3(0.1, 0.2, 0.0);
    expect_gradients_match(*car, d, p);
  }
  observer::SensorSpec g = spec(K::gyroscope, "chassis");
  g.direction = mbs::Vec3(0.3, 0.2, 1.0);  // an axis off the chassis's
  expect_gradients_match(*car, d, g);
  observer::SensorSpec a = spec(K::accelerometer, "chassis");
  a.direction = mbs::Vec3(1.0, -0.4, 0.2);
  a.gravity = mbs::Vec3(0, 0, -9.81);
  expect_gradients_match(*car, d, a);
  observer::SensorSpec r = spec(K::distance, "knuckle_fl");
  r.relative_to = "chassis";
  r.at = mbs::Vec3(0.05, 0.0, 0.1);
  r.to = mbs::Vec3(0.2, 0.1, 0.3);
  expect_gradients_match(*car, d, r);
  observer::SensorSpec w = spec(K::wheel_speed, "");
  w.coordinate = "theta_fl";
  expect_gradients_match(*car, d, w);
  observer::SensorSpec od = spec(K::odometer, "");
  od.coordinates = {"theta_rl", "theta_rr"};
  od.radius = 0.3;
  expect_gradients_match(*car, d, od);

  Scooter sc;
  sc.d.qd += Eigen::VectorXd::Random(sc.m->nq);
  sc.d.qdd = 5.0 * Eigen::VectorXd::Random(sc.m->nq);
  expect_gradients_match(*sc.m, sc.d, spec(K::gyroscope, "fork"));
  observer::SensorSpec sa = spec(K::accelerometer, "frame_and_rider");
  sa.axis = 1;
  sa.at = mbs::Vec3(0.4, 0.3, 0.0);
  expect_gradients_match(*sc.m, sc.d, sa);
  sa.direction = mbs::Vec3(1.0, 0.5, 0.0);
  expect_gradients_match(*sc.m, sc.d, sa);
  observer::SensorSpec sw = spec(K::wheel_speed, "front_wheel");
  sw.relative_to = "fork";
  expect_gradients_match(*sc.m, sc.d, sw);
  expect_gradients_match(*sc.m, sc.d, spec(K::wheel_speed, "rear_wheels"));
  observer::SensorSpec sd = spec(K::distance, "fork");
  sd.relative_to = "frame_and_rider";
  sd.at = mbs::Vec3(0.3, 0.1, 0.0);
  sd.to = mbs::Vec3(0.2, 0.4, 0.0);
  expect_gradients_match(*sc.m, sc.d, sd);
  observer::SensorSpec sp = spec(K::position, "fork");
  sp.axis = 0;
  sp.at = mbs::Vec3(0.5, 0.2, 0.0);
  expect_gradients_match(*sc.m, sc.d, sp);
}

TEST(VehicleSensors, OdometerReadsTheMeanSpinOfItsWheelsTimesTheRadius) {
  auto car = load("twin/models/bywire_car.yaml");
  mbs::Data d(*car);
  d.qd[car->coordinate_index("theta_rl")] = 10.0;  // rad/s: a turn, the outer wheel faster
  d.qd[car->coordinate_index("theta_rr")] = 20.0;
  observer::SensorSpec od = spec(observer::SensorKind::odometer, "");
  od.coordinates = {"theta_rl", "theta_rr"};
  od.radius = 0.3;
  EXPECT_DOUBLE_EQ(observer::Sensor(*car, od).measure(d), 0.3 * 15.0);  // the differential's mean
  od.radius = 0.0;
  EXPECT_THROW(observer::Sensor(*car, od), std::invalid_argument);
  od.radius = 0.3;
  od.coordinates = {"theta_rl", "theta_rl"};
  EXPECT_THROW(observer::Sensor(*car, od), std::invalid_argument);
  od.coordinates = {"theta_xx"};
  EXPECT_THROW(observer::Sensor(*car, od), std::invalid_argument);
}

TEST(ChassisStates, ReadsARigidMotionInChassisAxes) {
  auto car = load("twin/models/bywire_car.yaml");
  mbs::Data d(*car);
  // The chassis at its reference pose (axes = world axes) moving at (10, 1, 0) m/s and
  // yawing at 0.5 rad/s: ux' = w x ux = (0, 0.5, 0), uy' = (-0.5, 0, 0).
  d.qd.setZero();
  auto set = [&](const std::string& v, double x, double y, double z) {
    d.qd[car->coordinate_index(v + ".x")] = x;
    d.qd[car->coordinate_index(v + ".y")] = y;
    d.qd[car->coordinate_index(v + ".z")] = z;
  };
  set("O", 10, 1, 0);
  set("ux", 0, 0.5, 0);
  set("uy", -0.5, 0, 0);
  const observer::ChassisStates cs(*car, "chassis");
  const std::vector<double> v = cs.read(d);
  ASSERT_EQ(cs.names().size(), 7u);
  EXPECT_NEAR(v[0], 10.0, 1e-12);
  EXPECT_NEAR(v[1], 1.0, 1e-12);
  EXPECT_NEAR(v[2], 0.0, 1e-12);
  EXPECT_NEAR(v[3], 0.0, 1e-12);
  EXPECT_NEAR(v[4], 0.0, 1e-12);
  EXPECT_NEAR(v[5], 0.5, 1e-12);
  EXPECT_NEAR(v[6], std::atan2(1.0, 10.0), 1e-12);
  EXPECT_THROW(observer::ChassisStates(*car, "trailer"), std::invalid_argument);
}

// twin/state's named outputs: the chassis states, then the model file's outputs, then the
// force elements' quantities; a selection by shell patterns keeps their order and values.
TEST(StateOutputs, ChassisModelOutputsAndForceElementsInOneListAndSelectedByPattern) {
  auto car = load("twin/models/bywire_car.yaml");
  mbs::Data d(*car);
  auto integ = mbs::make_integrator(car, mbs::options_from(car->solver));
  integ->initialize(d);
  const observer::StateOutputs all(*car, "chassis");
  const auto& n = all.names();
  ASSERT_GT(n.size(), 7u);
  EXPECT_EQ(n[0], "forward_velocity");
  EXPECT_EQ(all.csv_names()[0], "chassis:forward_velocity");
  const auto index = [&](const std::string& name) { return static_cast<std::size_t>(std::find(n.begin(), n.end(), name) - n.begin()); };
  for (const char* name : {"cog.x", "acceleration.z", "spin_fl", "tire_fl.Fz", "tire_rr.slip_angle", "spring_fr.deflection"})
    EXPECT_LT(index(name), n.size()) << name;
  EXPECT_LT(index("cog.x"), index("tire_fl.Fz"));  // the model's outputs before the elements'
  EXPECT_EQ(all.csv_names()[index("tire_fl.Fz")], "out:tire_fl.Fz");
  EXPECT_EQ(all.units()[index("tire_fl.Fz")], "N");
  EXPECT_EQ(all.units()[index("acceleration.z")], "m/s^2");
  const std::vector<double> v = all.read(d);
  EXPECT_GT(v[index("tire_fl.Fz")], 1000.0);  // standing on its wheels

  const observer::StateOutputs some(*car, "chassis", {"tire_*.Fz", "yaw_rate"});
  EXPECT_EQ(some.names(), (std::vector<std::string>{"yaw_rate", "tire_fl.Fz", "tire_fr.Fz", "tire_rl.Fz", "tire_rr.Fz"}));
  const std::vector<double> w = some.read(d);
  ASSERT_EQ(w.size(), 5u);
  for (std::size_t k = 0; k < w.size(); ++k) EXPECT_EQ(w[k], v[index(some.names()[k])]) << some.names()[k];
  try {
    observer::StateOutputs(*car, "chassis", {"tyre_*"});
    ADD_FAILURE() << "a pattern matching nothing was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'tyre_*' matches none"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("tire_fl.Fz"), std::string::npos) << e.what();
  }
}

TEST(ChassisStates, TheSmallCarTurnedFromWorldAxes) {
  // The 1/10 car with its chassis yawed 1.1 rad: the velocity of O read in chassis axes.
  auto car = load("twin/models/f1tenth.yaml");
  mbs::Data d(*car);
  const double psi = 1.1, c = std::cos(psi), s = std::sin(psi);
  auto put = [&](const std::string& v, const mbs::Vec3& x, const mbs::Vec3& xd) {
    for (int k = 0; k < 3; ++k) {
      d.q[car->coordinate_index(v + "." + "xyz"[k])] = x[k];
      d.qd[car->coordinate_index(v + "." + "xyz"[k])] = xd[k];
    }
  };
  // Every point and unit vector of the chassis moved rigidly: turned by psi about z, O
  // moved to (1, 2, 0.075) at (1.5, 0.1, 0) m/s in chassis axes, yawing at r. (The
  // chassis's basis is its point differences FL - O, ..., not its unit vectors.)
  const double r = 0.8;  // rad/s
  mbs::Mat3 rot;
  rot << c, -s, 0, s, c, 0, 0, 0, 1;
  const mbs::Vec3 w(0, 0, r), o(1, 2, 0.075), vo = rot * mbs::Vec3(1.5, 0.1, 0);
  const mbs::Data ref(*car);
  auto ref_of = [&](const std::string& v) {
    mbs::Vec3 x;
    for (int k = 0; k < 3; ++k) x[k] = ref.q[car->coordinate_index(v + "." + "xyz"[k])];
    return x;
  };
  const mbs::Vec3 o_ref = ref_of("O");
  for (const char* p : {"O", "FL", "FR", "RL", "RR"}) {
    const mbs::Vec3 x = o + rot * (ref_of(p) - o_ref);
    put(p, x, vo + w.cross(x - o));
  }
  for (const char* u : {"ux", "uy", "uz"}) {
    const mbs::Vec3 x = rot * ref_of(u);
    put(u, x, w.cross(x));
  }
  const std::vector<double> v = observer::ChassisStates(*car, "chassis").read(d);
  EXPECT_NEAR(v[0], 1.5, 1e-12);
  EXPECT_NEAR(v[1], 0.1, 1e-12);
  EXPECT_NEAR(v[2], 0.0, 1e-12);
  EXPECT_NEAR(v[5], r, 1e-12);
}

TEST(SyntheticSessions, SensorsReadAtTheirOwnRates) {
  auto m = load("examples/models/four_bar.yaml");
  std::vector<observer::SensorSpec> s(2);
  s[0].name = "every_step";
  s[0].coordinate = "theta1";
  s[0].sigma = 0.01;
  s[1] = s[0];
  s[1].name = "at_40_hz";
  s[1].rate = 40;
  mbs::IntegratorOptions io = mbs::options_from(m->solver);
  io.formulation = mbs::Formulation::matrix_r;
  const observer::TruthRun tr = observer::simulate_truth(m, s, io, 5e-3, 1.0, 1, 3);
  int counts[2] = {0, 0};
  double last40 = 0.0;
  for (size_t i = 0; i < tr.t.size(); ++i) {
    for (const auto& r : tr.readings[i]) {
      ++counts[r.sensor];
      if (r.sensor == 1) {
        if (counts[1] > 1) {
          EXPECT_NEAR(tr.t[i] - last40, 0.025, 1e-9);  // 40 Hz on a 5 ms grid: every 5 steps
        }
        last40 = tr.t[i];
      }
    }
  }
  EXPECT_EQ(counts[0], 200);
  EXPECT_EQ(counts[1], 40);
}

TEST(InputTable, InterpolatesHoldsAndRefusesTimeGoingBack) {
  auto car = load("twin/models/bywire_car.yaml");
  const int n = static_cast<int>(car->inputs.size());
  std::vector<std::vector<double>> v(static_cast<size_t>(n), std::vector<double>{0.0, 0.0});
  v[0] = {0.0, 0.1};  // steer ramps 0 -> 0.1 rad over 1 s
  const models::InputTable t({1.0, 2.0}, v, "test");
  mbs::Data d(*car);
  t.evaluate(1.5, d);
  EXPECT_NEAR(d.input_value[0], 0.05, 1e-15);
  EXPECT_NEAR(d.input_rate[0], 0.1, 1e-15);
  t.evaluate(3.0, d);
  EXPECT_EQ(d.input_value[0], 0.1);
  EXPECT_EQ(d.input_rate[0], 0.0);
  EXPECT_THROW(models::InputTable({2.0, 1.0}, v, "test"), std::invalid_argument);
}

}  // namespace
