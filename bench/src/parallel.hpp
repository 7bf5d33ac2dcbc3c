// Splitting work over a fixed number of std::threads, the same helper for every
// system the benchmark measures (Embree single rays and packets, the oracle).
#pragma once

#include <atomic>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace pathkd::bench {

/// Calls fn(begin, end) on chunks of [0, count) from `threads` threads; chunks
/// are handed out in order from a shared counter so uneven chunks balance.
/// The first exception thrown by fn is rethrown on the calling thread.
template <class Fn>
void parallel_chunks(size_t count, size_t chunk, unsigned threads, Fn&& fn) {
  if (count == 0) return;
  if (chunk == 0) chunk = 1;
  if (threads <= 1 || count <= chunk) {
    fn(size_t{0}, count);
    return;
  }
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::atomic<bool> failed{false};
  auto worker = [&] {
    try {
      for (;;) {
        size_t begin = next.fetch_add(chunk, std::memory_order_relaxed);
        if (begin >= count || failed.load(std::memory_order_relaxed)) return;
        fn(begin, begin + chunk < count ? begin + chunk : count);
      }
    } catch (...) {
      if (!failed.exchange(true)) error = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (unsigned i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace pathkd::bench
