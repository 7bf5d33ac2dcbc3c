#include "pathkd/client/connection.hpp"

#include <cerrno>
#include <cstring>
#include <vector>

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

namespace pathkd::client {

namespace {

std::string system_message(const char* what) {
  return std::string(what) + ": " + std::strerror(errno);
}

}  // namespace

struct Connection::Impl {
  int fd = -1;
  ConnectOptions options;
  wire::FrameDecoder decoder;
  uint64_t next_id = 1;
  size_t outstanding = 0;

  Impl(const std::string& host, uint16_t port, ConnectOptions opts)
      : options(opts), decoder(opts.max_message_bytes) {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* found = nullptr;
    const std::string service = std::to_string(port);
    if (const int rc = getaddrinfo(host.c_str(), service.c_str(), &hints, &found); rc != 0) {
      throw ConnectionError("cannot resolve " + host + ": " + gai_strerror(rc));
    }
    std::string failure = "no address";
    for (addrinfo* a = found; a; a = a->ai_next) {
      fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
      if (fd < 0) continue;
      if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) break;
      failure = system_message("connect");
      ::close(fd);
      fd = -1;
    }
    freeaddrinfo(found);
    if (fd < 0) throw ConnectionError("cannot connect to " + host + ":" + service + ": " + failure);
    // Requests are written whole; Nagle would only delay small ones.
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  }

  ~Impl() { shut(); }

  void shut() {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }

  void write_all(std::span<const uint8_t> bytes) {
    if (fd < 0) throw ConnectionError("connection is closed");
    while (!bytes.empty()) {
      const ssize_t n = ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw ConnectionError(system_message("send"));
      }
      bytes = bytes.subspan(size_t(n));
    }
  }

  // Writes the pieces in order with as few system calls as the kernel allows.
  void write_all(std::vector<iovec> pieces) {
    if (fd < 0) throw ConnectionError("connection is closed");
    size_t first = 0;
    while (first < pieces.size()) {
      msghdr msg{};
      msg.msg_iov = pieces.data() + first;
      msg.msg_iovlen = pieces.size() - first;
      ssize_t n = ::sendmsg(fd, &msg, MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw ConnectionError(system_message("send"));
      }
      while (first < pieces.size() && size_t(n) >= pieces[first].iov_len) {
        n -= ssize_t(pieces[first].iov_len);
        ++first;
      }
      if (first < pieces.size()) {
        pieces[first].iov_base = static_cast<uint8_t*>(pieces[first].iov_base) + n;
        pieces[first].iov_len -= size_t(n);
      }
    }
  }

  uint64_t send_trace(uint64_t scene, std::span<const Ray> rays, TraceMode mode,
                      uint64_t min_frame) {
    GatheredTrace t = encode_trace_gathered(next_id, scene, rays, mode, min_frame);
    uint8_t* base = t.buffer.data();
    const size_t tail = t.rays_offset + rays.size_bytes();
    write_all({iovec{base, t.rays_offset}, iovec{const_cast<Ray*>(rays.data()), rays.size_bytes()},
               iovec{base + tail, t.buffer.size() - tail}});
    ++outstanding;
    return next_id++;
  }

  uint64_t send(const RequestBuffer& request) {
    write_all({request.data(), request.size()});
    ++outstanding;
    return next_id++;
  }

  // Reads straight into the decoder's buffer: a reply is received in place.
  wire::MessageBuffer read_message() {
    if (fd < 0) throw ConnectionError("connection is closed");
    for (;;) {
      const std::span<uint8_t> dst = decoder.next_buffer();
      if (dst.empty()) throw ConnectionError("the server's stream is out of sync");
      if (options.receive_timeout_ms > 0) {
        pollfd p{fd, POLLIN, 0};
        int rc;
        do {
          rc = ::poll(&p, 1, options.receive_timeout_ms);
        } while (rc < 0 && errno == EINTR);
        if (rc == 0) throw ConnectionError("timed out waiting for a reply");
        if (rc < 0) throw ConnectionError(system_message("poll"));
      }
      const ssize_t n = ::recv(fd, dst.data(), dst.size(), 0);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw ConnectionError(system_message("recv"));
      }
      if (n == 0) throw ConnectionError("connection closed by the server");
      switch (decoder.commit(size_t(n))) {
        case wire::FrameDecoder::Status::kNeedMore:
          break;
        case wire::FrameDecoder::Status::kMessage:
          return decoder.take_message();
        case wire::FrameDecoder::Status::kBadPrefix:
          throw ConnectionError("reply length prefix " + std::to_string(decoder.refused_length()) +
                                " refused");
        case wire::FrameDecoder::Status::kSkipped:
          // Only an allocation failure drops a reply here (no admission check).
          throw ConnectionError("a reply of " + std::to_string(decoder.skipped_length()) +
                                " bytes could not be allocated");
      }
    }
  }

  Reply read_reply() {
    Reply reply = decode_reply(read_message());
    if (outstanding > 0) --outstanding;
    return reply;
  }

  // A blocking call: nothing else may be in flight, or replies would mix.
  // `send` sends the request and returns its id.
  template <class T, class Send>
  T call_with(Send&& send) {
    if (outstanding != 0) {
      throw std::logic_error("blocking call with " + std::to_string(outstanding) +
                             " pipelined replies unread");
    }
    const uint64_t id = send();
    Reply reply = read_reply();
    if (reply.request_id != id && !reply.is_error()) {
      throw ConnectionError("reply to request " + std::to_string(reply.request_id) +
                            " while waiting for " + std::to_string(id));
    }
    return std::move(reply.get<T>());
  }

  template <class T>
  T call(const RequestBuffer& request) {
    return call_with<T>([&] { return send(request); });
  }
};

