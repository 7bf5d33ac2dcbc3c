// The length-prefix decoder and the verifier, without a server.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "pathkd/client/requests.hpp"
#include "pathkd/wire/buffer_pool.hpp"
#include "pathkd/wire/envelope.hpp"
#include "pathkd/wire/framing.hpp"

namespace pathkd::wire {
namespace {

std::vector<uint8_t> frame_of(std::span<const uint8_t> body) {
  std::vector<uint8_t> bytes(kPrefixBytes + body.size());
  write_prefix(bytes.data(), uint32_t(body.size()));
  std::memcpy(bytes.data() + kPrefixBytes, body.data(), body.size());
  return bytes;
}

std::vector<uint8_t> hello_bytes(uint64_t id) {
  auto request = client::encode_hello(id, "framing-test");
  return {request.data(), request.data() + request.size()};
}

TEST(Framing, PrefixIsLittleEndian) {
  uint8_t b[4];
  write_prefix(b, 0x01020304u);
  EXPECT_EQ(b[0], 4);
  EXPECT_EQ(b[3], 1);
  EXPECT_EQ(read_prefix(b), 0x01020304u);
}

TEST(Framing, SizePrefixedFlatBufferIsOneFrame) {
  // The encoders' output is the frame itself: prefix = bytes after it.
  const auto bytes = hello_bytes(7);
  EXPECT_EQ(read_prefix(bytes.data()), bytes.size() - kPrefixBytes);
}

TEST(Framing, DecodesWholeMessage) {
  FrameDecoder decoder;
  std::vector<MessageBuffer> out;
  const auto bytes = hello_bytes(1);
  ASSERT_TRUE(decoder.feed(bytes, out));
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].size(), bytes.size());
  EXPECT_EQ(0, std::memcmp(out[0].data(), bytes.data(), bytes.size()));
  const Envelope* e = verify_envelope(out[0]);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->request_id(), 1u);
  EXPECT_EQ(e->message_type(), Message::Hello);
}

TEST(Framing, DecodesOneByteAtATime) {
  FrameDecoder decoder;
  std::vector<MessageBuffer> out;
  auto bytes = hello_bytes(1);
  const auto second = hello_bytes(2);
  bytes.insert(bytes.end(), second.begin(), second.end());
  for (uint8_t b : bytes) ASSERT_TRUE(decoder.feed({&b, 1}, out));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(verify_envelope(out[1])->request_id(), 2u);
}

TEST(Framing, DecodesManyInOneChunk) {
  FrameDecoder decoder;
  std::vector<MessageBuffer> out;
  std::vector<uint8_t> bytes;
  for (uint64_t id = 1; id <= 50; ++id) {
    const auto one = hello_bytes(id);
    bytes.insert(bytes.end(), one.begin(), one.end());
  }
  ASSERT_TRUE(decoder.feed(bytes, out));
  ASSERT_EQ(out.size(), 50u);
  for (uint64_t id = 1; id <= 50; ++id) EXPECT_EQ(verify_envelope(out[id - 1])->request_id(), id);
}

TEST(Framing, RefusesPrefixBelowMinimum) {
  FrameDecoder decoder;
  std::vector<MessageBuffer> out;
  const std::vector<uint8_t> body(3, 0);
  EXPECT_FALSE(decoder.feed(frame_of(body), out));
  EXPECT_EQ(decoder.error(), PrefixError::kTooSmall);
  EXPECT_EQ(decoder.refused_length(), 3u);
  EXPECT_TRUE(out.empty());
}

TEST(Framing, RefusesOversizePrefixBeforeAllocating) {
  FrameDecoder decoder(1000);
  uint8_t prefix[4];
  write_prefix(prefix, 0xFFFFFFF0u);
  std::vector<MessageBuffer> out;
  EXPECT_FALSE(decoder.feed(prefix, out));
  EXPECT_EQ(decoder.error(), PrefixError::kTooLarge);
  EXPECT_EQ(decoder.refused_length(), 0xFFFFFFF0u);
  // Nothing more is read from a stream that lost its framing.
  EXPECT_TRUE(decoder.next_buffer().empty());
}

TEST(Framing, AcceptsExactlyTheMaximum) {
  FrameDecoder decoder(64);
  std::vector<MessageBuffer> out;
  const std::vector<uint8_t> body(64, 0xAB);
  EXPECT_TRUE(decoder.feed(frame_of(body), out));
  ASSERT_EQ(out.size(), 1u);
  FrameDecoder strict(63);
  out.clear();
  EXPECT_FALSE(strict.feed(frame_of(body), out));
  EXPECT_EQ(strict.error(), PrefixError::kTooLarge);
}

