// Cost per filter step (one prediction of 5 ms and one correction) of the observers on
// the benchmark mechanisms, with the multibody integrations each step takes.
//   bench_observer --benchmark_min_time=1 --benchmark_repetitions=3
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "twin/models/model_file.hpp"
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

void run(benchmark::State& state, observer::FilterKind kind, const Case& c) {
  const std::string path = std::string(TWIN_SOURCE_DIR) + "/examples/models/" + c.file;
  auto model = std::make_shared<const mbs::Model>(models::load_model(path));
  mbs::IntegratorOptions io;
  io.formulation = mbs::Formulation::matrix_r;
  const double dt = 5e-3;
  const observer::TruthRun tr = observer::simulate_truth(model, c.sensors, io, dt, 10.0, 1, 7);
  observer::FilterOptions fo;
  fo.integrator = io;
  fo.dt = dt;
  fo.acceleration_psd = c.psd;
  auto f = observer::make_filter(kind, model, c.sensors, fo);
  size_t i = 0;
  long steps = 0, filter_steps = 0;  // multibody steps of the sessions before the current one
  for (auto _ : state) {
    if (i == 0 || i + 1 >= tr.t.size()) {  // the 10 s session again from its start
      state.PauseTiming();
      steps += f->counts().steps;  // (initialize() resets the counts)
      f->initialize(mbs::Data(*model), 0.2, 0.1, 0.0);
      i = 0;
      state.ResumeTiming();
    }
    ++i;
    f->predict_to(tr.t[i]);
    f->correct(tr.readings[i]);
    ++filter_steps;
  }
  state.counters["mbs_steps"] = static_cast<double>(steps + f->counts().steps) / static_cast<double>(filter_steps);
  state.counters["rt_factor"] = benchmark::Counter(dt * static_cast<double>(filter_steps), benchmark::Counter::kIsRate);
  state.SetLabel(f->name() + " " + c.file);
}

}  // namespace

BENCHMARK_CAPTURE(run, FiveBarErrorEkf, twin::observer::FilterKind::error_ekf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarEkf, twin::observer::FilterKind::ekf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarCdEkf, twin::observer::FilterKind::cd_ekf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarSsukf, twin::observer::FilterKind::ssukf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FiveBarUkf, twin::observer::FilterKind::ukf, five_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarErrorEkf, twin::observer::FilterKind::error_ekf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarEkf, twin::observer::FilterKind::ekf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarCdEkf, twin::observer::FilterKind::cd_ekf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarSsukf, twin::observer::FilterKind::ssukf, four_bar())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(run, FourBarUkf, twin::observer::FilterKind::ukf, four_bar())->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
