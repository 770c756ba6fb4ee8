#pragma once
// The topics of DESIGN.md, each with its IDL type and its QoS profile
// (deploy/profiles/twin.xml). docs/topics.md documents them.
#include <array>
#include <string_view>

namespace twin::dds {

struct TopicInfo {
  std::string_view name;         // DDS topic name
  std::string_view type_name;    // IDL type, fully qualified
  std::string_view profile;      // data_writer / data_reader profile name
};

inline constexpr std::array<TopicInfo, 11> kTopics{{
    {"twin/catalog", "twin::msg::Catalog", "latched"},
    {"twin/sensors", "twin::msg::SensorBatch", "stream"},
    {"twin/bywire", "twin::msg::ByWireCommand", "stream"},
    {"twin/state", "twin::msg::EstimatedState", "snapshot"},
    {"twin/innovation", "twin::msg::Innovation", "stream"},
    {"twin/terrain/mesh", "twin::msg::TerrainMeshTile", "latched"},
    {"twin/terrain/octomap", "twin::msg::OctomapBlob", "latched"},
    {"twin/metrics/comfort", "twin::msg::ComfortMetrics", "state"},
    {"twin/metrics/validation", "twin::msg::ValidationMetrics", "state"},
    {"twin/discrepancy", "twin::msg::DiscrepancyReport", "latched"},
    {"twin/health", "twin::msg::Health", "state"},
}};

inline constexpr std::string_view kCatalog = "twin/catalog";
inline constexpr std::string_view kSensors = "twin/sensors";
inline constexpr std::string_view kByWire = "twin/bywire";
inline constexpr std::string_view kHealth = "twin/health";
inline constexpr std::string_view kState = "twin/state";
inline constexpr std::string_view kTerrainMesh = "twin/terrain/mesh";

// nullptr when the name is not a topic of the twin.
const TopicInfo* find_topic(std::string_view name);

}  // namespace twin::dds
