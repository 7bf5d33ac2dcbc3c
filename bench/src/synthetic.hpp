// Scenes generated in code: a large smooth mesh and adversarial layouts that
// probe what the paper leaves open (triangles straddling planes, equal codes,
// reference explosion; engine/README.md): huge straddling triangles,
// triangles lying in split planes, and long slivers that overlap many leaves.
#pragma once

#include <cstdint>

#include "mesh.hpp"

namespace pathkd::bench {

/// A closed torus with sinusoidal bumps: rings x sides quads, two triangles
/// each; major radius 1, y up. Stands in for a dense scanned mesh.
TriangleMesh make_bumpy_torus(uint32_t rings, uint32_t sides);

/// "Teapot in a stadium": a bumpy torus of about `object_triangles` triangles
/// and unit size, hovering over one ground triangle `stadium_scale` times larger.
TriangleMesh make_teapot_in_stadium(uint32_t object_triangles, float stadium_scale);

/// Appends 8 small triangles (a twentieth of the mesh's largest extent) at the corners of a
/// cube around the mesh's centre, `scale` times its largest extent across: the mesh becomes a
/// detailed object in a far larger scene, sharing few cells of the scene-wide Morton grid.
void add_far_corners(TriangleMesh& mesh, double scale);

/// nx x ny x nz unit cubes (12 triangles each) on even integer coordinates:
/// every face lies in an axis-aligned plane that a split may also use.
TriangleMesh make_box_grid(uint32_t nx, uint32_t ny, uint32_t nz);

/// `count` long thin triangles across the unit cube, a third along each axis at
/// random positions (length about 0.95, width `width`), so that they cross each
/// other everywhere: each one overlaps a whole row of kd-tree leaves while its
/// box stays thin (the kd-tree's adversary, not the BVH's).
TriangleMesh make_crossing_slivers(uint32_t count, float width, uint64_t seed);

}  // namespace pathkd::bench
