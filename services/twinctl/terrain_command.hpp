#pragma once
// twinctl terrain-publish: a road mesh file (.obj, .ply) on twin/terrain/mesh, as tiles,
// latched (TRANSIENT_LOCAL), for twins whose model's road is {type: terrain}; it stays
// up (a late twin gets the map from it) until a signal or --duration.
namespace CLI {
class App;
}

namespace twin::services {

void add_terrain_command(CLI::App& app, int& exit_code);

}  // namespace twin::services
