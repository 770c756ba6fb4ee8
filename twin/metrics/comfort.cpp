#include "twin/metrics/comfort.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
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


// Lanes of a group as one GCC vector; the same expressions compile for double (L = 1),
// element-wise IEEE operations either way, so a channel's numbers do not depend on the
// group it runs in.
template <std::size_t L>
struct Lanes {
  typedef double type __attribute__((vector_size(L * sizeof(double))));
};
template <>
struct Lanes<1> {
  using type = double;
};

template <class V>
[[gnu::always_inline]] inline V vmax(V a, V b) {
  return a < b ? b : a;  // std::max's definition, lane-wise
}

// One run with no ring wrap and no block end inside: slots as in the class.
template <std::size_t L>
[[gnu::always_inline]] inline void accumulate_kernel(double* __restrict st,
                                                     double* __restrict ring,
                                                     const double* __restrict x,
                                                     std::size_t run, double beta, double gain) {
  using V = typename Lanes<L>::type;
  V v_[9];
  for (int k = 0; k < 9; ++k) std::memcpy(&v_[k], st + k * L, sizeof(V));
  V S = v_[0], Smax = v_[1], E = v_[2], Emax = v_[3], B2 = v_[4], B4 = v_[5], P = v_[8];
  const V vb = V{} + beta, vg = V{} + gain;
  for (std::size_t i = 0; i < run; ++i) {
    V v, old;
    std::memcpy(&v, x + i * L, sizeof(V));
    std::memcpy(&old, ring + i * L, sizeof(V));
    const V v2 = v * v;
    S = (S + v2) - old;
    std::memcpy(ring + i * L, &v2, sizeof(V));
    Smax = vmax(Smax, S);
    E = vb * E + vg * v2;
    Emax = vmax(Emax, E);
    B2 += v2;
    B4 += v2 * v2;
    P = vmax(P, vmax(v, -v));
  }
  v_[0] = S, v_[1] = Smax, v_[2] = E, v_[3] = Emax, v_[4] = B2, v_[5] = B4, v_[8] = P;
  for (int k = 0; k < 9; ++k) std::memcpy(st + k * L, &v_[k], sizeof(V));
}

[[gnu::target_clones("avx2", "default")]] void accumulate(std::size_t L, double* st,
                                                          double* ring, const double* x,
                                                          std::size_t run, double beta,
                                                          double gain) {
  switch (L) {
    case 1: accumulate_kernel<1>(st, ring, x, run, beta, gain); break;
    case 2: accumulate_kernel<2>(st, ring, x, run, beta, gain); break;
    case 4: accumulate_kernel<4>(st, ring, x, run, beta, gain); break;
    default: throw std::logic_error("accumulate: lanes must be 1, 2 or 4");
  }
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
  std::size_t c = 0;
  for (std::size_t L : {std::size_t{4}, std::size_t{2}, std::size_t{1}})
    for (; C_ - c >= L; c += L) {
      Group g;
      g.first = c;
      g.lanes = L;
      g.state.assign(n_slots * L, 0.0);
      g.ring.assign(N_ * L, 0.0);
      groups_.push_back(std::move(g));
    }
  scratch_.assign(run_frames * 4, 0.0);
}

void ComfortAccumulatorBank::reset() {
  for (Group& g : groups_) {
    std::fill(g.state.begin(), g.state.end(), 0.0);
    std::fill(g.ring.begin(), g.ring.end(), 0.0);
  }
  pos_ = in_block_ = 0;
  frames_ = 0;
}

void ComfortAccumulatorBank::recompute_window(Group& g) {
  const std::size_t L = g.lanes;
  double* S = g.state.data() + sum_window * L;
  for (std::size_t l = 0; l < L; ++l) {
    double s = 0.0;
    for (std::size_t p = 0; p < N_; ++p) s += g.ring[p * L + l];
    S[l] = s;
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
  std::size_t n = 0;
  while (n < frames) {
    // Run to whichever comes first: the end of the chunk, the ring's wrap, the block's end.
    const std::size_t run = std::min({frames - n, N_ - pos_, block_size - in_block_, run_frames});
    for (Group& g : groups_) {
      const std::size_t L = g.lanes;
      const double* x = in + n * C + g.first;
      if (L == C) {
        x = in + n * C;  // the group is the whole frame: no copy
      } else {
        for (std::size_t i = 0; i < run; ++i)
          for (std::size_t l = 0; l < L; ++l) scratch_[i * L + l] = in[(n + i) * C + g.first + l];
        x = scratch_.data();
      }
      accumulate(L, g.state.data(), g.ring.data() + pos_ * L, x, run, beta_, gain_);
    }
    n += run;
    pos_ += run;
    in_block_ += run;
    if (pos_ == N_) {
      pos_ = 0;
      for (Group& g : groups_) recompute_window(g);
    }
    if (in_block_ == block_size) {
      in_block_ = 0;
      for (Group& g : groups_) {
        const std::size_t L = g.lanes;
        double* st = g.state.data();
        for (std::size_t l = 0; l < L; ++l) {
          st[tot2 * L + l] += st[blk2 * L + l];
          st[tot4 * L + l] += st[blk4 * L + l];
          st[blk2 * L + l] = st[blk4 * L + l] = 0.0;
        }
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
  const Group* g = &groups_.front();
  for (const Group& h : groups_)
    if (c >= h.first && c < h.first + h.lanes) g = &h;
  const std::size_t L = g->lanes, l = c - g->first;
  auto slot = [&](Slot k) { return g->state[k * L + l]; };
  const double n = static_cast<double>(frames_);
  const double s2 = slot(tot2) + slot(blk2), s4 = slot(tot4) + slot(blk4);
  m.duration_s = n / fs_;
  m.aw = std::sqrt(s2 / n);
  m.running_linear = std::sqrt(std::max(0.0, slot(sum_window)) / N_);
  m.running_exponential = std::sqrt(slot(expo));
  m.mtvv_linear = std::sqrt(std::max(0.0, slot(max_window)) / N_);
  m.mtvv_exponential = std::sqrt(slot(max_expo));
  m.mtvv = options_.mtvv_from == RunningRms::linear ? m.mtvv_linear : m.mtvv_exponential;
  m.vdv = std::sqrt(std::sqrt(s4 / fs_));
  m.msdv = std::sqrt(s2 / fs_);
  m.peak = slot(peak);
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
