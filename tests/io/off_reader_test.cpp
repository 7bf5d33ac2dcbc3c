// OFF: counts on either line, comments, colours; each malformation a typed error.
#include <gtest/gtest.h>

#include "pathkd/mesh_io.hpp"
#include "test_files.hpp"

namespace pathkd::test {
namespace {

using Tri = std::array<uint32_t, 3>;
using Vec = std::array<float, 3>;

MeshData load_off_text(const TempDir& dir, const std::string& text) {
  const std::string path = dir.path("mesh.off");
  write_file(path, text);
  return load_mesh(path);
}

TEST(OffReader, QuadAndTriangleWithCommentsAndFaceColours) {
  TempDir dir;
  const MeshData mesh = load_off_text(dir,
                                      "OFF\n"
                                      "# a square and a triangle\n"
                                      "\n"
                                      "5 2 0\n"
                                      "0 0 0\n1 0 0\n1 1 0   # corner\n0 1 0\n0.5 0.5 1\n"
                                      "4 0 1 2 3 255 0 0\n"
                                      "3 0 1 4\n");
  ASSERT_EQ(mesh.indices.size(), 9u);
  EXPECT_EQ(triangle(mesh, 0), (Tri{0, 1, 2}));
  EXPECT_EQ(triangle(mesh, 1), (Tri{0, 2, 3}));
  EXPECT_EQ(triangle(mesh, 2), (Tri{0, 1, 4}));
  EXPECT_EQ(vertex(mesh, 4), (Vec{0.5f, 0.5f, 1}));
}

TEST(OffReader, CountsOnTheKeywordLineAndColouredVertices) {
  TempDir dir;
  const MeshData mesh = load_off_text(dir,
                                      "COFF 3 1 3\r\n"
                                      "0 0 0 255 0 0 255\r\n1 0 0 0 255 0 255\r\n"
                                      "0 1 0 0 0 255 255\r\n"
                                      "3 2 1 0\r\n");
  ASSERT_EQ(mesh.indices.size(), 3u);
  EXPECT_EQ(triangle(mesh, 0), (Tri{2, 1, 0}));
  EXPECT_EQ(vertex(mesh, 1), (Vec{1, 0, 0}));
}

void expect_off_error(const std::string& text, const std::vector<std::string>& needles) {
  TempDir dir;
  const std::string path = dir.path("bad.off");
  write_file(path, text);
  std::vector<std::string> all = needles;
  all.push_back(path);
  expect_error([&] { load_mesh(path); }, ErrorCode::kParseError, all);
}

TEST(OffMalformed, EachCase) {
  expect_off_error("", {"empty file"});
  expect_off_error("PFF\n3 1 0\n", {"line 1", "not a supported OFF"});
  expect_off_error("4OFF\n3 1 0\n", {"not a supported OFF"});
  expect_off_error("OFF BINARY\n", {"binary OFF"});
  expect_off_error("OFF\n", {"counts"});
  expect_off_error("OFF\n3\n", {"line 2", "counts"});
  expect_off_error("OFF\nthree 1 0\n", {"bad count"});
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 0 0\n", {"vertex 2", "file ends early"});
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1\n3 0 1 2\n", {"line 5", "3 numeric"});
  expect_off_error("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", {"face 1", "file ends early"});
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", {"line 6", "out of range"});
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", {"at least 3"});
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", {"fewer than 4"});
  expect_off_error("OFF\n3 1 0\n0 0 0\n1 0 0\n0 nan 0\n3 0 1 2\n", {"line 5", "NaN"});
}

}  // namespace
}  // namespace pathkd::test
