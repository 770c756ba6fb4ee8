#pragma once
// A road mesh as square tiles, the way twin/terrain/mesh carries it (one TerrainMeshTile
// sample per tile, each small enough for a DDS sample): each triangle goes to the tile
// that holds its centroid, with the vertices it uses, in single precision relative to the
// tile's origin (millimetre-exact over kilometres of road, where single precision in world
// coordinates would not be). join_tiles puts a map back together.
#include <cstdint>
#include <vector>

#include "twin/road/mesh.hpp"

namespace twin::road {

struct MeshTile {
  std::int32_t tile_x = 0, tile_y = 0;  // the tile's index: it covers [x, x + size) x [y, y + size)
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // (tile_x size, tile_y size, lowest vertex z)
  std::vector<float> vertices;            // x, y, z triplets relative to origin, m
  std::vector<std::uint32_t> triangles;   // index triplets into this tile's vertices
};

// Throws RoadError when size is not positive, or a tile would need more than
// max_vertices vertices or max_triangles triangles (naming the tile: a smaller size).
std::vector<MeshTile> split_into_tiles(const TriangleMesh& mesh, double size, std::size_t max_vertices,
                                       std::size_t max_triangles);

// The tiles' triangles in one mesh (a vertex shared by two tiles appears once per tile).
// Throws RoadError on an index outside its tile's vertices or a count not a multiple of 3.
TriangleMesh join_tiles(const std::vector<MeshTile>& tiles);

}  // namespace twin::road
