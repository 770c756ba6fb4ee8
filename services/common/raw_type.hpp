#pragma once
// A type support that carries samples as their serialized bytes, unchanged, under
// the name of a generated type. The recorder takes samples with it and the replay
// writes them with it, so a recording replays byte for byte (re-serializing a
// decoded sample would not: Fast CDR leaves padding bytes unwritten).
#include <cstddef>
#include <memory>
#include <mutex>
#include <vector>

#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/common/InstanceHandle.h>

namespace twin::dds {

struct RawSample {
  std::vector<std::byte> bytes;  // encapsulation header + CDR body
  // The instance key, when the sample was serialized here (serialize_to_raw): RawType
  // gives it to the writer as it is, instead of decoding the whole sample for it (a
  // twin/state of the car is 6 kB to decode for a 32-character key).
  eprosima::fastrtps::rtps::InstanceHandle_t key;
  bool key_known = false;
};

// Serializes `sample` of the generated type `type` into out.bytes with every padding
// byte zero, so equal samples give equal bytes (Fast CDR alone leaves padding as it
// finds it in the buffer), and its key with them. No allocation once out.bytes has grown
// to the sample size.
bool serialize_to_raw(eprosima::fastdds::dds::TopicDataType& type, void* sample, RawSample& out);

// Decodes serialized bytes into a sample of the generated type `type`.
bool deserialize_from_raw(eprosima::fastdds::dds::TopicDataType& type, const RawSample& in, void* sample);

class RawType : public eprosima::fastdds::dds::TopicDataType {
 public:
  // `inner` is the generated type support of the same type: it gives the name, the
  // bound and the key of a sample.
  explicit RawType(std::unique_ptr<eprosima::fastdds::dds::TopicDataType> inner);
  ~RawType() override;

  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override;
  void deleteData(void* data) override;
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5 = false) override;

 private:
  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> inner_;
  void* scratch_ = nullptr;  // a sample of the inner type, for computing keys
  std::mutex scratch_mutex_;
};

}  // namespace twin::dds
