#include "twin/metrics/comfort.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace twin::metrics {
namespace {

constexpr std::size_t block_size = 4096;

std::string num(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

}  // namespace

ComfortAccumulatorBank::ComfortAccumulatorBank(std::size_t channels, double fs,
                                               ComfortOptions options)
    : C_(channels), fs_(fs), options_(options) {
  if (C_ == 0) throw std::invalid_argument("ComfortAccumulatorBank: no channels");
  if (!std::isfinite(fs) || fs <= 0)
    throw std::invalid_argument("comfort accumulator: sample rate must be finite and positive, got " +
                                num(fs) + " Hz");
  if (!std::isfinite(options.tau_s) || options.tau_s <= 0)
    throw std::invalid_argument("comfort accumulator: integration time tau must be finite and positive, got " +
                                num(options.tau_s) + " s");
  if (options.tau_s * fs < 1)
    throw std::invalid_argument("comfort accumulator: sample rate " + num(fs) +
                                " Hz too low for tau = " + num(options.tau_s) +
                                " s (needs tau fs >= 1, i.e. fs >= " + num(1 / options.tau_s) +
                                " Hz)");
  N_ = static_cast<std::size_t>(std::llround(options.tau_s * fs));
  beta_ = std::exp(-1.0 / (options.tau_s * fs));
  gain_ = -std::expm1(-1.0 / (options.tau_s * fs));  // 1 - beta without cancellation
  state_.assign(n_slots * C_, 0.0);
  ring_.assign(N_ * C_, 0.0);
}

void ComfortAccumulatorBank::reset() {
  std::fill(state_.begin(), state_.end(), 0.0);
  std::fill(ring_.begin(), ring_.end(), 0.0);
  pos_ = in_block_ = 0;
  frames_ = 0;
}

void ComfortAccumulatorBank::recompute_window() {
  double* __restrict S = slot(sum_window);
  for (std::size_t c = 0; c < C_; ++c) S[c] = 0.0;
  for (std::size_t p = 0; p < N_; ++p) {
    const double* __restrict r = ring_.data() + p * C_;
    for (std::size_t c = 0; c < C_; ++c) S[c] += r[c];
  }
}

void ComfortAccumulatorBank::add(const double* in, std::size_t frames) {
  const std::size_t total = frames * C_;
  const std::size_t bad = first_non_finite({in, total});
  if (bad != total) {
    std::ostringstream o;
    o.precision(17);
    o << "comfort accumulator: non-finite value " << in[bad] << " at index " << bad / C_
      << " of the chunk (sample " << frames_ + static_cast<std::int64_t>(bad / C_)
      << " since start)";
    if (C_ > 1) o << ", channel " << bad % C_;
    o << "; chunk rejected, nothing of it accumulated";
    throw std::invalid_argument(o.str());
  }
  const std::size_t C = C_;
  double* __restrict S = slot(sum_window);
  double* __restrict Smax = slot(max_window);
  double* __restrict E = slot(expo);
  double* __restrict Emax = slot(max_expo);
  double* __restrict B2 = slot(blk2);
  double* __restrict B4 = slot(blk4);
  double* __restrict T2 = slot(tot2);
  double* __restrict T4 = slot(tot4);
  double* __restrict P = slot(peak);
  const double beta = beta_, gain = gain_;
  std::size_t n = 0;
  while (n < frames) {
    // Run to whichever comes first: the end of the chunk, the ring's wrap, the block's end.
    const std::size_t run = std::min({frames - n, N_ - pos_, block_size - in_block_});
    for (std::size_t i = 0; i < run; ++i) {
      const double* __restrict x = in + (n + i) * C;
      double* __restrict r = ring_.data() + (pos_ + i) * C;
      for (std::size_t c = 0; c < C; ++c) {
        const double v = x[c];
        const double v2 = v * v;
        S[c] = (S[c] + v2) - r[c];
        r[c] = v2;
        Smax[c] = std::max(Smax[c], S[c]);
        E[c] = beta * E[c] + gain * v2;
        Emax[c] = std::max(Emax[c], E[c]);
        B2[c] += v2;
        B4[c] += v2 * v2;
        P[c] = std::max(P[c], std::abs(v));
      }
    }
    n += run;
    pos_ += run;
    in_block_ += run;
    if (pos_ == N_) {
      pos_ = 0;
      recompute_window();
    }
    if (in_block_ == block_size) {
      in_block_ = 0;
      for (std::size_t c = 0; c < C; ++c) {
        T2[c] += B2[c];
        T4[c] += B4[c];
        B2[c] = B4[c] = 0.0;
      }
    }
  }
  frames_ += static_cast<std::int64_t>(frames);
}

ComfortMetrics ComfortAccumulatorBank::metrics(std::size_t c) const {
  if (c >= C_)
    throw std::out_of_range("comfort accumulator: channel " + std::to_string(c) + " of " +
                            std::to_string(C_));
  ComfortMetrics m;
  m.samples = frames_;
  if (frames_ == 0) return m;
  const double n = static_cast<double>(frames_);
  const double s2 = slot(tot2)[c] + slot(blk2)[c], s4 = slot(tot4)[c] + slot(blk4)[c];
  m.duration_s = n / fs_;
  m.aw = std::sqrt(s2 / n);
  m.running_linear = std::sqrt(std::max(0.0, slot(sum_window)[c]) / N_);
  m.running_exponential = std::sqrt(slot(expo)[c]);
  m.mtvv_linear = std::sqrt(std::max(0.0, slot(max_window)[c]) / N_);
  m.mtvv_exponential = std::sqrt(slot(max_expo)[c]);
  m.mtvv = options_.mtvv_from == RunningRms::linear ? m.mtvv_linear : m.mtvv_exponential;
  m.vdv = std::sqrt(std::sqrt(s4 / fs_));
  m.msdv = std::sqrt(s2 / fs_);
  m.peak = slot(peak)[c];
  if (m.aw > 0) {
    m.crest_factor = m.peak / m.aw;
    m.mtvv_ratio = m.mtvv / m.aw;
    m.vdv_ratio = m.vdv / (m.aw * std::sqrt(std::sqrt(m.duration_s)));
  }
  m.crest_above_9 = m.crest_factor > crest_factor_limit;
  m.mtvv_ratio_above_1_5 = m.mtvv_ratio > mtvv_ratio_limit;
  m.vdv_ratio_above_1_75 = m.vdv_ratio > vdv_ratio_limit;
  m.additional_methods_apply = m.crest_above_9 || m.mtvv_ratio_above_1_5 || m.vdv_ratio_above_1_75;
  return m;
}

ComfortMetrics comfort_metrics(std::span<const double> aw, double fs,
                               const ComfortOptions& options) {
  if (aw.empty()) throw std::invalid_argument("comfort_metrics: empty signal");
  ComfortAccumulator acc(fs, options);
  acc.add(aw);
  return acc.metrics();
}

ComfortMetrics weighted_comfort_metrics(std::span<const double> acceleration, Weighting w,
                                        double fs, const ComfortOptions& options,
                                        BandPolicy policy) {
  if (acceleration.empty())
    throw std::invalid_argument("weighted_comfort_metrics: empty signal");
  WeightingFilter filter(w, fs, policy);
  ComfortAccumulator acc(fs, options);
  constexpr std::size_t chunk = 8192;
  std::vector<double> buf(std::min(chunk, acceleration.size()));
  for (std::size_t i = 0; i < acceleration.size(); i += chunk) {
    const std::size_t n = std::min(chunk, acceleration.size() - i);
    try {
      filter.process(acceleration.data() + i, buf.data(), n);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(e.what()) + " (record offset " +
                                  std::to_string(i) + ")");
    }
    acc.add(buf.data(), n);
  }
  return acc.metrics();
}

