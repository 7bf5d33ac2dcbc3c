// Ray packets (BuildConfig::rays_per_work_item; kernels/packet.cl,
// trace_kd_packet.cl, trace_bvh_packet.cl): for both structures the same rays
// traced 1, 8 and 16 to a work-item give the same closest hits bit for bit and
// the same occlusion (the kd-tree: the same any hits too), every packet's
// answers pass the oracle,
// no ray leaks out of a closed mesh, and batches of any length are written
// exactly. The other engine suites run the default width; their random rays
// mostly form packets that diverge (traced one by one), so the rays here are
// made to form real packets: camera grids, and random rays grouped by
// direction octant.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "test_util.hpp"

namespace pathkd::test {
namespace {

constexpr uint32_t kWidths[] = {1, 8, 16};

struct Widths {
  std::unique_ptr<Scene> scene[3];
  std::shared_ptr<const Frame> frame[3];
};

constexpr Structure kStructures[] = {Structure::kKd, Structure::kBvh};

Widths build_widths(const TestScene& s, Structure structure) {
  Widths w;
  for (int k = 0; k < 3; ++k) {
    BuildConfig config;
    config.structure = structure;
    config.rays_per_work_item = kWidths[k];
    w.scene[k] = std::make_unique<Scene>(engine(), s.meshes, config);
    w.frame[k] = w.scene[k]->build();
  }
  return w;
}

Ray ray_from(V3 o, V3 d, float tmin = 0.0f, float tmax = INFINITY) {
  return {{float(o.x), float(o.y), float(o.z)}, tmin, {float(d.x), float(d.y), float(d.z)}, tmax};
}

/// A pinhole camera's rays, row by row (how a renderer hands them over): an
/// n x n grid from `eye` towards `target`, spanning `spread` radians.
std::vector<Ray> camera_rays(V3 eye, V3 target, uint32_t n, double spread) {
  const V3 forward = (1.0 / length(target - eye)) * (target - eye);
  V3 helper = std::fabs(forward.z) < 0.9 ? V3{0, 0, 1} : V3{1, 0, 0};
  V3 right = cross(forward, helper);
  right = (1.0 / length(right)) * right;
  const V3 up = cross(right, forward);
  const double half = std::tan(spread / 2);
  std::vector<Ray> rays;
  for (uint32_t y = 0; y < n; ++y) {
    for (uint32_t x = 0; x < n; ++x) {
      const double sx = (2.0 * (x + 0.5) / n - 1.0) * half, sy = (1.0 - 2.0 * (y + 0.5) / n) * half;
      rays.push_back(ray_from(eye, forward + sx * right + sy * up));
    }
  }
  return rays;
}

/// Cameras around and inside the scene, one looking straight down an axis
/// (rays with zero components, ties between the largest components).
std::vector<Ray> coherent_rays(const TestScene& s) {
  const Box box = scene_bounds(s);
  const V3 c = 0.5 * (box.lo + box.hi);
  const double r = std::max(box.diagonal(), 1e-3);
  std::vector<Ray> rays;
  auto add = [&](V3 eye, V3 target, uint32_t n, double spread) {
    std::vector<Ray> more = camera_rays(eye, target, n, spread);
    rays.insert(rays.end(), more.begin(), more.end());
  };
  add(c + V3{1.2 * r, 0.7 * r, 0.9 * r}, c, 48, 0.9);
  add(c + V3{0, 0, 2 * r}, c, 40, 0.7);  // down the z axis: the centre column has dx = dy = 0
  add(c + V3{-0.1 * r, 0.05 * r, 0}, c + V3{r, 0.3 * r, 0.2 * r}, 32, 2.0);  // from inside
  add(c + V3{0.3 * r, -1.5 * r, 0.01 * r}, c, 23, 1.2);  // 529 rays: a ragged last packet
  return rays;
}

/// Random rays of every kind, grouped by direction octant so that neighbours
/// form packets whose rays diverge inside one octant (different sheared axes).
std::vector<Ray> octant_grouped(uint64_t seed, size_t per_kind, const TestScene& s) {
  std::vector<Ray> rays = mixed_rays(seed, per_kind, s);
  auto octant = [](const Ray& r) {
    return (r.dir[0] < 0 ? 1 : 0) | (r.dir[1] < 0 ? 2 : 0) | (r.dir[2] < 0 ? 4 : 0);
  };
  std::stable_sort(rays.begin(), rays.end(),
                   [&](const Ray& a, const Ray& b) { return octant(a) < octant(b); });
  return rays;
}

/// Any hits equal bit for bit (the kd packet traversal meets a lane's leaves in its ray's order).
void expect_same_any_hits(const Frame& a, const Frame& b, std::span<const Ray> rays,
                          const std::string& what) {
  const std::vector<Hit> ha = a.trace(rays, TraceMode::kAny), hb = b.trace(rays, TraceMode::kAny);
  size_t differ = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    if (std::memcmp(&ha[i], &hb[i], sizeof(Hit)) != 0 && ++differ <= 3) {
      ADD_FAILURE() << what << ": ray " << i << " any hit " << describe_hit(ha[i]) << " vs "
                    << describe_hit(hb[i]);
    }
  }
  EXPECT_EQ(differ, 0u) << what;
}

void expect_widths_agree(const TestScene& s, double max_excused, const std::string& what) {
  Oracle oracle(make_oracle_scene(s.meshes));
  std::vector<Ray> rays = coherent_rays(s);
  const std::vector<Ray> grouped = octant_grouped(7, 150, s);
  rays.insert(rays.end(), grouped.begin(), grouped.end());
  for (Structure structure : kStructures) {
    Widths w = build_widths(s, structure);
    const std::vector<Hit> hits = w.frame[0]->trace(rays, TraceMode::kClosest);
    const std::vector<Ray> halves = shorten_to_half(rays, hits);
    for (int k = 1; k < 3; ++k) {
      const std::string name = what + ", " + structure_name(structure) + ", " +
                               std::to_string(kWidths[k]) + " rays per work-item";
      expect_same_answers(*w.frame[0], *w.frame[k], rays, name);
      expect_same_answers(*w.frame[0], *w.frame[k], halves, name + ", half windows");
      if (structure == Structure::kKd) expect_same_any_hits(*w.frame[0], *w.frame[k], rays, name);
      expect_hits_match_both(*w.frame[k], oracle, rays, name, max_excused);
    }
  }
}

TEST(Packets, RandomSoupsAgreeAtEveryWidth) {
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    SoupConfig sc;
    sc.shared_vertices = seed % 2 == 0;
    if (seed == 3) sc.max_size = 0.4f;
    const TestScene s = random_soup(seed, 2000, sc);
    expect_widths_agree(s, 0.05, s.name + " seed " + std::to_string(seed));
  }
}

