#include "ray_file.hpp"

#include <bit>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace pathkd::trace {

// The records are the host's own struct layout; a big-endian host would need
// byte swapping here, and none of the project's targets is one.
static_assert(std::endian::native == std::endian::little,
              "RAYS and OUT are little-endian; add byte swapping for this host");

namespace {

[[noreturn]] void io_error(const std::string& path, const std::string& what) {
  throw Error(ErrorCode::kIoError, path + ": " + what);
}

}  // namespace

RayReader::RayReader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (!file_) io_error(path, std::string("cannot open rays: ") + std::strerror(errno));
  std::error_code ec;
  if (std::filesystem::is_regular_file(path, ec)) {
    const uint64_t bytes = std::filesystem::file_size(path, ec);
    if (!ec) {
      if (bytes % sizeof(Ray) != 0) {
        std::fclose(file_);
        file_ = nullptr;
        throw Error(ErrorCode::kParseError,
                    path + ": size " + std::to_string(bytes) +
                        " bytes is not a multiple of the 32-byte ray record");
      }
      size_known_ = true;
      ray_count_ = bytes / sizeof(Ray);
    }
  }
}

RayReader::~RayReader() {
  if (file_) std::fclose(file_);
}

bool RayReader::read(std::vector<Ray>& rays, size_t max_rays) {
  rays.resize(max_rays);
  const size_t got = std::fread(rays.data(), 1, max_rays * sizeof(Ray), file_);
  if (std::ferror(file_)) io_error(path_, std::string("read failed: ") + std::strerror(errno));
  if (got % sizeof(Ray) != 0) {
    throw Error(ErrorCode::kParseError, path_ + ": ends inside ray record " +
                                            std::to_string(rays_read_ + got / sizeof(Ray)) +
                                            " (size not a multiple of 32 bytes)");
  }
  rays.resize(got / sizeof(Ray));
  rays_read_ += rays.size();
  return !rays.empty();
}

HitWriter::HitWriter(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) io_error(path, std::string("cannot create output: ") + std::strerror(errno));
}

HitWriter::~HitWriter() {
  if (file_) {
    std::fclose(file_);
    std::remove(path_.c_str());
  }
}

void HitWriter::write(std::span<const Hit> hits) {
  records_.resize(hits.size());
  for (size_t i = 0; i < hits.size(); ++i) {
    records_[i] = {hits[i].t, hits[i].prim, hits[i].u, hits[i].v};
  }
  if (std::fwrite(records_.data(), sizeof(HitRecord), records_.size(), file_) != records_.size()) {
    io_error(path_, std::string("write failed: ") + std::strerror(errno));
  }
}

void HitWriter::commit() {
  std::FILE* file = file_;
  file_ = nullptr;
  if (std::fclose(file) != 0) {
    std::remove(path_.c_str());
    io_error(path_, std::string("write failed: ") + std::strerror(errno));
  }
}

}  // namespace pathkd::trace
