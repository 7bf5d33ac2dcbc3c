// The C++ client's side of the Python client's overhead measurement (overhead.py):
// creates a scene from raw files on a running pathkd-server, then times blocking
// Connection::trace calls of the same rays, and prints one line of milliseconds.
//
//   pathkd-client-timing HOST:PORT POSITIONS.f32 INDICES.u32 RAYS.bin REPEATS [any]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "pathkd/client/connection.hpp"

namespace {

template <class T>
std::vector<T> read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() % sizeof(T) != 0) throw std::runtime_error(path + ": partial record");
  std::vector<T> out(bytes.size() / sizeof(T));
  std::memcpy(out.data(), bytes.data(), bytes.size());
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: %s HOST:PORT POSITIONS.f32 INDICES.u32 RAYS.bin REPEATS [any]\n",
                 argv[0]);
    return 2;
  }
  try {
    std::vector<pathkd::MeshData> meshes(1);
    meshes[0].positions = read_file<float>(argv[2]);
    meshes[0].indices = read_file<uint32_t>(argv[3]);
    const auto rays = read_file<pathkd::Ray>(argv[4]);
    const int repeats = std::stoi(argv[5]);
    const auto mode = argc > 6 && std::string(argv[6]) == "any" ? pathkd::TraceMode::kAny
                                                                : pathkd::TraceMode::kClosest;
    auto c = pathkd::client::Connection::connect(argv[1]);
    c.hello("client-timing");
    const uint64_t scene = c.create_scene(meshes).scene_id;
    c.trace(scene, rays, mode);  // warm-up
    size_t hits = 0;
    for (int i = 0; i < repeats; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto reply = c.trace(scene, rays, mode);
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (reply.size() != rays.size()) throw std::runtime_error("short reply");
      if (i == 0 && mode == pathkd::TraceMode::kClosest) {
        for (const auto& h : reply.hits()) hits += h.prim != pathkd::kInvalidId;
      }
      std::printf("%s%.3f", i ? " " : "", ms);
    }
    std::printf("\n");
    std::fprintf(stderr, "%zu rays, %zu hit\n", rays.size(), hits);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pathkd-client-timing: %s\n", e.what());
    return 1;
  }
  return 0;
}
