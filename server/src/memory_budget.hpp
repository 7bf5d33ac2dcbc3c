// The server-wide memory budget (--max-memory-bytes): every scene, queued
// request and queued reply holds a Lease of the bytes it is charged, so that
// well-formed clients together cannot make the server allocate past it.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <utility>

#include "pathkd/types.hpp"

namespace pathkd::server {

/// Bytes a scene of `triangles` and `vertices` is charged before its first build: the
/// engine's peak build memory (at most 128 B/triangle on meshes, its tests assert) plus
/// the previous frame a query may still hold (tree and triangle copy, about 68 B/triangle),
/// rounded up to 256 B/triangle for scenes whose references exceed the meshes'; 16 B/vertex
/// for the positions kept on the device and their upload; 256 B per instance (its transform,
/// world box and share of the top level); 64 KiB of fixed cost. `triangles` and `vertices`
/// are those the scene stores: an instance reuses its source's and adds none.
uint64_t scene_estimate_bytes(uint64_t triangles, uint64_t vertices, uint64_t instances = 0);
/// Bytes a scene is charged after a build: what the build reported (its peak, plus the
/// frame it replaces, which a query may still hold) with a quarter more as a margin.
/// `vertices`: those the scene stores (an instance has none of its own).
uint64_t scene_charge_bytes(const TreeStats& built, uint64_t vertices);

/// An atomic count of charged bytes against a fixed limit; thread-safe.
class MemoryBudget {
 public:
  /// A charge of some bytes, released on destruction. Movable, not copyable.
  class Lease {
   public:
    Lease() = default;
    ~Lease() { release(); }
    Lease(Lease&& other) noexcept
        : budget_(std::exchange(other.budget_, nullptr)), bytes_(std::exchange(other.bytes_, 0)) {}
    Lease& operator=(Lease&& other) noexcept {
      if (this != &other) {
        release();
        budget_ = std::exchange(other.budget_, nullptr);
        bytes_ = std::exchange(other.bytes_, 0);
      }
      return *this;
    }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;

    uint64_t bytes() const { return bytes_; }
    /// Grows or shrinks the charge to `bytes`; false (unchanged) when growing does not fit.
    bool try_resize(uint64_t bytes);
    /// Sets the charge to `bytes` even past the limit (memory already allocated).
    void force_resize(uint64_t bytes);
    /// Returns the bytes to the budget.
    void release();

   private:
    friend class MemoryBudget;
    Lease(MemoryBudget* budget, uint64_t bytes) : budget_(budget), bytes_(bytes) {}
    MemoryBudget* budget_ = nullptr;
    uint64_t bytes_ = 0;
  };

  explicit MemoryBudget(uint64_t limit) : limit_(limit) {}
  MemoryBudget(const MemoryBudget&) = delete;
  MemoryBudget& operator=(const MemoryBudget&) = delete;

  uint64_t limit() const { return limit_; }
  uint64_t in_use() const { return in_use_.load(std::memory_order_relaxed); }
  /// A lease of `bytes`, or nullopt when in_use() + bytes would exceed the limit.
  std::optional<Lease> try_reserve(uint64_t bytes);
  /// A lease of `bytes` whatever the limit: for memory that exists already (a reply
  /// built, a frame whose build needed more than its estimate). Later reservations
  /// see the overdraft and are refused until it is returned.
  Lease force_reserve(uint64_t bytes);
  /// An empty lease on this budget, to resize later.
  Lease empty() { return Lease(this, 0); }

 private:
  bool try_add(uint64_t bytes);
  void add(uint64_t bytes) { in_use_.fetch_add(bytes, std::memory_order_relaxed); }
  void sub(uint64_t bytes) { in_use_.fetch_sub(bytes, std::memory_order_relaxed); }

  const uint64_t limit_;
  std::atomic<uint64_t> in_use_{0};
};

/// The default budget: half of the machine's physical memory, or half of the device's
/// global memory when that is smaller (device_global_bytes 0: unknown, ignored).
uint64_t default_memory_budget(uint64_t device_global_bytes);

}  // namespace pathkd::server
