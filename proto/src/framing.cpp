#include "pathkd/wire/framing.hpp"

#include <algorithm>
#include <cstring>
#include <new>
#include <stdexcept>
#include <utility>

#include "pathkd/wire/buffer_pool.hpp"

namespace pathkd::wire {

MessageBuffer::MessageBuffer(size_t size)
    : data_(BufferPool::shared().acquire(size)), size_(size) {}

MessageBuffer::~MessageBuffer() { BufferPool::shared().release(data_); }

MessageBuffer::MessageBuffer(MessageBuffer&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)), size_(std::exchange(other.size_, 0)) {}

MessageBuffer& MessageBuffer::operator=(MessageBuffer&& other) noexcept {
  if (this != &other) {
    BufferPool::shared().release(data_);
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
  }
  return *this;
}

std::span<const uint8_t> MessageBuffer::body() const {
  if (size_ < kPrefixBytes) return {};
  return {data_ + kPrefixBytes, size_ - kPrefixBytes};
}

uint32_t read_prefix(const uint8_t* bytes) {
  return uint32_t(bytes[0]) | uint32_t(bytes[1]) << 8 | uint32_t(bytes[2]) << 16 |
         uint32_t(bytes[3]) << 24;
}

void write_prefix(uint8_t* bytes, uint32_t length) {
  for (int i = 0; i < 4; ++i) bytes[i] = uint8_t(length >> (8 * i));
}

FrameDecoder::FrameDecoder(uint32_t max_message_bytes)
    : max_message_bytes_(std::min(max_message_bytes, kMaxMessageBytesCeiling)) {}

namespace {
constexpr size_t kScratchBytes = 64 * 1024;
}  // namespace

std::span<uint8_t> FrameDecoder::next_buffer() {
  if (error_ != PrefixError::kNone) return {};
  if (complete_) throw std::logic_error("FrameDecoder: take_message() first");
  if (!in_body_) return {prefix_ + prefix_filled_, kPrefixBytes - prefix_filled_};
  if (skipping_) {
    const size_t head = std::min<size_t>(skip_length_, kSkipHeadBytes);
    if (body_filled_ < head) return {skip_head_.data() + body_filled_, head - body_filled_};
    return {scratch_.data(), std::min(scratch_.size(), size_t(skip_length_) - body_filled_)};
  }
  return {message_.data() + kPrefixBytes + body_filled_,
          message_.size() - kPrefixBytes - body_filled_};
}

std::span<const uint8_t> FrameDecoder::skipped_head() const {
  return {skip_head_.data(), std::min<size_t>(skip_length_, kSkipHeadBytes)};
}

FrameDecoder::Status FrameDecoder::commit(size_t n) {
  if (error_ != PrefixError::kNone) return Status::kBadPrefix;
  if (!in_body_) {
    prefix_filled_ += n;
    if (prefix_filled_ < kPrefixBytes) return Status::kNeedMore;
    const uint32_t length = read_prefix(prefix_);
    // Checked before allocating: the prefix alone must not cost memory.
    if (length < kMinMessageBytes || length > max_message_bytes_) {
      error_ = length < kMinMessageBytes ? PrefixError::kTooSmall : PrefixError::kTooLarge;
      refused_length_ = length;
      return Status::kBadPrefix;
    }
    prefix_filled_ = 0;
    body_filled_ = 0;
    in_body_ = true;
    skipping_ = false;
    skip_reason_ = SkipReason::kNone;
    if (admission_ && !admission_(length)) {
      skip_reason_ = SkipReason::kRefused;
    } else {
      try {
        message_ = MessageBuffer(kPrefixBytes + size_t(length));
        std::memcpy(message_.data(), prefix_, kPrefixBytes);
        return Status::kNeedMore;
      } catch (const std::bad_alloc&) {
        skip_reason_ = SkipReason::kOutOfMemory;
      }
    }
    // Dropped: read into scratch and discarded, so the stream stays in sync.
    skipping_ = true;
    skip_length_ = length;
    if (scratch_.empty()) scratch_.resize(kScratchBytes);
    return Status::kNeedMore;
  }
  body_filled_ += n;
  if (skipping_) {
    if (body_filled_ < skip_length_) return Status::kNeedMore;
    in_body_ = false;
    skipping_ = false;
    return Status::kSkipped;
  }
  if (body_filled_ + kPrefixBytes < message_.size()) return Status::kNeedMore;
  in_body_ = false;
  complete_ = true;
  return Status::kMessage;
}

MessageBuffer FrameDecoder::take_message() {
  if (!complete_) throw std::logic_error("FrameDecoder: no complete message");
  complete_ = false;
  return std::move(message_);
}

bool FrameDecoder::feed(std::span<const uint8_t> bytes, std::vector<MessageBuffer>& out) {
  while (!bytes.empty()) {
    std::span<uint8_t> dst = next_buffer();
    if (dst.empty()) return false;
    const size_t n = std::min(dst.size(), bytes.size());
    std::memcpy(dst.data(), bytes.data(), n);
    bytes = bytes.subspan(n);
    switch (commit(n)) {
      case Status::kBadPrefix:
        return false;
      case Status::kMessage:
        out.push_back(take_message());
        break;
      case Status::kNeedMore:
      case Status::kSkipped:
        break;
    }
  }
  return error_ == PrefixError::kNone;
}

}  // namespace pathkd::wire
