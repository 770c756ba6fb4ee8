#include "services/observer/estimate_csv.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace twin::services {

EstimateCsv::EstimateCsv(const std::string& path, const observer::Filter& f, const observer::ObserverConfig& cfg,
                         const observer::StateOutputs* outputs)
    : out_(path), outputs_(outputs), sensors_(cfg.sensors.size()), force_(f.force_estimation()) {
  if (!out_) throw std::runtime_error("cannot write " + path);
  for (const auto& s : cfg.sensors) sensor_names_.push_back(s.spec.name);
}

void EstimateCsv::header(const observer::Filter& f) {
  // (At the first row: the state's coordinates are known once the filter has started.)
  const mbs::Model& m = f.model();
  const auto& z = f.state_coordinates();
  const int order = f.state_size() / f.state_coordinate_count();
  out_ << "t";
  const char* blocks[3] = {"", "v:", "a:"};
  for (int b = 0; b < order; ++b)
    for (int c : z) out_ << "," << blocks[b] << m.coords[static_cast<size_t>(c)].name << "," << blocks[b] << m.coords[static_cast<size_t>(c)].name << ".std";
  if (force_)
    for (int c : z) out_ << ",force:" << m.coords[static_cast<size_t>(c)].name;
  if (outputs_)
    for (const auto& n : outputs_->csv_names()) out_ << "," << n << "," << n << ".std";
  for (const auto& s : sensor_names_) out_ << ",innovation:" << s << ",innovation_std:" << s;
  out_ << ",nis,used,source_time_ns\n";
  header_ = true;
}

void EstimateCsv::row(const EngineUpdate& up, observer::Filter& f, const observer::StateOutputs::Values* outputs) {
  if (!header_) header(f);
  const std::vector<observer::Measurement>& readings = up.readings;
  const observer::UpdateOutcome& u = up.outcome;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9f", up.t);
  out_ << buf;
  const auto& e = f.estimate();
  const Eigen::MatrixXd& P = f.covariance();
  const auto& z = f.state_coordinates();
  const int nz = f.state_coordinate_count(), order = f.state_size() / nz;
  for (int b = 0; b < order; ++b)
    for (int k = 0; k < nz; ++k) {
      const int c = z[static_cast<size_t>(k)];
      const double v = b == 0 ? e.q[c] : b == 1 ? e.qd[c] : e.qdd[c];
      std::snprintf(buf, sizeof buf, ",%.12g,%.6g", v, std::sqrt(P(b * nz + k, b * nz + k)));
      out_ << buf;
    }
  if (force_)
    for (int c : z) {
      std::snprintf(buf, sizeof buf, ",%.8g", f.applied_force()[c]);
      out_ << buf;
    }
  if (outputs_) {
    if (!outputs || outputs->value.size() != outputs_->size())
      throw std::logic_error("EstimateCsv::row: the outputs' values are not those of the file's outputs");
    for (std::size_t k = 0; k < outputs->value.size(); ++k) {
      std::snprintf(buf, sizeof buf, ",%.9g,%.6g", outputs->value[k], outputs->std[k]);
      out_ << buf;
    }
  }
  // (The outcome lists the finite readings only, in order.)
  std::vector<double> innov(sensors_, std::nan("")), innov_std(sensors_, std::nan(""));
  for (size_t a = 0, used = 0; a < readings.size() && used < u.innovation.size(); ++a) {
    if (!std::isfinite(readings[a].value)) continue;
    innov[static_cast<size_t>(readings[a].sensor)] = u.innovation[used];
    innov_std[static_cast<size_t>(readings[a].sensor)] = std::sqrt(u.innovation_var[used]);
    ++used;
  }
  for (size_t a = 0; a < sensors_; ++a) {
    std::snprintf(buf, sizeof buf, ",%.6g,%.6g", innov[a], innov_std[a]);
    out_ << buf;
  }
  std::snprintf(buf, sizeof buf, ",%.6g,%d,%lld\n", u.nis, u.used, static_cast<long long>(up.t_ns));
  out_ << buf;
}

}  // namespace twin::services
