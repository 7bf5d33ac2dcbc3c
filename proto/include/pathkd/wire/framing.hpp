// Length-prefix framing of the pathkd wire protocol.
//
// A message on the socket is a FlatBuffers size-prefixed buffer: a 4-byte
// little-endian length N, then N bytes holding the Envelope. The decoder checks
// N against the limit before allocating anything, so a hostile prefix costs
// nothing. Socket code and tests drive the same decoder: sockets fill
// next_buffer() in place (no copy), tests and the client feed() byte chunks.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace pathkd::wire {

/// The protocol version Hello must carry.
inline constexpr uint32_t kProtocolVersion = 1;
/// Bytes of the length prefix.
inline constexpr size_t kPrefixBytes = 4;
/// Smallest body that can hold a FlatBuffers root offset and file identifier.
inline constexpr uint32_t kMinMessageBytes = 8;
/// Default largest body accepted, in bytes.
inline constexpr uint32_t kDefaultMaxMessageBytes = 256u << 20;
/// Largest body FlatBuffers itself can address (its verifier refuses more).
inline constexpr uint32_t kMaxMessageBytesCeiling = 0x7FFFFFFFu;

/// One received message: the 4-byte prefix followed by the body, exactly the
/// size-prefixed FlatBuffer as sent. Uninitialized on allocation (a 32 MB ray
/// batch is not zero-filled first) and drawn from BufferPool; the storage is
/// 16-byte aligned, so the FlatBuffers alignment of the size-prefixed buffer holds.
class MessageBuffer {
 public:
  MessageBuffer() = default;
  explicit MessageBuffer(size_t size);
  ~MessageBuffer();
  MessageBuffer(MessageBuffer&& other) noexcept;
  MessageBuffer& operator=(MessageBuffer&& other) noexcept;
  MessageBuffer(const MessageBuffer&) = delete;
  MessageBuffer& operator=(const MessageBuffer&) = delete;

  uint8_t* data() { return data_; }
  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }
  /// The body after the prefix.
  std::span<const uint8_t> body() const;
  std::span<const uint8_t> bytes() const { return {data_, size_}; }

 private:
  uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

/// Why a length prefix was refused.
enum class PrefixError { kNone, kTooSmall, kTooLarge };

/// Reads a little-endian length prefix.
uint32_t read_prefix(const uint8_t* bytes);
/// Writes a little-endian length prefix.
void write_prefix(uint8_t* bytes, uint32_t length);

/// Why a well-framed body was read and dropped instead of kept.
enum class SkipReason { kNone, kRefused, kOutOfMemory };

/// Incremental decoder of length-prefixed messages.
class FrameDecoder {
 public:
  /// Outcome of commit(). kSkipped: a body was read and dropped (see skip_reason());
  /// the stream stays in sync.
  enum class Status { kNeedMore, kMessage, kBadPrefix, kSkipped };
  /// Asked with a valid body length before the body is allocated; false drops the body
  /// (it is read into a small scratch buffer and discarded, SkipReason::kRefused).
  using Admission = std::function<bool(uint32_t length)>;
  /// Bytes of a dropped body kept for skipped_head().
  static constexpr size_t kSkipHeadBytes = 256;

  explicit FrameDecoder(uint32_t max_message_bytes = kDefaultMaxMessageBytes);

  /// Sets the admission check (none: every valid length is allocated).
  void set_admission(Admission admission) { admission_ = std::move(admission); }

  /// Where the next bytes go; empty after a bad prefix.
  std::span<uint8_t> next_buffer();
  /// Marks the first n bytes of next_buffer() as filled. kMessage: a message
  /// is complete, take it with take_message() before the next commit.
  Status commit(size_t n);
  /// The completed message; the decoder then waits for the next prefix.
  MessageBuffer take_message();

  /// Copies bytes in, appending every completed message to out (dropped bodies are
  /// left out). Returns false once a prefix was refused (the stream cannot be
  /// resynchronized).
  bool feed(std::span<const uint8_t> bytes, std::vector<MessageBuffer>& out);

  PrefixError error() const { return error_; }
  /// The refused length, after a bad prefix.
  uint32_t refused_length() const { return refused_length_; }
  uint32_t max_message_bytes() const { return max_message_bytes_; }
  /// After kSkipped: why the body was dropped, its length, and its first bytes
  /// (at most kSkipHeadBytes: enough for peek_request_id in envelope.hpp).
  SkipReason skip_reason() const { return skip_reason_; }
  uint32_t skipped_length() const { return skip_length_; }
  std::span<const uint8_t> skipped_head() const;

 private:
  uint32_t max_message_bytes_;
  Admission admission_;
  uint8_t prefix_[kPrefixBytes] = {};
  size_t prefix_filled_ = 0;
  MessageBuffer message_;
  size_t body_filled_ = 0;
  bool in_body_ = false;
  bool complete_ = false;
  PrefixError error_ = PrefixError::kNone;
  uint32_t refused_length_ = 0;
  // A body being dropped: skip_length_ bytes, the first ones kept in skip_head_.
  bool skipping_ = false;
  SkipReason skip_reason_ = SkipReason::kNone;
  uint32_t skip_length_ = 0;
  std::array<uint8_t, kSkipHeadBytes> skip_head_{};
  std::vector<uint8_t> scratch_;
};

}  // namespace pathkd::wire