// ------------------------------------------------------------------------------------

std::string to_string(Assessment a) {
  switch (a) {
    case Assessment::health: return "health";
    case Assessment::comfort: return "comfort";
    case Assessment::motion_sickness: return "motion sickness";
  }
  return "?";
}

std::string to_string(Location l) {
  switch (l) {
    case Location::seat_surface: return "seat surface";
    case Location::seat_back: return "seat back";
    case Location::feet: return "feet";
    case Location::standing_floor: return "standing floor";
    case Location::recumbent_pelvis: return "recumbent pelvis";
  }
  return "?";
}

std::string to_string(Axis a) {
  static const char* n[] = {"x", "y", "z", "rx", "ry", "rz"};
  return n[static_cast<int>(a)];
}

std::span<const AxisWeighting> axis_weightings(Assessment a, Location l) {
  using W = Weighting;
  using A = Axis;
  static const AxisWeighting health_seat[] = {{A::x, W::Wd, 1.4}, {A::y, W::Wd, 1.4},
                                              {A::z, W::Wk, 1.0}};
  static const AxisWeighting health_back[] = {{A::x, W::Wc, 0.8}};
  static const AxisWeighting comfort_seat[] = {{A::x, W::Wd, 1.0},   {A::y, W::Wd, 1.0},
                                               {A::z, W::Wk, 1.0},   {A::rx, W::We, 0.63},
                                               {A::ry, W::We, 0.4},  {A::rz, W::We, 0.2}};
  static const AxisWeighting comfort_back[] = {{A::x, W::Wc, 0.8}, {A::y, W::Wd, 0.5},
                                               {A::z, W::Wd, 0.4}};
  static const AxisWeighting comfort_feet[] = {{A::x, W::Wk, 0.25}, {A::y, W::Wk, 0.25},
                                               {A::z, W::Wk, 0.4}};
  static const AxisWeighting comfort_standing[] = {{A::x, W::Wd, 1.0}, {A::y, W::Wd, 1.0},
                                                   {A::z, W::Wk, 1.0}};
  static const AxisWeighting comfort_recumbent[] = {{A::x, W::Wk, 1.0}, {A::y, W::Wd, 1.0},
                                                    {A::z, W::Wd, 1.0}};
  static const AxisWeighting sickness[] = {{A::z, W::Wf, 1.0}};
  switch (a) {
    case Assessment::health:
      if (l == Location::seat_surface) return health_seat;
      if (l == Location::seat_back) return health_back;
      break;
    case Assessment::comfort:
      switch (l) {
        case Location::seat_surface: return comfort_seat;
        case Location::seat_back: return comfort_back;
        case Location::feet: return comfort_feet;
        case Location::standing_floor: return comfort_standing;
        case Location::recumbent_pelvis: return comfort_recumbent;
      }
      break;
    case Assessment::motion_sickness:
      if (l == Location::seat_surface || l == Location::standing_floor) return sickness;
      break;
  }
  throw std::invalid_argument("ISO 2631-1 tabulates no axis factors for " + to_string(a) +
                              " at the " + to_string(l));
}

