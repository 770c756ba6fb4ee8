#pragma once
// twin/terrain/mesh for a model whose road is `{type: terrain}`: the tiles of a road mesh
// to and from their DDS samples, and the wait for a whole map (twin-observer compiles
// such a model once its road has come). The publisher today is `twinctl terrain-publish`
// (a surveyed mesh file); the terrain service will be another.
#include <functional>
#include <string>
#include <vector>

#include "services/common/node.hpp"
#include "terrain.h"
#include "twin/road/mesh_tiles.hpp"

namespace twin::services {

// The IDL's bounds on one tile.
inline constexpr std::size_t kTileVertices = 12288 / 3, kTileTriangles = 24576 / 3;

twin::msg::TerrainMeshTile to_message(const road::MeshTile& tile, const std::string& map_id, double tile_size, std::size_t tile_count);
road::MeshTile from_message(const twin::msg::TerrainMeshTile& m);

// Waits up to timeout_s for every tile of map `map_id` ("" : of the first map a tile comes
// of) on twin/terrain/mesh (latched: a map published before this twin started comes too)
// and returns them joined. Throws std::runtime_error naming the map and how many of its
// tiles came when the time runs out or `stop` says so.
road::TriangleMesh receive_terrain(dds::Node& node, const std::string& map_id, double timeout_s,
                                   const std::function<bool()>& stop, std::string* map_received = nullptr);

}  // namespace twin::services
