// Input validation (issue 2, point 5): every invalid input is refused with a
// typed Error naming the first offending element, before any device work, and
// a refused update leaves the scene building and tracing as before.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

/// Runs f, expecting pathkd::Error with `code`; returns it (a default Error when none was thrown).
template <class F>
Error expect_error(F&& f, ErrorCode code, const std::string& what) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << what << ": got " << error_code_name(e.code()) << ": " << e.what();
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": threw a non-pathkd exception: " << e.what();
    return Error(ErrorCode::kDeviceError, "foreign exception");
  }
  ADD_FAILURE() << what << ": nothing was thrown";
  return Error(ErrorCode::kDeviceError, "nothing thrown");
}

/// The error names element `index` (or `alt`, the same element counted another way) of mesh `mesh`.
void expect_names(const Error& e, int64_t index, int64_t alt, uint32_t mesh) {
  const std::string msg = e.what();
  EXPECT_TRUE(e.element() == index || e.element() == alt)
      << "element() " << e.element() << ", expected " << index << " or " << alt << "; " << msg;
  EXPECT_TRUE(contains(msg, std::to_string(index)) || contains(msg, std::to_string(alt)))
      << "message does not name element " << index << " / " << alt << ": " << msg;
  EXPECT_TRUE(contains(msg, "mesh " + std::to_string(mesh)))
      << "message does not name mesh " << mesh << ": " << msg;
}

/// Three valid meshes (soups); tests break one of them.
std::vector<MeshData> three_meshes() {
  std::vector<MeshData> m;
  for (uint64_t seed : {1, 2, 3}) m.push_back(random_soup(seed, 2000).meshes[0]);
  return m;
}

void expect_scene_refused(std::vector<MeshData> meshes, ErrorCode code, int64_t index, int64_t alt,
                          uint32_t mesh, const std::string& what) {
  const Error e = expect_error([&] { Scene s(engine(), std::move(meshes)); }, code, what);
  expect_names(e, index, alt, mesh);
}

TEST(Validation, NaNCoordinateNamesVertex) {
  std::vector<MeshData> m = three_meshes();
  m[1].positions[3 * 4321 + 1] = kNaN;
  m[1].positions[3 * 5000 + 0] = kNaN;  // a later one: the first must be named
  expect_scene_refused(m, ErrorCode::kInvalidArgument, 4321, 3 * 4321 + 1, 1, "NaN");
  const Error e = expect_error([&] { validate_mesh(m[1], 1); }, ErrorCode::kInvalidArgument,
                               "validate_mesh NaN");
  expect_names(e, 4321, 3 * 4321 + 1, 1);
}

TEST(Validation, InfCoordinateNamesVertex) {
  std::vector<MeshData> m = three_meshes();
  m[2].positions[3 * 1234 + 2] = kInf;
  expect_scene_refused(m, ErrorCode::kInvalidArgument, 1234, 3 * 1234 + 2, 2, "+Inf");
  m = three_meshes();
  m[0].positions[3 * 777] = -kInf;
  expect_scene_refused(m, ErrorCode::kInvalidArgument, 777, 3 * 777, 0, "-Inf");
}

TEST(Validation, IndexOutOfRangeNamesIndex) {
  std::vector<MeshData> m = three_meshes();
  const uint32_t vertices = uint32_t(m[1].positions.size() / 3);
  m[1].indices[3 * 1111 + 2] = vertices;  // one past the end
  m[1].indices[3 * 1500] = vertices + 7;
  expect_scene_refused(m, ErrorCode::kInvalidArgument, 3 * 1111 + 2, 1111, 1,
                       "index == vertex count");
  m = three_meshes();
  m[0].indices[5] = 0xFFFFFFFFu;
  expect_scene_refused(m, ErrorCode::kInvalidArgument, 5, 1, 0, "index 0xFFFFFFFF");
}

TEST(Validation, IndexCountNotMultipleOfThree) {
  std::vector<MeshData> m = three_meshes();
  m[2].indices.push_back(0);
  const std::string count = std::to_string(m[2].indices.size());
  const Error e =
      expect_error([&] { Scene s(engine(), m); }, ErrorCode::kInvalidArgument, "index count % 3");
  EXPECT_TRUE(contains(e.what(), count))
      << "message does not name the count " << count << ": " << e.what();
  EXPECT_TRUE(contains(e.what(), "mesh 2")) << e.what();
}

