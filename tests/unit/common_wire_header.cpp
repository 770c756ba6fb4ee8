// The hand-written header reader against the generated serializers of every type.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "healthPubSubTypes.h"
#include "metricsPubSubTypes.h"
#include "sensorsPubSubTypes.h"
#include "statePubSubTypes.h"
#include "services/common/raw_type.hpp"
#include "services/common/state_view.hpp"
#include "services/common/type_registry.hpp"
#include "services/common/wire_header.hpp"
#include "terrainPubSubTypes.h"

namespace {

using eprosima::fastrtps::rtps::SerializedPayload_t;

template <class PubSub, class T>
std::vector<std::byte> serialize(T& sample) {
  PubSub type;
  SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  std::memset(payload.data, 0xAB, payload.max_size);  // garbage where Fast CDR leaves padding
  EXPECT_TRUE(type.serialize(&sample, &payload));
  return {reinterpret_cast<std::byte*>(payload.data), reinterpret_cast<std::byte*>(payload.data) + payload.length};
}

template <class T>
void fill_header(T& s, const char* vehicle, const char* session, std::uint64_t seq, std::int64_t t) {
  s.vehicle_id(vehicle);
  s.header().session_id(session);
  s.header().sequence_number(seq);
  s.header().source_time_ns(t);
}

TEST(WireHeader, SensorBatch) {
  twin::msg::SensorBatch b;
  fill_header(b, "car-7", "DS1", 42, 1650775094781591240LL);
  b.values({1.0, 2.0});
  const auto bytes = serialize<twin::msg::SensorBatchPubSubType>(b);
  const auto h = twin::dds::read_wire_header(bytes, twin::dds::find_type("twin::msg::SensorBatch")->prefix);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->vehicle_id, "car-7");
  EXPECT_EQ(h->session_id, "DS1");
  EXPECT_EQ(h->sequence_number, 42u);
  EXPECT_EQ(h->source_time_ns, 1650775094781591240LL);
}

TEST(WireHeader, TypesWithSeveralKeys) {
  twin::msg::TerrainMeshTile tile;
  fill_header(tile, "v", "s1", 7, 123);
  tile.tile_x(-3);
  tile.tile_y(9);
  auto h = twin::dds::read_wire_header(serialize<twin::msg::TerrainMeshTilePubSubType>(tile),
                                       twin::dds::find_type("twin::msg::TerrainMeshTile")->prefix);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->sequence_number, 7u);
  EXPECT_EQ(h->source_time_ns, 123);

  twin::msg::Health health;
  fill_header(health, "", "sess", 99, -5);  // an empty key string and a negative time
  health.service("twin-ingest");
  h = twin::dds::read_wire_header(serialize<twin::msg::HealthPubSubType>(health),
                                  twin::dds::find_type("twin::msg::Health")->prefix);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->vehicle_id, "");
  EXPECT_EQ(h->session_id, "sess");
  EXPECT_EQ(h->sequence_number, 99u);
  EXPECT_EQ(h->source_time_ns, -5);

  twin::msg::ComfortMetrics c;
  fill_header(c, "abc", "de", 3, 4);
  c.channel("imu.accel.z");
  h = twin::dds::read_wire_header(serialize<twin::msg::ComfortMetricsPubSubType>(c),
                                  twin::dds::find_type("twin::msg::ComfortMetrics")->prefix);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->sequence_number, 3u);
}

TEST(WireHeader, RejectsTruncatedAndForeignBytes) {
  twin::msg::SensorBatch b;
  fill_header(b, "car", "DS1", 1, 2);
  auto bytes = serialize<twin::msg::SensorBatchPubSubType>(b);
  for (std::size_t n : {0u, 3u, 8u, 20u}) {
    EXPECT_FALSE(twin::dds::read_wire_header(std::span(bytes).first(n), "s")) << n;
  }
  bytes[1] = std::byte{7};  // not a CDR encapsulation
  EXPECT_FALSE(twin::dds::read_wire_header(bytes, "s"));
}

