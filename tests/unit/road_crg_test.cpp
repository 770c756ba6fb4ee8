// OpenCRG files: the hand-made examples of the OpenCRG distribution and a measured road
// (tests/data/crg, BSD via Project Chrono), checked against what their headers describe.
#include "twin/road/crg.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace twin::road {
namespace {

std::string data(const std::string& name) { return std::string{TWIN_SOURCE_DIR} + "/tests/data/crg/" + name; }

std::string slurp(const std::string& path) {
  std::ifstream in{path, std::ios::binary};
  return {std::istreambuf_iterator<char>{in}, std::istreambuf_iterator<char>{}};
}

std::string write_tmp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::path{TWIN_BINARY_DIR} / "road_test_tmp";
  std::filesystem::create_directories(dir);
  const auto p = (dir / name).string();
  std::ofstream{p, std::ios::binary} << text;
  return p;
}

// The grid's bilinear interpolant, computed here from the parsed table.
double grid_bilinear(const CrgSurface& s, double u, double v) {
  const double su = (u - s.u_begin()) / s.u_increment();
  const int i = std::min(static_cast<int>(su), s.nu() - 2);
  const auto& vv = s.v();
  int k = 0;
  while (k + 2 < s.nv() && vv[k + 1] <= v) ++k;
  const double fu = su - i, fv = (v - vv[k]) / (vv[k + 1] - vv[k]);
  return (1 - fu) * ((1 - fv) * s.z_grid(i, k) + fv * s.z_grid(i, k + 1)) +
         fu * ((1 - fv) * s.z_grid(i + 1, k) + fv * s.z_grid(i + 1, k + 1));
}

TEST(RoadCrg, EveryHandmadeFileParses) {
  for (const auto& e : std::filesystem::directory_iterator{data("")}) {
    const auto name = e.path().filename().string();
    if (name.rfind("handmade_", 0) != 0) continue;
    SCOPED_TRACE(name);
    const CrgSurface s = CrgSurface::load(e.path().string());
    EXPECT_EQ(s.nv(), 7);
    EXPECT_GE(s.nu(), 22);
    EXPECT_NEAR(s.v().front(), -1.5, 1e-12);
    EXPECT_NEAR(s.v().back(), 1.5, 1e-12);
    // A query on the reference line in the middle of the road answers.
    const Eigen::Vector2d mid = s.uv_to_xy(0.5 * (s.u_begin() + s.u_end()) + 0.3, 0.1);
    const auto q = s.query(mid.x(), mid.y());
    ASSERT_TRUE(q);
    EXPECT_TRUE(std::isfinite(q->z));
    EXPECT_NEAR(q->normal.norm(), 1.0, 1e-12);
  }
}

TEST(RoadCrg, StraightGridValuesAndMissing) {
  const CrgSurface s = CrgSurface::load(data("handmade_straight.crg"));
  EXPECT_EQ(s.format(), "LRFI");
  EXPECT_EQ(s.nu(), 23);
  EXPECT_DOUBLE_EQ(s.u_end(), 22.0);
  EXPECT_NEAR(*s.height(1.0, 0.0), 0.0111111, 1e-12);   // row 2, long section 4
  EXPECT_NEAR(*s.height(19.0, 0.0), 0.0333333, 1e-12);  // row 20, the 33 mm peak
  EXPECT_NEAR(*s.height(2.5, 0.25), 0.5 * (0.0111111 + 0.5 * (0.0111111 + 0.0111111)), 1e-9);
  // *missing* at rows 8 and 9, v = -1.5 and v = +1.5 (row 8): no road in their cells.
  EXPECT_TRUE(std::isnan(s.z_grid(7, 0)));
  EXPECT_FALSE(s.height(7.0, -1.5));
  EXPECT_FALSE(s.height(6.5, -1.25));
  EXPECT_FALSE(s.height(7.5, 1.4));
  EXPECT_TRUE(s.height(7.5, 0.0));
  EXPECT_EQ(s.nan_count(), 3u);
  // Outside the grid: no road.
  EXPECT_FALSE(s.height(-0.01, 0.0));
  EXPECT_FALSE(s.height(22.01, 0.0));
  EXPECT_FALSE(s.height(5.0, 1.51));
  // The double-precision (LDFI, 4 values per record, rows over two records) and the
  // minimalist variants are the same road.
  const CrgSurface d = CrgSurface::load(data("handmade_straight_double.crg"));
  const CrgSurface m = CrgSurface::load(data("handmade_straight_minimalist.crg"));
  for (double x : {0.3, 5.5, 12.25, 19.0})
    for (double y : {-1.2, 0.0, 0.7}) {
      EXPECT_NEAR(*d.height(x, y), *s.height(x, y), 1e-6);
      EXPECT_NEAR(*m.height(x, y), *s.height(x, y), 1e-15);
    }
  // Missing in the minimalist file too; the NaN mode "keep last" fills it.
  EXPECT_FALSE(m.height(7.0, -1.5));
  CrgOptions keep;
  keep.nan_mode = 2;
  const CrgSurface k = CrgSurface::load(data("handmade_straight.crg"), keep);
  EXPECT_EQ(k.nan_count(), 0u);
  EXPECT_NEAR(*k.height(7.0, -1.5), 0.0111111, 1e-12);  // the value at v = -1.0 of row 8
}

