#include "twin/road/mesh_tiles.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <unordered_map>
#include <utility>

namespace twin::road {

std::vector<MeshTile> split_into_tiles(const TriangleMesh& mesh, double size, std::size_t max_vertices,
                                       std::size_t max_triangles) {
  if (!(size > 0.0) || !std::isfinite(size)) throw RoadError("mesh tiles: the tile size must be positive, got " + std::to_string(size));
  // Triangles by tile (ordered by index, so the same mesh gives the same tiles).
  std::map<std::pair<std::int32_t, std::int32_t>, std::vector<std::size_t>> by_tile;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (std::uint32_t v : mesh.triangles[t]) {
      if (v >= mesh.vertices.size()) throw RoadError("mesh tiles: triangle " + std::to_string(t) + " uses vertex " + std::to_string(v) + " of " + std::to_string(mesh.vertices.size()));
      c += mesh.vertices[v] / 3.0;
    }
    by_tile[{static_cast<std::int32_t>(std::floor(c.x() / size)), static_cast<std::int32_t>(std::floor(c.y() / size))}].push_back(t);
  }
  std::vector<MeshTile> tiles;
  for (const auto& [key, tris] : by_tile) {
    MeshTile tile;
    tile.tile_x = key.first;
    tile.tile_y = key.second;
    std::unordered_map<std::uint32_t, std::uint32_t> local;
    std::vector<std::uint32_t> used;
    double z_min = std::numeric_limits<double>::infinity();
    for (std::size_t t : tris)
      for (std::uint32_t v : mesh.triangles[t]) {
        const auto [it, fresh] = local.emplace(v, static_cast<std::uint32_t>(used.size()));
        if (fresh) used.push_back(v), z_min = std::min(z_min, mesh.vertices[v].z());
        tile.triangles.push_back(it->second);
      }
    const std::string where = "mesh tiles: tile (" + std::to_string(tile.tile_x) + ", " + std::to_string(tile.tile_y) + ") of " + std::to_string(size) + " m";
    if (used.size() > max_vertices)
      throw RoadError(where + " has " + std::to_string(used.size()) + " vertices, more than a tile carries (" + std::to_string(max_vertices) + "): take smaller tiles");
    if (tris.size() > max_triangles)
      throw RoadError(where + " has " + std::to_string(tris.size()) + " triangles, more than a tile carries (" + std::to_string(max_triangles) + "): take smaller tiles");
    tile.origin = {tile.tile_x * size, tile.tile_y * size, z_min};
    for (std::uint32_t v : used)
      for (int k = 0; k < 3; ++k) tile.vertices.push_back(static_cast<float>(mesh.vertices[v][k] - tile.origin[k]));
    tiles.push_back(std::move(tile));
  }
  return tiles;
}

TriangleMesh join_tiles(const std::vector<MeshTile>& tiles) {
  TriangleMesh m;
  for (const MeshTile& tile : tiles) {
    const std::string where = "mesh tile (" + std::to_string(tile.tile_x) + ", " + std::to_string(tile.tile_y) + ")";
    if (tile.vertices.size() % 3 != 0 || tile.triangles.size() % 3 != 0)
      throw RoadError(where + ": " + std::to_string(tile.vertices.size()) + " vertex coordinates and " + std::to_string(tile.triangles.size()) +
                      " triangle indices: each must be a multiple of 3");
    const std::size_t n = tile.vertices.size() / 3, base = m.vertices.size();
    for (std::size_t v = 0; v < n; ++v)
      m.vertices.push_back(tile.origin + Eigen::Vector3d(tile.vertices[3 * v], tile.vertices[3 * v + 1], tile.vertices[3 * v + 2]));
    for (std::size_t t = 0; t + 2 < tile.triangles.size(); t += 3) {
      std::array<std::uint32_t, 3> tri;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t i = tile.triangles[t + static_cast<std::size_t>(k)];
        if (i >= n) throw RoadError(where + ": triangle " + std::to_string(t / 3) + " uses vertex " + std::to_string(i) + " of " + std::to_string(n));
        tri[static_cast<std::size_t>(k)] = static_cast<std::uint32_t>(base + i);
      }
      m.triangles.push_back(tri);
    }
  }
  return m;
}

}  // namespace twin::road
