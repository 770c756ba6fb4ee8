#pragma once
// The twin's inputs taken off their DDS readers on a thread of their own, as they come,
// into a bounded queue that the engine thread works through.
//
// Why not the engine thread: while it runs the filter through a burst, samples wait in the
// readers' histories, and Fast DDS 2.9 walks a reader's whole history for each sample it
// receives (History::get_change_nts, ReaderHistory::remove_fragmented_changes_until:
// 10 % of the twin's CPU in a replay at full speed, with hundreds of batches waiting).
// Taken at once, the histories stay short, the samples are decoded on the other core, and
// an arrival is stamped when it arrives, not when the engine is free.
//
// Order: items are queued in the order they were taken. A producer's FINISHED (twin/health)
// comes after every sample it sent: twin-ingest sends it once every reader acknowledged
// them, and the health taken in a pass is queued after that pass's data.
// Bounds: at `capacity` items the thread stops taking until the engine takes some (the
// readers' histories, then the producers' flow control, hold the rest).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <variant>
#include <vector>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>

#include "bywire.h"
#include "catalog.h"
#include "health.h"
#include "sensors.h"

namespace twin::services {

class InputReceiver {
 public:
  using Clock = std::chrono::steady_clock;
  struct Item {
    std::variant<twin::msg::Catalog, twin::msg::SensorBatch, twin::msg::ByWireCommand, twin::msg::Health> msg;
    Clock::time_point arrival;  // when it was taken off the reader
    // The engine thread's clocks when it was taken (set_clocks: the filter's compute and
    // the outputs', between its arrival and a state's publication, are then known).
    double filter_seconds = 0.0, output_seconds = 0.0;
  };
  // Raw readers (dds::Node::reader(..., raw = true)); the thread starts at once.
  InputReceiver(eprosima::fastdds::dds::DataReader* catalog, eprosima::fastdds::dds::DataReader* sensors,
                eprosima::fastdds::dds::DataReader* bywire, eprosima::fastdds::dds::DataReader* health,
                std::size_t capacity);
  ~InputReceiver();  // stops the thread and joins it
  InputReceiver(const InputReceiver&) = delete;
  InputReceiver& operator=(const InputReceiver&) = delete;

  // Appends what has come to out, in order; waits up to `wait` when nothing has. Returns
  // how many were appended.
  std::size_t take(std::vector<Item>& out, std::chrono::microseconds wait);
  // The engine thread's running totals of filter and output compute (s), stamped on each
  // arrival.
  void set_clocks(double filter_seconds, double output_seconds) {
    filter_clock_.store(filter_seconds, std::memory_order_relaxed);
    output_clock_.store(output_seconds, std::memory_order_relaxed);
  }

 private:
  void run();
  template <class PubSubType>
  std::size_t drain(eprosima::fastdds::dds::DataReader* r, std::vector<Item>& into);
  eprosima::fastdds::dds::DataReader *catalog_, *sensors_, *bywire_, *health_;
  std::size_t capacity_;
  std::atomic<bool> stop_{false};
  eprosima::fastdds::dds::GuardCondition wake_;  // ends the thread's wait at once (~InputReceiver)
  std::atomic<double> filter_clock_{0.0}, output_clock_{0.0};
  std::mutex mutex_;
  std::condition_variable has_items_, has_room_;
  std::deque<Item> queue_;
  std::thread thread_;
};

}  // namespace twin::services