TEST(RoadCrg, VPositionsByNumber) {
  // handmade_vtest: long sections by number, v = -1.5 + (N - 1) 0.5; values by column.
  const CrgSurface s = CrgSurface::load(data("handmade_vtest.crg"));
  EXPECT_NEAR(*s.height(10.0, -1.5), 0.0, 1e-12);
  EXPECT_NEAR(*s.height(10.0, -0.5), 2.2222222, 1e-12);
  EXPECT_NEAR(*s.height(10.0, 0.0), 3.3333333, 1e-12);
  EXPECT_NEAR(*s.height(10.0, -0.25), 0.5 * (2.2222222 + 3.3333333), 1e-12);
  EXPECT_NEAR(*s.height(10.0, 1.5), 5.5555555, 1e-12);
}

// handmade_sloped: "sloped reference line": z = grid + z_ref(u), z_ref' = the slope channel
// of each interval (row 1 "**unused**").
TEST(RoadCrg, SlopedFollowsItsSlopeChannel) {
  const CrgSurface s = CrgSurface::load(data("handmade_sloped.crg"));
  const double slope[] = {0,     0.011, 0.022, 0.033, 0.044, 0.055, 0.066, 0.077, 0.088, 0.099, 0.11,
                          0.11,  0.099, 0.088, 0.077, 0.066, 0.055, 0.044, 0.033, 0.022, 0.011, 0.0};
  ASSERT_EQ(s.nu(), 23);
  double zref = 0.0;
  for (int i = 0; i < 22; ++i) {
    for (double f : {0.0, 0.5}) {
      const double u = i + f;
      for (double v : {-1.4, 0.0, 1.1}) {
        EXPECT_NEAR(*s.height(u, v), grid_bilinear(s, u, v) + zref + f * slope[i], 1e-12) << u << " " << v;
      }
    }
    zref += slope[i];
  }
  EXPECT_NEAR(*s.height(22.0, 0.0) - grid_bilinear(s, 22.0, 0.0), 1.21, 1e-9);  // sum of the slopes x 1 m
  // The normal tilts back by the slope: n_x = -dz/dx / |.|, on a flat part of the grid.
  const auto q = s.query(4.5, 0.6);  // grid row 5..6 at v=0.6: interior, slope 0.044
  ASSERT_TRUE(q);
  const double dzdx = (*s.height(4.5 + 1e-6, 0.6) - *s.height(4.5 - 1e-6, 0.6)) / 2e-6;
  EXPECT_NEAR(-q->normal.x() / q->normal.z(), dzdx, 1e-6);
}

// handmade_banked: z = grid + b(u) v with the banking channel per row.
TEST(RoadCrg, BankedFollowsItsBankingChannel) {
  const CrgSurface s = CrgSurface::load(data("handmade_banked.crg"));
  const double bank[] = {0,     0,     0.011, 0.022, 0.033, 0.044, 0.055, 0.066, 0.077, 0.088, 0.099, 0.11,
                         0.11,  0.099, 0.088, 0.077, 0.066, 0.055, 0.044, 0.033, 0.022, 0.011, 0.0};
  for (int i = 0; i < 22; ++i)
    for (double v : {-1.5, -0.3, 1.2}) {
      const double u = i + 0.25;
      const double b = 0.75 * bank[i] + 0.25 * bank[i + 1];
      EXPECT_NEAR(*s.height(u, v), grid_bilinear(s, u, v) + b * v, 1e-12) << u << " " << v;
    }
}

