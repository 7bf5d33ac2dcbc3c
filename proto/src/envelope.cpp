#include "pathkd/wire/envelope.hpp"

namespace pathkd::wire {

namespace {
// Depth: Envelope > CreateScene > Mesh > vector is the deepest legitimate
// nesting; the table budget bounds a message of many tiny meshes.
constexpr flatbuffers::uoffset_t kMaxDepth = 16;
constexpr flatbuffers::uoffset_t kMaxTables = 1u << 22;
}  // namespace

const Envelope* verify_envelope(const MessageBuffer& message) {
  if (message.size() < kPrefixBytes + kMinMessageBytes) return nullptr;
  flatbuffers::Verifier verifier(message.data(), message.size(), kMaxDepth, kMaxTables);
  if (!VerifySizePrefixedEnvelopeBuffer(verifier)) return nullptr;
  return GetSizePrefixedEnvelope(message.data());
}

flatbuffers::Offset<TreeStats> make_tree_stats(flatbuffers::FlatBufferBuilder& fbb,
                                               const pathkd::TreeStats& s) {
  auto bits = fbb.CreateVector(s.code_bits, 3);
  return CreateTreeStats(fbb, s.triangles, s.nodes, s.leaves, s.max_depth, s.references,
                         s.oversized, bits, s.tree_bytes, s.triangle_bytes, s.peak_build_bytes,
                         s.build_ms);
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
  return s;
}

pathkd::TraceMode to_engine(TraceMode mode) {
  return mode == TraceMode::Any ? pathkd::TraceMode::kAny : pathkd::TraceMode::kClosest;
}

TraceMode to_wire(pathkd::TraceMode mode) {
  return mode == pathkd::TraceMode::kAny ? TraceMode::Any : TraceMode::Closest;
}

}  // namespace pathkd::wire
