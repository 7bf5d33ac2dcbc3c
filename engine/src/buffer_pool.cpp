#include "buffer_pool.hpp"

#include <algorithm>

namespace pathkd::detail {

namespace {
/// New buffers get 1/64 more than asked (a deforming mesh's tree changes
/// size a little from frame to frame, and a slightly larger request should
/// still find its buffer), in whole cache lines.
size_t capacity_for(size_t bytes) {
  constexpr size_t kLine = 64;
  const size_t padded = bytes + bytes / 64;
  return (padded + kLine - 1) / kLine * kLine;
}
/// A free buffer serves a request when it is at most a quarter (plus a page)
/// larger: a small request never pins a large buffer.
bool fits(size_t capacity, size_t bytes) {
  return capacity >= bytes && capacity - bytes <= bytes / 4 + 4096;
}
}  // namespace

void BufferPool::reclaim() {
  for (Entry& e : entries_) {
    if (e.lent && e.buffer.getInfo<CL_MEM_REFERENCE_COUNT>() == 1) e.lent = false;
  }
}

void BufferPool::begin_use() {
  std::lock_guard<std::mutex> lock(mutex_);
  reclaim();
  // Free now, free at the previous build's start, and not taken in between:
  // a whole build went by without needing it.
  std::erase_if(entries_,
                [](const Entry& e) { return !e.lent && e.free_at_begin && !e.taken_since_begin; });
  for (Entry& e : entries_) {
    e.free_at_begin = !e.lent;
    e.taken_since_begin = false;
  }
}

cl::Buffer BufferPool::acquire(size_t bytes, uint64_t* counter) {
  bytes = std::max<size_t>(bytes, 4);
  std::lock_guard<std::mutex> lock(mutex_);
  reclaim();
  Entry* best = nullptr;
  for (Entry& e : entries_) {
    if (!e.lent && fits(e.capacity, bytes) && (!best || e.capacity < best->capacity)) best = &e;
  }
  if (!best) {
    Entry e;
    e.capacity = capacity_for(bytes);
    e.buffer = cl::Buffer(context_, CL_MEM_READ_WRITE, e.capacity);
    entries_.push_back(std::move(e));
    best = &entries_.back();
  }
  best->lent = true;
  best->taken_since_begin = true;
  *counter += best->capacity;
  return best->buffer;
}

uint64_t BufferPool::free_bytes() {
  std::lock_guard<std::mutex> lock(mutex_);
  reclaim();
  uint64_t sum = 0;
  for (const Entry& e : entries_) sum += e.lent ? 0 : e.capacity;
  return sum;
}

}  // namespace pathkd::detail
