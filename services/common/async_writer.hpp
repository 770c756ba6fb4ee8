#pragma once
// A typed writer that can write from a thread of its own. The caller fills a sample from
// a pool and hands it over; the worker serializes it (serialize_to_raw), stamps it
// through a hook and writes it (the SHM copy and the readers' wake-up: 50 us a state of
// the car, a fifth of the twin's engine thread at full speed). Or the caller writes it
// itself, when nothing is in flight (commit's `here`): on a busy two-core host the
// worker can wait milliseconds for a core, which a caller that has nothing else to do
// should not wait for. Samples are written in the order they were committed; nothing is
// dropped: with every slot in flight, acquire() waits for the worker, as a KEEP_ALL
// write waits for its readers.
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include <fastdds/dds/topic/Topic.hpp>
#include <spdlog/spdlog.h>

#include "services/common/node.hpp"
#include "services/common/raw_type.hpp"

namespace twin::dds {

template <class PubSubType, class Tag>
class AsyncWriter {
 public:
  using Sample = typename PubSubType::type;
  // Runs on the writing thread just before the sample is serialized (e.g. the latency to
  // its publication), with the tag it was committed with.
  using BeforeWrite = std::function<void(Sample&, const Tag&)>;

  AsyncWriter(Node& node, std::string_view topic, std::size_t capacity, std::function<bool()> stop,
              BeforeWrite before = nullptr)
      : writer_(node.writer(topic, /*raw=*/true)),
        slots_(capacity < 1 ? 1 : capacity),
        stop_(std::move(stop)),
        before_(std::move(before)) {
    worker_ = std::thread([this] { run(); });
  }
  AsyncWriter(const AsyncWriter&) = delete;
  AsyncWriter& operator=(const AsyncWriter&) = delete;
  ~AsyncWriter() {
    {
      std::lock_guard lock(mutex_);
      closing_ = true;
    }
    wake_worker_.notify_one();
    worker_.join();
  }

  // The next slot to fill, as the last sample written from it left it (its sequences keep
  // their storage). Waits while every slot is in flight. Fill it, then commit().
  Sample& acquire() {
    std::unique_lock lock(mutex_);
    if (committed_ - written_ >= slots_.size() && idle_) {
      lock.unlock();
      wake_worker_.notify_one();  // (every slot waiting for a worker that was not woken)
      lock.lock();
    }
    slot_free_.wait(lock, [&] { return committed_ - written_ < slots_.size(); });
    return slots_[committed_ % slots_.size()].sample;
  }

  // Hands the slot acquire() gave to the worker; with `here`, writes it on this thread
  // instead when the worker has nothing in flight (else it queues, to keep the order).
  // Call kick() after the last of a burst of commits.
  void commit(std::int64_t source_time_ns, const Tag& tag, bool here = false) {
    bool wake;
    {
      std::unique_lock lock(mutex_);
      Slot& s = slots_[committed_ % slots_.size()];
      s.source_time_ns = source_time_ns;
      s.tag = tag;
      if (here && written_ == committed_) {
        // (The worker takes only slots below committed_: this one stays the caller's.)
        lock.unlock();
        const bool ok = write_slot(s, caller_raw_);
        lock.lock();
        ++committed_;
        ++written_;
        if (ok) ++written_ok_;
        return;
      }
      ++committed_;
      // (A worker busy with the samples before this one takes it without a wake-up; an
      // idle one is woken once kWakeBatch are waiting, or by kick(): at full speed one
      // futex call and context switch per 16 samples instead of one per sample.)
      wake = idle_ && committed_ - written_ >= kWakeBatch;
    }
    if (wake) wake_worker_.notify_one();
  }

  // Wakes the worker for what is waiting (fewer than kWakeBatch): after a burst of commits.
  void kick() {
    bool wake;
    {
      std::lock_guard lock(mutex_);
      wake = idle_ && written_ < committed_;
    }
    if (wake) wake_worker_.notify_one();
  }

  // Waits until every committed sample has been written (or given up at stop()).
  void flush() {
    kick();
    std::unique_lock lock(mutex_);
    slot_free_.wait(lock, [&] { return written_ == committed_; });
  }

  std::uint64_t written_ok() const {
    std::lock_guard lock(mutex_);
    return written_ok_;
  }
  eprosima::fastdds::dds::DataWriter* get() { return writer_; }

 private:
  static constexpr std::uint64_t kWakeBatch = 16;
  struct Slot {
    Sample sample;
    std::int64_t source_time_ns = 0;
    Tag tag{};
  };

  bool write_slot(Slot& s, RawSample& raw) {
    if (before_) before_(s.sample, s.tag);
    // (A PubSubType per thread: the generated getKey writes into the type's own buffer.)
    thread_local PubSubType type;
    if (!serialize_to_raw(type, &s.sample, raw)) {
      // (TypedWriter throws; here no caller waits: said, and not counted as written.)
      spdlog::error("{}: a sample does not serialize; not written", writer_->get_topic()->get_name());
      return false;
    }
    return write_blocking(writer_, &raw, s.source_time_ns, stop_) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }

  void run() {
    RawSample raw;
    std::unique_lock lock(mutex_);
    while (true) {
      idle_ = true;
      wake_worker_.wait(lock, [&] { return closing_ || written_ < committed_; });
      idle_ = false;
      if (written_ == committed_) return;  // closing, all written
      Slot& s = slots_[written_ % slots_.size()];
      lock.unlock();
      // The slot is the worker's until written_ moves past it: acquire() hands out only
      // slots below written_ + capacity.
      const bool ok = write_slot(s, raw);
      lock.lock();
      ++written_;
      if (ok) ++written_ok_;
      slot_free_.notify_all();
    }
  }

  eprosima::fastdds::dds::DataWriter* writer_;
  std::vector<Slot> slots_;
  RawSample caller_raw_;  // commit(here)'s serialized bytes
  std::function<bool()> stop_;
  BeforeWrite before_;
  mutable std::mutex mutex_;
  std::condition_variable wake_worker_, slot_free_;
  std::uint64_t committed_ = 0, written_ = 0, written_ok_ = 0;
  bool idle_ = false, closing_ = false;
  std::thread worker_;
};

}  // namespace twin::dds
