# Kernel sources are real .cl files; the build embeds them into pathkd_kernels.
set(PATHKD_KERNEL_FILES
  common.h.cl        # shared types and helpers, prepended to every program
  bounds.cl          # triangle boxes and scene bounds (reduction)
  morton.cl          # grid setup and Morton keys
  radix_sort.cl      # LSD radix sort of 64-bit keys
  scan.cl            # exclusive prefix sums
  tree.cl            # split planes and parent links by path compression
  regions.cl         # node and leaf regions, home leaves
  references.cl      # leaf references for straddling triangles
  bvh.cl             # BVH boxes bottom up, 4-wide nodes
  triangle_test.cl   # the watertight ray/triangle test both traversals share
  trace_kd.cl        # kd-tree traversal, closest and any hit
  trace_bvh.cl       # BVH traversal, closest and any hit
  packet.cl          # ray packets: 8 or 16 rays per work-item, the packet triangle test
  trace_bvh_packet.cl # BVH traversal of ray packets
  trace_kd_packet.cl # kd-tree traversal of ray packets
  ray_order.cl       # incoherent batches sorted by octant and origin before tracing
  trace_instances.cl # two-level scenes: a top level over a bottom-level BVH's instances
)
set(out "${CMAKE_CURRENT_BINARY_DIR}/embedded_kernels.cpp")
list(TRANSFORM PATHKD_KERNEL_FILES PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/" OUTPUT_VARIABLE deps)
string(REPLACE ";" "\\;" files_arg "${PATHKD_KERNEL_FILES}")
add_custom_command(
  OUTPUT "${out}"
  COMMAND ${CMAKE_COMMAND} "-DOUT=${out}" "-DDIR=${CMAKE_CURRENT_SOURCE_DIR}"
          "-DFILES=${files_arg}" -P "${PROJECT_SOURCE_DIR}/cmake/EmbedKernels.cmake"
  DEPENDS ${deps} "${PROJECT_SOURCE_DIR}/cmake/EmbedKernels.cmake"
  COMMENT "Embedding OpenCL kernels")
add_library(pathkd_kernels STATIC "${out}")
# embedded_kernels.hpp is for engine/src only: nothing of it is installed.
target_include_directories(pathkd_kernels PUBLIC "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>")
set_target_properties(pathkd_kernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
