// Cost per filter step (one prediction of 5 ms and one correction) of the observers on
// the benchmark mechanisms, and on the car (1 ms) and the scooter (0.5 ms) as their
// example observer files have them, with the multibody integrations each step takes.
//   bench_observer --benchmark_min_time=1 --benchmark_repetitions=3
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "twin/models/input_table.hpp"
#include "twin/models/model_file.hpp"
#include "twin/observer/config.hpp"
#include "twin/observer/filter.hpp"
#include "twin/observer/scenario.hpp"

namespace {

using namespace twin;

struct Case {
  const char* file;
  std::vector<std::string> cranks;
  std::vector<observer::SensorSpec> sensors;
  double psd;
};

observer::SensorSpec encoder(const char* coord) {
  observer::SensorSpec s;
  s.name = coord;
  s.kind = observer::SensorKind::encoder;
  s.coordinate = coord;
  s.sigma = 3.14159265358979 / 180.0;
  return s;
}

Case five_bar() { return {"five_bar.yaml", {"theta1", "theta2"}, {encoder("theta1"), encoder("theta2")}, 1.0}; }
Case four_bar() { return {"four_bar.yaml", {"theta1"}, {encoder("theta1")}, 0.1}; }

// One filter step (prediction to the next reading's time, correction) per iteration, over
// the session again and again from its start (restarts not timed); counters: multibody
// integrations per filter step, and the real-time factor. read_estimate: the estimate read
// after each correction too, as a twin that publishes every update does (the errorEKF makes
// it consistent then: Filter::estimate()).
template <typename Restart>
void measure(benchmark::State& state, observer::Filter& f, const observer::TruthRun& tr, double dt, Restart restart,
             bool read_estimate = false) {
  size_t i = 0;
  long steps = 0, filter_steps = 0;  // multibody steps of the sessions before the current one
  for (auto _ : state) {
    if (i == 0 || i + 1 >= tr.t.size()) {
      state.PauseTiming();
      steps += f.counts().steps;  // (initialize() resets the counts)
      restart();
      i = 0;
      state.ResumeTiming();
    }
    ++i;
    f.predict_to(tr.t[i]);
    f.correct(tr.readings[i]);
    if (read_estimate) benchmark::DoNotOptimize(f.estimate().qd.data());
    ++filter_steps;
  }
  state.counters["mbs_steps"] = static_cast<double>(steps + f.counts().steps) / static_cast<double>(filter_steps);
  state.counters["rt_factor"] = benchmark::Counter(dt * static_cast<double>(filter_steps), benchmark::Counter::kIsRate);
}

// formulation: the filter's (matrix-R, or penalty for the UKF and SSUKF in dependent
// coordinates); the session is matrix-R's.
void run(benchmark::State& state, observer::FilterKind kind, const Case& c,
         mbs::Formulation formulation = mbs::Formulation::matrix_r) {
  const std::string path = std::string(TWIN_SOURCE_DIR) + "/examples/models/" + c.file;
  auto model = std::make_shared<const mbs::Model>(models::load_model(path));
  mbs::IntegratorOptions io;
  io.formulation = mbs::Formulation::matrix_r;
  const double dt = 5e-3;
  const observer::TruthRun tr = observer::simulate_truth(model, c.sensors, io, dt, 10.0, 1, 7);
  observer::FilterOptions fo;
  fo.integrator = io;
  fo.integrator.formulation = formulation;
  fo.dt = dt;
  fo.acceleration_psd = c.psd;
  auto f = observer::make_filter(kind, model, c.sensors, fo);
  measure(state, *f, tr, dt, [&] { f->initialize(mbs::Data(*model), 0.2, 0.1, 0.0); });
  state.SetLabel(f->name() + (f->dependent_coordinates() ? " penalty " : " ") + c.file);
}

// The vehicles as their example observer files configure them (docs/observers.md,
// "Vehicles"), on a synthetic session of the exact model, with the files' model errors.
struct Vehicle {
  const char* model;
  const char* observer;
  const char* inputs;  // "" : none
  std::vector<std::string> errors;
  double duration;
};
Vehicle car() {
  return {"twin/models/bywire_car.yaml", "examples/observers/bywire_car_imu_wheels.yaml", "twin/models/inputs/bywire_car_jturn.csv",
          {"bodies.chassis.mass=913"}, 8.0};
}
Vehicle scooter() {
  return {"twin/models/scooter.yaml", "examples/observers/scooter_imu_wheel.yaml", "",
          {"bodies.frame_and_rider.mass=14+70", "forces.front_tyre.stiffness=111e3", "forces.rear_tyres.stiffness=2*70e3"}, 6.0};
}

void run_vehicle(benchmark::State& state, observer::FilterKind kind, const Vehicle& v, bool read_estimate = false) {
  const std::string root = TWIN_SOURCE_DIR;
  const observer::ObserverConfig cfg = observer::load_observer_config(root + "/" + v.observer);
  const std::vector<std::string> independent = observer::model_overrides(cfg);
  auto truth = std::make_shared<const mbs::Model>(models::load_model(root + "/" + v.model, independent));
  std::vector<std::string> wrong_set = independent;
  wrong_set.insert(wrong_set.end(), v.errors.begin(), v.errors.end());
  auto wrong = std::make_shared<const mbs::Model>(models::load_model(root + "/" + v.model, wrong_set));
  models::InputTable inputs;
  if (*v.inputs) inputs = models::InputTable::load_csv(root + "/" + v.inputs, *truth);
  observer::FilterOptions fo = observer::filter_options(cfg, *wrong);
  if (!inputs.empty()) fo.inputs = [&inputs](double t, mbs::Data& d) { inputs.evaluate(t, d); };
  const std::vector<observer::SensorSpec> specs = observer::sensor_specs(cfg);
  const observer::TruthRun tr =
      observer::simulate_truth(truth, specs, fo.integrator, fo.dt, v.duration, 1, 7, observer::ProcessNoise{}, fo.inputs);
  auto f = observer::make_filter(kind, wrong, specs, fo);
  measure(state, *f, tr, fo.dt,
          [&] { f->initialize(mbs::Data(*wrong), cfg.sigma_position, cfg.sigma_velocity, cfg.sigma_acceleration); },
          read_estimate);
  state.SetLabel(f->name() + " " + wrong->name + (read_estimate ? ", estimate read at every step" : ""));
}

}  // namespace

