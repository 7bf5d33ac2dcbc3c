#include "server.hpp"

#include <atomic>
#include <condition_variable>
#include <csignal>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <asio.hpp>

#include "metrics.hpp"
#include "reply_builder.hpp"
#include "service_context.hpp"
#include "session.hpp"

namespace pathkd::server {

struct Server::Impl {
  Impl(Engine& engine, ServerConfig server_config)
      : config(std::move(server_config)),
        context(engine, this->config),
        work(asio::make_work_guard(io)),
        acceptor(io),
        signals(io) {}

  void accept_next() {
    acceptor.async_accept(asio::make_strand(io), [this](const std::error_code& ec,
                                                        asio::ip::tcp::socket socket) {
      if (ec) {
        if (ec != asio::error::operation_aborted) {
          spdlog::warn("accept failed: {}", ec.message());
          accept_next();
        }
        return;
      }
      std::shared_ptr<Session> session;
      {
        std::lock_guard lock(mutex);
        if (stopping) return;  // the socket closes as it goes out of scope
        if (sessions.size() >= config.max_connections) {
          refuse(std::move(socket));
          accept_next();
          return;
        }
        const uint64_t id = next_session++;
        session = std::make_shared<Session>(std::move(socket), id, context, [this](uint64_t sid) {
          std::lock_guard l(mutex);
          sessions.erase(sid);
          changed.notify_all();
        });
        sessions.emplace(id, session);
      }
      // start() runs on the session's strand, like every later handler.
      asio::dispatch(session->executor(), [session] { session->start(); });
      accept_next();
    });
  }

  // Over the connection limit: one small Error, written at once (it fits any
  // socket buffer), then close.
  void refuse(asio::ip::tcp::socket socket) {
    const Failure failure{
        wire::ErrorCode::LimitExceeded,
        fmt::format("the server holds {} connections, its limit", config.max_connections),
        int64_t(config.max_connections)};
    context.stats.error_sent(uint32_t(failure.code));
    spdlog::warn("refused a connection: {}", failure.message);
    const ReplyBuffer reply = make_error(0, failure);
    std::error_code ec;
    asio::write(socket, asio::buffer(reply.data(), reply.size()), ec);
    socket.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
    socket.close(ec);
  }

  // Waits for the next SIGINT/SIGTERM: SIGTERM drains for config.drain_grace_s,
  // SIGINT (or any signal during a drain) stops at once.
  void wait_signal() {
    signals.async_wait([this](const std::error_code& ec, int signal) {
      if (ec) return;
      bool again = false;
      {
        std::lock_guard lock(mutex);
        again = stop_requested;
      }
      const double grace = signal == SIGTERM && !again ? config.drain_grace_s : 0;
      spdlog::info("signal {}: stopping{}", signal,
                   grace > 0 ? fmt::format(" (draining for up to {} s)", grace) : "");
      request_stop(grace);
      wait_signal();
    });
  }

  void request_stop(double grace) {
    {
      std::lock_guard lock(mutex);
      if (!stop_requested || grace < drain_grace) drain_grace = grace;
      stop_requested = true;
    }
    changed.notify_all();
  }

  // Live sessions now.
  std::vector<std::shared_ptr<Session>> open_sessions() {
    std::vector<std::shared_ptr<Session>> open;
    for (auto& [id, weak] : sessions) {
      if (auto session = weak.lock()) open.push_back(std::move(session));
    }
    return open;
  }

  ServerConfig config;
  ServiceContext context;
  asio::io_context io;
  asio::executor_work_guard<asio::io_context::executor_type> work;
  asio::ip::tcp::acceptor acceptor;
  asio::signal_set signals;
  std::vector<std::thread> threads;
  std::string endpoint;