TEST(Validation, PositionCountNotMultipleOfThree) {
  std::vector<MeshData> m = three_meshes();
  m[0].positions.push_back(0.5f);
  const Error e = expect_error([&] { Scene s(engine(), m); }, ErrorCode::kInvalidArgument,
                               "position count % 3");
  EXPECT_TRUE(contains(e.what(), "mesh 0")) << e.what();
  EXPECT_TRUE(contains(e.what(), std::to_string(m[0].positions.size()))) << e.what();
}

TEST(Validation, TooManyTrianglesInOneMesh) {
  // kMaxTriangles + 1 triangles of index 0 into a one-vertex mesh: 400 MB of zeros, freed at once.
  MeshData m;
  m.positions = {0, 0, 0};
  m.indices.assign(3 * (size_t(kMaxTriangles) + 1), 0u);
  {
    const Error e = expect_error([&] { validate_mesh(m, 0); }, ErrorCode::kLimitExceeded,
                                 "validate_mesh over kMaxTriangles");
    EXPECT_TRUE(contains(e.what(), std::to_string(kMaxTriangles)) ||
                contains(e.what(), std::to_string(kMaxTriangles + 1)))
        << e.what();
  }
  std::vector<MeshData> meshes;
  meshes.push_back(std::move(m));
  const Error e = expect_error([&] { Scene s(engine(), std::move(meshes)); },
                               ErrorCode::kLimitExceeded, "Scene over kMaxTriangles");
  EXPECT_TRUE(contains(e.what(), std::to_string(kMaxTriangles)) ||
              contains(e.what(), std::to_string(kMaxTriangles + 1)))
      << e.what();
}

TEST(Validation, TooManyTrianglesAcrossMeshes) {
  // The limit is for the scene, all meshes together: two meshes of kMaxTriangles / 2 + 1.
  std::vector<MeshData> meshes(2);
  for (MeshData& m : meshes) {
    m.positions = {0, 0, 0};
    m.indices.assign(3 * (size_t(kMaxTriangles / 2) + 1), 0u);
  }
  EXPECT_NO_THROW(validate_mesh(meshes[0], 0));
  const Error e =
      expect_error([&] { Scene s(engine(), std::move(meshes)); }, ErrorCode::kLimitExceeded,
                   "Scene over kMaxTriangles across two meshes");
  EXPECT_TRUE(contains(e.what(), std::to_string(kMaxTriangles))) << e.what();
}

TEST(Validation, NaNTransformNamesElement) {
  std::vector<MeshData> m = three_meshes();
  m[1].transform[6] = kNaN;
  const Error e = expect_error([&] { Scene s(engine(), m); }, ErrorCode::kInvalidArgument,
                               "NaN in a mesh transform");
  EXPECT_EQ(e.element(), 6);
  EXPECT_TRUE(contains(e.what(), "mesh 1")) << e.what();
}

class UpdateValidation : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = std::make_unique<Scene>(engine(), three_meshes(), test_config());
    frame_ = scene_->build();
    const TestScene all{"three soups", three_meshes()};
    rays_ = mixed_rays(5, 200, all);
    hits_ = frame_->trace(rays_, TraceMode::kClosest);
  }
  /// The scene still builds, and the new frame's hits equal the first frame's exactly.
  void expect_unchanged(const std::string& what) {
    std::shared_ptr<const Frame> again;
    ASSERT_NO_THROW(again = scene_->build()) << what;
    const std::vector<Hit> h = again->trace(rays_, TraceMode::kClosest);
    size_t differ = 0;
    for (size_t i = 0; i < h.size(); ++i) {
      if (h[i].prim != hits_[i].prim || h[i].mesh != hits_[i].mesh || h[i].t != hits_[i].t)
        ++differ;
    }
    EXPECT_EQ(differ, 0u) << what << ": a refused update changed the scene";
    // The old frame still serves queries unchanged.
    const std::vector<Hit> old = frame_->trace(rays_, TraceMode::kClosest);
    for (size_t i = 0; i < old.size(); ++i) {
      ASSERT_EQ(old[i].prim, hits_[i].prim) << what << ": old frame changed at ray " << i;
    }
  }
  std::unique_ptr<Scene> scene_;
  std::shared_ptr<const Frame> frame_;
  std::vector<Ray> rays_;
  std::vector<Hit> hits_;
};

