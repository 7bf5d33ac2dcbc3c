#include "pathkd/wire/values.hpp"

#include <cstddef>
#include <type_traits>
#include <vector>

namespace pathkd::wire {

namespace {

// Pins. Each conversion below names every field of a struct and of its table.
// FieldCount counts an aggregate's fields (an array's elements one by one), and
// the signature of flatc's Create function lists the table's fields in schema
// order, so adding, removing or retyping a field on either side stops the build
// here, where the conversions must follow.
struct AnyField {
  template <class T>
  operator T() const;  // NOLINT(google-explicit-constructor): converts to any field
};
template <class T, class... Fields>
constexpr size_t field_count() {
  if constexpr (requires { T{Fields{}..., AnyField{}}; }) {
    return field_count<T, Fields..., AnyField>();
  } else {
    return sizeof...(Fields);
  }
}

using Builder = flatbuffers::FlatBufferBuilder;

static_assert(field_count<ServiceLimits>() == 8);
static_assert(
    std::is_same_v<decltype(&CreateLimits),
                   flatbuffers::Offset<Limits> (*)(Builder&, uint64_t, uint32_t, uint32_t, uint32_t,
                                                   uint32_t, uint32_t, uint64_t, uint32_t)>);

static_assert(field_count<StatsSnapshot>() == 14);
static_assert(
    std::is_same_v<decltype(&CreateStatsReply),
                   flatbuffers::Offset<StatsReply> (*)(
                       Builder&, double, uint64_t, uint64_t, uint64_t, uint64_t, double, double,
                       uint64_t, double, double,
                       flatbuffers::Offset<flatbuffers::Vector<flatbuffers::Offset<ErrorCount>>>,
                       uint64_t, uint64_t, uint64_t)>);

// pathkd::TreeStats belongs to the engine (pathkd/types.hpp): 15 fields, code_bits
// counted as its 3 elements.
static_assert(field_count<pathkd::TreeStats>() == 17);
static_assert(
    std::is_same_v<decltype(&CreateTreeStats),
                   flatbuffers::Offset<TreeStats> (*)(
                       Builder&, uint32_t, uint32_t, uint32_t, uint32_t, uint64_t, uint32_t,
                       flatbuffers::Offset<flatbuffers::Vector<uint32_t>>, uint64_t, uint64_t,
                       uint64_t, double, Structure, bool, uint32_t, uint32_t)>);
static_assert(uint8_t(Structure::Kd) == uint8_t(pathkd::Structure::kKd) &&
              uint8_t(Structure::Bvh) == uint8_t(pathkd::Structure::kBvh));

}  // namespace

flatbuffers::Offset<Limits> make_limits(flatbuffers::FlatBufferBuilder& fbb,
                                        const ServiceLimits& l) {
  return CreateLimits(fbb, l.max_message_bytes, l.max_rays_per_batch, l.max_triangles_per_scene,
                      l.max_meshes_per_scene, l.max_scenes_per_connection, l.max_pipelined_requests,
                      l.max_memory_bytes, l.max_instances_per_scene);
}

ServiceLimits read_limits(const Limits* w) {
  if (!w) return {0, 0, 0, 0, 0, 0, 0, 0};
  // The server never sends more than kMaxMessageBytesCeiling, which fits.
  return {uint32_t(w->max_message_bytes()),
          w->max_rays_per_batch(),
          w->max_triangles_per_scene(),
          w->max_meshes_per_scene(),
          w->max_scenes_per_connection(),
          w->max_pipelined_requests(),
          w->max_memory_bytes(),
          w->max_instances_per_scene()};
}

flatbuffers::Offset<StatsReply> make_stats_reply(flatbuffers::FlatBufferBuilder& fbb,
                                                 const StatsSnapshot& s) {
  std::vector<flatbuffers::Offset<ErrorCount>> errors;
  for (const auto& [code, count] : s.errors) {
    errors.push_back(CreateErrorCount(fbb, ErrorCode(code), count));
  }
  return CreateStatsReply(
      fbb, s.uptime_s, s.connections_accepted, s.connections_open, s.scenes_open, s.frames_built,
      s.build_ms_p50, s.build_ms_p99, s.rays_traced, s.trace_ms_total, s.rays_per_second,
      fbb.CreateVector(errors), s.frames_over_budget, s.memory_bytes_in_use, s.memory_budget_bytes);
}

StatsSnapshot read_stats_reply(const StatsReply& m) {
  StatsSnapshot s;
  s.uptime_s = m.uptime_s();
  s.connections_accepted = m.connections_accepted();
  s.connections_open = m.connections_open();
  s.scenes_open = m.scenes_open();
  s.frames_built = m.frames_built();
  s.frames_over_budget = m.frames_over_budget();
  s.build_ms_p50 = m.build_ms_p50();
  s.build_ms_p99 = m.build_ms_p99();
  s.rays_traced = m.rays_traced();
  s.trace_ms_total = m.trace_ms_total();
  s.rays_per_second = m.rays_per_second();
  s.memory_bytes_in_use = m.memory_bytes_in_use();
  s.memory_budget_bytes = m.memory_budget_bytes();
  if (const auto* errors = m.errors()) {
    for (const ErrorCount* e : *errors) s.errors[uint32_t(e->code())] = e->count();
  }
  return s;
}

flatbuffers::Offset<TreeStats> make_tree_stats(flatbuffers::FlatBufferBuilder& fbb,
                                               const pathkd::TreeStats& s) {
  auto bits = fbb.CreateVector(s.code_bits, 3);
  return CreateTreeStats(fbb, s.triangles, s.nodes, s.leaves, s.max_depth, s.references,
                         s.oversized, bits, s.tree_bytes, s.triangle_bytes, s.peak_build_bytes,
                         s.build_ms, Structure(s.structure), s.refitted, s.rebuilt_triangles,
                         s.instances);
}

pathkd::TreeStats read_tree_stats(const TreeStats* w) {
  pathkd::TreeStats s;
  if (!w) return s;
  s.triangles = w->triangles();
  s.nodes = w->nodes();
  s.leaves = w->leaves();
  s.max_depth = w->max_depth();
  s.references = w->references();
  s.oversized = w->oversized();
  if (const auto* bits = w->code_bits()) {
    for (uint32_t i = 0; i < 3 && i < bits->size(); ++i) s.code_bits[i] = bits->Get(i);
  }
  s.tree_bytes = w->tree_bytes();
  s.triangle_bytes = w->triangle_bytes();
  s.peak_build_bytes = w->peak_build_bytes();
  s.build_ms = w->build_ms();
  s.structure = w->structure() == Structure::Bvh ? pathkd::Structure::kBvh : pathkd::Structure::kKd;
  s.refitted = w->refitted();
  s.rebuilt_triangles = w->rebuilt_triangles();
  s.instances = w->instances();
  return s;
}

}  // namespace pathkd::wire
