// Large byte buffers kept for reuse by messages and builders.
//
// glibc maps every allocation over 32 MiB (a 1M-ray request) afresh, and the
// kernel faults in and zeroes each 4 KiB page on first touch: measured here
// at 50 to 70 ms per 32 MiB, more than the socket transfer itself. Buffers
// of at least kMinPooledBytes go back to this pool instead of the system, so
// steady traffic reuses pages that are already mapped.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <unordered_map>

#include <flatbuffers/flatbuffers.h>

namespace pathkd::wire {

class BufferPool {
 public:
  /// Smaller buffers use malloc directly.
  static constexpr size_t kMinPooledBytes = 1u << 20;
  /// Idle bytes kept at most by default; beyond this a released buffer is freed.
  static constexpr size_t kMaxIdleBytes = size_t(512) << 20;

  /// The process-wide pool.
  static BufferPool& shared();

  /// At least `size` uninitialized bytes, 16-byte aligned. Throws std::bad_alloc.
  uint8_t* acquire(size_t size);
  /// Returns a buffer from acquire().
  void release(uint8_t* data);
  /// Lowers (or raises) the idle bytes kept, freeing idle buffers over it now: the
  /// server keeps them to a part of its memory budget.
  void set_max_idle_bytes(size_t bytes);

  ~BufferPool();

 private:
  std::mutex mutex_;
  std::multimap<size_t, uint8_t*> idle_;         // capacity -> buffer
  std::unordered_map<uint8_t*, size_t> in_use_;  // pooled buffers lent out
  size_t idle_bytes_ = 0;
  size_t max_idle_bytes_ = kMaxIdleBytes;
};

/// A FlatBuffers allocator drawing from BufferPool::shared(), so builders
/// and the DetachedBuffers they release reuse mapped pages too.
class PoolAllocator : public flatbuffers::Allocator {
 public:
  /// The one instance (it must outlive every DetachedBuffer using it).
  static PoolAllocator& instance();
  uint8_t* allocate(size_t size) override;
  void deallocate(uint8_t* p, size_t size) override;
};

}  // namespace pathkd::wire
