#include "services/record/recorder.hpp"

#include <unistd.h>

#include <chrono>
#include <cstring>
#include <thread>

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/rtps/common/SerializedPayload.h>
#include <spdlog/spdlog.h>

#include "healthPubSubTypes.h"
#include "services/common/topics.hpp"
#include "services/common/type_registry.hpp"
#include "services/common/wire_header.hpp"

namespace twin::services {

using eprosima::fastrtps::types::ReturnCode_t;

namespace {

mcap::Compression parse_compression(const std::string& s) {
  if (s == "zstd") return mcap::Compression::zstd;
  if (s == "lz4") return mcap::Compression::lz4;
  if (s == "none") return mcap::Compression::none;
  throw std::invalid_argument("--compression " + s + ": expected zstd, lz4 or none");
}

std::uint64_t to_ns(const eprosima::fastrtps::rtps::Time_t& t) { return static_cast<std::uint64_t>(t.to_ns()); }

}  // namespace

Recorder::Recorder(const RecordOptions& options, dds::Node& node) : options_(options) {
  mcap::WriterOptions wo;
  wo.profile = "";  // no standard profile covers DDS/omgidl; the channels say what they carry
  wo.library = std::string("twin-record ") + TWIN_VERSION;
  wo.compression = parse_compression(options.compression);
  wo.chunk_size = options.chunk_size;
  writer_.open(options.out, wo);

  std::vector<std::string> topics = options.topics;
  if (topics.empty()) {
    for (const auto& t : dds::kTopics) topics.emplace_back(t.name);
  }
  // Register every channel before any reader exists, so listener callbacks only write.
  std::vector<std::pair<const dds::TopicInfo*, std::uint16_t>> planned;
  for (const auto& name : topics) {
    const auto* info = dds::find_topic(name);
    if (info == nullptr) throw std::invalid_argument("--topics: '" + name + "' is not a topic of the twin");
    const auto* type = dds::find_type(info->type_name);
    const auto schema = writer_.add_schema(std::string(type->type_name), "omgidl", std::string(type->idl_text));
    const auto channel = writer_.add_channel(schema, std::string(info->name), "cdr",
                                             {{"dds_type", std::string(info->type_name)},
                                              {"qos_profile", std::string(info->profile)}});
    planned.emplace_back(info, channel);
  }
  writer_.add_metadata("twin-record", {{"version", TWIN_VERSION},
                                       {"domain", std::to_string(node.domain())},
                                       {"participant_profile", options.node.participant_profile},
                                       {"pid", std::to_string(::getpid())}});
  // Readers first, listeners after: a callback never sees readers_ change, and nothing
  // here holds mutex_ while Fast DDS holds a reader's lock.
  for (const auto& [info, channel] : planned) {
    auto* reader = node.reader(info->name, nullptr, /*raw=*/true);
    const auto* type = dds::find_type(info->type_name);
    readers_.emplace(reader, TopicState{std::string(info->name), type->prefix, info->profile == "stream", channel});
  }
  for (auto& [reader, state] : readers_) reader->set_listener(this);
}

Recorder::~Recorder() {
  if (!closed_) {
    try {
      finish();
    } catch (...) {
    }
  }
}

void Recorder::on_data_available(eprosima::fastdds::dds::DataReader* reader) {
  // Fast DDS calls this with the reader's own lock held, while finish() takes from the
  // readers with mutex_ held: blocking here then would deadlock. So wait for mutex_
  // only while finish() has not begun; finish() drains whatever is left.
  std::unique_lock lock(mutex_, std::defer_lock);
  while (!lock.try_lock()) {
    if (closing_.load()) return;
    std::this_thread::yield();
  }
  auto it = readers_.find(reader);
  if (it == readers_.end() || closed_) return;
  drain(reader, it->second);
}

void Recorder::drain(eprosima::fastdds::dds::DataReader* reader, TopicState& state) {
  eprosima::fastdds::dds::SampleInfo info;
  while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;  // instance state changes (a writer left)
    const std::uint64_t t = to_ns(info.source_timestamp);
    mcap::Message m;
    m.channel_id = state.channel;
    m.sequence = static_cast<std::uint32_t>(state.messages);
    m.log_time = t;
    m.publish_time = t;
    m.data = sample_.bytes;
    writer_.write(m);
    ++state.messages;
    state.bytes += sample_.bytes.size();
    if (source_first_ns_ == 0 || t < source_first_ns_) source_first_ns_ = t;
    source_last_ns_ = std::max(source_last_ns_, t);
    if (auto h = dds::read_wire_header(sample_.bytes, state.prefix)) {
      const auto missing = tracker_.observe(state.topic, h->vehicle_id, h->session_id, h->sequence_number, state.lossless);
      if (missing > 0) {
        spdlog::warn("{}: vehicle '{}' session '{}': {} sample(s) missing before sequence {}", state.topic,
                     h->vehicle_id, h->session_id, missing, h->sequence_number);
      }
    } else {
      ++state.unreadable;
    }
    if (state.topic == dds::kHealth) on_health(sample_);
  }
}

