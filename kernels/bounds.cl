// Stage 1: the scene's bounds.

// Partial bounds of a contiguous chunk of triangles: centroid box (the Morton
// grid) and vertex box (the root region). 12 floats per chunk. One work-item
// per chunk walks it in order, which keeps the reduction simple and streaming.
// Each triangle's box centre is kept for morton_keys, which then streams
// through them instead of reading every triangle's vertices a second time
// (scattered loads): x and y in the triangle's key slot (keys_a, which
// morton_keys overwrites in place), z in the other key half (keys_b, free
// until the sort).
__kernel void triangle_bounds_partial(__global const float* local_pos,
                                      __global const uint* tri_vertices,
                                      __global const float* transforms,
                                      __global const uint* mesh_tri_first, uint mesh_count,
                                      uint tri_count, uint chunk, __global float* partials,
                                      __global ulong* centre_xy, __global float* centre_z) {
  SceneInput in = {local_pos, tri_vertices, transforms, mesh_tri_first, mesh_count};
  uint g = get_global_id(0);
  uint begin = g * chunk;
  uint end = min(tri_count, begin + chunk);
  float3 cmin = (float3)(INFINITY), cmax = (float3)(-INFINITY);
  float3 bmin = (float3)(INFINITY), bmax = (float3)(-INFINITY);
  uint mesh = mesh_count;
  Transform m;
  for (uint t = begin; t < end; ++t) {
    transform_of(in, t, &mesh, &m);
    float3 a, b, c;
    transform_corners(m, local_pos, vload3(t, tri_vertices), &a, &b, &c);
    float3 lo, hi;
    triangle_box(a, b, c, &lo, &hi);
    float3 centre = 0.5f * (lo + hi);
    centre_xy[t] = as_ulong(centre.xy);
    centre_z[t] = centre.z;
    cmin = min_finite(cmin, centre);
    cmax = max_finite(cmax, centre);
    bmin = min_finite(bmin, lo);
    bmax = max_finite(bmax, hi);
  }
  __global float* out = partials + 12 * g;
  vstore3(cmin, 0, out);
  vstore3(cmax, 1, out);
  vstore3(bmin, 2, out);
  vstore3(bmax, 3, out);
}
