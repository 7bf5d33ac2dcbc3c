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

flatbuffers::DetachedBuffer finish_envelope(flatbuffers::FlatBufferBuilder& fbb,
                                            uint64_t request_id, Message type,
                                            flatbuffers::Offset<void> message) {
  auto envelope = CreateEnvelope(fbb, request_id, type, message);
  FinishSizePrefixedEnvelopeBuffer(fbb, envelope);
  return fbb.Release();
}

pathkd::TraceMode to_engine(TraceMode mode) {
  return mode == TraceMode::Any ? pathkd::TraceMode::kAny : pathkd::TraceMode::kClosest;
}

TraceMode to_wire(pathkd::TraceMode mode) {
  return mode == pathkd::TraceMode::kAny ? TraceMode::Any : TraceMode::Closest;
}

}  // namespace pathkd::wire
