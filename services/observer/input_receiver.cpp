#include "services/observer/input_receiver.hpp"

#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <spdlog/spdlog.h>

#include "bywirePubSubTypes.h"
#include "catalogPubSubTypes.h"
#include "healthPubSubTypes.h"
#include "sensorsPubSubTypes.h"
#include "services/common/typed_io.hpp"

namespace twin::services {

using eprosima::fastdds::dds::DataReader;

InputReceiver::InputReceiver(DataReader* catalog, DataReader* sensors, DataReader* bywire, DataReader* health,
                             std::size_t capacity)
    : catalog_(catalog), sensors_(sensors), bywire_(bywire), health_(health), capacity_(capacity) {
  thread_ = std::thread([this] { run(); });
}

InputReceiver::~InputReceiver() {
  stop_ = true;
  wake_.set_trigger_value(true);  // (else the thread sat out its wait: 100 ms at every exit)
  has_room_.notify_all();
  if (thread_.joinable()) thread_.join();
}

template <class PubSubType>
std::size_t InputReceiver::drain(DataReader* r, std::vector<Item>& into) {
  dds::RawSample raw;
  typename PubSubType::type msg;
  return dds::drain<PubSubType>(r, raw, msg, [&](const typename PubSubType::type& m) {
    into.push_back(Item{m, Clock::now(), filter_clock_.load(std::memory_order_relaxed), output_clock_.load(std::memory_order_relaxed)});
  });
}

void InputReceiver::run() {
  using namespace eprosima::fastdds::dds;
  // Woken by data on any of the four readers, or by the destructor (wake_).
  WaitSet ws;
  for (DataReader* r : {catalog_, sensors_, bywire_, health_}) {
    r->get_statuscondition().set_enabled_statuses(StatusMask::data_available());
    ws.attach_condition(r->get_statuscondition());
  }
  ws.attach_condition(wake_);
  std::vector<Item> pass, health;
  ConditionSeq active;
  while (!stop_) {
    pass.clear();
    health.clear();
    // Health first, then the data, then the health queued after them: a FINISHED taken here
    // follows every sample its producer sent (they were acknowledged before it was sent).
    drain<twin::msg::HealthPubSubType>(health_, health);
    drain<twin::msg::CatalogPubSubType>(catalog_, pass);
    drain<twin::msg::SensorBatchPubSubType>(sensors_, pass);
    drain<twin::msg::ByWireCommandPubSubType>(bywire_, pass);
    for (auto& h : health) pass.push_back(std::move(h));
    if (pass.empty()) {
      ws.wait(active, eprosima::fastrtps::Duration_t(0, 100'000'000));
      continue;
    }
    std::unique_lock lock(mutex_);
    for (auto& item : pass) {
      has_room_.wait(lock, [&] { return stop_ || queue_.size() < capacity_; });
      if (stop_) return;
      queue_.push_back(std::move(item));
      if (queue_.size() == 1) has_items_.notify_one();
    }
    has_items_.notify_one();
  }
}

std::size_t InputReceiver::take(std::vector<Item>& out, std::chrono::microseconds wait) {
  std::unique_lock lock(mutex_);
  if (queue_.empty() && wait.count() > 0) has_items_.wait_for(lock, wait, [&] { return !queue_.empty(); });
  const std::size_t n = queue_.size();
  for (auto& item : queue_) out.push_back(std::move(item));
  queue_.clear();
  lock.unlock();
  if (n) has_room_.notify_one();
  return n;
}

}  // namespace twin::services
