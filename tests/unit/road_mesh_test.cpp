// Triangle meshes: loaders (OBJ, ascii/binary PLY), vertical queries and closest points.
#include "twin/road/mesh.hpp"
#include "twin/road/mesh_tiles.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

namespace twin::road {
namespace {

// An n x n grid of quads over [0, size]^2, each split along its (i, j)-(i+1, j+1)
// diagonal, heights f(x, y).
template <class F>
TriangleMesh grid_mesh(int n, double size, F f) {
  TriangleMesh m;
  const double h = size / n;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.vertices.emplace_back(i * h, j * h, f(i * h, j * h));
  auto id = [n](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

std::filesystem::path tmp(const std::string& name) {
  const auto dir = std::filesystem::path{TWIN_BINARY_DIR} / "road_test_tmp";
  std::filesystem::create_directories(dir);
  return dir / name;
}

const auto plane = [](double x, double y) { return 0.3 + 0.2 * x - 0.1 * y; };

TEST(RoadMesh, TiltedPlaneHeightAndNormal) {
  const MeshSurface s{grid_mesh(20, 10.0, plane)};
  const Eigen::Vector3d n = Eigen::Vector3d{-0.2, 0.1, 1.0}.normalized();
  std::mt19937_64 rng{3};
  std::uniform_real_distribution<double> u{0.0, 10.0};
  for (int k = 0; k < 2000; ++k) {
    const double x = u(rng), y = u(rng);
    const auto q = s.query(x, y);
    ASSERT_TRUE(q) << x << " " << y;
    EXPECT_NEAR(q->z, plane(x, y), 1e-12);
    EXPECT_NEAR((q->normal - n).norm(), 0.0, 1e-12);
  }
  // On vertices and edges too.
  EXPECT_NEAR(*s.height(5.0, 5.0), plane(5.0, 5.0), 1e-12);
  EXPECT_NEAR(*s.height(10.0, 10.0), plane(10.0, 10.0), 1e-12);
  EXPECT_NEAR(*s.height(0.0, 3.3), plane(0.0, 3.3), 1e-12);
  // Outside: no road.
  EXPECT_FALSE(s.query(-0.01, 5.0));
  EXPECT_FALSE(s.query(5.0, 10.01));
  EXPECT_FALSE(s.height(1e9, 0.0));
  EXPECT_FALSE(s.query(std::nan(""), 1.0));
}

TEST(RoadMesh, ClosestPointOnTiltedPlane) {
  const MeshSurface s{grid_mesh(20, 10.0, plane)};
  const Eigen::Vector3d n = Eigen::Vector3d{-0.2, 0.1, 1.0}.normalized();
  const Eigen::Vector3d on{4.2, 6.1, plane(4.2, 6.1)};
  const Eigen::Vector3d p = on + 0.25 * n;  // a sphere centre 0.25 m above the plane
  const auto c = s.closest_point(p, 0.3);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->distance, 0.25, 1e-12);
  EXPECT_NEAR((c->point - on).norm(), 0.0, 1e-12);
  EXPECT_NEAR((c->normal - n).norm(), 0.0, 1e-12);
  EXPECT_FALSE(s.closest_point(p, 0.2));                        // out of reach
  EXPECT_FALSE(s.closest_point({50.0, 50.0, 0.0}, 1.0));        // far outside
}

TEST(RoadMesh, HundredThousandTrianglesMatchInterpolant) {
  const auto f = [](double x, double y) { return 0.05 * std::sin(0.7 * x) * std::cos(0.4 * y) + 0.01 * x; };
  const int n = 224;  // 2 * 224^2 = 100352 triangles
  const double size = 100.0, h = size / n;
  const MeshSurface s{grid_mesh(n, size, f)};
  ASSERT_GE(s.mesh().triangles.size(), 100000u);
  std::mt19937_64 rng{5};
  std::uniform_real_distribution<double> u{0.0, size};
  double worst_interp = 0.0, worst_analytic = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double x = u(rng), y = u(rng);
    const auto z = s.height(x, y);
    ASSERT_TRUE(z);
    // The triangle-linear interpolant of the grid (diagonal (i, j)-(i+1, j+1)).
    const int i = std::min(n - 1, static_cast<int>(x / h)), j = std::min(n - 1, static_cast<int>(y / h));
    const double fx = x / h - i, fy = y / h - j;
    const double z00 = f(i * h, j * h), z10 = f((i + 1) * h, j * h), z01 = f(i * h, (j + 1) * h),
                 z11 = f((i + 1) * h, (j + 1) * h);
    const double expected = fx >= fy ? z00 + fx * (z10 - z00) + fy * (z11 - z10)
                                     : z00 + fy * (z01 - z00) + fx * (z11 - z01);
    worst_interp = std::max(worst_interp, std::abs(*z - expected));
    worst_analytic = std::max(worst_analytic, std::abs(*z - f(x, y)));
  }
  EXPECT_LT(worst_interp, 1e-12);
  // Linear interpolation error bound: |f''| h^2 / 4 with |f''| <= 0.05 * 0.7^2 (+ mixed terms).
  EXPECT_LT(worst_analytic, 0.05 * (0.49 + 0.28 + 0.16) * h * h / 2.0);
  EXPECT_FALSE(s.height(-1.0, 50.0));
  EXPECT_FALSE(s.height(50.0, 100.5));
}

TEST(RoadMesh, ClosestPointAgreesWithBruteForce) {
  const auto f = [](double x, double y) { return 0.2 * std::sin(x) * std::cos(0.5 * y); };
  const TriangleMesh m = grid_mesh(30, 6.0, f);
  const MeshSurface s{m};
  std::mt19937_64 rng{9};
  std::uniform_real_distribution<double> u{-0.5, 6.5}, w{-0.3, 0.5};
  int hits = 0;
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d p{u(rng), u(rng), w(rng)};
    const double r = 0.4;
    double best = r;
    const auto c = s.closest_point(p, r);
    // brute force: a mesh of each candidate triangle alone
    std::optional<double> brute;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
      const auto& tri = m.triangles[t];
      const Eigen::Vector3d a = m.vertices[tri[0]], b = m.vertices[tri[1]], cc = m.vertices[tri[2]];
      const Eigen::Vector3d lo = a.cwiseMin(b).cwiseMin(cc), hi = a.cwiseMax(b).cwiseMax(cc);
      if ((p - p.cwiseMax(lo).cwiseMin(hi)).norm() > best) continue;
      TriangleMesh one{{a, b, cc}, {{0, 1, 2}}};
      const auto d = MeshSurface{one}.closest_point(p, best);
      if (d && d->distance <= best) best = d->distance, brute = d->distance;
    }
    ASSERT_EQ(c.has_value(), brute.has_value()) << p.transpose();
    if (c) {
      EXPECT_NEAR(c->distance, *brute, 1e-12);
      ++hits;
    }
  }
  EXPECT_GT(hits, 50);
}

