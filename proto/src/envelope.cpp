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
  const Envelope* envelope = GetSizePrefixedEnvelope(message.data());
  // The verifier accepts a union whose type is set and whose table is absent (it
  // verifies a null table as valid); every reader would then dereference null.
  if (envelope->message_type() != Message::NONE && !envelope->message()) return nullptr;
  return envelope;
}

std::optional<uint64_t> peek_request_id(std::span<const uint8_t> head) {
  auto read = [&](uint64_t at, size_t bytes, uint64_t& out) {
    if (at > head.size() || bytes > head.size() - at) return false;
    out = 0;
    for (size_t i = 0; i < bytes; ++i) out |= uint64_t(head[at + i]) << (8 * i);
    return true;
  };
  uint64_t root = 0, vtable_offset = 0, vtable_size = 0, field = 0, id = 0;
  if (!read(0, 4, root) || !read(root, 4, vtable_offset)) return std::nullopt;
  // The table's first word is a signed offset back to its vtable.
  const int64_t vtable = int64_t(root) - int64_t(int32_t(uint32_t(vtable_offset)));
  if (vtable < 0 || !read(uint64_t(vtable), 2, vtable_size)) return std::nullopt;
  // Entry 0 of the vtable (after its two sizes) is request_id, field 0 of Envelope.
  if (vtable_size < 6) return 0;  // absent: the default
  if (!read(uint64_t(vtable) + 4, 2, field)) return std::nullopt;
  if (field == 0) return 0;
  if (!read(root + field, 8, id)) return std::nullopt;
  return id;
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
