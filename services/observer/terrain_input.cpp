#include "services/observer/terrain_input.hpp"

#include <chrono>
#include <map>
#include <stdexcept>
#include <thread>
#include <utility>

#include <spdlog/spdlog.h>

#include "services/common/topics.hpp"
#include "services/common/typed_io.hpp"
#include "terrainPubSubTypes.h"

namespace twin::services {

twin::msg::TerrainMeshTile to_message(const road::MeshTile& tile, const std::string& map_id, double tile_size, std::size_t tile_count) {
  twin::msg::TerrainMeshTile m;
  m.vehicle_id("");
  m.tile_x(tile.tile_x);
  m.tile_y(tile.tile_y);
  m.map_id(map_id);
  m.frame("map");
  m.origin_x(tile.origin.x());
  m.origin_y(tile.origin.y());
  m.origin_z(tile.origin.z());
  m.tile_size_m(tile_size);
  m.tile_count(static_cast<std::uint32_t>(tile_count));
  m.vertices(tile.vertices);
  m.triangles(tile.triangles);
  return m;
}

road::MeshTile from_message(const twin::msg::TerrainMeshTile& m) {
  road::MeshTile t;
  t.tile_x = m.tile_x();
  t.tile_y = m.tile_y();
  t.origin = {m.origin_x(), m.origin_y(), m.origin_z()};
  t.vertices = m.vertices();
  t.triangles = m.triangles();
  return t;
}

road::TriangleMesh receive_terrain(dds::Node& node, const std::string& map_id, double timeout_s,
                                   const std::function<bool()>& stop, std::string* map_received) {
  auto* reader = node.reader(dds::kTerrainMesh, nullptr, /*raw=*/true);
  dds::RawSample raw;
  twin::msg::TerrainMeshTile msg;
  std::string map = map_id;
  std::size_t count = 0;
  std::map<std::pair<std::int32_t, std::int32_t>, road::MeshTile> tiles;
  const auto start = std::chrono::steady_clock::now();
  spdlog::info("waiting up to {} s for the road mesh{} on twin/terrain/mesh", timeout_s, map.empty() ? "" : " '" + map + "'");
  while (true) {
    dds::drain<twin::msg::TerrainMeshTilePubSubType>(reader, raw, msg, [&](const twin::msg::TerrainMeshTile& m) {
      if (map.empty()) map = std::string(m.map_id());
      if (std::string(m.map_id()) != map) return;  // (another map)
      count = m.tile_count();
      tiles[{m.tile_x(), m.tile_y()}] = from_message(m);
    });
    if (count > 0 && tiles.size() >= count) break;
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (waited > timeout_s || stop())
      throw std::runtime_error("no whole road mesh" + (map.empty() ? std::string() : " '" + map + "'") + " on twin/terrain/mesh " +
                               (stop() ? "before the stop" : "within " + std::to_string(timeout_s) + " s") + " (" +
                               std::to_string(tiles.size()) + " of " + (count ? std::to_string(count) : std::string("?")) +
                               " tiles came; publish one with twinctl terrain-publish, or see --terrain-timeout)");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::vector<road::MeshTile> all;
  for (auto& [k, t] : tiles) all.push_back(std::move(t));
  road::TriangleMesh mesh = road::join_tiles(all);
  spdlog::info("road mesh '{}': {} tiles, {} triangles", map, all.size(), mesh.triangles.size());
  if (map_received) *map_received = map;
  return mesh;
}

}  // namespace twin::services
