// Every glTF file of Debian's assimp-testmodels, valid or broken, in a child
// process with a time limit: each loads or is refused with a message naming the
// problem; none crashes or hangs.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <set>

#include "pathkd/anim/animator.hpp"
#include "pathkd/anim/gltf_loader.hpp"

namespace {

constexpr const char* kModels = "/usr/share/assimp/models/glTF2";
constexpr int kTimeoutMs = 20000;

struct Outcome {
  bool finished = false;  // exited normally
  std::string report;     // "OK ..." or "ERR ..." from the child
  std::string failure;    // crash or timeout
};

// Loads and animates the file in a child process so that a crash or a hang
// is reported instead of taking the test binary down.
Outcome run_isolated(const std::string& path) {
  int fds[2];
  if (pipe(fds) != 0) return {false, "", "pipe failed"};
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    std::string out;
    try {
      const pathkd::anim::Model m = pathkd::anim::load_gltf(path);
      pathkd::anim::Animator a(m, m.animations.empty() ? std::nullopt : std::optional<uint32_t>(0));
      for (int k = 0; k <= 4; ++k) a.evaluate(a.duration() * k / 4);
      out = "OK " + std::to_string(m.triangle_count()) + " triangles";
    } catch (const pathkd::Error& e) {
      out = std::string("ERR ") + e.what();
    } catch (const std::exception& e) {
      out = std::string("EXC ") + e.what();  // not a pathkd::Error: counts as a failure
    }
    ssize_t ignored = write(fds[1], out.data(), out.size());
    (void)ignored;
    _exit(0);
  }
  close(fds[1]);
  Outcome o;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(kTimeoutMs);
  char buf[4096];
  for (;;) {
    const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                          deadline - std::chrono::steady_clock::now())
                                          .count());
    if (left <= 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
      close(fds[0]);
      return {false, o.report, "timed out after " + std::to_string(kTimeoutMs) + " ms"};
    }
    pollfd p{fds[0], POLLIN, 0};
    if (poll(&p, 1, left) <= 0) continue;
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n <= 0) break;
    o.report.append(buf, static_cast<size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (WIFSIGNALED(status))
    return {false, o.report, "killed by signal " + std::to_string(WTERMSIG(status))};
  o.finished = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (!o.finished) o.failure = "exit status " + std::to_string(status);
  return o;
}

}  // namespace

TEST(BadInput, AssimpTestModelsLoadOrAreRefusedClearly) {
  if (!std::filesystem::is_directory(kModels)) {
    GTEST_SKIP() << kModels << " not found (Debian package assimp-testmodels)";
  }
  // Files known to be broken: each must be refused, with these words.
  const std::vector<std::pair<std::string, std::string>> broken = {
      {"IndexOutOfRange/IndexOutOfRange.gltf", "out of range"},
      {"IndexOutOfRange/AllIndicesOutOfRange.gltf", "out of range"},
      {"BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", "not finite"},
      {"IncorrectVertexArrays/Cube.gltf", "not a multiple of 3"},
      {"RecursiveNodes/RecursiveNodes.gltf", "cycle"},
      {"MissingBin/BoxTextured.gltf", "BoxTextured0.bin"},
      {"draco/2CylinderEngine.gltf", "KHR_draco_mesh_compression"},
  };
  std::set<std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(kModels)) {
    const std::string ext = e.path().extension().string();
    if (e.is_regular_file() && (ext == ".gltf" || ext == ".glb")) files.insert(e.path().string());
  }
  ASSERT_GT(files.size(), 20u);
  size_t loaded = 0, refused = 0;
  for (const std::string& path : files) {
    const Outcome o = run_isolated(path);
    const std::string rel = path.substr(std::string(kModels).size() + 1);
    ASSERT_TRUE(o.failure.empty()) << rel << ": " << o.failure;
    ASSERT_TRUE(o.report.rfind("OK ", 0) == 0 || o.report.rfind("ERR ", 0) == 0)
        << rel << ": " << o.report;
    if (o.report.rfind("ERR ", 0) == 0) {
      ++refused;
      // A clear message names the file and says more than a word.
      EXPECT_NE(o.report.find(rel), std::string::npos) << o.report;
      EXPECT_GT(o.report.size(), rel.size() + 20) << o.report;
    } else {
      ++loaded;
    }
    for (const auto& [name, words] : broken) {
      if (rel != name) continue;
      EXPECT_EQ(o.report.rfind("ERR ", 0), 0u) << rel << " should be refused: " << o.report;
      EXPECT_NE(o.report.find(words), std::string::npos) << rel << ": " << o.report;
    }
    std::cout << "[ file     ] " << rel << ": " << o.report << "\n";
  }
  EXPECT_GE(refused, broken.size());
  EXPECT_GT(loaded, 20u);
}
