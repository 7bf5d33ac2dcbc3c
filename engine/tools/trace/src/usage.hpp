// What `pathkd-trace --help` says beyond the options: the file formats and
// exit codes, which outside tools rely on. Keep in step with engine/README.md.
#pragma once

namespace pathkd::trace {

inline constexpr const char* kDescription =
    "Builds the pathkd kd-tree of a mesh on an OpenCL device and traces a file of rays\n"
    "against it, writing one hit record per ray. For checking the engine from any\n"
    "outside tool.";

inline constexpr const char* kFormatsHelp = R"(FILES
  MESH  One mesh; triangle index = position in file order, polygons split into
        fans (v0, vi, vi+1).
          .obj        v and f statements; 1-based and negative (relative)
                      indices; v, v/vt, v//vn, v/vt/vn corners.
          .ply        ascii, binary_little_endian or binary_big_endian; vertex
                      x, y, z of any numeric type (other properties skipped);
                      face list 'vertex_indices' or 'vertex_index'.
          .off        OFF, COFF, NOFF, STOFF (ASCII); face colours ignored.
          .gltf .glb  glTF 2.0, default scene, bind pose: every TRIANGLES,
                      TRIANGLE_STRIP and TRIANGLE_FAN primitive of every node,
                      placed by the node's world transform (skinned nodes: no
                      node transform, as glTF requires); morph targets not
                      applied; point and line primitives skipped (reported).
                      Triangles ordered by a depth-first walk of the scene's
                      nodes, then primitive order.
        Any of these may be gzip-compressed (e.g. .ply.gz); detected from the
        content.
  RAYS  Raw little-endian float32, 8 per ray (32 bytes):
          ox oy oz tmin dx dy dz tmax
        tmax may be +inf. Hits count for tmin <= t <= tmax, t in units of the
        direction's length (it need not be normalized).
  OUT   16 bytes per ray, in RAYS order, little-endian:
          float32 t       distance to the hit, +inf on a miss
          uint32  index   triangle index in MESH, 0xFFFFFFFF on a miss
          float32 u, v    barycentric weights of the triangle's 2nd and 3rd vertex
        With --mode any, only the index is meaningful: some hit triangle, or
        0xFFFFFFFF. OUT is removed again if the run fails.
  --stats FILE.json  one JSON object: triangles, vertices, rays, hits, mode,
        rebuilds, build_ms_median (median of the engine's build times over
        the rebuilds; mean of the middle two for an even count), build_ms_min,
        build_ms_max, build_ms (all), build_call_ms_median (Scene::build wall
        time), trace_ms (trace calls only, file I/O excluded), mrays_per_s,
        nodes, leaves, max_depth, references, oversized, refs_per_triangle,
        code_bits, tree_bytes, tree_bytes_per_triangle, triangle_bytes,
        peak_build_bytes (device memory), peak_build_bytes_per_triangle,
        device, device_platform, device_is_gpu, mesh, mesh_format, load_ms.

DEVICE
  --device, else $PATHKD_DEVICE, else the first GPU, else the first CPU
  device. Forms: gpu, cpu, P:D (platform and device numbers), or a substring
  of the device name.

EXIT STATUS
  0 success; 1 an error (message on stderr: unreadable or malformed file,
  invalid mesh, OpenCL failure); 2 bad command line.
  Progress goes to stderr unless --quiet.)";

}  // namespace pathkd::trace