class AdversarialPackets : public ::testing::TestWithParam<NamedScene> {};

TEST_P(AdversarialPackets, AgreeAtEveryWidth) {
  const NamedScene& named = GetParam();
  expect_widths_agree(named.make(), named.max_excused, named.name);
}

INSTANTIATE_TEST_SUITE_P(Scenes, AdversarialPackets, ::testing::ValuesIn(adversarial_scenes()),
                         named_scene_name);

/// From one point inside a closed sphere, rays through its vertices and edges
/// in the order of their directions, so that packets gather rays aimed at
/// neighbouring edges: none may escape.
void expect_no_leaks_through_edges(const TestScene& s, const Widths& w) {
  const MeshData& m = s.meshes[0];
  const V3 origins[] = {{0, 0, 0}, {0.31, -0.22, 0.17}, {0.0, 0.0, 0.5}};
  for (const V3& o : origins) {
    std::vector<Ray> rays;
    for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
      for (int e = 0; e < 3; ++e) {
        const float* a = &m.positions[3 * size_t(m.indices[t + e])];
        const float* b = &m.positions[3 * size_t(m.indices[t + (e + 1) % 3])];
        const V3 va{a[0], a[1], a[2]}, vb{b[0], b[1], b[2]};
        rays.push_back(ray_from(o, va - o));               // a vertex
        rays.push_back(ray_from(o, 0.5 * (va + vb) - o));  // an edge's midpoint
      }
    }
    // Neighbouring directions next to each other: by octant, then by azimuth.
    auto key = [](const Ray& r) {
      const int oct = (r.dir[0] < 0 ? 1 : 0) | (r.dir[1] < 0 ? 2 : 0) | (r.dir[2] < 0 ? 4 : 0);
      return std::make_pair(oct, std::atan2(double(r.dir[1]), double(r.dir[0])));
    };
    std::stable_sort(rays.begin(), rays.end(),
                     [&](const Ray& x, const Ray& y) { return key(x) < key(y); });
    for (int k = 0; k < 3; ++k) {
      for (TraceMode mode : {TraceMode::kClosest, TraceMode::kAny}) {
        const std::vector<Hit> hits = w.frame[k]->trace(rays, mode);
        size_t leaks = 0;
        for (const Hit& h : hits) leaks += h.prim == kInvalidId ? 1 : 0;
        EXPECT_EQ(leaks, 0u) << rays.size() << " rays from (" << o.x << ", " << o.y << ", " << o.z
                             << "), " << kWidths[k] << " per work-item, "
                             << (mode == TraceMode::kAny ? "any" : "closest") << " hit";
      }
    }
    expect_same_answers(*w.frame[0], *w.frame[1], rays, "icosphere edges, 8 per work-item");
    expect_same_answers(*w.frame[0], *w.frame[2], rays, "icosphere edges, 16 per work-item");
  }
}

