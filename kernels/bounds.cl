// Stage 1: world-space vertices and the scene's bounds.

// World position of every vertex: each mesh's transform (row-major 3x4) is
// applied on the device, so a rigidly moving mesh uploads 12 floats a frame.
__kernel void transform_vertices(__global const float* local_pos, __global float* world_pos,
                                 __global const float* transforms,
                                 __global const uint* mesh_vertex_first, uint mesh_count,
                                 uint vertex_count) {
  uint v = get_global_id(0);
  if (v >= vertex_count) return;
  // Binary search for the mesh holding vertex v (meshes are few; this is cheap).
  uint lo = 0, hi = mesh_count;
  while (hi - lo > 1) {
    uint mid = (lo + hi) / 2;
    if (mesh_vertex_first[mid] <= v)
      lo = mid;
    else
      hi = mid;
  }
  __global const float* m = transforms + 12 * lo;
  float3 p = vload3(v, local_pos);
  float3 w = (float3)(m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3],
                      m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
                      m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11]);
  vstore3(w, v, world_pos);
}

// Partial bounds of a contiguous chunk of triangles: centroid box (the Morton
// grid) and vertex box (the root region). 12 floats per chunk. One work-item
// per chunk walks it in order, which keeps the reduction simple and streaming.
__kernel void triangle_bounds_partial(__global const float* world,
                                      __global const uint* tri_vertices, uint tri_count, uint chunk,
                                      __global float* partials) {
  uint g = get_global_id(0);
  uint begin = g * chunk;
  uint end = min(tri_count, begin + chunk);
  float3 cmin = (float3)(INFINITY), cmax = (float3)(-INFINITY);
  float3 bmin = (float3)(INFINITY), bmax = (float3)(-INFINITY);
  for (uint t = begin; t < end; ++t) {
    uint3 idx = vload3(t, tri_vertices);
    float3 a = load_vertex(world, idx.x), b = load_vertex(world, idx.y),
           c = load_vertex(world, idx.z);
    float3 lo = fmin(fmin(a, b), c), hi = fmax(fmax(a, b), c);
    float3 centre = 0.5f * (lo + hi);
    cmin = fmin(cmin, centre);
    cmax = fmax(cmax, centre);
    bmin = fmin(bmin, lo);
    bmax = fmax(bmax, hi);
  }
  __global float* out = partials + 12 * g;
  vstore3(cmin, 0, out);
  vstore3(cmax, 1, out);
  vstore3(bmin, 2, out);
  vstore3(bmax, 3, out);
}
