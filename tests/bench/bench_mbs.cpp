// Cost per step and real-time factor of the multibody formulations (docs/performance.md).
//   BUILD/bin/bench_mbs [--benchmark_filter=...]
// Time is the wall time per step; the counter rt_factor the simulated seconds per wall
// second on one core; iters and factors the mean Newton iterations and numeric
// factorizations per step. Models: the shipped five-bar and Andrews examples, and the
// IFToMM N-four-bar built here for N = 10, 40, 160 (the shipped n_four_bar_40.yaml is the
// same mechanism, from examples/models/gen_n_four_bar.sh). Vehicles (twin/models): the
// 14-DOF car at dt = 1 ms straight at 20 m/s and cornering at 10 m/s on a flat road, and
// straight at 20 m/s on a 100 000-triangle mesh (written here to a temporary OBJ file),
// with the tangent-plane and with the four-sphere contact;
// the scooter at the seed study's 1/25600 s over the step track; the 1/10 car at 1 ms.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "twin/mbs/integrator.hpp"
#include "twin/mbs/model_builder.hpp"
#include "twin/models/model_file.hpp"

namespace {

using namespace twin::mbs;

std::shared_ptr<const Model> example(const std::string& name) {
  return std::make_shared<const Model>(
      twin::models::load_model(std::string(TWIN_SOURCE_DIR) + "/examples/models/" + name));
}

// IFToMM A02: fixed points (i, 0), moving points B_i = (i, 1), N + 1 rockers and N couplers
// of 1 m and 1 kg; B0 starts at 1 m/s along x; the first rocker's angle is independent.
std::shared_ptr<const Model> n_four_bar(int n) {
  ModelBuilder b("n_four_bar_" + std::to_string(n), 2);
  b.set_gravity({0, -9.81, 0});
  std::vector<PointId> top;
  for (int i = 0; i <= n; ++i) {
    const PointId o = b.add_point("O" + std::to_string(i), {double(i), 0, 0}, true);
    const PointId t = b.add_point("B" + std::to_string(i), {double(i), 1, 0});
    b.add_bar("rocker" + std::to_string(i), o, t, 1.0);
    if (i > 0) b.add_bar("coupler" + std::to_string(i), top.back(), t, 1.0);
    top.push_back(t);
    if (i == 0) {
      const CoordId th = b.add_angle("theta0", VecExpr::fixed({1, 0, 0}), VecExpr::diff(t, o), NAN);
      b.set_independent({th});
    }
  }
  b.set_initial_velocity(b.point_coord(top[0], 0), 1.0);
  return std::make_shared<const Model>(b.build());
}

std::shared_ptr<const Model> vehicle(const std::string& file, const std::vector<std::string>& overrides) {
  return std::make_shared<const Model>(
      twin::models::load_model(std::string(TWIN_SOURCE_DIR) + "/twin/models/" + file, overrides));
}

// The car cruising at v (its speed controller on, the engine off), the rack at `rack` m.
std::vector<std::string> car_cruising(double v, double rack, const std::string& road = "") {
  const std::string V = std::to_string(v), W = std::to_string(v / 0.275);
  std::vector<std::string> o = {"forces.engine.enabled=false", "forces.cruise.enabled=true",
                                "forces.cruise.rate=" + std::to_string(v / 0.282), "drivers.rack_fl=" + std::to_string(rack),
                                "drivers.rack_fr=" + std::to_string(rack),
                                "initial={velocities: {O: [" + V + ", 0, 0], theta_fl: " + W + ", theta_fr: " + W +
                                    ", theta_rl: " + W + ", theta_rr: " + W + "}}"};
  for (const char* w : {"fl", "fr", "rl", "rr"}) o.push_back(std::string("forces.brake_") + w + ".pressure=0");
  if (!road.empty()) o.push_back("road=" + road);
  return o;
}

// 100 000 triangles: a strip 150 m x 6 m (y from -3 to 3) of 1000 x 50 cells, each two
// triangles, with a 2 mm undulation.
std::string mesh_file() {
  const auto path = std::filesystem::temp_directory_path() / "twin_bench_mesh_100k.obj";
  if (std::filesystem::exists(path)) return path.string();
  std::ofstream out(path);
  const int nx = 1000, ny = 50;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = -10.0 + 0.15 * i, y = -3.0 + 0.12 * j;
      out << "v " << x << ' ' << y << ' ' << 0.002 * std::sin(0.9 * x) * std::cos(1.3 * y) << '\n';
    }
  auto id = [&](int i, int j) { return j * (nx + 1) + i + 1; };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      out << "f " << id(i, j) << ' ' << id(i + 1, j) << ' ' << id(i + 1, j + 1) << '\n';
      out << "f " << id(i, j) << ' ' << id(i + 1, j + 1) << ' ' << id(i, j + 1) << '\n';
    }
  return path.string();
}

