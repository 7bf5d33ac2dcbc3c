// Verified access to a received message, the one way to finish a message, and
// the ties between the wire types and the engine's plain types (Ray, Hit,
// TraceMode, ErrorCode). The field-by-field conversions are in values.hpp.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "pathkd/types.hpp"
#include "pathkd/wire/framing.hpp"
#include "pathkd/wire/pathkd_generated.h"

namespace pathkd::wire {

/// Runs the FlatBuffers verifier over a whole size-prefixed message and
/// returns its Envelope, or nullptr when any offset, length, union or string
/// is out of bounds, or when the union names a type without its table (which
/// the FlatBuffers verifier lets through). Nothing of a message is read before
/// this succeeds; after it, message_as_<T>() of the named type is never null.
const Envelope* verify_envelope(const MessageBuffer& message);

/// The request_id of an Envelope read from the first bytes of its body (after the length
/// prefix) without the rest of the buffer: for a body that was dropped unread (too large
/// for the memory budget), so that its refusal still names the request. Every offset is
/// bounds-checked against `head`; nullopt when the id is not within it. Not a verifier:
/// use it only to address an Error reply.
std::optional<uint64_t> peek_request_id(std::span<const uint8_t> head);

/// Wraps `message` (of union type `type`) in an Envelope carrying `request_id` and
/// finishes the buffer size-prefixed: exactly the bytes to write to the socket.
/// Requests and replies alike.
flatbuffers::DetachedBuffer finish_envelope(flatbuffers::FlatBufferBuilder& fbb,
                                            uint64_t request_id, Message type,
                                            flatbuffers::Offset<void> message);

/// Hits are copied as raw 20-byte records between the engine and the wire.
static_assert(FLATBUFFERS_LITTLEENDIAN, "the wire is little-endian");
static_assert(sizeof(wire::Hit) == sizeof(pathkd::Hit));
static_assert(offsetof(pathkd::Hit, t) == 0 && offsetof(pathkd::Hit, prim) == 4 &&
              offsetof(pathkd::Hit, u) == 8 && offsetof(pathkd::Hit, v) == 12 &&
              offsetof(pathkd::Hit, mesh) == 16);
/// Floats per ray in TraceRays.rays (the engine's Ray record).
inline constexpr uint32_t kFloatsPerRay = sizeof(pathkd::Ray) / sizeof(float);
static_assert(kFloatsPerRay == 8);

/// The pathkd::TraceMode of a wire mode, and back.
pathkd::TraceMode to_engine(TraceMode mode);
TraceMode to_wire(pathkd::TraceMode mode);

/// The pathkd::Motion of a wire motion (one the caller checked is at most Motion::MAX), and
/// back. The schema gives the engine's numbers, pinned below.
constexpr pathkd::Motion to_engine(Motion motion) { return pathkd::Motion(uint8_t(motion)); }
constexpr Motion to_wire(pathkd::Motion motion) { return Motion(uint8_t(motion)); }
static_assert(to_engine(Motion::Deforming) == pathkd::Motion::kDeforming &&
                  to_engine(Motion::Rigid) == pathkd::Motion::kRigid &&
                  to_engine(Motion::Static) == pathkd::Motion::kStatic &&
                  Motion::MAX == Motion::Static,
              "the wire promises the engine's motions (proto/pathkd.fbs, Motion)");

/// The wire code of an engine error. The schema gives the engine's codes their
/// numbers (1..6); a new engine code fails the build here (-Wswitch), a renumbered
/// one at the static_assert below.
constexpr ErrorCode to_wire(pathkd::ErrorCode code) {
  switch (code) {
    case pathkd::ErrorCode::kInvalidArgument:
      return ErrorCode::InvalidArgument;
    case pathkd::ErrorCode::kLimitExceeded:
      return ErrorCode::LimitExceeded;
    case pathkd::ErrorCode::kDeviceError:
      return ErrorCode::DeviceError;
    case pathkd::ErrorCode::kNotFound:
      return ErrorCode::NotFound;
    case pathkd::ErrorCode::kIoError:
      return ErrorCode::IoError;
    case pathkd::ErrorCode::kParseError:
      return ErrorCode::ParseError;
  }
  return ErrorCode::DeviceError;  // not an engine code: only a corrupted value gets here
}
/// Whether engine code n is wire code n for 1..6, as the schema promises.
constexpr bool engine_codes_keep_their_numbers() {
  for (uint32_t n = 1; n <= 6; ++n) {
    if (uint32_t(to_wire(pathkd::ErrorCode(n))) != n) return false;
  }
  return true;
}
static_assert(engine_codes_keep_their_numbers(),
              "the wire promises the engine's numbers (proto/pathkd.fbs, ErrorCode)");

}  // namespace pathkd::wire
