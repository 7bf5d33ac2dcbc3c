#include "test_files.hpp"

#include <zlib.h>

#include <fstream>
#include <random>

namespace pathkd::test {

TempDir::TempDir() {
  std::random_device entropy;
  for (int attempt = 0;; ++attempt) {
    dir_ = std::filesystem::temp_directory_path() /
           ("pathkd-io-test-" + std::to_string(entropy()) + std::to_string(attempt));
    if (std::filesystem::create_directory(dir_)) break;
  }
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  ASSERT_TRUE(out.good()) << "cannot write " << path;
}

std::string gzip(const std::string& bytes) {
  z_stream stream{};
  // 16 + MAX_WBITS: a gzip header and trailer, as gzip(1) writes.
  EXPECT_EQ(deflateInit2(&stream, Z_BEST_SPEED, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY),
            Z_OK);
  std::string out(deflateBound(&stream, bytes.size()), '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  stream.avail_in = static_cast<uInt>(bytes.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&stream, Z_FINISH), Z_STREAM_END);
  out.resize(stream.total_out);
  deflateEnd(&stream);
  return out;
}

void expect_error(const std::function<void()>& load, ErrorCode code,
                  const std::vector<std::string>& needles) {
  try {
    load();
    ADD_FAILURE() << "no error was raised";
  } catch (const Error& e) {
    EXPECT_EQ(static_cast<int>(e.code()), static_cast<int>(code)) << "message: " << e.what();
    for (const std::string& needle : needles) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
          << "message '" << e.what() << "' lacks '" << needle << "'";
    }
  } catch (const std::exception& e) {
    ADD_FAILURE() << "untyped exception: " << e.what();
  }
}

std::array<uint32_t, 3> triangle(const MeshData& mesh, size_t k) {
  return {mesh.indices.at(3 * k), mesh.indices.at(3 * k + 1), mesh.indices.at(3 * k + 2)};
}

std::array<float, 3> vertex(const MeshData& mesh, size_t v) {
  return {mesh.positions.at(3 * v), mesh.positions.at(3 * v + 1), mesh.positions.at(3 * v + 2)};
}

}  // namespace pathkd::test