  std::mutex mutex;  // the fields below
  std::condition_variable changed;
  std::map<uint64_t, std::weak_ptr<Session>> sessions;
  uint64_t next_session = 1;
  bool stop_requested = false;
  double drain_grace = 0;  // of the stop requested
  bool stopping = false;
  bool stopped = false;
  bool listening = false;             // the acceptor is open
  std::atomic<bool> draining{false};  // from step 1 of stop()
  std::unique_ptr<MetricsServer> metrics;
  std::string metrics_endpoint;
};

Server::Server(Engine& engine, ServerConfig config)
    : impl_(std::make_unique<Impl>(engine, std::move(config))) {}

Server::~Server() { stop(); }

uint16_t Server::start() {
  Impl& s = *impl_;
  const auto address = asio::ip::make_address(s.config.host);
  const asio::ip::tcp::endpoint endpoint(address, s.config.port);
  s.acceptor.open(endpoint.protocol());
  s.acceptor.set_option(asio::ip::tcp::acceptor::reuse_address(true));
  s.acceptor.bind(endpoint);
  s.acceptor.listen(asio::socket_base::max_listen_connections);
  const uint16_t port = s.acceptor.local_endpoint().port();
  s.endpoint = address.is_v6() ? fmt::format("[{}]:{}", s.config.host, port)
                               : fmt::format("{}:{}", s.config.host, port);
  if (s.config.handle_signals) {
    s.signals.add(SIGINT);
    s.signals.add(SIGTERM);
    s.wait_signal();
  }
  if (s.config.metrics) {
    s.metrics =
        std::make_unique<MetricsServer>(s.config.metrics_host, s.config.metrics_port,
                                        s.context.stats, [&s] { return s.draining.load(); });
    const bool v6 = s.config.metrics_host.find(':') != std::string::npos;
    s.metrics_endpoint = v6 ? fmt::format("[{}]:{}", s.config.metrics_host, s.metrics->port())
                            : fmt::format("{}:{}", s.config.metrics_host, s.metrics->port());
  }
  {
    std::lock_guard lock(s.mutex);
    s.listening = true;
  }
  s.accept_next();
  const uint32_t n = std::max<uint32_t>(1, s.config.io_threads);
  for (uint32_t i = 0; i < n; ++i) {
    s.threads.emplace_back([&s] {
      // A handler that throws (a bug, or an allocation failing in Asio) must not end
      // the thread: log it and go on serving.
      for (;;) {
        try {
          s.io.run();
          return;
        } catch (const std::bad_alloc&) {
          spdlog::error("I/O thread: out of memory in a handler; continuing");
        } catch (const std::exception& e) {
          spdlog::error("I/O thread: a handler threw: {}; continuing", e.what());
        }
      }
    });
  }
  spdlog::info("listening on {} (device: {})", s.endpoint, s.context.device);
  return port;
}

std::string Server::endpoint() const { return impl_->endpoint; }

void Server::wait() {
  std::unique_lock lock(impl_->mutex);
  impl_->changed.wait(lock, [&] { return impl_->stop_requested; });
}

void Server::request_stop(double drain_grace_s) { impl_->request_stop(drain_grace_s); }

bool Server::accepting() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->listening;
}

void Server::stop() {
  Impl& s = *impl_;
  using Clock = std::chrono::steady_clock;
  auto after = [](double seconds) {
    return Clock::now() +
           std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  };
  double grace = 0;
  {
    std::lock_guard lock(s.mutex);
    if (s.stopped) return;
    s.stopped = s.stopping = true;
    if (!s.stop_requested) s.drain_grace = 0;
    s.stop_requested = true;
    grace = s.drain_grace;
  }
  s.changed.notify_all();
  if (!s.threads.empty()) {
    // 1. No new connections: the port refuses them from here on.
    s.draining = true;
    std::promise<void> closed;
    asio::post(s.io, [&s, &closed] {
      std::error_code ec;
      s.acceptor.close(ec);
      closed.set_value();
    });
    closed.get_future().wait();
    {
      std::lock_guard lock(s.mutex);
      s.listening = false;
    }
    // 2. Drain: open connections are served until they close or the grace ends
    // (a second signal shortens it: request_stop lowers drain_grace).
    {
      std::unique_lock lock(s.mutex);
      if (grace > 0 && !s.sessions.empty()) {
        spdlog::info("draining {} connections for up to {} s", s.sessions.size(), grace);
        const auto start = Clock::now();
        s.changed.wait_until(lock, after(grace), [&] {
          return s.sessions.empty() ||
                 Clock::now() - start >= std::chrono::duration<double>(s.drain_grace);
        });
        spdlog::info("drained: {} connections still open", s.sessions.size());
      }
    }
    // 3. Running builds and traces finish and answer; queued ones are dropped.
    s.context.builds.stop();
    s.context.traces.stop();
    // 4. What was read and not answered gets ShuttingDown; each connection closes
    // after its last reply.
    std::vector<std::shared_ptr<Session>> open;
    {
      std::lock_guard lock(s.mutex);
      open = s.open_sessions();
    }
    for (auto& session : open) session->finish();
    open.clear();
    {
      std::unique_lock lock(s.mutex);
      s.changed.wait_until(lock, after(s.config.stop_flush_s), [&] { return s.sessions.empty(); });
      open = s.open_sessions();
    }
    // Connections whose client does not take its replies are closed regardless;
    // bounded, because a stuck one must not hang shutdown.
    if (!open.empty()) spdlog::warn("closing {} connections with replies unsent", open.size());
    for (auto& session : open) session->stop();
    open.clear();
    std::unique_lock lock(s.mutex);
    s.changed.wait_for(lock, std::chrono::seconds(5), [&] { return s.sessions.empty(); });
  }
  s.context.builds.stop();
  s.context.traces.stop();
  if (!s.threads.empty()) {
    std::promise<void> cancelled;
    asio::post(s.io, [&s, &cancelled] {
      std::error_code ec;
      s.signals.cancel(ec);
      cancelled.set_value();
    });
    cancelled.get_future().wait();
  }
  s.work.reset();
  s.io.stop();
  s.metrics.reset();
  for (auto& t : s.threads) t.join();
  s.threads.clear();
  spdlog::info("stopped");
}

StatsSnapshot Server::stats() const { return impl_->context.stats.snapshot(); }

std::string Server::metrics_endpoint() const { return impl_->metrics_endpoint; }

}  // namespace pathkd::server
