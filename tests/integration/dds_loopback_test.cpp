// Real DDS in one process (two participants on this host only): loss accounting of the
// recorder against known drops, and the QoS profiles' promises.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "catalogPubSubTypes.h"
#include "ingest/mcap/reader.hpp"
#include "sensorsPubSubTypes.h"
#include "services/common/async_writer.hpp"
#include "services/common/node.hpp"
#include "services/common/raw_type.hpp"
#include "services/common/wire_header.hpp"
#include "services/record/recorder.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

twin::dds::NodeOptions node_options(const std::string& name) {
  twin::dds::NodeOptions o;
  o.service_name = name;
  o.participant_profile = "local";
  o.domain = std::atoi(std::getenv("TWIN_DOMAIN_ID") ? std::getenv("TWIN_DOMAIN_ID") : "199");
  return o;
}

fs::path temp_file(const std::string& name) {
  const auto dir = fs::temp_directory_path() / ("twin_integration_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

TEST(RecorderLossAccounting, CountsExactlyTheSamplesAPublisherDropped) {
  twin::dds::Node publisher(node_options("test-publisher"));
  twin::dds::Node recorder_node(node_options("twin-record"));
  twin::services::RecordOptions ro;
  ro.out = temp_file("gaps.mcap").string();
  ro.topics = {"twin/sensors"};
  twin::services::Recorder recorder(ro, recorder_node);

  auto* writer = publisher.writer("twin/sensors", /*raw=*/true);
  ASSERT_TRUE(twin::dds::wait_for_readers(writer, 1, 10s, nullptr));

  // 1..300 for two vehicles; vehicle a loses 5, 6, 7, 100 and 150 (3 gaps, 5 samples),
  // vehicle b loses 300 only at the end (not detectable: nothing follows) and 2.
  const std::set<std::uint64_t> drop_a{5, 6, 7, 100, 150};
  const std::set<std::uint64_t> drop_b{2};
  twin::msg::SensorBatchPubSubType type;
  twin::dds::RawSample raw;
  std::uint64_t sent = 0;
  for (std::uint64_t seq = 1; seq <= 300; ++seq) {
    for (const char* vehicle : {"a", "b"}) {
      const auto& drops = vehicle[0] == 'a' ? drop_a : drop_b;
      if (drops.count(seq)) continue;
      twin::msg::SensorBatch b;
      b.vehicle_id(vehicle);
      b.header().session_id("gaps");
      b.header().sequence_number(seq);
      b.header().source_time_ns(static_cast<std::int64_t>(seq) * 1000000);
      b.values({static_cast<double>(seq)});
      ASSERT_TRUE(twin::dds::serialize_to_raw(type, &b, raw));
      ASSERT_EQ(twin::dds::write_blocking(writer, &raw, b.header().source_time_ns(), nullptr),
                eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
      ++sent;
    }
  }
  ASSERT_EQ(writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)),
            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  const auto summary = recorder.finish();
  const auto& t = summary["topics"]["twin/sensors"];
  EXPECT_EQ(t["messages"].get<std::uint64_t>(), sent);
  EXPECT_EQ(t["missing"].get<std::uint64_t>(), drop_a.size() + drop_b.size());
  EXPECT_EQ(t["gaps"].get<std::uint64_t>(), 4u);  // 5-7, 100, 150 of a; 2 of b

  twin::mcap::Reader reader(ro.out);
  twin::mcap::MessageView m;
  std::uint64_t n = 0;
  while (reader.next(m)) ++n;
  EXPECT_TRUE(reader.status().ok) << reader.status().message;
  EXPECT_TRUE(reader.status().complete);
  EXPECT_EQ(n, sent);
}

TEST(Profiles, LatchedCatalogReachesALateJoiner) {
  twin::dds::Node publisher(node_options("test-catalog"));
  auto* writer = publisher.writer("twin/catalog");
  twin::msg::Catalog c;
  c.vehicle_id("late");
  c.header().session_id("s");
  c.header().sequence_number(1);
  twin::msg::ChannelInfo ch;
  ch.name("imu.accel.x");
  c.channels().push_back(ch);
  ASSERT_TRUE(writer->write(&c));

  // The reader exists only after the sample was written.
  twin::dds::Node late(node_options("test-late-joiner"));
  auto* reader = late.reader("twin/catalog", nullptr);
  twin::msg::Catalog got;
  eprosima::fastdds::dds::SampleInfo info;
  bool received = false;
  for (int i = 0; i < 500 && !received; ++i) {  // bounded: 10 s
    received = reader->take_next_sample(&got, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
               info.valid_data;
    if (!received) std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(received);
  EXPECT_EQ(got.vehicle_id().to_string(), "late");
  ASSERT_EQ(got.channels().size(), 1u);
  EXPECT_EQ(got.channels()[0].name().to_string(), "imu.accel.x");
}

TEST(AsyncWriter, WritesEverySampleInCommitOrderFromEitherThreadWithItsKey) {
  // 900 batches of two vehicles through 8 slots, alternating runs handed to the worker
  // and written on the caller's thread: a reliable KEEP_ALL reader gets each one once, in
  // order per vehicle; the stamp ran for each; the instance keys are the vehicles'. (Within
  // the stream profile's 500 samples per instance: the reader takes them at the end.)
  twin::dds::Node sub(node_options("test-async-reader"));
  auto* reader = sub.reader("twin/sensors", nullptr, /*raw=*/true);
  twin::dds::Node pub(node_options("test-async-writer"));
  struct Stamp {
    std::uint64_t seq = 0;
  };
  std::uint64_t stamped = 0;
  {
    twin::dds::AsyncWriter<twin::msg::SensorBatchPubSubType, Stamp> w(
        pub, "twin/sensors", 8, [] { return false; },
        [&](twin::msg::SensorBatch& b, const Stamp& s) {
          b.first_time_ns(static_cast<std::int64_t>(s.seq) * 1000);  // (set on the writing thread)
          ++stamped;
        });
    ASSERT_TRUE(twin::dds::wait_for_readers(w.get(), 1, 10s, nullptr));
    for (std::uint64_t k = 1; k <= 900; ++k) {
      twin::msg::SensorBatch& b = w.acquire();
      b.vehicle_id(k % 2 ? "car" : "scooter");
      b.header().session_id("s");
      b.header().sequence_number(k);
      b.values({static_cast<double>(k)});
      w.commit(static_cast<std::int64_t>(k), Stamp{k}, /*here=*/(k / 50) % 2 == 1);
    }
    w.flush();
    EXPECT_EQ(w.written_ok(), 900u);
    w.get()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
  }
  EXPECT_EQ(stamped, 900u);
  twin::dds::RawSample raw;
  eprosima::fastdds::dds::SampleInfo info;
  std::map<std::string, std::uint64_t> last;
  std::set<eprosima::fastrtps::rtps::InstanceHandle_t> handles;
  std::size_t got = 0;
  for (int i = 0; i < 500 && got < 900; ++i) {  // bounded: 10 s
    while (reader->take_next_sample(&raw, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const auto h = twin::dds::read_wire_header(raw.bytes, "s");  // (SensorBatch: vehicle_id, then the header)
      ASSERT_TRUE(h);
      EXPECT_GT(h->sequence_number, last[h->vehicle_id]) << h->vehicle_id;
      last[h->vehicle_id] = h->sequence_number;
      handles.insert(info.instance_handle);
      ++got;
    }
    if (got < 900) std::this_thread::sleep_for(20ms);
  }
  EXPECT_EQ(got, 900u);
  EXPECT_EQ(last["car"], 899u);
  EXPECT_EQ(last["scooter"], 900u);
  EXPECT_EQ(handles.size(), 2u);  // one instance per vehicle
}

}  // namespace
