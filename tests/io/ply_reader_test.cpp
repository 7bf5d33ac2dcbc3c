// PLY: ASCII, binary little- and big-endian, gzip; extra properties of every
// type skipped by their declared size; each malformation a typed error.
#include <gtest/gtest.h>

#include "pathkd/mesh_io.hpp"
#include "test_files.hpp"

namespace pathkd::test {
namespace {

using Tri = std::array<uint32_t, 3>;
using Vec = std::array<float, 3>;

// Four vertices (a unit square, z = 0.25 * index) and two faces: a quad and a triangle.
constexpr double kCoords[4][3] = {{0, 0, 0}, {1, 0, 0.25}, {1, 1, 0.5}, {0.1, 1, 0.75}};

void expect_square(const MeshData& mesh) {
  ASSERT_EQ(mesh.positions.size(), 12u);
  for (size_t v = 0; v < 4; ++v) {
    EXPECT_EQ(vertex(mesh, v),
              (Vec{float(kCoords[v][0]), float(kCoords[v][1]), float(kCoords[v][2])}))
        << "vertex " << v;
  }
  ASSERT_EQ(mesh.indices.size(), 9u);
  EXPECT_EQ(triangle(mesh, 0), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 1), (Tri{0, 2, 3}));
  EXPECT_EQ(triangle(mesh, 2), (Tri{3, 1, 0}));
}

const char* kBinaryHeader =
    "element vertex 4\n"
    "property uchar red\n"
    "property double x\n"
    "property short s\n"
    "property double y\n"
    "property list uchar float texcoord\n"
    "property double z\n"
    "property int flags\n"
    "element edge 1\n"
    "property int vertex1\n"
    "property int vertex2\n"
    "element face 2\n"
    "property float quality\n"
    "property list uint int vertex_index\n"
    "property list ushort double extra\n"
    "end_header\n";

// The body of kBinaryHeader; `put` writes one value in the file's byte order.
template <typename Put>
std::string binary_body(Put put) {
  std::string b;
  for (int v = 0; v < 4; ++v) {
    put(b, uint8_t(200 + v));
    put(b, kCoords[v][0]);
    put(b, int16_t(-v));
    put(b, kCoords[v][1]);
    put(b, uint8_t(2));
    put(b, 0.5f);
    put(b, 0.25f);
    put(b, kCoords[v][2]);
    put(b, int32_t(7));
  }
  put(b, int32_t(0));
  put(b, int32_t(1));
  const std::vector<std::vector<int32_t>> faces = {{0, 1, 2, 3}, {3, 1, 0}};
  for (const auto& face : faces) {
    put(b, 1.0f);
    put(b, uint32_t(face.size()));
    for (int32_t i : face) put(b, i);
    put(b, uint16_t(1));
    put(b, 3.0);
  }
  return b;
}

std::string binary_le_file() {
  return std::string("ply\nformat binary_little_endian 1.0\ncomment test\n") + kBinaryHeader +
         binary_body([](std::string& b, auto v) { append(b, v); });
}

TEST(PlyReader, AsciiWithExtraPropertiesAndDoubles) {
  TempDir dir;
  const std::string path = dir.path("square.ply");
  write_file(path,
             "ply\r\n"
             "format ascii 1.0\r\n"
             "comment made by hand\r\n"
             "obj_info nothing\r\n"
             "element vertex 4\r\n"
             "property double x\r\n"
             "property double y\r\n"
             "property float nx\r\n"
             "property double z\r\n"
             "property uchar red\r\n"
             "element face 2\r\n"
             "property list uchar int vertex_indices\r\n"
             "property list uchar float texcoord\r\n"
             "property int flags\r\n"
             "end_header\r\n"
             "0 0 1 0 255\r\n"
             "1 0 1 0.25 0\r\n"
             "1 1 1 0.5 7\r\n"
             "0.1 1 1 0.75 9\r\n"
             "4 0 1 2 3 2 0.5 0.5 -3\r\n"
             "3 3 1 0 0 1\r\n");
  const LoadedMesh loaded = load_mesh_with_info(path);
  expect_square(loaded.mesh);
  EXPECT_EQ(loaded.info.format, MeshFormat::kPly);
  EXPECT_EQ(loaded.info.faces, 2u);
  EXPECT_EQ(loaded.info.split_faces, 1u);
}

TEST(PlyReader, BinaryLittleEndianSkipsEveryOtherPropertyByType) {
  TempDir dir;
  const std::string path = dir.path("square_le.ply");
  write_file(path, binary_le_file());
  expect_square(load_mesh(path));
}

// Found by the ply fuzzer (tests/fuzz/regressions/ply): an element with a huge count and
// no properties made the reader loop over items that read nothing. Refused at once, in
// both encodings.
TEST(PlyReader, ElementWithoutPropertiesIsRefusedAtOnce) {
  TempDir dir;
  for (const char* format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
    const std::string path = dir.path(std::string("empty_") + format + ".ply");
    write_file(path, std::string("ply\nformat ") + format +
                         " 1.0\nelement padding 2222222222222222\nelement vertex 3\n"
                         "property float x\nproperty float y\nproperty float z\nend_header\n");
    expect_error([&] { load_mesh(path); }, ErrorCode::kParseError,
                 {path, "element 'padding'",
                  "2222222222222222 elements declared without any "
                  "property"});
  }
}

TEST(PlyReader, BinaryBigEndian) {
  TempDir dir;
  const std::string path = dir.path("square_be.ply");
  write_file(path, std::string("ply\nformat binary_big_endian 1.0\n") + kBinaryHeader +
                       binary_body([](std::string& b, auto v) { append_swapped(b, v); }));
  expect_square(load_mesh(path));
}

TEST(PlyReader, GzippedBinaryAndAscii) {
  TempDir dir;
  const std::string path = dir.path("square.ply.gz");
  write_file(path, gzip(binary_le_file()));
  const LoadedMesh loaded = load_mesh_with_info(path);
  EXPECT_TRUE(loaded.info.gzipped);
  expect_square(loaded.mesh);

  const std::string ascii = dir.path("tri.ply.gz");
  write_file(ascii, gzip("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                         "property float y\nproperty float z\nelement face 1\n"
                         "property list uchar uint vertex_indices\nend_header\n"
                         "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"));
  EXPECT_EQ(load_mesh(ascii).indices.size(), 3u);
}

TEST(PlyReader, PointCloudWithoutFacesHasNoTriangles) {
  TempDir dir;
  const std::string path = dir.path("points.ply");
  write_file(path,
             "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
             "property float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n");
  const MeshData mesh = load_mesh(path);
  EXPECT_EQ(mesh.positions.size(), 6u);
  EXPECT_TRUE(mesh.indices.empty());
}

void expect_ply_error(const std::string& bytes, const std::vector<std::string>& needles,
                      const char* name = "bad.ply") {
  TempDir dir;
  const std::string path = dir.path(name);
  write_file(path, bytes);
  std::vector<std::string> all = needles;
  all.push_back(path);
  expect_error([&] { load_mesh(path); }, ErrorCode::kParseError, all);
}

TEST(PlyMalformed, TruncatedBinaryNamesTheElement) {
  const std::string full = binary_le_file();
  expect_ply_error(full.substr(0, full.size() - 1), {"element 'face' 1", "ends early"});
  // Cut inside the vertex data: the fixed-size check reports it before reading.
  const size_t header = full.find("end_header\n") + 11;
  expect_ply_error(full.substr(0, header + 10), {"element 'vertex'"});
}

TEST(PlyMalformed, BinaryWithTrailingBytes) {
  expect_ply_error(binary_le_file() + "xx", {"unexpected data"});
}

TEST(PlyMalformed, IndexOutOfRange) {
  expect_ply_error(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
      {"element 'face' 0", "line 13", "vertex index 3 out of range"});
  expect_ply_error(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n",
      {"vertex index -1 out of range"});
}

TEST(PlyMalformed, BadHeaders) {
  expect_ply_error("PLY\nformat ascii 1.0\n", {"line 1", "not a PLY file"});
  expect_ply_error("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n",
                   {"no 'end_header'"});
  expect_ply_error("ply\nformat binary_middle_endian 1.0\nend_header\n", {"line 2", "encoding"});
  expect_ply_error("ply\nformat ascii 2.0\nend_header\n", {"version"});
  expect_ply_error("ply\nformat ascii 1.0\nproperty float x\nend_header\n",
                   {"line 3", "before any element"});
  expect_ply_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n",
                   {"line 4", "unknown type"});
  expect_ply_error("ply\nformat ascii 1.0\nelement vertex -5\nend_header\n", {"element count"});
  expect_ply_error(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nend_header\n0 0\n",
      {"no property 'z'"});
  expect_ply_error("ply\nelement vertex 0\nend_header\n", {"no 'format'"});
  expect_ply_error(
      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list float int vertex_indices\n"
      "end_header\n",
      {"count type"});
  expect_ply_error(
      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar float vertex_indices\n"
      "end_header\n",
      {"list of integers"});
  expect_ply_error("ply\nformat ascii 1.0\nelement face 0\nend_header\n", {"no 'vertex' element"});
}

TEST(PlyMalformed, BadAsciiBodies) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  expect_ply_error(header + "0 0 0\n1 0 0\n0 1 0\n", {"element 'face' 0", "ends early"});
  expect_ply_error(header + "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", {"line 11", "bad number"});
  expect_ply_error(header + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", {"needs 3"});
  expect_ply_error(header + "0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n", {"out of its type's range"});
  expect_ply_error(header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n", {"unexpected data"});
  expect_ply_error(header + "0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n", {"element 'vertex' 1", "infinite"});
}

TEST(PlyMalformed, NegativeBinaryListCount) {
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list char int vertex_indices\n"
      "end_header\n";
  append(bytes, int8_t(-1));
  expect_ply_error(bytes, {"element 'face' 0", "negative list length"});
}

TEST(PlyMalformed, CorruptOrTruncatedGzip) {
  const std::string packed = gzip(binary_le_file());
  expect_ply_error(packed.substr(0, packed.size() / 2), {"gzip", "truncated"}, "bad.ply.gz");
  std::string flipped = packed;
  flipped[12] ^= 0x5a;
  flipped[13] ^= 0xa5;
  expect_ply_error(flipped, {"gzip"}, "bad.ply.gz");
}

}  // namespace
}  // namespace pathkd::test
