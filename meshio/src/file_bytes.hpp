// Whole files in memory, and gzip inflation: every reader parses a byte span,
// so readers never touch the file system or zlib themselves.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace pathkd::io {

/// Inflated gzip data larger than this is refused: it bounds what a small
/// hostile file can make the loader allocate (a mesh at the engine's limits,
/// as ASCII PLY, stays well below it).
inline constexpr uint64_t kMaxInflatedBytes = uint64_t{8} << 30;

/// Reads a whole file; throws Error(kIoError) naming the path on failure.
std::vector<std::byte> read_file_bytes(const std::string& path);

/// True when the bytes start with the gzip magic number.
bool is_gzip(std::span<const std::byte> bytes);

/// Inflates gzip data (concatenated members too); throws Error(kParseError)
/// naming `name` when the data is corrupt or truncated.
std::vector<std::byte> gunzip(std::span<const std::byte> bytes, const std::string& name);

}  // namespace pathkd::io
