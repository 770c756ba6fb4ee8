#include "services/observer/twin_engine.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "twin/models/model_file.hpp"

namespace twin::services {

std::vector<std::string> filter_model_overrides(const std::vector<std::string>& overrides, const observer::ObserverConfig& cfg) {
  std::vector<std::string> all = observer::model_overrides(cfg);
  all.insert(all.end(), overrides.begin(), overrides.end());
  return all;
}

std::shared_ptr<const mbs::Model> load_filter_model(const std::string& path, const std::vector<std::string>& overrides,
                                                     const observer::ObserverConfig& cfg, std::shared_ptr<const road::Surface> terrain) {
  return std::make_shared<const mbs::Model>(models::load_model(path, filter_model_overrides(overrides, cfg), std::move(terrain)));
}

TwinEngine::TwinEngine(std::shared_ptr<const mbs::Model> model, const observer::ObserverConfig& cfg, const EngineOptions& o)
    : model_(std::move(model)),
      cfg_(cfg),
      inputs_(*model_, o.inputs),
      buffer_(static_cast<std::int64_t>(std::llround(o.reorder_window_s * 1e9))) {
  if (!(o.reorder_window_s >= 0.0) || !std::isfinite(o.reorder_window_s))
    throw std::invalid_argument("reorder window must be >= 0 s, got " + std::to_string(o.reorder_window_s));
  for (const auto& ic : cfg_.inputs)
    if (model_->input_index(ic.input) < 0)
      throw std::invalid_argument(cfg_.source + ": input '" + ic.input + "' is not an input of " + model_->where());
  observer::FilterOptions fo = observer::filter_options(cfg_, *model_);
  if (!model_->inputs.empty()) fo.inputs = [this](double t, mbs::Data& d) { inputs_.evaluate(t, d); };
  fo.force_estimation = fo.force_estimation || o.force_estimation;
  const observer::FilterKind kind = o.filter.empty() ? cfg_.kind : observer::parse_filter_kind(o.filter);
  filter_ = observer::make_filter(kind, model_, observer::sensor_specs(cfg_), fo);
  if (!(o.silence_s > 0.0) || !std::isfinite(o.silence_s))
    throw std::invalid_argument("sensor silence must be > 0 s, got " + std::to_string(o.silence_s));
  silence_ns_ = static_cast<std::int64_t>(std::llround(o.silence_s * 1e9));
  clock_ = o.clock ? o.clock : [] { return std::chrono::steady_clock::now(); };
  input_arrival_.assign(static_cast<std::size_t>(inputs_.size()), std::chrono::steady_clock::time_point{});
  sensor_last_ns_.assign(cfg_.sensors.size(), INT64_MIN);
}

std::vector<TwinEngine::Silence> TwinEngine::silent_sensors() const {
  std::vector<Silence> out;
  if (last_applied_ns_ == INT64_MIN) return out;
  for (std::size_t k = 0; k < sensor_last_ns_.size(); ++k)
    if (sensor_last_ns_[k] == INT64_MIN || last_applied_ns_ - sensor_last_ns_[k] > silence_ns_)
      out.push_back({static_cast<int>(k), sensor_last_ns_[k]});
  return out;
}


void TwinEngine::set_channels(const std::map<std::uint32_t, std::string>& names, const std::string& session,
                              const std::map<std::uint32_t, std::string>& bywire_roles) {
  std::map<std::string, std::uint32_t> id;
  for (const auto& [i, n] : names) id[n] = i;
  auto find = [&](const std::string& name, const std::string& who) {
    const auto it = id.find(name);
    if (it != id.end()) return it->second;
    std::string list;
    for (const auto& [i, n] : names) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument(cfg_.source + ": " + who + " reads channel '" + name + "', which session " + session +
                                " does not have (channels: " + list + ")");
  };
  sensor_of_.clear();
  input_of_.clear();
  role_input_.clear();
  channel_of_sensor_.assign(cfg_.sensors.size(), 0);
  for (std::size_t k = 0; k < cfg_.sensors.size(); ++k) {
    const std::uint32_t c = find(cfg_.sensors[k].channel, "sensor '" + cfg_.sensors[k].spec.name + "'");
    sensor_of_[c] = static_cast<int>(k);
    channel_of_sensor_[k] = c;
  }
  // Model inputs <- channels (the observer file's, else bywire.<input>): samples of the
  // channel, or the by-wire command's field when the channel carries a role.
  const std::vector<std::string> inputs = observer::input_channels(cfg_, *model_);
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const std::uint32_t c = find(inputs[i], "model input '" + model_->inputs[i].name + "'");
    const auto role = bywire_roles.find(c);
    if (role != bywire_roles.end() && ingest::bywire_field(role->second) != 0)
      role_input_.push_back({ingest::bywire_field(role->second), static_cast<int>(i)});
    else
      input_of_[c] = static_cast<int>(i);
  }
}

