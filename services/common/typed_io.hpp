#pragma once
// Typed writers and readers over the generated types of idl/.
//
// TypedWriter serializes with zeroed padding (serialize_to_raw) and writes the bytes
// through a raw writer: equal samples are equal on the wire and in recordings, and a
// node can mix its own typed writers with raw recording or replay of the same type.
// TypedReader decodes raw samples into the generated type for a callback.
#include <cstdint>
#include <functional>
#include <string_view>

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "services/common/node.hpp"
#include "services/common/raw_type.hpp"

namespace twin::dds {

template <class PubSubType>
class TypedWriter {
 public:
  using Sample = typename PubSubType::type;

  TypedWriter(Node& node, std::string_view topic, std::string_view profile = {})
      : writer_(node.writer(topic, /*raw=*/true, profile)) {}

  // Blocks while the history is full (KEEP_ALL flow control) until written or stop().
  eprosima::fastrtps::types::ReturnCode_t write(Sample& sample, std::int64_t source_time_ns,
                                                const std::function<bool()>& stop = nullptr) {
    if (!serialize_to_raw(type_, &sample, raw_)) {
      throw DdsError(std::string(writer_->get_topic()->get_name()) + ": a sample does not serialize");
    }
    return write_blocking(writer_, &raw_, source_time_ns, stop);
  }

  eprosima::fastdds::dds::DataWriter* get() { return writer_; }

 private:
  eprosima::fastdds::dds::DataWriter* writer_;
  PubSubType type_;
  RawSample raw_;
};

template <class PubSubType>
class TypedReader : public eprosima::fastdds::dds::DataReaderListener {
 public:
  using Sample = typename PubSubType::type;
  using Callback = std::function<void(const Sample&, const eprosima::fastdds::dds::SampleInfo&)>;

  // The callback runs on a Fast DDS listener thread.
  TypedReader(Node& node, std::string_view topic, Callback on_sample, std::string_view profile = {})
      : on_sample_(std::move(on_sample)), reader_(node.reader(topic, this, /*raw=*/true, profile)) {}
  ~TypedReader() override { reader_->set_listener(nullptr); }

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    eprosima::fastdds::dds::SampleInfo info;
    while (reader->take_next_sample(&raw_, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (deserialize_from_raw(type_, raw_, &sample_)) on_sample_(sample_, info);
    }
  }

  eprosima::fastdds::dds::DataReader* get() { return reader_; }

 private:
  Callback on_sample_;
  PubSubType type_;
  RawSample raw_;
  Sample sample_;
  eprosima::fastdds::dds::DataReader* reader_;
};

// Takes every available sample of a raw `reader`, decoded into `sample`, calling f for
// each; returns how many were taken. (For a service that polls its readers from one
// thread instead of listening.)
template <class PubSubType, class F>
std::size_t drain(eprosima::fastdds::dds::DataReader* reader, RawSample& raw, typename PubSubType::type& sample, F&& f) {
  // (One per thread: constructing a type support computes its type's maximum serialized
  // size, 1024 channels' worth for a catalog: 3.6 % of twin-monitor's CPU, which drains
  // its readers thousands of times a second.)
  thread_local PubSubType type;
  eprosima::fastdds::dds::SampleInfo info;
  std::size_t n = 0;
  while (reader->take_next_sample(&raw, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    if (deserialize_from_raw(type, raw, &sample)) {
      f(sample);
      ++n;
    }
  }
  return n;
}

}  // namespace twin::dds
