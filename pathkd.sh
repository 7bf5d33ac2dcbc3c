#!/usr/bin/env bash
# pathkd's two entry points for a fresh Debian machine:
#   ./pathkd.sh run    install, build, start the server, replay the embedded animation
#   ./pathkd.sh test   install, build, run every test (CTest)
# Both install the Debian packages they need (as root, or through sudo).
set -euo pipefail
cd "$(dirname "$0")"

BUILD_DIR="${PATHKD_BUILD_DIR:-build}"
PACKAGES=(
  cmake g++ make pkg-config
  pocl-opencl-icd clinfo ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers
  libasio-dev libflatbuffers-dev flatbuffers-compiler
  libtinygltf-dev nlohmann-json3-dev libstb-dev
  libspdlog-dev libcli11-dev zlib1g-dev
  libgtest-dev libembree-dev python3-matplotlib python3-venv
  assimp-testmodels libassimp-dev
  clang-format
  clang-14 libclang-rt-14-dev
  haproxy prometheus-cpp-dev
)

log() { printf '[pathkd] %s\n' "$*" >&2; }

# Every C++ and OpenCL C file must be as clang-format (.clang-format) writes it.
check_format() {
  log "checking the C++ and OpenCL C formatting (clang-format, .clang-format)"
  local files
  mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.cl' '*.h' 2>/dev/null || true)
  if ((${#files[@]} == 0)); then
    mapfile -t files < <(find engine kernels server clients proto tests bench meshio stats \
      \( -name '*.cpp' -o -name '*.hpp' -o -name '*.cl' -o -name '*.h' \) 2>/dev/null)
  fi
  if ! clang-format --dry-run --Werror "${files[@]}"; then
    log "unformatted files (above): run  clang-format -i <file>  and commit"
    return 1
  fi
}

install_packages() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]} == 0)); then return; fi
  log "installing Debian packages: ${missing[*]}"
  local sudo=""
  if [[ $(id -u) -ne 0 ]]; then sudo="sudo"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# Configures (its output shown: it says which optional parts are not built and why)
# and builds; extra arguments go to the configure step.
build() {
  log "configuring and building in $BUILD_DIR/"
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release "$@"
  cmake --build "$BUILD_DIR" -j "$(nproc)"
}

# The sanitizer passes of `test`, each in its own folder, built with clang-14:
#   $BUILD_DIR-asan  address,undefined, plus the libFuzzer targets: the server, client,
#                    io, animation and engine tests, then each fuzz target for
#                    PATHKD_FUZZ_SECONDS (30)
#   $BUILD_DIR-tsan  thread: the server's concurrency tests
# Only the targets those tests need are built. PATHKD_SANITIZERS=0 skips both.
sanitizer_tests() {
  if [[ "${PATHKD_SANITIZERS:-1}" == 0 ]]; then
    log "PATHKD_SANITIZERS=0: skipping the sanitizer and fuzz passes"
    return
  fi
  if ! command -v clang++-14 >/dev/null; then
    log "clang++-14 not found: skipping the sanitizer and fuzz passes"
    return
  fi
  local jobs
  jobs="$(nproc)"
  local supp="$PWD/tests/sanitizers"
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:suppressions=$supp/asan.supp"
  export LSAN_OPTIONS="suppressions=$supp/lsan.supp"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp"

  log "address,undefined: configuring and building in $BUILD_DIR-asan/ (clang-14)"
  CC=clang-14 CXX=clang++-14 cmake -S . -B "$BUILD_DIR-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DPATHKD_SANITIZE=address,undefined -DPATHKD_FUZZ=ON -DPATHKD_WITH_BENCH=OFF \
    -DPATHKD_FUZZ_SECONDS="${PATHKD_FUZZ_SECONDS:-30}" >/dev/null
  cmake --build "$BUILD_DIR-asan" -j "$jobs" --target pathkd_sanitized_tests
  log "address,undefined: server, client, io, animation, engine and soak tests; then the fuzzers"
  ctest --test-dir "$BUILD_DIR-asan" --output-on-failure -j "$jobs" \
    -L '^(server|server-concurrency|clients|io|anim|engine|soak)$'
  ctest --test-dir "$BUILD_DIR-asan" --output-on-failure -j "$jobs" -L '^fuzz$'

  log "thread: configuring and building in $BUILD_DIR-tsan/ (clang-14)"
  CC=clang-14 CXX=clang++-14 cmake -S . -B "$BUILD_DIR-tsan" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DPATHKD_SANITIZE=thread -DPATHKD_WITH_BENCH=OFF >/dev/null
  cmake --build "$BUILD_DIR-tsan" -j "$jobs" --target pathkd_concurrency_tests
  log "thread: the server's concurrency tests"
  ctest --test-dir "$BUILD_DIR-tsan" --output-on-failure -j "$jobs" -L '^server-concurrency$'
}

run_main_job() {
  local seconds="${PATHKD_RUN_SECONDS:-10}"
  log "starting pathkd-server on a free loopback port and replaying the embedded animation for ${seconds}s"
  # pathkd-replay starts the server itself (port 0, reads its "listening on" line) and stops it.
  "$BUILD_DIR/clients/replay/pathkd-replay" --spawn-server "$BUILD_DIR/server/pathkd-server" \
    --seconds "$seconds" "$@"
}

case "${1:-}" in
  run)
    shift
    install_packages
    build
    run_main_job "$@"
    ;;
  test)
    shift
    install_packages
    check_format
    build -DPATHKD_WERROR=ON  # a warning fails the test run (and CI, which runs this)
    log "running the tests"
    ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc)" "$@"
    sanitizer_tests
    ;;
  *)
    echo "usage: ./pathkd.sh run [pathkd-replay flags]   |   ./pathkd.sh test [ctest flags]" >&2
    exit 2
    ;;
esac
