#include "pathkd/wire/buffer_pool.hpp"

#include <cstdlib>
#include <new>

namespace pathkd::wire {

BufferPool& BufferPool::shared() {
  static BufferPool* pool = new BufferPool();  // lives to exit: buffers may be released late
  return *pool;
}

BufferPool::~BufferPool() {
  for (auto& [capacity, data] : idle_) std::free(data);
}

uint8_t* BufferPool::acquire(size_t size) {
  if (size == 0) size = 1;
  if (size >= kMinPooledBytes) {
    std::lock_guard lock(mutex_);
    // The smallest idle buffer that fits, unless it would waste over half.
    auto it = idle_.lower_bound(size);
    if (it != idle_.end() && it->first <= 2 * size) {
      uint8_t* data = it->second;
      in_use_.emplace(data, it->first);
      idle_bytes_ -= it->first;
      idle_.erase(it);
      return data;
    }
  }
  auto* data = static_cast<uint8_t*>(std::malloc(size));
  if (!data) throw std::bad_alloc();
  if (size >= kMinPooledBytes) {
    std::lock_guard lock(mutex_);
    in_use_.emplace(data, size);
  }
  return data;
}

void BufferPool::set_max_idle_bytes(size_t bytes) {
  std::lock_guard lock(mutex_);
  max_idle_bytes_ = bytes;
  while (!idle_.empty() && idle_bytes_ > max_idle_bytes_) {
    auto last = std::prev(idle_.end());
    idle_bytes_ -= last->first;
    std::free(last->second);
    idle_.erase(last);
  }
}

void BufferPool::release(uint8_t* data) {
  if (!data) return;
  {
    std::lock_guard lock(mutex_);
    auto it = in_use_.find(data);
    if (it != in_use_.end()) {
      const size_t capacity = it->second;
      in_use_.erase(it);
      // Evict the largest idle buffers first: they are the rarest to reuse.
      while (!idle_.empty() && idle_bytes_ + capacity > max_idle_bytes_) {
        auto last = std::prev(idle_.end());
        idle_bytes_ -= last->first;
        std::free(last->second);
        idle_.erase(last);
      }
      if (capacity <= max_idle_bytes_) {
        idle_.emplace(capacity, data);
        idle_bytes_ += capacity;
        return;
      }
    }
  }
  std::free(data);
}

PoolAllocator& PoolAllocator::instance() {
  static PoolAllocator* allocator = new PoolAllocator();
  return *allocator;
}

uint8_t* PoolAllocator::allocate(size_t size) { return BufferPool::shared().acquire(size); }

void PoolAllocator::deallocate(uint8_t* p, size_t) { BufferPool::shared().release(p); }

}  // namespace pathkd::wire
