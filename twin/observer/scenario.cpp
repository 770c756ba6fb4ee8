#include "twin/observer/scenario.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

namespace twin::observer {

TruthRun simulate_truth(std::shared_ptr<const mbs::Model> truth, const std::vector<SensorSpec>& sensors,
                        const mbs::IntegratorOptions& o, double dt, double duration, int every, std::uint64_t seed) {
  if (!(dt > 0.0) || !(duration > 0.0) || every < 1) throw std::invalid_argument("simulate_truth: dt, duration and every must be positive");
  std::vector<Sensor> compiled;
  for (const auto& s : sensors) compiled.emplace_back(*truth, s);
  auto integ = mbs::make_integrator(truth, o);
  mbs::Data d(*truth);
  integ->initialize(d);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  TruthRun run;
  const long steps = std::lround(duration / dt);
  run.t.reserve(static_cast<size_t>(steps) + 1);
  auto record = [&](bool read) {
    run.t.push_back(d.t);
    run.q.push_back(d.q);
    run.qd.push_back(d.qd);
    std::vector<Measurement> r;
    if (read)
      for (size_t k = 0; k < compiled.size(); ++k)
        r.push_back({static_cast<int>(k), d.t, compiled[k].measure(d) + compiled[k].sigma() * unit(rng)});
    run.readings.push_back(std::move(r));
  };
  record(false);
  for (long i = 1; i <= steps; ++i) {
    const mbs::StepReport rep = integ->step(d, dt);
    if (!rep.converged) throw std::runtime_error("simulate_truth: " + rep.message);
    d.t = static_cast<double>(i) * dt;  // no drift of the step times
    record(i % every == 0);
  }
  return run;
}

CoordinateErrors rms_errors(const std::vector<double>& estimate_q, const std::vector<double>& estimate_qd,
                            const TruthRun& truth, int coord) {
  if (estimate_q.size() != truth.t.size() || estimate_qd.size() != truth.t.size())
    throw std::invalid_argument("rms_errors: the estimate and the truth differ in length");
  double sq = 0.0, sv = 0.0;
  const size_t n = truth.t.size();
  for (size_t i = 1; i < n; ++i) {
    sq += std::pow(estimate_q[i] - truth.q[i][coord], 2);
    sv += std::pow(estimate_qd[i] - truth.qd[i][coord], 2);
  }
  const double k = n > 1 ? static_cast<double>(n - 1) : 1.0;
  return {std::sqrt(sq / k), std::sqrt(sv / k)};
}

}  // namespace twin::observer
