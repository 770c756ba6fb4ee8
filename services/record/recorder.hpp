#pragma once
// twin-record: takes the raw bytes of every sample of the chosen topics and writes
// them to MCAP (schema encoding omgidl with the complete IDL, message encoding cdr),
// counting sequence gaps per stream.
#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <nlohmann/json.hpp>

#include "ingest/mcap/writer.hpp"
#include "services/common/health.hpp"
#include "services/common/node.hpp"
#include "services/common/raw_type.hpp"
#include "services/common/sequence_tracker.hpp"

namespace twin::services {

struct RecordOptions {
  std::string out;
  std::vector<std::string> topics;      // default: every twin topic
  std::string compression = "lz4";      // lz4, zstd, none (see docs/performance.md)
  std::uint64_t chunk_size = 4u << 20;
  double duration_s = 0.0;              // 0: until stopped
  bool exit_on_end = false;             // stop when every service of wait_for seen has finished
  // The services (names or their prefixes, as on twin/health) whose end --exit-on-end waits
  // for: the producers by default; add twin-observer, twin-monitor to keep their last
  // samples, which they publish after the producer's end.
  std::vector<std::string> wait_for = {"twin-ingest"};
  std::string summary_json;
  dds::NodeOptions node;
};

class Recorder : public eprosima::fastdds::dds::DataReaderListener {
 public:
  Recorder(const RecordOptions& options, dds::Node& node);
  ~Recorder() override;

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;

  // True once every producer that announced itself on twin/health has finished.
  bool producers_finished() const { return producers_finished_.load(); }
  // Closes the open chunk and flushes the file, so a crash loses nothing older than
  // the last flush (called once a second: slow topics fill a chunk slowly).
  void flush();
  // Takes what is left in every reader, closes the file; returns the summary.
  nlohmann::json finish();
  std::vector<dds::HealthCounter> counters() const;

 private:
  struct TopicState {
    std::string topic;
    std::string_view prefix;
    bool lossless = false;  // a "stream" topic: every sample from sequence 1 must arrive
    std::uint16_t channel = 0;
    std::uint64_t messages = 0;
    std::uint64_t bytes = 0;
    std::uint64_t unreadable = 0;  // header could not be parsed
  };
  void drain(eprosima::fastdds::dds::DataReader* reader, TopicState& state);
  void on_health(const dds::RawSample& sample);

  const RecordOptions& options_;
  mcap::Writer writer_;
  mutable std::mutex mutex_;  // one writer of the file; listener threads take turns
  std::map<eprosima::fastdds::dds::DataReader*, TopicState> readers_;
  dds::SequenceTracker tracker_;
  dds::RawSample sample_;
  std::uint64_t source_first_ns_ = 0;
  std::uint64_t source_last_ns_ = 0;
  // Producers seen on twin/health (service@host:pid) -> finished?, and what each said it published.
  std::map<std::string, bool> producers_;
  std::map<std::string, std::map<std::string, std::uint64_t>> producer_published_;
  std::atomic<bool> producers_finished_{false};
  std::atomic<bool> closing_{false};  // finish() has begun: listeners must not block on mutex_
  bool closed_ = false;
};

}  // namespace twin::services