TEST(RawType, KeepsBytesAndComputesTheGeneratedKey) {
  twin::msg::SensorBatch b;
  fill_header(b, "car-7", "DS1", 5, 10);
  b.values({3.0});
  twin::msg::SensorBatchPubSubType typed;
  eprosima::fastrtps::rtps::InstanceHandle_t expected;
  ASSERT_TRUE(typed.getKey(&b, &expected));

  twin::dds::RawType raw(std::make_unique<twin::msg::SensorBatchPubSubType>());
  EXPECT_EQ(std::string(raw.getName()), "twin::msg::SensorBatch");
  twin::dds::RawSample sample;
  sample.bytes = serialize<twin::msg::SensorBatchPubSubType>(b);
  eprosima::fastrtps::rtps::InstanceHandle_t handle;
  ASSERT_TRUE(raw.getKey(&sample, &handle));
  EXPECT_EQ(handle, expected);

  SerializedPayload_t payload(raw.getSerializedSizeProvider(&sample)());
  ASSERT_TRUE(raw.serialize(&sample, &payload));
  twin::dds::RawSample back;
  ASSERT_TRUE(raw.deserialize(&payload, &back));
  EXPECT_EQ(back.bytes, sample.bytes);
}

TEST(RawType, ASampleSerializedHereCarriesItsKeyAndAReceivedOneIsDecodedForIt) {
  twin::msg::SensorBatchPubSubType typed;
  twin::msg::SensorBatch a, b;
  fill_header(a, "car-7", "DS1", 5, 10);
  fill_header(b, "scooter-2", "DS1", 5, 10);
  eprosima::fastrtps::rtps::InstanceHandle_t key_a, key_b;
  ASSERT_TRUE(typed.getKey(&a, &key_a));
  ASSERT_TRUE(typed.getKey(&b, &key_b));
  ASSERT_NE(key_a, key_b);

  twin::dds::RawSample sample;
  ASSERT_TRUE(twin::dds::serialize_to_raw(typed, &a, sample));
  EXPECT_TRUE(sample.key_known);
  EXPECT_EQ(sample.key, key_a);
  twin::dds::RawType raw(std::make_unique<twin::msg::SensorBatchPubSubType>());
  eprosima::fastrtps::rtps::InstanceHandle_t handle;
  ASSERT_TRUE(raw.getKey(&sample, &handle));
  EXPECT_EQ(handle, key_a);

  // Bytes taken from the wire into the same sample: its key is theirs, not the one
  // serialize_to_raw left.
  twin::dds::RawSample other;
  ASSERT_TRUE(twin::dds::serialize_to_raw(typed, &b, other));
  SerializedPayload_t payload(raw.getSerializedSizeProvider(&other)());
  ASSERT_TRUE(raw.serialize(&other, &payload));
  ASSERT_TRUE(raw.deserialize(&payload, &sample));
  EXPECT_FALSE(sample.key_known);
  ASSERT_TRUE(raw.getKey(&sample, &handle));
  EXPECT_EQ(handle, key_b);
}