TEST(RoadMesh, TwoLayersQueryNearAndRayDown) {
  TriangleMesh m = grid_mesh(4, 4.0, [](double, double) { return 0.0; });
  const TriangleMesh top = grid_mesh(2, 2.0, [](double, double) { return 3.0; });  // a bridge deck
  const auto base = static_cast<std::uint32_t>(m.vertices.size());
  for (const auto& v : top.vertices) m.vertices.push_back(v + Eigen::Vector3d{1.0, 1.0, 0.0});
  for (const auto& t : top.triangles) m.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  const MeshSurface s{m};
  EXPECT_NEAR(*s.height(2.0, 2.0), 3.0, 1e-15);             // top-most
  EXPECT_NEAR(s.query_near(2.0, 2.0, 0.4)->z, 0.0, 1e-15);  // nearest a hint
  EXPECT_NEAR(s.ray_down(2.0, 2.0, 2.0)->z, 0.0, 1e-15);    // below the deck
  EXPECT_NEAR(s.ray_down(2.0, 2.0, 5.0)->z, 3.0, 1e-15);
  EXPECT_FALSE(s.ray_down(2.0, 2.0, -1.0));
  EXPECT_NEAR(*s.height(0.5, 0.5), 0.0, 1e-15);
}

TEST(RoadMesh, LoadObjQuadsAndIgnoredRecords) {
  const auto path = tmp("quad.obj");
  {
    std::ofstream o{path};
    o << "# a tilted unit square as one quad\nmtllib x.mtl\no road\n"
      << "v 0 0 0\nv 1 0 0.5\nv 1 1 0.5\nv 0 1 0\nvt 0 0\nvn 0 0 1\ns off\n"
      << "f 1/1/1 2/1/1 3/1/1 4/1/1\n";
  }
  const TriangleMesh m = load_obj(path.string());
  EXPECT_EQ(m.vertices.size(), 4u);
  EXPECT_EQ(m.triangles.size(), 2u);
  const MeshSurface s{m};
  EXPECT_NEAR(*s.height(0.5, 0.7), 0.25, 1e-15);
  {
    std::ofstream o{path};
    o << "v 0 0 0\nv 1 0 0\nv 1 1 x\n";
  }
  try {
    load_obj(path.string());
    FAIL();
  } catch (const RoadError& e) {
    EXPECT_NE(std::string{e.what()}.find("quad.obj:3"), std::string::npos) << e.what();
  }
  {
    std::ofstream o{path};
    o << "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 7\n";
  }
  EXPECT_THROW(load_obj(path.string()), RoadError);
}

