#include "memory_budget.hpp"

#include <algorithm>

#include <unistd.h>

namespace pathkd::server {

namespace {
constexpr uint64_t kBytesPerTriangle = 256;
constexpr uint64_t kBytesPerVertex = 16;
constexpr uint64_t kBytesPerInstance = 256;
constexpr uint64_t kSceneFixedBytes = 64 * 1024;
}  // namespace

uint64_t scene_estimate_bytes(uint64_t triangles, uint64_t vertices, uint64_t instances) {
  return kBytesPerTriangle * triangles + kBytesPerVertex * vertices +
         kBytesPerInstance * instances + kSceneFixedBytes;
}

uint64_t scene_charge_bytes(const TreeStats& built, uint64_t vertices) {
  const uint64_t actual = built.peak_build_bytes + built.tree_bytes + built.triangle_bytes +
                          kBytesPerVertex * vertices + kSceneFixedBytes;
  return actual + actual / 4;
}

bool MemoryBudget::try_add(uint64_t bytes) {
  uint64_t used = in_use_.load(std::memory_order_relaxed);
  do {
    if (bytes > limit_ || used > limit_ - bytes) return false;
  } while (!in_use_.compare_exchange_weak(used, used + bytes, std::memory_order_relaxed));
  return true;
}

std::optional<MemoryBudget::Lease> MemoryBudget::try_reserve(uint64_t bytes) {
  if (!try_add(bytes)) return std::nullopt;
  return Lease(this, bytes);
}

MemoryBudget::Lease MemoryBudget::force_reserve(uint64_t bytes) {
  add(bytes);
  return Lease(this, bytes);
}

bool MemoryBudget::Lease::try_resize(uint64_t bytes) {
  if (!budget_) return false;
  if (bytes > bytes_) {
    if (!budget_->try_add(bytes - bytes_)) return false;
  } else {
    budget_->sub(bytes_ - bytes);
  }
  bytes_ = bytes;
  return true;
}

void MemoryBudget::Lease::force_resize(uint64_t bytes) {
  if (!budget_) return;
  if (bytes > bytes_) {
    budget_->add(bytes - bytes_);
  } else {
    budget_->sub(bytes_ - bytes);
  }
  bytes_ = bytes;
}

void MemoryBudget::Lease::release() {
  if (budget_ && bytes_) budget_->sub(bytes_);
  bytes_ = 0;
}

uint64_t default_memory_budget(uint64_t device_global_bytes) {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page = sysconf(_SC_PAGESIZE);
  uint64_t memory = pages > 0 && page > 0 ? uint64_t(pages) * uint64_t(page) : (8ull << 30);
  if (device_global_bytes > 0) memory = std::min(memory, device_global_bytes);
  return memory / 2;
}

}  // namespace pathkd::server
