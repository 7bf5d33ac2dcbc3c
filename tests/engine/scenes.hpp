// Seeded scene and ray generators for the engine tests: random triangle soups,
// adversarial scenes (equal codes, huge straddling triangles, degenerate triangles,
// planes on grid boundaries, far offsets), closed meshes for watertightness.
#pragma once

#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "oracle.hpp"
#include "pathkd/engine.hpp"

namespace pathkd::test {

using Rng = std::mt19937_64;

/// A named scene: what the tests hand to pathkd::Scene.
struct TestScene {
  std::string name;
  std::vector<MeshData> meshes;
  uint32_t triangles() const;
};

/// Knobs of a random soup.
struct SoupConfig {
  float extent = 1.0f;      ///< centroids uniform in [0, extent]^3
  float min_size = 0.002f;  ///< triangle size, log-uniform in [min_size, max_size] * extent
  float max_size = 0.1f;
  bool shared_vertices = false;  ///< index into a shared vertex pool instead of 3 fresh vertices
};

/// Random triangles of random orientation (seeded).
TestScene random_soup(uint64_t seed, uint32_t triangles, const SoupConfig& config = {});
/// No meshes at all.
TestScene empty_scene();
/// One mesh with no vertices and no triangles.
TestScene empty_mesh_scene();
/// A single triangle.
TestScene one_triangle();
/// `copies` identical triangles (separate vertices, identical coordinates).
TestScene copies_of_one_triangle(uint32_t copies = 10000);
/// `count` triangles of varied shape whose centroids coincide (to float rounding) inside one
/// finest Morton cell, plus two corner triangles that stretch the grid.
TestScene one_finest_cell(uint64_t seed, uint32_t count = 2000);
/// 1,000 random triangles over the unit scene and a cluster of 12,000 small ones within 0.05 of
/// the origin (ids from 1000 on): at 9 code bits (an 8^3 grid) the cluster's centroids share one
/// cell, a run of equal codes that crosses the build's blocks of keys (8,192 at most each).
TestScene soup_with_dense_cluster();
/// 2,000 random triangles in the unit cube and 8 small ones at the corners of a cube 8 units
/// across around it: a detailed object in a far larger scene, whose kd regions reach far past it.
TestScene soup_with_far_corners();
/// Closed unit boxes on a checkerboard of an n^3 lattice: every face lies on an integer plane,
/// the bounds are [0, n]^3 (grid-cell boundaries when n is a power of two), and touching boxes
/// share coplanar faces.
TestScene box_grid(uint32_t n = 8);
/// Axis-aligned quads (two triangles each) lying exactly on the given planes, spanning `box`.
void add_plane_quads(TestScene& scene, std::span<const std::pair<uint32_t, float>> planes,
                     const Box& box);
/// Zero-area triangles (repeated vertices, collinear vertices, points) and needles among normal
/// ones; `points` false leaves out the triangles whose three vertices coincide.
TestScene degenerate_triangles(uint64_t seed, uint32_t count = 1500, bool points = true);
/// Long thin triangles among small ones: a dense cluster of 6,000 small triangles in [0, 0.1]^3,
/// 2,000 over the unit cube, and 240 slivers (width 1e-3) along the axes, half of them across the
/// cube (0.9 long) and half from inside the cluster out to 0.15 to 0.6, whose home leaves are the
/// cluster's small ones while they cross few of the large leaves beyond it.
TestScene long_slivers_over_cluster(uint64_t seed);
/// One huge triangle across a stadium, a few long sticks, and many tiny triangles in its middle.
TestScene teapot_in_stadium(uint64_t seed, uint32_t tiny = 2000);
/// Every position shifted by `offset` (in float).
TestScene offset_scene(TestScene scene, float offset);
/// Every position scaled by `scale` (in float).
TestScene scaled_scene(TestScene scene, float scale);
/// A closed icosphere of 20 * 4^subdivisions triangles (shared vertices, consistent winding).
/// A mesh transform: rotation by `angle` about z, uniform `scale`, then translation `t`.
Transform rotation_z(double angle, double scale, V3 t);
TestScene icosphere(uint32_t subdivisions, float radius, V3 centre = {});
/// A closed box [lo, hi] whose faces are n x n grids of quads (shared vertices).
TestScene closed_box(uint32_t n, V3 lo, V3 hi);

/// Bounds of a scene's positions after transforms (double).
Box scene_bounds(const TestScene& scene);

/// Ray kinds for ray sets.
enum class RayKind {
  kRandom,        ///< origins around the scene, random directions, [0, inf)
  kAimed,         ///< from outside the scene towards random points on random triangles
  kInside,        ///< origins inside the scene's bounds, random directions
  kAxisParallel,  ///< directions with one or two zero components (+0 and -0)
  kWindow,        ///< aimed rays with finite tmin/tmax windows around and away from the hit,
                  ///< empty and inverted windows, and windows at negative t (behind the origin)
  kUnnormalized,  ///< aimed rays with direction lengths from 1e-3 to 1e3
};
/// `count` rays of one kind over `scene` (seeded).
std::vector<Ray> make_rays(RayKind kind, uint64_t seed, size_t count, const TestScene& scene);
/// Rays whose origin has coordinate `axis` exactly equal to a plane value; half of them also
/// parallel to that plane (direction component 0), the rest random.
std::vector<Ray> rays_on_planes(uint64_t seed, size_t count,
                                std::span<const std::pair<uint32_t, float>> planes, const Box& box);
/// A mix of every kind, `per_kind` rays each.
std::vector<Ray> mixed_rays(uint64_t seed, size_t per_kind, const TestScene& scene);

/// `count` rays (tmin 0, tmax inf) from points uniform in [from_lo, from_hi]^3 through points
/// uniform in [to_lo, to_hi]^3.
std::vector<Ray> rays_between(uint64_t seed, size_t count, double from_lo, double from_hi,
                              double to_lo, double to_hi);
/// mixed_rays over soup_with_dense_cluster() and 400 rays from points around its cluster through
/// random points inside it.
std::vector<Ray> rays_at_dense_cluster(const TestScene& scene);

/// Name of a ray kind.
const char* ray_kind_name(RayKind kind);

}  // namespace pathkd::test