void run(benchmark::State& state, const std::shared_ptr<const Model>& m, Formulation f, double dt,
         double period) {
  IntegratorOptions o = options_from(m->solver);
  o.formulation = f;
  auto integ = make_integrator(m, o);
  Data start(*m);
  integ->initialize(start);
  Data d = start;
  long steps = 0, iters = 0, facts = 0;
  for (auto _ : state) {
    const StepReport r = integ->step(d, dt);
    if (!r.converged) {
      state.SkipWithError(r.message.c_str());
      break;
    }
    iters += r.iterations;
    facts += r.factorizations;
    ++steps;
    if (d.t > period) {  // stay in the regime measured: restart from the initial state
      state.PauseTiming();
      d = start;
      state.ResumeTiming();
    }
  }
  state.counters["rt_factor"] = benchmark::Counter(dt * double(steps), benchmark::Counter::kIsRate);
  state.counters["iters"] = steps ? double(iters) / double(steps) : 0.0;
  state.counters["factors"] = steps ? double(facts) / double(steps) : 0.0;
  state.counters["nq"] = m->nq;
  state.SetLabel(m->name + " " + to_string(f) + " " + integ->solver_name());
}

void FiveBar(benchmark::State& s, Formulation f) { run(s, example("five_bar.yaml"), f, 2e-3, 5.0); }
void Andrews(benchmark::State& s, Formulation f) { run(s, example("andrews.yaml"), f, 1e-5, 0.03); }
// Matrix-R with the first rocker's angle as the only independent coordinate cannot
// cross the singular (horizontal) positions, where the mechanism gains N degrees of
// freedom; it is timed on the first 0.6 s, before the first crossing at 0.72 s.
void NFourBar(benchmark::State& s, Formulation f) {
  run(s, n_four_bar(static_cast<int>(s.range(0))), f, 1e-3, f == Formulation::matrix_r ? 0.6 : 20.0);
}

void CarStraight20(benchmark::State& s) { run(s, vehicle("bywire_car.yaml", car_cruising(20, 0)), Formulation::ali3p, 1e-3, 5.0); }
void CarCornering10(benchmark::State& s) {
  run(s, vehicle("bywire_car.yaml", car_cruising(10, -0.13 * 0.02)), Formulation::ali3p, 1e-3, 5.0);
}
void CarMeshStraight20(benchmark::State& s) {
  run(s, vehicle("bywire_car.yaml", car_cruising(20, 0, "{type: mesh, file: " + mesh_file() + "}")), Formulation::ali3p,
      1e-3, 5.0);
}
void CarMeshFourSpheres20(benchmark::State& s) {
  std::vector<std::string> o = car_cruising(20, 0, "{type: mesh, file: " + mesh_file() + "}");
  for (const char* w : {"fl", "fr", "rl", "rr"}) o.push_back(std::string("forces.tire_") + w + ".contact=four_spheres");
  run(s, vehicle("bywire_car.yaml", o), Formulation::ali3p, 1e-3, 5.0);
}
void ScooterTrack(benchmark::State& s) { run(s, vehicle("scooter.yaml", {}), Formulation::ali3p, 1.0 / 25600, 1.5); }
// The 1/10 car cornering at 2 m/s (steer 0.05 rad, the ESC holding 2 m/s).
void F1tenth(benchmark::State& s) {
  run(s, vehicle("f1tenth.yaml", {"drivers.delta_fl=0.05", "drivers.delta_fr=0.05", "forces.drive.rate=2/0.0508"}),
      Formulation::ali3p, 1e-3, 5.0);
}

// (A warm-up of 0.3 s before each: without it the first benchmark of a series ran up to
// 1.3x slower than the same work later in the series.)
BENCHMARK(CarStraight20)->Unit(benchmark::kMicrosecond)->MinWarmUpTime(0.3);
BENCHMARK(CarCornering10)->Unit(benchmark::kMicrosecond)->MinWarmUpTime(0.3);
BENCHMARK(CarMeshStraight20)->Unit(benchmark::kMicrosecond)->MinWarmUpTime(0.3);
BENCHMARK(CarMeshFourSpheres20)->Unit(benchmark::kMicrosecond)->MinWarmUpTime(0.3);
BENCHMARK(ScooterTrack)->Unit(benchmark::kMicrosecond)->MinWarmUpTime(0.3);
BENCHMARK(F1tenth)->Unit(benchmark::kMicrosecond)->MinWarmUpTime(0.3);
BENCHMARK_CAPTURE(FiveBar, ali3p, Formulation::ali3p);
BENCHMARK_CAPTURE(FiveBar, matrixr, Formulation::matrix_r);
BENCHMARK_CAPTURE(FiveBar, penalty, Formulation::penalty);
BENCHMARK_CAPTURE(Andrews, ali3p, Formulation::ali3p);
BENCHMARK_CAPTURE(Andrews, matrixr, Formulation::matrix_r);
BENCHMARK_CAPTURE(NFourBar, ali3p, Formulation::ali3p)->Arg(10)->Arg(40)->Arg(160);
BENCHMARK_CAPTURE(NFourBar, matrixr, Formulation::matrix_r)->Arg(10)->Arg(40)->Arg(160);

}  // namespace

BENCHMARK_MAIN();