TEST(Framing, GatheredTraceIsTheSameMessage) {
  std::vector<Ray> rays(1000);
  for (size_t i = 0; i < rays.size(); ++i) rays[i] = Ray{{float(i), 1, 2}, 0, {0, 0, -1}, 1e9f};
  const auto plain = client::encode_trace(42, 7, rays, pathkd::TraceMode::kAny, 3);
  auto gathered = client::encode_trace_gathered(42, 7, rays, pathkd::TraceMode::kAny, 3);
  ASSERT_EQ(plain.size(), gathered.buffer.size());
  ASSERT_LE(gathered.rays_offset + rays.size() * sizeof(Ray), gathered.buffer.size());
  std::memcpy(gathered.buffer.data() + gathered.rays_offset, rays.data(),
              rays.size() * sizeof(Ray));
  EXPECT_EQ(0, std::memcmp(plain.data(), gathered.buffer.data(), plain.size()));
}

TEST(BufferPool, ReusesLargeBuffersOnly) {
  BufferPool& pool = BufferPool::shared();
  uint8_t* big = pool.acquire(3u << 20);
  pool.release(big);
  uint8_t* again = pool.acquire(3u << 20);
  EXPECT_EQ(again, big);  // the mapped pages come back
  uint8_t* other = pool.acquire(3u << 20);
  EXPECT_NE(other, again);  // lent out, not shared
  pool.release(other);
  pool.release(again);
  // A much smaller request does not take a buffer twice its size.
  uint8_t* small = pool.acquire(1u << 20);
  EXPECT_NE(small, big);
  pool.release(small);
  MessageBuffer m(5u << 20);
  m.data()[(5u << 20) - 1] = 1;
  MessageBuffer moved = std::move(m);
  EXPECT_EQ(m.data(), nullptr);
  EXPECT_EQ(moved.size(), 5u << 20);
}

TEST(Verifier, RefusesGarbageAndTruncation) {
  std::vector<uint8_t> garbage(100);
  std::mt19937 rng(1);
  for (auto& b : garbage) b = uint8_t(rng());
  FrameDecoder decoder;
  std::vector<MessageBuffer> out;
  ASSERT_TRUE(decoder.feed(frame_of(garbage), out));
  EXPECT_EQ(verify_envelope(out[0]), nullptr);

  // A valid message cut short, re-framed with its new length.
  const auto bytes = hello_bytes(3);
  std::vector<uint8_t> cut(bytes.begin() + kPrefixBytes, bytes.end() - 8);
  out.clear();
  ASSERT_TRUE(decoder.feed(frame_of(cut), out));
  EXPECT_EQ(verify_envelope(out[0]), nullptr);
}

TEST(Verifier, RefusesWrongFileIdentifier) {
  auto bytes = hello_bytes(3);
  bytes[kPrefixBytes + 4] = 'X';  // "PKD1" follows the root offset
  FrameDecoder decoder;
  std::vector<MessageBuffer> out;
  ASSERT_TRUE(decoder.feed(bytes, out));
  EXPECT_EQ(verify_envelope(out[0]), nullptr);
}

TEST(Verifier, PlainBufferBehindAHandWrittenPrefixIsRefused) {
  // The protocol is FlatBuffers' size-prefixed buffer; a plain buffer with
  // its own prefix puts 8-byte fields off their alignment (proto/README.md, Framing).
  flatbuffers::FlatBufferBuilder fbb;
  auto msg = CreateHelloDirect(fbb, kProtocolVersion, "plain");
  FinishEnvelopeBuffer(fbb, CreateEnvelope(fbb, 5, Message::Hello, msg.Union()));
  FrameDecoder decoder;
  std::vector<MessageBuffer> out;
  ASSERT_TRUE(decoder.feed(frame_of({fbb.GetBufferPointer(), fbb.GetSize()}), out));
  EXPECT_EQ(verify_envelope(out[0]), nullptr);
}

TEST(Verifier, SurvivesRandomByteFlips) {
  // Seeded mutations of a real request: the verifier either refuses them or
  // every field it vouched for is readable.
  std::vector<Ray> rays(4, Ray{{0, 0, 0}, 0, {0, 0, 1}, 10});
  auto request = client::encode_trace(9, 1, rays);
  const std::vector<uint8_t> base(request.data(), request.data() + request.size());
  const uint32_t seed = 12345;
  std::mt19937 rng(seed);
  int accepted = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    auto bytes = base;
    for (int k = 0; k < 3; ++k) {
      bytes[kPrefixBytes + rng() % (bytes.size() - kPrefixBytes)] ^= uint8_t(1u << (rng() % 8));
    }
    FrameDecoder decoder;
    std::vector<MessageBuffer> out;
    ASSERT_TRUE(decoder.feed(bytes, out)) << "seed " << seed << " trial " << trial;
    if (const Envelope* e = verify_envelope(out[0])) {
      ++accepted;
      if (const auto* t = e->message_as_TraceRays()) {
        if (t->rays()) {
          volatile float sum = 0;
          for (float f : *t->rays()) sum = sum + f;
        }
      }
    }
  }
  EXPECT_LT(accepted, 3000);  // most flips land in offsets and are caught
}

}  // namespace
}  // namespace pathkd::wire
