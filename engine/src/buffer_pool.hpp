// Device buffers recycled from build to build (a scene's frames) or from
// trace to trace (the scratch of sorted traces).
//
// Every frame gets new buffers (frames are immutable and may be traced while
// the next one builds), but allocating them afresh each frame is costly: on
// the CPU device a new buffer is fresh memory, and the page faults of first
// touching it were a quarter of a dragon rebuild (PoCL 3.1, 2 cores: BVH
// rebuild 106 -> 87 ms, refit 42 -> 30 ms, kd 332 -> 240 ms when freed memory
// was kept instead). The pool keeps a reference to every buffer it lends; a
// buffer whose only reference left is the pool's belongs to no frame, scene
// state or pending command any more and is lent again. OpenCL's reference
// count decides this, so no frame has to say which of its buffers it shares
// (a refit frame shares the last rebuild's topology, for one).
//
// All device work goes through the engine's one in-order queue, so a reused
// buffer's new contents are written after every command that read the old.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <vector>

#include "cl_include.hpp"

namespace pathkd::detail {

class BufferPool {
 public:
  explicit BufferPool(cl::Context context) : context_(std::move(context)) {}

  /// Starts a build (or a trace): buffers their holders have let go become
  /// free, and those free since the previous call without being taken are
  /// released (so the pool keeps about one build's buffers beyond those alive).
  void begin_use();
  /// A buffer of at least `bytes`; its capacity is added to `*counter`.
  cl::Buffer acquire(size_t bytes, uint64_t* counter);
  /// Bytes held by free buffers (for the memory figures).
  uint64_t free_bytes();

 private:
  struct Entry {
    cl::Buffer buffer;
    size_t capacity = 0;
    bool lent = false;
    bool free_at_begin = false;  // at the last begin_use
    bool taken_since_begin = false;
  };
  void reclaim();  // with mutex_ held

  cl::Context context_;
  std::mutex mutex_;
  std::vector<Entry> entries_;
};

}  // namespace pathkd::detail
