#include "session.hpp"

#include <chrono>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "request_handler.hpp"

namespace pathkd::server {

namespace {

constexpr size_t kMaxBuffersPerWrite = 64;
constexpr auto kLingerGrace = std::chrono::seconds(2);

std::chrono::steady_clock::duration seconds(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

}  // namespace

Session::Session(asio::ip::tcp::socket socket, uint64_t session_id, ServiceContext& context,
                 OnClosed on_closed)
    : socket_(std::move(socket)),
      id_(session_id),
      context_(context),
      on_closed_(std::move(on_closed)),
      decoder_(context.config.limits.max_message_bytes),
      idle_timer_(socket_.get_executor()),
      write_timer_(socket_.get_executor()) {
  std::error_code ec;
  const auto remote = socket_.remote_endpoint(ec);
  peer_ =
      ec ? fmt::format("connection {}", id_)
         : fmt::format("connection {} ({}:{})", id_, remote.address().to_string(), remote.port());
}

Session::~Session() = default;

void Session::start() {
  std::error_code ec;
  // Small replies must not wait for Nagle's timer: latency is a target.
  socket_.set_option(asio::ip::tcp::no_delay(true), ec);
  std::weak_ptr<Session> weak = weak_from_this();
  handler_ = std::make_shared<RequestHandler>(
      context_, peer_, [weak](ReplyBuffer reply, bool close_after) {
        if (auto self = weak.lock()) {
          // Charged here, before the handler returns its own charge of the reply.
          MemoryBudget::Lease lease = self->context_.budget.force_reserve(reply.size());
          self->in_transit_.fetch_add(1, std::memory_order_relaxed);
          asio::post(
              self->socket_.get_executor(),
              [self, reply = std::move(reply), lease = std::move(lease), close_after]() mutable {
                self->deliver(std::move(reply), std::move(lease), close_after);
              });
        }
      });
  // A body is charged to the memory budget before it is allocated; one that does
  // not fit is read and dropped, and its request refused (LimitExceeded).
  decoder_.set_admission([this](uint32_t length) {
    auto lease = context_.budget.try_reserve(uint64_t(length) + wire::kPrefixBytes);
    if (!lease) return false;
    pending_lease_ = std::move(*lease);
    return true;
  });
  context_.stats.connection_opened();
  spdlog::info("{}: accepted", peer_);
  last_input_ = std::chrono::steady_clock::now();
  arm_idle_timer();
  read_next();
}

void Session::stop() {
  asio::post(socket_.get_executor(),
             [self = shared_from_this()] { self->close("server shutting down"); });
}

void Session::finish() {
  asio::post(socket_.get_executor(), [self = shared_from_this()] {
    if (self->closed_ || !self->handler_) return;
    self->finishing_ = true;
    // Its ShuttingDown replies are posted to this strand, so they run before the
    // writes below find the queue empty.
    self->handler_->refuse_pending();
    asio::post(self->socket_.get_executor(), [self] { self->finish_if_done(); });
  });
}

void Session::finish_if_done() {
  if (!finishing_ || closed_ || lingering_ || writing_ || !writes_.empty()) return;
  // Replies the handler has passed on may still be on their way to deliver().
  if (handler_->unanswered() != 0 || in_transit_.load(std::memory_order_relaxed) != 0) return;
  linger_close("server shutting down");
}

bool Session::may_read() const {
  return !closed_ && !lingering_ && !finishing_ && !close_after_write_ && !handler_->closing() &&
         handler_->unanswered() < context_.config.limits.max_pipelined_requests &&
         queued_bytes_ < context_.config.max_queued_reply_bytes;
}

void Session::read_next() {
  if (reading_ || !may_read()) return;
  const std::span<uint8_t> buffer = decoder_.next_buffer();
  reading_ = true;
  // read_some, not read: every chunk counts as activity for the idle timer,
  // so a large message arriving slowly is not mistaken for silence.
  socket_.async_read_some(
      asio::buffer(buffer.data(), buffer.size()),
      [self = shared_from_this()](const std::error_code& ec, size_t n) { self->on_read(ec, n); });
}

void Session::on_read(const std::error_code& ec, size_t n) {
  reading_ = false;
  if (closed_) return;
  if (lingering_) {
    // The read was in flight when the connection began to close: its bytes are
    // discarded like everything after them.
    if (ec) {
      close(linger_reason_);
    } else {
      drain_input();
    }
    return;
  }
  if (ec) {
    close(ec == asio::error::eof ? "closed by peer" : ec.message());
    return;
  }
  last_input_ = std::chrono::steady_clock::now();
  switch (decoder_.commit(n)) {
    case wire::FrameDecoder::Status::kNeedMore:
      break;
    case wire::FrameDecoder::Status::kMessage:
      handler_->handle(decoder_.take_message(), std::move(pending_lease_));
      break;
    case wire::FrameDecoder::Status::kSkipped:
      handler_->handle_skipped(decoder_.skip_reason(), decoder_.skipped_length(),
                               decoder_.skipped_head());
      break;
    case wire::FrameDecoder::Status::kBadPrefix:
      handler_->handle_bad_prefix(decoder_.error(), decoder_.refused_length());
      return;
  }
  read_next();
}

void Session::deliver(ReplyBuffer reply, MemoryBudget::Lease lease, bool close_after) {
  in_transit_.fetch_sub(1, std::memory_order_relaxed);
  if (closed_) return;
  queued_bytes_ += reply.size();
  writes_.push_back(std::move(reply));
  write_leases_.push_back(std::move(lease));
  if (close_after) close_after_write_ = true;
  write_next();
  // A reply may free a pipeline slot the reader was waiting for.
  read_next();
}

void Session::write_next() {
  if (writing_ || closed_) return;
  if (writes_.empty()) {
    if (close_after_write_ && !lingering_) linger_close("closed after an error reply");
    finish_if_done();
    return;
  }
  std::vector<asio::const_buffer> buffers;
  in_flight_ = std::min(writes_.size(), kMaxBuffersPerWrite);
  buffers.reserve(in_flight_);
  for (size_t i = 0; i < in_flight_; ++i)
    buffers.emplace_back(writes_[i].data(), writes_[i].size());
  writing_ = true;
  const uint64_t generation = ++write_generation_;
  write_timer_.expires_after(seconds(context_.config.write_timeout_s));
  write_timer_.async_wait([self = shared_from_this(), generation](const std::error_code& ec) {
    if (ec || self->closed_ || !self->writing_ || self->write_generation_ != generation) return;
    spdlog::warn("{}: slow reader: a reply write took over {} s", self->peer_,
                 self->context_.config.write_timeout_s);
    self->close("write timeout");
  });
  asio::async_write(socket_, buffers,
                    [self = shared_from_this()](const std::error_code& ec, size_t) {
                      self->writing_ = false;
                      self->write_timer_.cancel();
                      if (self->closed_) return;
                      if (ec) {
                        self->close(ec.message());
                        return;
                      }
                      for (size_t i = 0; i < self->in_flight_; ++i) {
                        self->queued_bytes_ -= self->writes_.front().size();
                        self->writes_.pop_front();
                        self->write_leases_.pop_front();
                      }
                      self->in_flight_ = 0;
                      self->write_next();
                      self->read_next();
                    });
}

void Session::arm_idle_timer() {
  const auto timeout = seconds(context_.config.idle_timeout_s);
  idle_timer_.expires_at(last_input_ + timeout);
  idle_timer_.async_wait([self = shared_from_this(), timeout](const std::error_code& ec) {
    if (ec || self->closed_ || self->lingering_) return;
    const bool silent = std::chrono::steady_clock::now() - self->last_input_ >= timeout;
    if (silent && self->handler_->unanswered() == 0 && !self->writing_) {
      spdlog::info("{}: idle for {} s", self->peer_, self->context_.config.idle_timeout_s);
      self->close("idle timeout");
      return;
    }
    // Input arrived, or replies are still owed (which counts as activity):
    // look again a timeout after the last activity.
    if (silent) self->last_input_ = std::chrono::steady_clock::now();
    self->arm_idle_timer();
  });
}

void Session::linger_close(const std::string& why) {
  lingering_ = true;
  linger_reason_ = why;
  std::error_code ec;
  socket_.shutdown(asio::ip::tcp::socket::shutdown_send, ec);
  idle_timer_.expires_after(kLingerGrace);
  idle_timer_.async_wait([self = shared_from_this()](const std::error_code& e) {
    if (!e) self->close(self->linger_reason_);
  });
  discard_.resize(64 * 1024);
  // A read in flight hands over to drain_input when it completes (on_read).
  if (!reading_) drain_input();
}

void Session::drain_input() {
  socket_.async_read_some(asio::buffer(discard_),
                          [self = shared_from_this()](const std::error_code& ec, size_t) {
                            if (self->closed_) return;
                            if (ec) {
                              self->close(self->linger_reason_);
                              return;
                            }
                            self->drain_input();
                          });
}

void Session::close(const std::string& why) {
  if (closed_) return;
  closed_ = true;
  spdlog::info("{}: closed ({})", peer_, why);
  handler_->shutdown();
  std::error_code ec;
  socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
  socket_.close(ec);
  idle_timer_.cancel();
  write_timer_.cancel();
  writes_.clear();
  write_leases_.clear();
  pending_lease_.release();
  queued_bytes_ = 0;
  context_.stats.connection_closed();
  if (on_closed_) on_closed_(id_);
}

}  // namespace pathkd::server
