// Files the io tests write for themselves: a private temporary folder, byte
// and text writers, gzip, and the check that a load fails with a typed error.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "pathkd/types.hpp"

namespace pathkd::test {

/// A fresh folder under the system temp folder, removed with its contents.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  /// Path of `name` inside the folder.
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

 private:
  std::filesystem::path dir_;
};

/// Writes bytes to `path` (test failure if that fails).
void write_file(const std::string& path, const std::string& bytes);
/// gzip-compresses bytes.
std::string gzip(const std::string& bytes);

/// Appends the raw bytes of a value (host order: the tests run on
/// little-endian hosts and swap for big-endian files themselves).
template <typename T>
void append(std::string& out, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  out.append(raw, sizeof(T));
}
/// Appends a value's bytes in reverse order (big-endian on this host).
template <typename T>
void append_swapped(std::string& out, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  for (size_t i = sizeof(T); i-- > 0;) out.push_back(raw[i]);
}

/// Runs `load` and checks that it throws pathkd::Error with `code` and a
/// message containing every string of `needles`.
void expect_error(const std::function<void()>& load, ErrorCode code,
                  const std::vector<std::string>& needles);

/// Triangle k of a mesh's index list.
std::array<uint32_t, 3> triangle(const MeshData& mesh, size_t k);
/// Vertex v of a mesh's positions.
std::array<float, 3> vertex(const MeshData& mesh, size_t v);

}  // namespace pathkd::test
