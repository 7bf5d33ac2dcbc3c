// PNG files through stb_image_write (Debian's libstb).
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace pathkd::render {

/// Writes width x height RGB8 pixels, row 0 at the top; throws
/// pathkd::Error(kIoError) naming the file when it cannot be written.
void write_png(const std::string& path, uint32_t width, uint32_t height,
               std::span<const uint8_t> rgb);

/// "out.png" -> "out_0007.png" for frame 7 of a sequence.
std::string sequence_path(const std::string& path, uint32_t frame);

}  // namespace pathkd::render
