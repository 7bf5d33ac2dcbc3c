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
    ;;
  *)
    echo "usage: ./pathkd.sh run [pathkd-replay flags]   |   ./pathkd.sh test [ctest flags]" >&2
    exit 2
    ;;
esac
