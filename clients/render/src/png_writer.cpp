#include "png_writer.hpp"

#include <stb_image_write.h>

#include <cstdio>
#include <filesystem>

#include "pathkd/types.hpp"

namespace pathkd::render {

void write_png(const std::string& path, uint32_t width, uint32_t height,
               std::span<const uint8_t> rgb) {
  if (rgb.size() != size_t{width} * height * 3) {
    throw Error(ErrorCode::kInvalidArgument, "write_png: pixel count does not match the size");
  }
  if (!stbi_write_png(path.c_str(), static_cast<int>(width), static_cast<int>(height), 3,
                      rgb.data(), static_cast<int>(width * 3))) {
    throw Error(ErrorCode::kIoError, "cannot write " + path);
  }
}

std::string sequence_path(const std::string& path, uint32_t frame) {
  const std::filesystem::path p(path);
  char number[16];
  std::snprintf(number, sizeof number, "_%04u", frame);
  return (p.parent_path() / (p.stem().string() + number + p.extension().string())).string();
}

}  // namespace pathkd::render
