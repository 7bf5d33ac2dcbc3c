// One client connection: socket reads into the frame decoder, messages to the
// RequestHandler, replies from its sink onto a write queue with one gathered
// write in flight. Every handler holds the session alive (Asio's
// shared_from_this idiom) and runs on the session's strand.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <asio.hpp>

#include "pathkd/wire/framing.hpp"
#include "reply_builder.hpp"
#include "service_context.hpp"

namespace pathkd::server {

class RequestHandler;

/// One TCP connection and its RequestHandler.
class Session : public std::enable_shared_from_this<Session> {
 public:
  /// Called once, on the strand, when the session has closed.
  using OnClosed = std::function<void(uint64_t session_id)>;

  /// `socket` must use a strand executor.
  Session(asio::ip::tcp::socket socket, uint64_t session_id, ServiceContext& context,
          OnClosed on_closed);
  ~Session();

  /// The session's strand.
  asio::any_io_executor executor() { return socket_.get_executor(); }
  void start();
  /// Closes the connection without waiting for replies (the last step of a server
  /// shutdown, for connections that did not finish); safe from any thread.
  void stop();
  /// Server shutdown, once no engine work runs: every request read and unanswered
  /// gets Error (ShuttingDown), nothing more is read, and the connection closes after
  /// its last reply is written. Safe from any thread.
  void finish();

 private:
  void read_next();
  void on_read(const std::error_code& ec, size_t n);
  void deliver(ReplyBuffer reply, MemoryBudget::Lease lease, bool close_after);
  /// Closes (lingering) when finishing and every reply is written.
  void finish_if_done();
  void write_next();
  void arm_idle_timer();
  bool may_read() const;
  /// Sends FIN, then discards input until the peer closes or a short grace
  /// ends: closing with unread input would reset the connection and could
  /// destroy the Error reply before the client reads it.
  void linger_close(const std::string& why);
  void drain_input();
  void close(const std::string& why);

  asio::ip::tcp::socket socket_;
  const uint64_t id_;
  ServiceContext& context_;
  OnClosed on_closed_;
  std::string peer_;
  wire::FrameDecoder decoder_;
  std::shared_ptr<RequestHandler> handler_;

  std::deque<ReplyBuffer> writes_;                // front ones are in flight while writing_
  std::deque<MemoryBudget::Lease> write_leases_;  // each queued reply's charge
  MemoryBudget::Lease pending_lease_;             // the message being received
  std::atomic<uint32_t> in_transit_{0};           // replies posted to deliver(), not run yet
  size_t in_flight_ = 0;                          // buffers of writes_ in the current write
  uint64_t queued_bytes_ = 0;
  uint64_t write_generation_ = 0;
  bool reading_ = false;
  bool writing_ = false;
  bool close_after_write_ = false;
  bool lingering_ = false;
  bool finishing_ = false;
  bool closed_ = false;
  std::chrono::steady_clock::time_point last_input_;
  asio::steady_timer idle_timer_;
  asio::steady_timer write_timer_;
  std::vector<uint8_t> discard_;
  std::string linger_reason_;
};

}  // namespace pathkd::server