BENCHMARK_CAPTURE(run_vehicle, CarErrorEkf, twin::observer::FilterKind::error_ekf, car())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run_vehicle, CarErrorEkfRead, twin::observer::FilterKind::error_ekf, car(), true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run_vehicle, CarSsukf, twin::observer::FilterKind::ssukf, car())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run_vehicle, ScooterErrorEkf, twin::observer::FilterKind::error_ekf, scooter())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run_vehicle, ScooterSsukf, twin::observer::FilterKind::ssukf, scooter())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarErrorEkf, twin::observer::FilterKind::error_ekf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarEkf, twin::observer::FilterKind::ekf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarCdEkf, twin::observer::FilterKind::cd_ekf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarSsukf, twin::observer::FilterKind::ssukf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarUkf, twin::observer::FilterKind::ukf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarSsukfPenalty, twin::observer::FilterKind::ssukf, five_bar(), twin::mbs::Formulation::penalty)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarUkfPenalty, twin::observer::FilterKind::ukf, five_bar(), twin::mbs::Formulation::penalty)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarErrorEkf, twin::observer::FilterKind::error_ekf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarEkf, twin::observer::FilterKind::ekf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarCdEkf, twin::observer::FilterKind::cd_ekf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarSsukf, twin::observer::FilterKind::ssukf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarUkf, twin::observer::FilterKind::ukf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarSsukfPenalty, twin::observer::FilterKind::ssukf, four_bar(), twin::mbs::Formulation::penalty)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarUkfPenalty, twin::observer::FilterKind::ukf, four_bar(), twin::mbs::Formulation::penalty)
    ->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