Connection::Connection(const std::string& host, uint16_t port, ConnectOptions options)
    : impl_(std::make_unique<Impl>(host, port, options)) {}

Connection Connection::connect(std::string_view endpoint, ConnectOptions options) {
  const auto colon = endpoint.rfind(':');
  if (colon == std::string_view::npos) {
    throw ConnectionError("endpoint '" + std::string(endpoint) + "' is not HOST:PORT");
  }
  std::string host(endpoint.substr(0, colon));
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  int port = 0;
  try {
    port = std::stoi(std::string(endpoint.substr(colon + 1)));
  } catch (const std::exception&) {
    port = -1;
  }
  if (port <= 0 || port > 65535) {
    throw ConnectionError("endpoint '" + std::string(endpoint) + "' has no valid port");
  }
  return Connection(host, uint16_t(port), options);
}

Connection::~Connection() = default;
Connection::Connection(Connection&&) noexcept = default;
Connection& Connection::operator=(Connection&&) noexcept = default;

Welcome Connection::hello(std::string_view client_name, std::string_view auth_token) {
  return impl_->call<Welcome>(encode_hello(impl_->next_id, client_name, auth_token));
}

SceneCreated Connection::create_scene(std::span<const MeshData> meshes, uint64_t first_frame,
                                      const SceneOptions& options) {
  return impl_->call<SceneCreated>(
      encode_create_scene(impl_->next_id, meshes, first_frame, options));
}

FrameBuilt Connection::update_frame(uint64_t scene, uint64_t frame, const FrameUpdate& update) {
  return impl_->call<FrameBuilt>(encode_update_frame(impl_->next_id, scene, frame, update));
}

Hits Connection::trace(uint64_t scene, std::span<const Ray> rays, TraceMode mode,
                       uint64_t min_frame) {
  return impl_->call_with<Hits>([&] { return impl_->send_trace(scene, rays, mode, min_frame); });
}

StatsReply Connection::stats() { return impl_->call<StatsReply>(encode_stats(impl_->next_id)); }

void Connection::drop_scene(uint64_t scene) {
  impl_->call<SceneDropped>(encode_drop_scene(impl_->next_id, scene));
}

uint64_t Connection::send_hello(std::string_view client_name, std::string_view auth_token) {
  return impl_->send(encode_hello(impl_->next_id, client_name, auth_token));
}

uint64_t Connection::send_create_scene(std::span<const MeshData> meshes, uint64_t first_frame,
                                       const SceneOptions& options) {
  return impl_->send(encode_create_scene(impl_->next_id, meshes, first_frame, options));
}

uint64_t Connection::send_update_frame(uint64_t scene, uint64_t frame, const FrameUpdate& update) {
  return impl_->send(encode_update_frame(impl_->next_id, scene, frame, update));
}

uint64_t Connection::send_trace(uint64_t scene, std::span<const Ray> rays, TraceMode mode,
                                uint64_t min_frame) {
  return impl_->send_trace(scene, rays, mode, min_frame);
}

uint64_t Connection::send_stats() { return impl_->send(encode_stats(impl_->next_id)); }

uint64_t Connection::send_drop_scene(uint64_t scene) {
  return impl_->send(encode_drop_scene(impl_->next_id, scene));
}

void Connection::send_raw(std::span<const uint8_t> bytes, size_t replies) {
  impl_->write_all(bytes);
  impl_->outstanding += replies;
}

Reply Connection::read_reply() { return impl_->read_reply(); }

size_t Connection::outstanding() const { return impl_->outstanding; }

uint64_t Connection::next_request_id() const { return impl_->next_id; }

void Connection::close() { impl_->shut(); }

}  // namespace pathkd::client