TEST(RoadMesh, LoadPlyAsciiAndBinary) {
  const TriangleMesh g = grid_mesh(3, 3.0, plane);
  const auto ascii = tmp("plane_ascii.ply"), binary = tmp("plane_binary.ply");
  {
    std::ofstream o{ascii};
    o << "ply\nformat ascii 1.0\ncomment test\nelement vertex " << g.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty double z\nproperty uchar red\n"
      << "element face " << g.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    o.precision(17);
    for (const auto& v : g.vertices) o << v.x() << " " << v.y() << " " << v.z() << " 7\n";
    for (const auto& t : g.triangles) o << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
  {
    std::ofstream o{binary, std::ios::binary};
    o << "ply\nformat binary_little_endian 1.0\nelement vertex " << g.vertices.size()
      << "\nproperty double x\nproperty double y\nproperty double z\n"
      << "element face " << g.triangles.size() << "\nproperty list uchar uint vertex_indices\nend_header\n";
    for (const auto& v : g.vertices) o.write(reinterpret_cast<const char*>(v.data()), 24);
    for (const auto& t : g.triangles) {
      const unsigned char three = 3;
      o.write(reinterpret_cast<const char*>(&three), 1);
      o.write(reinterpret_cast<const char*>(t.data()), 12);
    }
  }
  for (const auto& path : {ascii, binary}) {
    const TriangleMesh m = load_ply(path.string());
    ASSERT_EQ(m.triangles.size(), g.triangles.size()) << path;
    const MeshSurface s{m};
    EXPECT_NEAR(*s.height(1.3, 2.1), plane(1.3, 2.1), 1e-6) << path;  // float x, y in the ascii file
  }
  {
    std::ofstream o{ascii};
    o << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty flot z\n";
  }
  try {
    load_ply(ascii.string());
    FAIL();
  } catch (const RoadError& e) {
    EXPECT_NE(std::string{e.what()}.find("plane_ascii.ply:6"), std::string::npos) << e.what();
  }
}

// twin/terrain/mesh's tiles: every triangle in the tile of its centroid, the vertices in
// single precision relative to the tile's origin; joined again, the surface answers as the
// mesh did (to float rounding of metre-scale offsets), and a tile too big is refused.
TEST(RoadMesh, TilesSplitAndJoinBackToTheSameSurface) {
  TriangleMesh m;
  const int n = 30;  // a 30 x 30 grid of 1.7 m squares on a wavy surface, 1 km off the origin
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = 1000.0 + 1.7 * i, y = -500.0 + 1.7 * j;
      m.vertices.emplace_back(x, y, 0.3 * std::sin(0.2 * x) + 0.1 * std::cos(0.3 * y));
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = static_cast<std::uint32_t>(j * (n + 1) + i);
      m.triangles.push_back({a, a + 1, a + static_cast<std::uint32_t>(n) + 2});
      m.triangles.push_back({a, a + static_cast<std::uint32_t>(n) + 2, a + static_cast<std::uint32_t>(n) + 1});
    }
  const std::vector<MeshTile> tiles = split_into_tiles(m, 10.0, 4096, 8192);
  ASSERT_GE(tiles.size(), 25u);
  std::size_t triangles = 0;
  for (const MeshTile& t : tiles) {
    triangles += t.triangles.size() / 3;
    EXPECT_DOUBLE_EQ(t.origin.x(), 10.0 * t.tile_x);
    for (std::size_t k = 0; k < t.vertices.size(); k += 3) EXPECT_GE(t.vertices[k + 2], 0.0f);  // z above the tile's lowest
  }
  EXPECT_EQ(triangles, m.triangles.size());
  const MeshSurface a(m), b(join_tiles(tiles));
  // (Inside the squares, off their diagonals: on an edge the top-most of two triangles may
  // change with the rounding.)
  for (int k = 0; k < 200; ++k) {
    const double x = 1000.0 + 1.7 * (k % 29 + 0.3), y = -500.0 + 1.7 * (k / 29 * 4 + 0.55);
    const auto pa = a.query(x, y), pb = b.query(x, y);
    ASSERT_TRUE(pa && pb) << x << ", " << y;
    EXPECT_NEAR(pa->z, pb->z, 1e-5);
    EXPECT_NEAR(pa->normal.dot(pb->normal), 1.0, 1e-9);
  }
  try {
    split_into_tiles(m, 60.0, 4096, 500);
    ADD_FAILURE() << "a tile of more triangles than a sample carries was made";
  } catch (const RoadError& e) {
    EXPECT_NE(std::string(e.what()).find("take smaller tiles"), std::string::npos) << e.what();
  }
  MeshTile bad = tiles.front();
  bad.triangles.back() = 100000;
  EXPECT_THROW(join_tiles({bad}), RoadError);
}

TEST(RoadMesh, RejectsBadArrays) {
  TriangleMesh m = grid_mesh(1, 1.0, plane);
  m.triangles.push_back({0, 1, 99});
  EXPECT_THROW(MeshSurface{m}, RoadError);
  EXPECT_THROW(MeshSurface{TriangleMesh{}}, RoadError);
}

}  // namespace
}  // namespace twin::road