void TwinEngine::add_bywire(const ingest::ByWireSample& c) {
  bool used = false;
  for (const auto& [bit, input] : role_input_) {
    if (!(c.present & bit)) continue;
    const double v = bit == ingest::kSteering ? c.steering_angle_rad
                     : bit == ingest::kThrottle ? c.throttle
                     : bit == ingest::kBrake    ? c.brake_pressure_pa
                                                : c.speed_command_mps;
    add_input(input, c.time_ns, v);
    used = true;
  }
  if (used) ++counts_.bywire;
}

bool TwinEngine::add(std::uint32_t channel, std::int64_t t_ns, double value) {
  if (sensor_of_.count(channel)) return buffer_.push({t_ns, channel, value});
  const auto in = input_of_.find(channel);
  if (in != input_of_.end()) {
    add_input(in->second, t_ns, value);
    return true;
  }
  ++counts_.unknown_channel;
  return true;
}

void TwinEngine::add_input(int input, std::int64_t t_ns, double value_si) {
  inputs_.add(input, t_ns, value_si);
  input_arrival_[static_cast<std::size_t>(input)] = clock_();
}

void TwinEngine::settle(mbs::Data& d, double t0) const {
  // The inputs of t0 held (the values, without their rates), the model stepped with the
  // filter's own integrator and step from 0, then its clock set to t0.
  const auto held = [this, t0](double, mbs::Data& x) {
    inputs_.evaluate(t0, x);
    x.input_rate.setZero();
  };
  const observer::FilterOptions fo = observer::filter_options(cfg_, *model_);
  auto integ = mbs::make_integrator(model_, fo.integrator);
  held(0.0, d);
  integ->initialize(d);
  long steps = 0, retries = 0;
  while (d.t < cfg_.settle - 1e-12) {
    const mbs::StepReport rep = observer::step_with_retries(*integ, d, std::min(fo.dt, cfg_.settle - d.t), held, steps, retries);
    if (!rep.converged)
      throw std::runtime_error(cfg_.source + ": the model's settling run (filter.settle " + std::to_string(cfg_.settle) +
                               " s) failed at t = " + std::to_string(d.t) + " s: " + rep.message);
  }
  d.t = t0;
}

int TwinEngine::advance(bool flush, const std::function<void(const EngineUpdate&)>& on_update) {
  ready_.clear();
  // The readings wait for the model's inputs of their time: a vehicle's commands come on
  // their own topic, and a sensor stream that runs ahead of them (a replay at full speed
  // does, by far more than the window) would step the model on commands it has not got
  // yet. An input whose samples stopped silence_s before the sensors' newest, and none of
  // which came for silence_s of wall time, is taken as stopped (held from then on) and
  // waited for no longer.
  std::int64_t limit = INT64_MAX;
  if (!flush) {
    const auto now = clock_();
    for (int i = 0; i < inputs_.size(); ++i) {
      const std::int64_t t = inputs_.newest_ns(i);
      if (t == INT64_MIN) continue;
      const bool stopped = buffer_.newest() - t > silence_ns_ &&
                           now - input_arrival_[static_cast<std::size_t>(i)] > std::chrono::nanoseconds(silence_ns_);
      if (!stopped) limit = std::min(limit, t);
    }
  }
  buffer_.release(flush, ready_, limit);
  if (ready_.empty()) return 0;
  if (!started_) {
    // The clock from the first sample, and the filter started with the inputs known by
    // then (the window's worth beyond it).
    origin_ns_ = ready_.front().t_ns < 1'000'000'000'000'000LL ? 0 : ready_.front().t_ns;
    inputs_.set_origin(origin_ns_);
    const double t0 = 1e-9 * static_cast<double>(ready_.front().t_ns - origin_ns_);
    initial_ = std::make_unique<mbs::Data>(*model_);
    if (cfg_.settle > 0.0) settle(*initial_, t0);
    initial_->t = t0;
    filter_->initialize(*initial_, cfg_.sigma_position, cfg_.sigma_velocity, cfg_.sigma_acceleration);
    started_ = true;
  }
  int updates = 0;
  std::size_t i = 0;
  while (i < ready_.size()) {
    const std::int64_t t_ns = ready_[i].t_ns;
    update_.t_ns = t_ns;
    update_.t = 1e-9 * static_cast<double>(t_ns - origin_ns_);
    update_.readings.clear();
    for (; i < ready_.size() && ready_[i].t_ns == t_ns; ++i)
      update_.readings.push_back({sensor_of_.at(ready_[i].channel), update_.t, ready_[i].value});
    if (update_.t < filter_->time()) continue;  // (before the model's start)
    const auto start = std::chrono::steady_clock::now();
    try {
      filter_->predict_to(update_.t);
    } catch (const std::runtime_error& e) {
      ++counts_.prediction_failed;
      problem_ = e.what();
      counts_.filter_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      continue;
    }
    update_.outcome = filter_->correct(update_.readings);
    counts_.filter_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    counts_.applied += static_cast<long>(update_.readings.size());
    for (const auto& r : update_.readings)
      if (std::isfinite(r.value)) sensor_last_ns_[static_cast<std::size_t>(r.sensor)] = t_ns;
    last_applied_ns_ = t_ns;
    ++counts_.updates;
    ++updates;
    if (on_update) on_update(update_);
  }
  return updates;
}

}  // namespace twin::services
