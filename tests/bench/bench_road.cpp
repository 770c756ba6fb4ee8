// Google Benchmark: cost of one road query (ns) on each surface, at random points inside
// its bounds (drawn before timing), and of mesh closest-point queries (sphere contact).
#include "twin/road/crg.hpp"
#include "twin/road/flat.hpp"
#include "twin/road/iso8608.hpp"
#include "twin/road/mesh.hpp"
#include "twin/road/profile.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

namespace {

using namespace twin::road;

std::vector<Eigen::Vector2d> points(const Bounds& b, int n, double y_lim = 1e9) {
  std::mt19937_64 rng{1};
  std::uniform_real_distribution<double> ux{b.x_min, b.x_max}, uy{std::max(b.y_min, -y_lim), std::min(b.y_max, y_lim)};
  std::vector<Eigen::Vector2d> p(n);
  for (auto& q : p) q = {ux(rng), uy(rng)};
  return p;
}

TriangleMesh sine_mesh(int n, double size) {
  TriangleMesh m;
  const double h = size / n;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      m.vertices.emplace_back(i * h, j * h, 0.05 * std::sin(0.7 * i * h) * std::cos(0.4 * j * h));
  auto id = [n](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

template <class S>
void run_query(benchmark::State& state, const S& s, double y_lim = 1e9) {
  const auto pts = points(s.bounds(), 4096, y_lim);
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& p = pts[k++ & 4095];
    auto q = s.query(p.x(), p.y());
    benchmark::DoNotOptimize(q);
  }
}
template <class S>
void run_height(benchmark::State& state, const S& s, double y_lim = 1e9) {
  const auto pts = points(s.bounds(), 4096, y_lim);
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& p = pts[k++ & 4095];
    auto z = s.height(p.x(), p.y());
    benchmark::DoNotOptimize(z);
  }
}

const FlatSurface& flat() {
  static const FlatSurface s{FlatParams{0.0, 0.05, 0.0, 0.0, 0.0, 1.0, Bounds{0.0, 100.0, -2.0, 2.0}}};
  return s;
}
const ProfileSurface& profile() {
  static const ProfileSurface s = make_scooter_track();
  return s;
}
const Iso8608Surface& iso() {
  static const Iso8608Surface s{[] {
    Iso8608Params p;
    p.two_tracks = true;
    p.coherence_rho = 0.5;
    return p;
  }()};
  return s;
}
const CrgSurface& crg_straight() {
  static const CrgSurface s = CrgSurface::load(std::string{TWIN_SOURCE_DIR} + "/tests/data/crg/Horstwalde.crg");
  return s;
}
const CrgSurface& crg_curved() {
  static const CrgSurface s = CrgSurface::load(std::string{TWIN_SOURCE_DIR} + "/tests/data/crg/handmade_circle.crg");
  return s;
}
const MeshSurface& mesh() {
  static const MeshSurface s{sine_mesh(224, 100.0)};  // 100352 triangles
  return s;
}

void BM_FlatHeight(benchmark::State& s) { run_height(s, flat()); }
void BM_FlatQuery(benchmark::State& s) { run_query(s, flat()); }
void BM_ProfileHeight(benchmark::State& s) { run_height(s, profile(), 2.0); }
void BM_ProfileQuery(benchmark::State& s) { run_query(s, profile(), 2.0); }
void BM_Iso8608Height(benchmark::State& s) { run_height(s, iso()); }
void BM_Iso8608Query(benchmark::State& s) { run_query(s, iso()); }
void BM_CrgHorstwaldeHeight(benchmark::State& s) { run_height(s, crg_straight()); }
void BM_CrgHorstwaldeQuery(benchmark::State& s) { run_query(s, crg_straight()); }
void BM_CrgCircleHeight(benchmark::State& s) { run_height(s, crg_curved()); }
void BM_CrgCircleQuery(benchmark::State& s) { run_query(s, crg_curved()); }
void BM_Mesh100kHeight(benchmark::State& s) { run_height(s, mesh()); }
void BM_Mesh100kQuery(benchmark::State& s) { run_query(s, mesh()); }

// Closest point within r of a sphere centre 0.1 m above the surface (a tire sphere in contact).
void BM_Mesh100kClosestPoint(benchmark::State& state) {
  const MeshSurface& m = mesh();
  const double r = static_cast<double>(state.range(0)) / 100.0;
  const auto pts = points(m.bounds(), 4096);
  std::vector<Eigen::Vector3d> c(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k) c[k] = {pts[k].x(), pts[k].y(), m.height(pts[k].x(), pts[k].y()).value_or(0) + 0.1};
  std::size_t k = 0;
  for (auto _ : state) {
    auto q = m.closest_point(c[k++ & 4095], r);
    benchmark::DoNotOptimize(q);
  }
  state.counters["cell_m"] = m.cell_size();
}

// The bin grid's cell size against the query cost (default: the mean triangle size).
void BM_Mesh100kHeightCell(benchmark::State& state) {
  static const TriangleMesh tm = sine_mesh(224, 100.0);
  const MeshSurface m{tm, MeshOptions{static_cast<double>(state.range(0)) / 1000.0, 1.0}};
  run_height(state, m);
  state.counters["tris_per_cell"] = m.mean_cell_load();
}

BENCHMARK(BM_FlatHeight);
BENCHMARK(BM_FlatQuery);
BENCHMARK(BM_ProfileHeight);
BENCHMARK(BM_ProfileQuery);
BENCHMARK(BM_Iso8608Height);
BENCHMARK(BM_Iso8608Query);
BENCHMARK(BM_CrgHorstwaldeHeight);
BENCHMARK(BM_CrgHorstwaldeQuery);
BENCHMARK(BM_CrgCircleHeight);
BENCHMARK(BM_CrgCircleQuery);
BENCHMARK(BM_Mesh100kHeight);
BENCHMARK(BM_Mesh100kQuery);
BENCHMARK(BM_Mesh100kClosestPoint)->Arg(15)->Arg(30);
BENCHMARK(BM_Mesh100kHeightCell)->Arg(223)->Arg(446)->Arg(893)->Arg(1786);

}  // namespace

BENCHMARK_MAIN();
