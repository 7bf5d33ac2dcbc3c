// The pathkd-server executable: --help, port 0 reporting, auth token file,
// and SIGTERM/SIGINT shutdown with a client connected.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <string>

#include <fcntl.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "pathkd/client/connection.hpp"

#ifndef PATHKD_SERVER_EXE
#error "PATHKD_SERVER_EXE must name the server executable"
#endif

namespace {

// A child pathkd-server whose stdout is read for the "listening on" line.
class Child {
 public:
  // address_space: an RLIMIT_AS for the child, in bytes (0: none).
  explicit Child(std::vector<std::string> args, uint64_t address_space = 0) {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe");
    pid_ = fork();
    if (pid_ == 0) {
      if (address_space) {
        const rlimit limit{rlim_t(address_space), rlim_t(address_space)};
        setrlimit(RLIMIT_AS, &limit);
      }
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      std::vector<char*> argv;
      std::string exe = PATHKD_SERVER_EXE;
      argv.push_back(exe.data());
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    out_ = out[0];
  }
  ~Child() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  // Whatever the child still prints until it exits or `timeout_ms` pass (diagnostics).
  std::string rest(int timeout_ms = 5000) {
    std::string text;
    for (;;) {
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, timeout_ms) <= 0) return text;
      char buf[4096];
      const ssize_t n = read(out_, buf, sizeof buf);
      if (n <= 0) return text;
      text.append(buf, size_t(n));
    }
  }
  // Reads stdout until a line starting with `prefix`; "" on EOF or timeout.
  std::string wait_line(const std::string& prefix, int timeout_ms = 30000) {
    std::string line;
    for (;;) {
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, timeout_ms) <= 0) return "";
      char ch;
      if (read(out_, &ch, 1) != 1) return "";
      if (ch != '\n') {
        line += ch;
        continue;
      }
      if (line.rfind(prefix, 0) == 0) return line;
      line.clear();
    }
  }
  // Exit status after `sig`, or -1 when it did not exit within the timeout.
  int stop(int sig, int timeout_ms = 15000) {
    kill(pid_, sig);
    return wait_exit(timeout_ms);
  }
  int wait_exit(int timeout_ms = 15000) {
    for (int waited = 0; waited < timeout_ms; waited += 10) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        reaped_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      usleep(10000);
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  bool reaped_ = false;
};

uint16_t port_of(const std::string& line) {
  return uint16_t(std::stoi(line.substr(line.rfind(':') + 1)));
}

TEST(Cli, HelpExitsZero) {
  Child child({"--help"});
  EXPECT_NE(child.wait_line("  --listen"), "");
  EXPECT_EQ(child.wait_exit(), 0);
}

TEST(Cli, BadListenAddressIsRefused) {
  Child child({"--listen", "nowhere"});
  EXPECT_EQ(child.wait_exit(), 2);
}

TEST(Cli, PortZeroIsReportedAndSigtermStopsCleanlyWithAClientConnected) {
  // SIGTERM serves the open connection for the drain grace, then closes it and lingers up to
  // 2 s for the client (which reads only after stop) to close its side. With the default grace
  // (10 s) that took 12 of stop()'s 15 s, and a loaded CI machine once needed the rest; a 1 s
  // grace keeps the same sequence well inside the wait. One CI run here (2026-12-22) still saw
  // the server not exit within 15 s: a failure now prints the server's info log, which times
  // each shutdown step, so that a repeat shows which one waited.
  Child child({"--listen", "127.0.0.1:0", "--log-level", "info", "--drain-grace", "1"});
  const std::string line = child.wait_line("listening on ");
  ASSERT_NE(line, "") << "no 'listening on' line";
  const uint16_t port = port_of(line);
  EXPECT_GT(port, 0);
  pathkd::client::ConnectOptions options;
  options.receive_timeout_ms = 30000;
  pathkd::client::Connection c("127.0.0.1", port, options);
  const auto welcome = c.hello("cli-test");
  EXPECT_EQ(welcome.protocol_version, 1u);
  EXPECT_EQ(child.stop(SIGTERM), 0) << "the server's log since it listened:\n" << child.rest(1000);
  EXPECT_THROW(c.read_reply(), pathkd::client::ConnectionError);
}

TEST(Cli, SigintStopsCleanly) {
  Child child({"--listen", "127.0.0.1:0", "--log-level", "warn"});
  ASSERT_NE(child.wait_line("listening on "), "");
  EXPECT_EQ(child.stop(SIGINT), 0);
}

