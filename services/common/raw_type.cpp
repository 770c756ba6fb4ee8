#include "services/common/raw_type.hpp"

#include <cstring>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace twin::dds {

using eprosima::fastrtps::rtps::SerializedPayload_t;

bool serialize_to_raw(eprosima::fastdds::dds::TopicDataType& type, void* sample, RawSample& out) {
  const std::uint32_t bound = type.getSerializedSizeProvider(sample)();
  out.bytes.assign(bound, std::byte{0});
  SerializedPayload_t payload;
  payload.data = reinterpret_cast<unsigned char*>(out.bytes.data());
  payload.max_size = bound;
  const bool ok = type.serialize(sample, &payload);
  out.bytes.resize(ok ? payload.length : 0);
  payload.data = nullptr;  // not ours to free
  out.key_known = ok && type.m_isGetKeyDefined && type.getKey(sample, &out.key, false);
  return ok;
}

bool deserialize_from_raw(eprosima::fastdds::dds::TopicDataType& type, const RawSample& in, void* sample) {
  SerializedPayload_t payload;
  payload.data = reinterpret_cast<unsigned char*>(const_cast<std::byte*>(in.bytes.data()));
  payload.length = static_cast<uint32_t>(in.bytes.size());
  payload.max_size = payload.length;
  const bool ok = type.deserialize(&payload, sample);
  payload.data = nullptr;  // not ours to free
  return ok;
}

RawType::RawType(std::unique_ptr<eprosima::fastdds::dds::TopicDataType> inner) : inner_(std::move(inner)) {
  setName(inner_->getName());
  m_typeSize = inner_->m_typeSize;
  m_isGetKeyDefined = inner_->m_isGetKeyDefined;
  auto_fill_type_information(false);
  auto_fill_type_object(false);
  scratch_ = inner_->createData();
}

RawType::~RawType() { inner_->deleteData(scratch_); }

bool RawType::serialize(void* data, SerializedPayload_t* payload) {
  const auto& bytes = static_cast<RawSample*>(data)->bytes;
  if (bytes.size() < 4 || bytes.size() > payload->max_size) return false;
  std::memcpy(payload->data, bytes.data(), bytes.size());
  payload->length = static_cast<uint32_t>(bytes.size());
  payload->encapsulation = static_cast<unsigned char>(bytes[1]) == 1 ? CDR_LE : CDR_BE;
  return true;
}

bool RawType::deserialize(SerializedPayload_t* payload, void* data) {
  auto* raw = static_cast<RawSample*>(data);
  raw->bytes.resize(payload->length);  // keeps capacity: no allocation once warmed up
  std::memcpy(raw->bytes.data(), payload->data, payload->length);
  raw->key_known = false;
  return true;
}

std::function<uint32_t()> RawType::getSerializedSizeProvider(void* data) {
  const auto size = static_cast<uint32_t>(static_cast<RawSample*>(data)->bytes.size());
  return [size] { return size; };
}

void* RawType::createData() { return new RawSample(); }

void RawType::deleteData(void* data) { delete static_cast<RawSample*>(data); }

bool RawType::getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) {
  if (!m_isGetKeyDefined) return false;
  auto* raw = static_cast<RawSample*>(data);
  if (raw->key_known && !force_md5) {
    *handle = raw->key;
    return true;
  }
  // The key is whatever the generated type says it is: decode into the scratch sample.
  std::lock_guard lock(scratch_mutex_);
  return deserialize_from_raw(*inner_, *raw, scratch_) &&
         inner_->getKey(scratch_, handle, force_md5);
}

}  // namespace twin::dds
