// OBJ: fans, negative indices, corner forms, and each malformation a typed error.
#include <gtest/gtest.h>

#include "pathkd/mesh_io.hpp"
#include "test_files.hpp"

namespace pathkd::test {
namespace {

using Tri = std::array<uint32_t, 3>;
using Vec = std::array<float, 3>;

MeshData load_obj_text(const TempDir& dir, const std::string& text) {
  const std::string path = dir.path("mesh.obj");
  write_file(path, text);
  return load_mesh(path);
}

TEST(ObjReader, QuadsAndPentagonsSplitIntoFansInFileOrder) {
  TempDir dir;
  const MeshData mesh = load_obj_text(dir,
                                      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 2 0\n"
                                      "f 1 2 3 4\n"
                                      "f 1 2 3\n"
                                      "f 1 2 3 4 5\n");
  ASSERT_EQ(mesh.indices.size(), 3u * (2 + 1 + 3));
  EXPECT_EQ(triangle(mesh, 0), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 1), (Tri{0, 2, 3}));
  EXPECT_EQ(triangle(mesh, 2), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 3), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 4), (Tri{0, 2, 3}));
  EXPECT_EQ(triangle(mesh, 5), (Tri{0, 3, 4}));
  EXPECT_EQ(vertex(mesh, 4), (Vec{0.5f, 2, 0}));
  EXPECT_EQ(mesh.transform, kIdentityTransform);
}

TEST(ObjReader, NegativeIndicesCountBackFromTheLastVertexReadSoFar) {
  TempDir dir;
  const MeshData mesh = load_obj_text(dir,
                                      "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
                                      "f -3 -2 -1\n"
                                      "v 5 5 5\n"
                                      "f -1 -2 -4\n");
  ASSERT_EQ(mesh.indices.size(), 6u);
  EXPECT_EQ(triangle(mesh, 0), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 1), (Tri{3, 2, 0}));
}

TEST(ObjReader, CornerFormsCommentsOtherStatementsAndCrlf) {
  TempDir dir;
  const MeshData mesh = load_obj_text(dir,
                                      "# a comment\r\n"
                                      "mtllib none.mtl\r\n"
                                      "o thing\r\ng group\r\ns off\r\nusemtl red\r\n"
                                      "v 0 0 0 1.0\r\nv 1 0 0 0.5 0.5 0.5\r\nv 0 1 0\r\nv 1 1 0\r\n"
                                      "vt 0 0\r\nvt 1 0\r\nvt 0 1\r\nvn 0 0 1\r\n"
                                      "f 1/1 2/2 3/3\r\n"
                                      "f 1//1 2//1 3//1   # trailing comment\r\n"
                                      "f 2/2/1 4/1/1 \\\r\n 3/3/1\r\n"
                                      "l 1 2\r\np 1\r\n");
  ASSERT_EQ(mesh.indices.size(), 9u);
  EXPECT_EQ(triangle(mesh, 0), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 1), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 2), (Tri{1, 3, 2}));
  EXPECT_EQ(vertex(mesh, 1), (Vec{1, 0, 0}));
}

TEST(ObjReader, GzippedObjIsDetectedFromItsBytes) {
  TempDir dir;
  const std::string path = dir.path("mesh.obj.gz");
  write_file(path, gzip("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
  const LoadedMesh loaded = load_mesh_with_info(path);
  EXPECT_TRUE(loaded.info.gzipped);
  EXPECT_EQ(loaded.mesh.indices.size(), 3u);
}

TEST(ObjReader, FileInfoCountsFacesAndSplitFaces) {
  TempDir dir;
  const std::string path = dir.path("info.obj");
  write_file(path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf 1 2 3\n");
  const LoadedMesh loaded = load_mesh_with_info(path);
  EXPECT_EQ(loaded.info.format, MeshFormat::kObj);
  EXPECT_EQ(loaded.info.faces, 2u);
  EXPECT_EQ(loaded.info.split_faces, 1u);
  EXPECT_FALSE(loaded.info.gzipped);
}

struct BadObj {
  const char* label;
  const char* text;
  const char* needle;
};

class ObjMalformed : public testing::TestWithParam<BadObj> {};

TEST_P(ObjMalformed, RaisesParseErrorNamingTheLine) {
  TempDir dir;
  const std::string path = dir.path("bad.obj");
  write_file(path, GetParam().text);
  expect_error([&] { load_mesh(path); }, ErrorCode::kParseError, {path, GetParam().needle});
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ObjMalformed,
    testing::Values(
        BadObj{"IndexZero", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "line 4"},
        BadObj{"IndexPastTheEnd", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "out of range"},
        BadObj{"IndexForwardReference", "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", "line 3"},
        BadObj{"NegativeIndexBeforeFirst", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n",
               "out of range"},
        BadObj{"TwoVertexFace", "v 0 0 0\nv 1 0 0\nf 1 2\n", "needs 3"},
        BadObj{"BadCoordinate", "v 0 0 zero\n", "bad coordinate"},
        BadObj{"MissingCoordinate", "v 0 0\n", "line 1"},
        BadObj{"NanCoordinate", "v 0 nan 0\n", "NaN"},
        BadObj{"HugeCoordinate", "v 0 1e300 0\n", "float range"},
        BadObj{"BadCorner", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/x 2 3\n", "bad face corner"},
        BadObj{"UnknownStatement", "v 0 0 0\nbogus 1 2 3\n", "line 2"},
        BadObj{"BinaryGarbage", "\x7f\x45LF\x02\x01\x01\n\x03\x00", "unknown statement"}),
    [](const testing::TestParamInfo<BadObj>& param_info) { return param_info.param.label; });

}  // namespace
}  // namespace pathkd::test