double AxisValues::operator[](Axis a) const {
  const double v[] = {x, y, z, rx, ry, rz};
  return v[static_cast<int>(a)];
}

double vector_sum(std::span<const double> k, std::span<const double> aw) {
  if (k.size() != aw.size())
    throw std::invalid_argument("vector_sum: " + std::to_string(k.size()) + " factors for " +
                                std::to_string(aw.size()) + " values");
  double s = 0;
  for (std::size_t i = 0; i < k.size(); ++i) {
    if (!std::isfinite(k[i]) || !std::isfinite(aw[i]) || aw[i] < 0)
      throw std::invalid_argument("vector_sum: value " + std::to_string(i) + " is " +
                                  num(aw[i]) + " with factor " + num(k[i]) +
                                  " (need finite, a_w >= 0)");
    s += k[i] * k[i] * aw[i] * aw[i];
  }
  return std::sqrt(s);
}

double vector_sum(Assessment a, Location l, const AxisValues& aw) {
  const auto table = axis_weightings(a, l);
  std::vector<double> k, v;
  for (Axis ax : {Axis::x, Axis::y, Axis::z, Axis::rx, Axis::ry, Axis::rz}) {
    const auto it = std::find_if(table.begin(), table.end(),
                                 [&](const AxisWeighting& t) { return t.axis == ax; });
    if (it == table.end()) {
      if (aw[ax] != 0)
        throw std::invalid_argument("vector_sum: axis " + to_string(ax) + " has no factor for " +
                                    to_string(a) + " at the " + to_string(l) + " but a_w = " +
                                    num(aw[ax]));
      continue;
    }
    k.push_back(it->k);
    v.push_back(aw[ax]);
  }
  return vector_sum(k, v);
}

double overall_total(std::span<const double> point_values) {
  std::vector<double> ones(point_values.size(), 1.0);
  return vector_sum(ones, point_values);
}

std::string to_string(ComfortReaction r) {
  static const char* n[] = {"not uncomfortable", "a little uncomfortable",
                            "fairly uncomfortable", "uncomfortable", "very uncomfortable",
                            "extremely uncomfortable"};
  return n[static_cast<int>(r)];
}

const std::array<double, 5>& comfort_cut_points() {
  static const std::array<double, 5> cuts = {0.315, std::sqrt(0.5 * 0.63), std::sqrt(0.8 * 1.0),
                                             std::sqrt(1.25 * 1.6), std::sqrt(2.0 * 2.5)};
  return cuts;
}

ComfortReaction comfort_reaction(double av) {
  if (!std::isfinite(av) || av < 0)
    throw std::invalid_argument("comfort_reaction: a_v must be finite and >= 0, got " + num(av));
  const auto& cuts = comfort_cut_points();
  const auto band = std::upper_bound(cuts.begin(), cuts.end(), av) - cuts.begin();
  return static_cast<ComfortReaction>(band);
}

}  // namespace twin::metrics