// handmade_circle: headings step 0.25 rad every 10 m, so the reference line's nodes lie on
// a circle of radius 5 / sin(0.125) = 40.10 m (the step from 3.0 to -3.0 is 2 pi - 6 = 0.283
// rad: the node between those two intervals is excluded). 25 rows: 24 intervals, 240 m.
TEST(RoadCrg, CircleRadius) {
  const CrgSurface s = CrgSurface::load(data("handmade_circle.crg"));
  ASSERT_EQ(s.nu(), 25);
  EXPECT_DOUBLE_EQ(s.u_end(), 240.0);
  const double expected = 5.0 / std::sin(0.125);
  int checked = 0;
  for (int i = 1; i + 1 < s.nu(); ++i) {
    if (i == 12) continue;  // the heading wrap
    const Eigen::Vector2d a = s.uv_to_xy((i - 1) * 10.0, 0.0), b = s.uv_to_xy(i * 10.0, 0.0),
                          c = s.uv_to_xy((i + 1) * 10.0, 0.0);
    const double ab = (b - a).norm(), bc = (c - b).norm(), ca = (a - c).norm();
    const double cross = std::abs((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
    EXPECT_NEAR(ab * bc * ca / (2.0 * cross), expected, 1e-9) << i;
    ++checked;
  }
  EXPECT_EQ(checked, 22);
  EXPECT_NEAR((s.uv_to_xy(10.0, 0.0) - s.uv_to_xy(0.0, 0.0)).norm(), 10.0, 1e-12);
}

// (u, v) -> (x, y) -> (u, v) is the identity on the curved files; heights agree both ways;
// the normal agrees with finite differences of the height.
TEST(RoadCrg, CurvedReferenceLineInversion) {
  for (const char* name : {"handmade_curved.crg", "handmade_arc.crg", "handmade_circle.crg",
                           "handmade_curved_banked_sloped.crg", "handmade_curved_minimalist.crg"}) {
    SCOPED_TRACE(name);
    const CrgSurface s = CrgSurface::load(data(name));
    std::mt19937_64 rng{11};
    std::uniform_real_distribution<double> uu{s.u_begin(), s.u_end()}, vv{-1.5, 1.5};
    double worst = 0.0, worst_n = 0.0;
    for (int k = 0; k < 2000; ++k) {
      const double u = uu(rng), v = vv(rng);
      const Eigen::Vector2d xy = s.uv_to_xy(u, v);
      const auto back = s.xy_to_uv(xy.x(), xy.y());
      ASSERT_TRUE(back) << u << " " << v;
      worst = std::max(worst, (*back - Eigen::Vector2d{u, v}).norm());
      const auto h = s.height(xy.x(), xy.y());
      const auto huv = s.height_uv(u, v);
      ASSERT_EQ(h.has_value(), huv.has_value());
      if (!h) continue;
      EXPECT_NEAR(*h, *huv, 1e-9);
      const auto q = s.query(xy.x(), xy.y());
      const double e = 1e-6;
      const auto hx1 = s.height(xy.x() + e, xy.y()), hx0 = s.height(xy.x() - e, xy.y());
      const auto hy1 = s.height(xy.x(), xy.y() + e), hy0 = s.height(xy.x(), xy.y() - e);
      if (!hx1 || !hx0 || !hy1 || !hy0) continue;
      const Eigen::Vector3d fd = normal_from_gradient((*hx1 - *hx0) / (2 * e), (*hy1 - *hy0) / (2 * e));
      // (skip points within e of a grid line, where the gradient jumps)
      if ((fd - q->normal).norm() > 1e-4) {
        const double fu = std::fmod(u - s.u_begin(), s.u_increment()) / s.u_increment();
        if (fu < 1e-3 || fu > 1 - 1e-3) continue;
        bool near_v = false;
        for (double g : s.v()) near_v |= std::abs(v - g) < 1e-4;
        if (near_v) continue;
      }
      worst_n = std::max(worst_n, (fd - q->normal).norm());
    }
    EXPECT_LT(worst, 1e-9);
    EXPECT_LT(worst_n, 1e-4);
  }
}

TEST(RoadCrg, HorstwaldeBinaryParsesWithFiniteHeights) {
  const CrgSurface s = CrgSurface::load(data("Horstwalde.crg"));
  EXPECT_EQ(s.format(), "KRBI");
  EXPECT_EQ(s.nu(), 2503);
  EXPECT_EQ(s.nv(), 45);
  EXPECT_NEAR(s.u_end(), 250.2, 1e-9);
  EXPECT_NEAR(s.v().front(), -2.2, 1e-12);
  EXPECT_NEAR(s.v().back(), 2.2, 1e-12);
  EXPECT_EQ(s.nan_count(), 0u);
  double zmin = 1e9, zmax = -1e9;
  for (int i = 0; i < s.nu(); ++i)
    for (int k = 0; k < s.nv(); ++k) {
      const auto z = s.height(s.u_begin() + i * s.u_increment(), s.v()[k]);
      ASSERT_TRUE(z && std::isfinite(*z)) << i << " " << k;
      zmin = std::min(zmin, *z), zmax = std::max(zmax, *z);
    }
  EXPECT_GE(zmin, 0.0);
  EXPECT_LE(zmax, 1.8);  // the twist track's ramps
  EXPECT_GT(zmax, 1.0);
  EXPECT_FALSE(s.height(-0.5, 0.0));
  EXPECT_FALSE(s.height(100.0, 2.3));
  // A copy with a NaN region (rows 100..119, the 10 right-most long sections): no road there.
  std::string bytes = slurp(data("Horstwalde.crg"));
  const auto start = bytes.find('\n', bytes.find("$$$$")) + 1;
  const unsigned char nan_be[4] = {0x7f, 0xc0, 0x00, 0x00};
  for (int i = 100; i < 120; ++i)
    for (int k = 0; k < 10; ++k) std::memcpy(&bytes[start + 4 * (i * 45 + k)], nan_be, 4);
  const CrgSurface h = CrgSurface::load(write_tmp("horstwalde_nan.crg", bytes));
  EXPECT_EQ(h.nan_count(), 200u);
  EXPECT_FALSE(h.height(11.0, -1.8));
  EXPECT_FALSE(h.query(10.05, -2.2));
  EXPECT_TRUE(h.height(11.0, 0.0));
  EXPECT_TRUE(h.height(20.0, -1.8));
}

void expect_error(const std::string& path, const std::string& needle) {
  try {
    (void)CrgSurface::load(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const RoadError& e) {
    EXPECT_NE(std::string{e.what()}.find(needle), std::string::npos) << e.what();
  }
}

TEST(RoadCrg, MalformedFilesNameFileAndLine) {
  const std::string text = slurp(data("handmade_straight.crg"));
  std::vector<std::string> lines;
  {
    std::istringstream in{text};
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  auto join = [](const std::vector<std::string>& ls) {
    std::string s;
    for (const auto& l : ls) s += l + "\n";
    return s;
  };
  std::size_t sep = 0;
  while (lines[sep].rfind("$$$$", 0) != 0) ++sep;
  // A bad number on a data line (line numbers are 1-based).
  auto bad = lines;
  bad[sep + 5].replace(11, 9, "0.0x11111");
  expect_error(write_tmp("bad_number.crg", join(bad)), "bad_number.crg:" + std::to_string(sep + 6) + ":");
  // Truncated in the middle of a data line.
  auto cut = std::vector<std::string>(lines.begin(), lines.begin() + static_cast<long>(sep) + 10);
  cut.back().resize(35);
  expect_error(write_tmp("truncated.crg", join(cut)), "truncated.crg:" + std::to_string(sep + 10) + ":");
  // A missing D: channel: the data rows have one value too many.
  auto missing = lines;
  std::size_t d = 0;
  while (missing[d].rfind("D:long section 7", 0) != 0) ++d;
  missing.erase(missing.begin() + static_cast<long>(d));
  expect_error(write_tmp("missing_channel.crg", join(missing)), "missing_channel.crg:" + std::to_string(sep + 1) + ":");
  // A bad header value.
  auto head = lines;
  std::size_t r = 0;
  while (head[r].rfind("REFERENCE_LINE_INCREMENT", 0) != 0) ++r;
  head[r] = "REFERENCE_LINE_INCREMENT = 1.0.0";
  expect_error(write_tmp("bad_header.crg", join(head)), "bad_header.crg:" + std::to_string(r + 1) + ":");
  // No $KD_Definition block at all.
  auto nokd = lines;
  std::size_t kd = 0;
  while (nokd[kd].rfind("$KD_Definition", 0) != 0) ++kd;
  nokd[kd] = "$NOT_KD";
  expect_error(write_tmp("no_kd.crg", join(nokd)), "no_kd.crg: no $KD_Definition");
  // Binary data cut at a record boundary inside a row.
  std::string bin = slurp(data("Horstwalde.crg"));
  bin.resize(bin.size() - 80 * 100);
  expect_error(write_tmp("horstwalde_cut.crg", bin), "horstwalde_cut.crg: binary data end inside a row");
  bin.resize(bin.size() - 7);
  expect_error(write_tmp("horstwalde_cut2.crg", bin), "not a whole number of 80-byte records");
}

}  // namespace
}  // namespace twin::road
