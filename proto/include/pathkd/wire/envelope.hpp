// Verified access to a received message, and the layout ties between the wire
// types and the engine's plain types (Ray, Hit, TreeStats).
#pragma once

#include <cstdint>

#include "pathkd/types.hpp"
#include "pathkd/wire/framing.hpp"
#include "pathkd/wire/pathkd_generated.h"

namespace pathkd::wire {

/// Runs the FlatBuffers verifier over a whole size-prefixed message and
/// returns its Envelope, or nullptr when any offset, length, union or string
/// is out of bounds. Nothing of a message is read before this succeeds.
const Envelope* verify_envelope(const MessageBuffer& message);

/// Hits are copied as raw 20-byte records between the engine and the wire.
static_assert(FLATBUFFERS_LITTLEENDIAN, "the wire is little-endian");
static_assert(sizeof(wire::Hit) == sizeof(pathkd::Hit));
static_assert(offsetof(pathkd::Hit, t) == 0 && offsetof(pathkd::Hit, prim) == 4 &&
              offsetof(pathkd::Hit, u) == 8 && offsetof(pathkd::Hit, v) == 12 &&
              offsetof(pathkd::Hit, mesh) == 16);
/// Floats per ray in TraceRays.rays (the engine's Ray record).
inline constexpr uint32_t kFloatsPerRay = sizeof(pathkd::Ray) / sizeof(float);
static_assert(kFloatsPerRay == 8);

/// Engine figures to the wire.
flatbuffers::Offset<TreeStats> make_tree_stats(flatbuffers::FlatBufferBuilder& fbb,
                                               const pathkd::TreeStats& stats);
/// Wire figures to the engine's struct (absent fields are zero).
pathkd::TreeStats read_tree_stats(const TreeStats* stats);

/// The pathkd::TraceMode of a wire mode, and back.
pathkd::TraceMode to_engine(TraceMode mode);
TraceMode to_wire(pathkd::TraceMode mode);

}  // namespace pathkd::wire