TEST(StateView, ReadsWhatTheGeneratedTypeWroteAndRefusesTruncatedOrCorruptBytes) {
  twin::msg::EstimatedState m;
  m.vehicle_id("car-7");
  m.header().session_id("DS1");
  m.header().sequence_number(42);
  m.header().source_time_ns(-3);
  m.model("bywire_car");
  m.filter("errorEKF");
  m.coordinate_names({"O.x", "theta_fl", "a_rather_longer_coordinate_name"});
  m.q({1.5, -2.0, 3.25});
  m.qd({0.1, 0.2, 0.3});
  m.q_std({1e-3, 2e-3, 3e-3});
  m.qd_std({4e-3, 5e-3, 6e-3});
  twin::msg::NamedValue a, b;
  a.name("tire_fl.Fz");
  a.value(2150.5);
  a.std_dev(245.0);
  a.unit("N");
  b.name("yaw_rate");
  b.value(-0.25);
  b.std_dev(std::nan(""));
  b.unit("rad/s");
  m.outputs({a, b});
  m.real_time_factor(5.5);
  m.latency_ms(0.75);
  twin::msg::EstimatedStatePubSubType type;
  twin::dds::RawSample raw;
  ASSERT_TRUE(twin::dds::serialize_to_raw(type, &m, raw));

  twin::dds::StateView v;
  ASSERT_TRUE(twin::dds::read_state_view(raw.bytes, v));
  EXPECT_EQ(v.vehicle_id, "car-7");
  EXPECT_EQ(v.session_id, "DS1");
  EXPECT_EQ(v.sequence_number, 42u);
  EXPECT_EQ(v.source_time_ns, -3);
  EXPECT_EQ(v.model, "bywire_car");
  EXPECT_EQ(v.filter, "errorEKF");
  ASSERT_EQ(v.coordinate_names.size(), 3u);
  EXPECT_EQ(v.coordinate_names[2], "a_rather_longer_coordinate_name");
  EXPECT_EQ(v.q, std::vector<double>({1.5, -2.0, 3.25}));
  EXPECT_EQ(v.qd_std, std::vector<double>({4e-3, 5e-3, 6e-3}));
  ASSERT_EQ(v.outputs.size(), 2u);
  EXPECT_EQ(v.outputs[0].name, "tire_fl.Fz");
  EXPECT_EQ(v.outputs[0].value, 2150.5);
  EXPECT_EQ(v.outputs[0].std_dev, 245.0);
  EXPECT_EQ(v.outputs[0].unit, "N");
  EXPECT_EQ(v.outputs[1].unit, "rad/s");
  EXPECT_TRUE(std::isnan(v.outputs[1].std_dev));
  EXPECT_EQ(v.real_time_factor, 5.5);
  EXPECT_EQ(v.latency_ms, 0.75);

  // Every truncation is refused (the last byte may be padding: the bytes' own length).
  for (std::size_t n = 0; n < raw.bytes.size(); ++n)
    EXPECT_FALSE(twin::dds::read_state_view(std::span(raw.bytes).first(n), v)) << n;
  // A sequence length that would run past the end sizes nothing.
  auto corrupt = raw.bytes;
  const std::uint32_t huge = 0x7fffffffu;
  // (The coordinate_names length. Body offsets: vehicle_id 0..10, session_id 12..20, the
  // sequence number 24..32, the time 32..40, model 40..55, filter 56..69, aligned to 72;
  // the body starts after the 4-byte encapsulation.)
  const std::size_t at = 4 + 72;
  std::uint32_t was = 0;
  std::memcpy(&was, corrupt.data() + at, 4);
  ASSERT_EQ(was, 3u);
  std::memcpy(corrupt.data() + at, &huge, 4);
  EXPECT_FALSE(twin::dds::read_state_view(corrupt, v));
  corrupt[1] = std::byte{7};
  EXPECT_FALSE(twin::dds::read_state_view(corrupt, v));
}

TEST(TypeRegistry, EveryTopicHasATypeWithCompleteIdl) {
  for (const auto& t : twin::dds::all_types()) {
    EXPECT_NE(t.idl_text.find("struct MessageHeader"), std::string_view::npos) << t.type_name;
    EXPECT_EQ(t.idl_text.find("#include"), std::string_view::npos) << t.type_name;
    const auto short_name = t.type_name.substr(t.type_name.rfind(':') + 1);
    EXPECT_NE(t.idl_text.find("struct " + std::string(short_name)), std::string_view::npos) << t.type_name;
    EXPECT_EQ(std::string(t.make()->getName()), std::string(t.type_name));
  }
}

}  // namespace
