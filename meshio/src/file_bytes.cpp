#include "file_bytes.hpp"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

#include "io_error.hpp"

namespace pathkd::io {

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

std::string errno_text() { return std::strerror(errno); }

}  // namespace

std::vector<std::byte> read_file_bytes(const std::string& path) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw_io_error(path, "cannot open: " + errno_text());
  std::vector<std::byte> bytes;
  // Read in chunks rather than trusting a size from fseek: the path may be a
  // pipe or a file that grows while it is read.
  constexpr size_t kChunk = size_t{1} << 20;
  size_t used = 0;
  for (;;) {
    bytes.resize(used + kChunk);
    const size_t got = std::fread(bytes.data() + used, 1, kChunk, file.get());
    used += got;
    if (got < kChunk) break;
  }
  if (std::ferror(file.get())) throw_io_error(path, "read failed: " + errno_text());
  bytes.resize(used);
  bytes.shrink_to_fit();
  return bytes;
}

bool is_gzip(std::span<const std::byte> bytes) {
  return bytes.size() >= 2 && bytes[0] == std::byte{0x1f} && bytes[1] == std::byte{0x8b};
}

std::vector<std::byte> gunzip(std::span<const std::byte> bytes, const std::string& name) {
  z_stream stream{};
  // 16 + MAX_WBITS: expect a gzip header and trailer (not raw zlib).
  if (inflateInit2(&stream, 16 + MAX_WBITS) != Z_OK) {
    throw_io_error(name, "zlib inflateInit2 failed");
  }
  struct Ender {
    z_stream* s;
    ~Ender() { inflateEnd(s); }
  } ender{&stream};

  std::vector<std::byte> out(std::max<size_t>(bytes.size() * 4, 1 << 16));
  size_t in_pos = 0;
  size_t out_pos = 0;
  for (;;) {
    // zlib counts in uInt; feed at most 1 GiB per call.
    constexpr size_t kStep = size_t{1} << 30;
    if (stream.avail_in == 0 && in_pos < bytes.size()) {
      const size_t n = std::min(kStep, bytes.size() - in_pos);
      stream.next_in = reinterpret_cast<Bytef*>(const_cast<std::byte*>(bytes.data() + in_pos));
      stream.avail_in = static_cast<uInt>(n);
      in_pos += n;
    }
    if (out_pos == out.size()) {
      if (out.size() >= kMaxInflatedBytes) {
        throw_parse_error(
            name, "gzip",
            "inflates to more than " + std::to_string(kMaxInflatedBytes >> 30) + " GiB");
      }
      out.resize(std::min<uint64_t>(out.size() * 2, kMaxInflatedBytes));
    }
    const size_t room = std::min(kStep, out.size() - out_pos);
    stream.next_out = reinterpret_cast<Bytef*>(out.data() + out_pos);
    stream.avail_out = static_cast<uInt>(room);
    const int rc = inflate(&stream, Z_NO_FLUSH);
    out_pos += room - stream.avail_out;
    if (rc == Z_STREAM_END) {
      // Concatenated gzip members (as `cat a.gz b.gz` makes) form one stream.
      const bool more = stream.avail_in > 0 || in_pos < bytes.size();
      if (!more) break;
      if (inflateReset(&stream) != Z_OK) throw_parse_error(name, "gzip", "inflateReset failed");
      continue;
    }
    if (rc == Z_BUF_ERROR) {
      // No progress possible: either out of output room (loop grows it) or
      // the input ended before the gzip trailer.
      if (stream.avail_out == 0) continue;
      throw_parse_error(name, "gzip", "truncated compressed data");
    }
    if (rc != Z_OK) {
      throw_parse_error(name, "gzip",
                        std::string("corrupt compressed data: ") +
                            (stream.msg ? stream.msg : "inflate error " + std::to_string(rc)));
    }
  }
  out.resize(out_pos);
  out.shrink_to_fit();
  return out;
}

}  // namespace pathkd::io
