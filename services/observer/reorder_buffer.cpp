#include "services/observer/reorder_buffer.hpp"

#include <algorithm>

namespace twin::services {

bool ReorderBuffer::push(const TimedSample& s) {
  ++counts_.received;
  if (s.t_ns <= released_until_ && released_until_ != INT64_MIN) {
    // (At the horizon itself: a sample of the time already applied, after its update.)
    ++counts_.late;
    return false;
  }
  if (s.t_ns < newest_) ++counts_.out_of_order;
  if (s.t_ns > newest_) newest_ = s.t_ns;
  heap_.push({s, counts_.received});
  return true;
}

void ReorderBuffer::release(bool flush, std::vector<TimedSample>& out, std::int64_t limit) {
  if (heap_.empty()) return;
  const std::int64_t horizon = flush ? INT64_MAX : std::min(newest_ - window_ns_, limit);
  while (!heap_.empty() && heap_.top().first.t_ns <= horizon) {
    out.push_back(heap_.top().first);
    released_until_ = heap_.top().first.t_ns;
    heap_.pop();
  }
}

}  // namespace twin::services
