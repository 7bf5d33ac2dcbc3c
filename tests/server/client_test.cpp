// The client library's own behaviour: connecting, blocking versus pipelined
// use, and how failures surface.
#include <gtest/gtest.h>

#include <chrono>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "test_support.hpp"

namespace pathkd::test {
namespace {

// A port with a listening socket that never accepts or answers.
class SilentListener {
 public:
  SilentListener() {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    listen(fd_, 4);
    socklen_t len = sizeof(a);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~SilentListener() { close(fd_); }
  uint16_t port() const { return port_; }

 private:
  int fd_ = -1;
  uint16_t port_ = 0;
};

TEST(Client, ConnectFailuresAreConnectionErrors) {
  uint16_t unused = 0;
  {
    SilentListener l;
    unused = l.port();
  }  // closed: nothing listens there now
  EXPECT_THROW(client::Connection("127.0.0.1", unused), client::ConnectionError);
  EXPECT_THROW(client::Connection::connect("no-port"), client::ConnectionError);
  EXPECT_THROW(client::Connection::connect("127.0.0.1:99999"), client::ConnectionError);
  EXPECT_THROW(client::Connection::connect("host.invalid:7878"), client::ConnectionError);
}

TEST(Client, ReceiveTimeoutFailsInsteadOfHanging) {
  SilentListener l;
  client::ConnectOptions options;
  options.receive_timeout_ms = 200;
  client::Connection c("127.0.0.1", l.port(), options);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_THROW(c.hello("x"), client::ConnectionError);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
}

TEST(Client, ConnectParsesEndpoints) {
  TestServer server(test_config());
  auto c = client::Connection::connect("127.0.0.1:" + std::to_string(server.port()));
  EXPECT_EQ(c.hello("endpoint").protocol_version, 1u);
}

TEST(Client, BlockingCallRefusedWhilePipelinedRepliesAreUnread) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  const uint64_t id = c.send_stats();
  EXPECT_EQ(c.outstanding(), 1u);
  EXPECT_THROW(c.stats(), std::logic_error);
  auto reply = c.read_reply();
  EXPECT_EQ(reply.request_id, id);
  EXPECT_EQ(c.outstanding(), 0u);
  EXPECT_NO_THROW(c.stats());
}

TEST(Client, ServerErrorCarriesCodeMessageAndRequestId) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  const uint64_t next = c.next_request_id();
  try {
    c.drop_scene(424242);
    FAIL() << "no error";
  } catch (const client::ServerError& e) {
    EXPECT_EQ(e.code(), uint32_t(wire::ErrorCode::NotFound));
    EXPECT_STREQ(e.code_name(), "NotFound");
    EXPECT_EQ(e.request_id(), next);
    EXPECT_EQ(e.element(), 424242);
    EXPECT_NE(e.server_message().find("424242"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("NotFound"), std::string::npos);
  }
  // Pipelined, the same error is a value, and the wrong type is refused.
  c.send_drop_scene(424242);
  auto reply = c.read_reply();
  EXPECT_TRUE(reply.is_error());
  EXPECT_THROW(reply.get<client::SceneDropped>(), client::ServerError);
  c.send_stats();
  auto stats = c.read_reply();
  EXPECT_THROW(stats.get<client::Hits>(), client::ConnectionError);
}

TEST(Client, HitsOutliveMoves) {
  TestServer server(test_config());
  auto c = server.connect_and_hello();
  const auto scene = c.create_scene(test_scene(6, 8)).scene_id;
  const auto rays = random_rays(100, 2);
  client::Hits first = c.trace(scene, rays);
  const Hit h0 = first.hits()[0];
  client::Hits moved = std::move(first);
  ASSERT_EQ(moved.size(), 100u);
  EXPECT_EQ(moved.hits()[0].prim, h0.prim);
  EXPECT_EQ(moved.hits()[0].t, h0.t);
}

}  // namespace
}  // namespace pathkd::test
