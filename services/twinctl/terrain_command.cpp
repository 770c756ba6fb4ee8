#include "services/twinctl/terrain_command.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "services/common/node.hpp"
#include "services/common/shutdown.hpp"
#include "services/common/topics.hpp"
#include "services/common/typed_io.hpp"
#include "services/observer/terrain_input.hpp"
#include "services/twinctl/command_output.hpp"
#include "terrainPubSubTypes.h"

namespace twin::services {
namespace {

struct TerrainOptions {
  std::string mesh, map_id;
  double tile_size = 20.0;
  double duration_s = 0.0;
  dds::NodeOptions node;
};

int run_terrain_publish(const TerrainOptions& o) {
  const std::string ext = std::filesystem::path(o.mesh).extension().string();
  if (ext != ".obj" && ext != ".ply") {
    std::fprintf(stderr, "twinctl terrain-publish: %s: a mesh file must be .obj or .ply\n", o.mesh.c_str());
    return 2;
  }
  std::vector<road::MeshTile> tiles;
  std::size_t triangles = 0;
  try {
    const road::TriangleMesh mesh = ext == ".obj" ? road::load_obj(o.mesh) : road::load_ply(o.mesh);
    road::MeshSurface check(mesh);  // (refuses bad indices, non-finite vertices, an empty mesh)
    triangles = mesh.triangles.size();
    tiles = road::split_into_tiles(mesh, o.tile_size, kTileVertices, kTileTriangles);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "twinctl terrain-publish: %s\n", e.what());
    return 2;
  }
  const std::string map_id = o.map_id.empty() ? std::filesystem::path(o.mesh).stem().string() : o.map_id;
  dds::Shutdown::install();
  dds::Node node(o.node);
  dds::TypedWriter<twin::msg::TerrainMeshTilePubSubType> writer(node, dds::kTerrainMesh);
  const auto stop = [] { return dds::Shutdown::requested(); };
  for (const auto& t : tiles) {
    twin::msg::TerrainMeshTile m = to_message(t, map_id, o.tile_size, tiles.size());
    writer.write(m, 0, stop);
  }
  std::fprintf(stderr, "twinctl terrain-publish: map '%s' (%zu triangles of %s) as %zu tiles of %g m on twin/terrain/mesh%s\n",
               map_id.c_str(), triangles, o.mesh.c_str(), tiles.size(), o.tile_size,
               o.duration_s > 0 ? "" : "; held until Ctrl-C");
  const auto start = std::chrono::steady_clock::now();
  while (!stop()) {
    if (o.duration_s > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= o.duration_s) break;
    dds::Shutdown::wait_for(std::chrono::milliseconds(100));
  }
  return 0;
}

}  // namespace

void add_terrain_command(CLI::App& app, int& exit_code) {
  auto o = std::make_shared<TerrainOptions>();
  o->node.service_name = "twinctl-terrain";
  auto* c = app.add_subcommand("terrain-publish",
                               "publish a road mesh (.obj, .ply) on twin/terrain/mesh as latched tiles, for twins whose model's road is {type: terrain}");
  c->add_option("mesh", o->mesh, "the road mesh, world frame (x forward, y left, z up), m")->required()->check(CLI::ExistingFile);
  c->add_option("--map-id", o->map_id, "the map's id (default: the file's name without extension)");
  c->add_option("--tile-size", o->tile_size, "edge of a square tile, m (a tile carries at most 4096 vertices and 8192 triangles)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  c->add_option("--duration", o->duration_s, "wall seconds to stay up for late subscribers (default: until SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  dds::add_node_options(*c, o->node);
  c->footer("Exit status: 0 done, 2 bad input (the file, a tile too big for a sample: take smaller tiles).");
  c->callback([o, &exit_code] {
    try {
      exit_code = run_terrain_publish(*o);
    } catch (...) {
      exit_code = exit_status_of_current_exception("twinctl terrain-publish: ");
    }
  });
}

}  // namespace twin::services