TEST(Packets, NoRayLeaksThroughEdgesOfAClosedMesh) {
  const TestScene s = icosphere(4, 1.0f);
  for (Structure structure : kStructures) {
    SCOPED_TRACE(structure_name(structure));
    expect_no_leaks_through_edges(s, build_widths(s, structure));
  }
}

/// Batches whose length is not a multiple of the packet: every ray answered,
/// nothing written past the batch, and rays with empty or NaN windows inside
/// a packet miss without disturbing their neighbours.
void expect_ragged_batches_exact(const Widths& w) {
  std::vector<Ray> base = camera_rays({0.2, 0.1, 3.0}, {0, 0, 0}, 8, 0.5);
  for (size_t i = 3; i < base.size(); i += 11) {
    base[i].tmin = 1.0f;  // empty windows
    base[i].tmax = -1.0f;
  }
  base[5].tmin = NAN;
  base[9].tmax = 0.5f;     // ends before the sphere
  base[12].dir[0] = 0.0f;  // a zero component: traced one ray at a time in its packet
  const Hit sentinel{-7.0f, 0xABCDEF01u, 3.0f, 4.0f, 0x12345678u};
  for (size_t count : {size_t(1), size_t(7), size_t(8), size_t(9), size_t(17), size_t(63)}) {
    const std::span<const Ray> rays(base.data(), count);
    const std::vector<Hit> single = w.frame[0]->trace(rays, TraceMode::kClosest);
    for (int k = 1; k < 3; ++k) {
      std::vector<Hit> out(count + 20, sentinel);
      w.frame[k]->trace(rays, TraceMode::kClosest, std::span<Hit>(out.data(), count));
      for (size_t i = 0; i < count; ++i) {
        EXPECT_EQ(std::memcmp(&out[i], &single[i], sizeof(Hit)), 0)
            << "ray " << i << " of " << count << ": " << describe_hit(out[i]) << " vs "
            << describe_hit(single[i]) << " (" << kWidths[k] << " per work-item)";
      }
      for (size_t i = count; i < out.size(); ++i) {
        EXPECT_EQ(std::memcmp(&out[i], &sentinel, sizeof(Hit)), 0)
            << "written past a batch of " << count << " at " << i;
      }
      std::vector<uint8_t> occ(count + 20, 0x5A);
      w.frame[k]->occluded(rays, std::span<uint8_t>(occ.data(), count));
      for (size_t i = count; i < occ.size(); ++i) EXPECT_EQ(occ[i], 0x5A) << "occlusion overrun";
    }
    for (size_t i = 0; i < count; ++i) {
      const bool empty = !(rays[i].tmin <= rays[i].tmax) || i == 9;
      if (empty) {
        EXPECT_EQ(single[i].prim, kInvalidId) << "ray " << i << " has no window";
      }
    }
  }
}

TEST(Packets, RaggedBatchesAndEmptyWindows) {
  const TestScene s = icosphere(3, 1.0f);
  for (Structure structure : kStructures) {
    SCOPED_TRACE(structure_name(structure));
    expect_ragged_batches_exact(build_widths(s, structure));
  }
}

TEST(Packets, OtherWidthsAreRefused) {
  const TestScene s = one_triangle();
  for (uint32_t width : {0u, 2u, 4u, 32u}) {
    BuildConfig config;
    config.structure = Structure::kBvh;
    config.rays_per_work_item = width;
    try {
      Scene scene(engine(), s.meshes, config);
      ADD_FAILURE() << "rays_per_work_item " << width << " was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
      EXPECT_NE(std::string(e.what()).find("rays_per_work_item"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace pathkd::test