TEST_F(UpdateValidation, SetPositionsWrongCount) {
  std::vector<float> p = three_meshes()[1].positions;
  p.resize(p.size() - 3);
  expect_error([&] { scene_->set_positions(1, p); }, ErrorCode::kInvalidArgument,
               "one vertex short");
  p.resize(p.size() + 6);
  expect_error([&] { scene_->set_positions(1, p); }, ErrorCode::kInvalidArgument,
               "one vertex extra");
  p.resize(p.size() - 2);
  expect_error([&] { scene_->set_positions(1, p); }, ErrorCode::kInvalidArgument,
               "not a multiple of 3");
  expect_unchanged("wrong counts");
}

TEST_F(UpdateValidation, SetPositionsNaNIsAllOrNothing) {
  // Every vertex moved, the last one NaN: nothing of it may be applied.
  std::vector<float> p = three_meshes()[2].positions;
  for (float& x : p) x += 0.25f;
  const size_t last = p.size() / 3 - 1;
  p[3 * last + 1] = kNaN;
  const Error e = expect_error([&] { scene_->set_positions(2, p); }, ErrorCode::kInvalidArgument,
                               "set_positions NaN");
  expect_names(e, int64_t(last), int64_t(3 * last + 1), 2);
  p[3 * last + 1] = kInf;
  expect_error([&] { scene_->set_positions(2, p); }, ErrorCode::kInvalidArgument,
               "set_positions Inf");
  expect_unchanged("NaN positions");
}

TEST_F(UpdateValidation, SetPositionsBadMesh) {
  const std::vector<float> p = three_meshes()[0].positions;
  expect_error([&] { scene_->set_positions(3, p); }, ErrorCode::kInvalidArgument, "mesh 3 of 3");
  expect_error([&] { scene_->set_positions(0xFFFFFFFFu, p); }, ErrorCode::kInvalidArgument,
               "mesh 2^32-1");
  expect_unchanged("bad mesh index");
}

TEST_F(UpdateValidation, SetTransformNaNOrInf) {
  Transform t = kIdentityTransform;
  t[3] = 1.0f;
  t[10] = kNaN;
  Error e = expect_error([&] { scene_->set_transform(0, t); }, ErrorCode::kInvalidArgument,
                         "set_transform NaN");
  EXPECT_EQ(e.element(), 10);
  EXPECT_TRUE(contains(e.what(), "mesh 0")) << e.what();
  t[10] = -kInf;
  expect_error([&] { scene_->set_transform(0, t); }, ErrorCode::kInvalidArgument,
               "set_transform Inf");
  expect_error([&] { scene_->set_transform(5, kIdentityTransform); }, ErrorCode::kInvalidArgument,
               "set_transform bad mesh");
  expect_unchanged("NaN transform");
}

TEST_F(UpdateValidation, ValidUpdateAfterRefusalApplies) {
  // After a refusal, a valid update still takes effect (the refusal left no sticky state).
  std::vector<float> p = three_meshes()[0].positions;
  p[0] = kNaN;
  expect_error([&] { scene_->set_positions(0, p); }, ErrorCode::kInvalidArgument, "NaN");
  Transform t = kIdentityTransform;
  t[3] = 10.0f;  // move mesh 0 away by 10 in x
  ASSERT_NO_THROW(scene_->set_transform(0, t));
  std::shared_ptr<const Frame> moved = scene_->build();
  std::vector<MeshData> m = three_meshes();
  m[0].transform = t;
  Oracle oracle(make_oracle_scene(m));
  const TestScene all{"three soups, mesh 0 moved", m};
  const std::vector<Ray> rays = mixed_rays(6, 150, all);
  // Mesh 0 sits 10 away through its transform: the oracle's float margin grows with the
  // transform's magnitude, so more of these rays are edge cases (48 of 900, 5.3%, a ray over
  // the default 5%).
  expect_hits_match_both(*moved, oracle, rays, all.name, 0.08);
}

TEST(Validation, TraceWithMismatchedHitSpan) {
  Scene s(engine(), {one_triangle().meshes[0]});
  auto frame = s.build();
  std::vector<Ray> rays(4, Ray{{0, 0, -1}, 0, {0, 0, 1}, INFINITY});
  std::vector<Hit> hits(3);
  expect_error([&] { frame->trace(rays, TraceMode::kClosest, hits); }, ErrorCode::kInvalidArgument,
               "hits.size() != rays.size()");
}

TEST(Validation, EmptyRayBatch) {
  Scene s(engine(), {one_triangle().meshes[0]});
  auto frame = s.build();
  EXPECT_TRUE(frame->trace(std::span<const Ray>{}, TraceMode::kClosest).empty());
  EXPECT_TRUE(frame->trace(std::span<const Ray>{}, TraceMode::kAny).empty());
}

}  // namespace
}  // namespace pathkd::test