// A flat grid of n x n quads (2 n^2 triangles).
pathkd::MeshData grid(uint32_t n) {
  pathkd::MeshData mesh;
  mesh.positions.reserve(3ull * (n + 1) * (n + 1));
  for (uint32_t i = 0; i <= n; ++i) {
    for (uint32_t j = 0; j <= n; ++j) {
      mesh.positions.insert(mesh.positions.end(), {float(i) / n, 0.0f, float(j) / n});
    }
  }
  mesh.indices.reserve(6ull * n * n);
  for (uint32_t i = 0; i < n; ++i) {
    for (uint32_t j = 0; j < n; ++j) {
      const uint32_t a = i * (n + 1) + j, b = a + n + 1;
      mesh.indices.insert(mesh.indices.end(), {a, a + 1, b, a + 1, b + 1, b});
    }
  }
  return mesh;
}

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PATHKD_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define PATHKD_SANITIZED 1
#endif
#endif

// Memory really running out: under an address-space limit that leaves the server no room
// for a 144 MB message (its budget far above), the failed allocation (std::bad_alloc) is
// LimitExceeded and the server goes on serving. (Device memory running out cannot be
// tested this way on PoCL 3.1: it asserts in pocl_create_migration_commands instead of
// returning CL_MEM_OBJECT_ALLOCATION_FAILURE, which the budget exists to prevent.)
TEST(Cli, OutOfMemoryIsLimitExceededAndTheServerServesOn) {
#ifdef PATHKD_SANITIZED
  GTEST_SKIP() << "SKIPPED: sanitizer runtimes reserve more address space than the limit";
#else
  Child child({"--listen", "127.0.0.1:0", "--log-level", "warn", "--max-memory-bytes",
               std::to_string(64ull << 30)},
              uint64_t(600) << 20);
  const std::string line = child.wait_line("listening on ");
  ASSERT_NE(line, "") << "the server did not start under a 600 MiB address-space limit";
  pathkd::client::ConnectOptions options;
  options.receive_timeout_ms = 120000;
  pathkd::client::Connection c("127.0.0.1", port_of(line), options);
  c.hello("cli-oom");
  {
    // 2000 x 2000 quads: 8M triangles, 144 MB of message, about 1 GB at the build's peak.
    const std::vector<pathkd::MeshData> big = {grid(2000)};
    try {
      c.create_scene(big);
      ADD_FAILURE() << "an 8M-triangle scene was built under a 600 MiB address space";
    } catch (const pathkd::client::ServerError& e) {
      EXPECT_EQ(e.code(), uint32_t(pathkd::wire::ErrorCode::LimitExceeded)) << e.what();
      EXPECT_NE(e.server_message().find("out of memory"), std::string::npos) << e.what();
    } catch (const pathkd::client::ConnectionError& e) {
      FAIL() << "the server died: " << e.what() << "\n" << child.rest();
    }
  }
  const std::vector<pathkd::MeshData> small = {grid(8)};
  EXPECT_NO_THROW(c.create_scene(small));
  EXPECT_GE(c.stats().errors[uint32_t(pathkd::wire::ErrorCode::LimitExceeded)], 1u);
  EXPECT_EQ(child.stop(SIGINT), 0);
#endif
}

TEST(Cli, AuthTokenFileIsEnforced) {
  char path[] = "/tmp/pathkd-token-XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  const std::string token = "tok-123\n";
  ASSERT_EQ(write(fd, token.data(), token.size()), ssize_t(token.size()));
  close(fd);
  Child child({"--listen", "127.0.0.1:0", "--log-level", "error", "--auth-token-file", path});
  const std::string line = child.wait_line("listening on ");
  ASSERT_NE(line, "");
  pathkd::client::ConnectOptions options;
  options.receive_timeout_ms = 30000;
  {
    pathkd::client::Connection c("127.0.0.1", port_of(line), options);
    EXPECT_THROW(c.hello("x", "wrong"), pathkd::client::ServerError);
  }
  {
    pathkd::client::Connection c("127.0.0.1", port_of(line), options);
    EXPECT_NO_THROW(c.hello("x", "tok-123"));  // the file's trailing newline is not part of it
  }
  EXPECT_EQ(child.stop(SIGTERM), 0);
  unlink(path);
}

}  // namespace
