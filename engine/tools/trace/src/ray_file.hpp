// The RAYS and OUT files of pathkd-trace: raw little-endian records, read and
// written in blocks so that a file of any size streams through bounded memory.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "pathkd/types.hpp"

namespace pathkd::trace {

/// One OUT record: 16 bytes, t (+inf on a miss), triangle (kInvalidId on a
/// miss), barycentric u and v.
struct HitRecord {
  float t;
  uint32_t prim;
  float u;
  float v;
};
static_assert(sizeof(HitRecord) == 16);

/// Reads 32-byte ray records (pathkd::Ray is exactly that record).
class RayReader {
 public:
  /// Opens `path`; throws Error(kIoError) when it cannot be opened, and
  /// Error(kParseError) when a regular file's size is not a multiple of 32.
  explicit RayReader(const std::string& path);
  ~RayReader();

  /// Rays in the file, when its size is known up front (a regular file).
  bool size_known() const { return size_known_; }
  uint64_t ray_count() const { return ray_count_; }

  /// Reads up to `max_rays` rays into `rays` (resized to what was read);
  /// false once the file is exhausted. Throws Error(kParseError) on a
  /// trailing partial record, Error(kIoError) on a read error.
  bool read(std::vector<Ray>& rays, size_t max_rays);

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  bool size_known_ = false;
  uint64_t ray_count_ = 0;
  uint64_t rays_read_ = 0;
};

/// Writes OUT records; the file is removed again unless commit() is called,
/// so that a failed run never leaves a plausible-looking partial OUT.
class HitWriter {
 public:
  /// Creates `path`; throws Error(kIoError) when it cannot.
  explicit HitWriter(const std::string& path);
  ~HitWriter();

  /// Appends one record per hit; throws Error(kIoError) on a write error.
  void write(std::span<const Hit> hits);
  /// Flushes and closes the file; throws Error(kIoError) when that fails.
  void commit();

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::vector<HitRecord> records_;
};

}  // namespace pathkd::trace