void Recorder::on_health(const dds::RawSample& sample) {
  twin::msg::HealthPubSubType type;
  twin::msg::Health h;
  const bool ok = dds::deserialize_from_raw(type, sample, &h);
  const std::string service = h.service().to_string();
  if (!ok) return;
  bool waited = false;
  for (const auto& w : options_.wait_for) waited = waited || service.rfind(w, 0) == 0;
  if (!waited) return;
  const std::string producer = service + "@" + h.host().to_string() + ":" + std::to_string(h.pid());
  const bool finished = h.status() == twin::msg::HEALTH_FINISHED || h.status() == twin::msg::HEALTH_FAILED;
  producers_[producer] = finished;
  // (What a producer published is its whole stream; a twin's or a monitor's states are
  // kept last-16 by their profile, so their counts are no promise.)
  if (finished && service.rfind("twin-ingest", 0) == 0) {
    auto& published = producer_published_[producer];
    for (const auto& c : h.counters()) published[c.topic().to_string()] = c.samples();
  }
  bool all = !producers_.empty();
  for (const auto& [name, done] : producers_) all = all && done;
  producers_finished_.store(all);
}

void Recorder::flush() {
  std::lock_guard lock(mutex_);
  if (!closed_) writer_.flush();
}

nlohmann::json Recorder::finish() {
  closing_.store(true);
  std::lock_guard lock(mutex_);
  // Samples acknowledged by a reader sit in its history until taken: take them all.
  for (auto& [reader, state] : readers_) drain(reader, state);
  closed_ = true;
  writer_.close();

  nlohmann::json topics = nlohmann::json::object();
  std::uint64_t total = 0;
  std::uint64_t missing = 0;
  for (const auto& [reader, state] : readers_) {
    if (state.messages == 0) continue;
    const auto c = tracker_.topic_totals(state.topic);
    topics[state.topic] = {{"messages", state.messages}, {"bytes", state.bytes}, {"missing", c.missing},
                           {"gaps", c.gaps}, {"out_of_order", c.out_of_order}, {"unreadable", state.unreadable}};
    total += state.messages;
    missing += c.missing;
  }
  // What the producers said they published, against what arrived.
  nlohmann::json expected = nlohmann::json::object();
  for (const auto& [producer, published] : producer_published_) {
    for (const auto& [topic, n] : published) {
      expected[topic] = expected.value(topic, std::uint64_t{0}) + n;
    }
  }
  std::uint64_t shortfall = 0;
  for (const auto& [topic, n] : expected.items()) {
    const std::uint64_t got = topics.contains(topic) ? topics[topic]["messages"].get<std::uint64_t>() : 0;
    if (got < n.get<std::uint64_t>()) shortfall += n.get<std::uint64_t>() - got;
  }
  return {{"file", options_.out},
          {"messages", total},
          {"missing", missing},
          {"producers_reported", expected},
          {"shortfall_vs_producers", shortfall},
          {"file_bytes", writer_.bytes_written()},
          {"source_span_s", source_last_ns_ > source_first_ns_ ? (source_last_ns_ - source_first_ns_) * 1e-9 : 0.0},
          {"topics", topics}};
}

std::vector<dds::HealthCounter> Recorder::counters() const {
  std::lock_guard lock(mutex_);
  std::vector<dds::HealthCounter> out;
  for (const auto& [reader, state] : readers_) {
    const auto c = tracker_.topic_totals(state.topic);
    out.push_back({state.topic, state.messages, c.missing, state.unreadable});
  }
  return out;
}

}  // namespace twin::services
