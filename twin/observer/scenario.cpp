#include "twin/observer/scenario.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

namespace twin::observer {

TruthRun simulate_truth(std::shared_ptr<const mbs::Model> truth, const std::vector<SensorSpec>& sensors,
                        const mbs::IntegratorOptions& o, double dt, double duration, int every, std::uint64_t seed) {
  return simulate_truth(std::move(truth), sensors, o, dt, duration, every, seed, ProcessNoise{});
}

TruthRun simulate_truth(std::shared_ptr<const mbs::Model> truth, const std::vector<SensorSpec>& sensors,
                        const mbs::IntegratorOptions& o, double dt, double duration, int every, std::uint64_t seed,
                        const ProcessNoise& noise, const InputFunction& inputs) {
  if (!(dt > 0.0) || !(duration > 0.0) || every < 1) throw std::invalid_argument("simulate_truth: dt, duration and every must be positive");
  std::vector<Sensor> compiled;
  for (const auto& s : sensors) compiled.emplace_back(*truth, s);
  auto integ = mbs::make_integrator(truth, o);
  mbs::Data d(*truth);
  if (inputs) inputs(d.t, d);
  integ->initialize(d);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  const bool noisy = noise.acceleration_psd > 0.0 || noise.initial_sigma.size() > 0;
  if (noisy && o.formulation != mbs::Formulation::matrix_r)
    throw std::invalid_argument("simulate_truth: process noise needs the matrix-R formulation (it moves the independent coordinates)");
  const std::vector<int>& z = integ->independent();
  const Eigen::Index nz = static_cast<Eigen::Index>(z.size());
  // Moves d by w in (z, zd) and makes it consistent.
  auto perturb = [&](const Eigen::VectorXd& w) {
    for (Eigen::Index k = 0; k < nz; ++k) {
      d.q[z[static_cast<size_t>(k)]] += w[k];
      d.qd[z[static_cast<size_t>(k)]] += w[nz + k];
    }
    if (!integ->conform_to_independent(d, nullptr)) throw std::runtime_error("simulate_truth: a noise draw left a state that does not assemble");
  };
  if (noise.initial_sigma.size() > 0) {
    if (noise.initial_sigma.size() != 2 * nz) throw std::invalid_argument("simulate_truth: initial_sigma needs 2 values per independent coordinate");
    Eigen::VectorXd w(2 * nz);
    for (Eigen::Index k = 0; k < 2 * nz; ++k) w[k] = noise.initial_sigma[k] * unit(rng);
    perturb(w);
  }
  // Q(dt) per coordinate: q [dt^3/3, dt^2/2; dt^2/2, dt] = L L^T.
  const double q = noise.acceleration_psd;
  const double l11 = std::sqrt(q * dt * dt * dt / 3.0);
  const double l21 = q > 0.0 ? (q * dt * dt / 2.0) / l11 : 0.0;
  const double l22 = std::sqrt(std::max(0.0, q * dt - l21 * l21));
  TruthRun run;
  run.independent = z;
  const long steps = std::lround(duration / dt);
  run.t.reserve(static_cast<size_t>(steps) + 1);
  // A sensor with a rate reads at the first step at or after each multiple of its period;
  // the others every `every` steps.
  std::vector<long> period_index(compiled.size(), 0);
  auto record = [&](bool read) {
    run.t.push_back(d.t);
    run.q.push_back(d.q);
    run.qd.push_back(d.qd);
    run.qdd.push_back(d.qdd);
    run.force_state.push_back(d.force_state);
    run.input_value.push_back(d.input_value);
    std::vector<Measurement> r;
    for (size_t k = 0; k < compiled.size(); ++k) {
      const double rate = compiled[k].spec().rate;
      bool reads = read;
      if (rate > 0.0) {
        const long n = static_cast<long>(std::floor(d.t * rate + 1e-6));
        reads = n > period_index[k];
        if (reads) period_index[k] = n;
      }
      if (reads) r.push_back({static_cast<int>(k), d.t, compiled[k].measure(d) + compiled[k].sigma() * unit(rng)});
    }
    run.readings.push_back(std::move(r));
  };
  record(false);  // t = 0: the initial state, no readings (a rate sensor's first period ends after it)
  for (long i = 1; i <= steps; ++i) {
    const mbs::StepReport rep = step_with_retries(*integ, d, dt, inputs, run.steps, run.retried);
    if (!rep.converged) throw std::runtime_error("simulate_truth: " + rep.message);
    d.t = static_cast<double>(i) * dt;  // no drift of the step times
    if (q > 0.0) {
      Eigen::VectorXd w(2 * nz);
      for (Eigen::Index k = 0; k < nz; ++k) {
        const double a = unit(rng), b = unit(rng);
        w[k] = l11 * a;
        w[nz + k] = l21 * a + l22 * b;
      }
      perturb(w);
    }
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
