#!/usr/bin/env bash
# Installs what somato needs (Debian 12 packages) and builds it into build/.
#
#   bash tools/setup.sh demo   # the library and the `somato` program only
#   bash tools/setup.sh test   # also the tests, the benchmarks and the examples (the default)
#
# Idempotent: packages are checked with dpkg-query first; apt-get (update + install) only
# runs when something is missing. Works as root, or through sudo when that is available.
# Environment: SOMATO_BUILD_DIR (default <repo>/build), SOMATO_JOBS (default: nproc).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${SOMATO_BUILD_DIR:-$ROOT/build}"
JOBS="${SOMATO_JOBS:-$(nproc 2>/dev/null || echo 2)}"

MODE="${1:-test}"
case "$MODE" in
  demo|test) ;;
  *) echo "usage: bash tools/setup.sh [demo|test]" >&2; exit 2 ;;
esac

PACKAGES=(
  build-essential cmake ninja-build
  libsimbody-dev libeigen3-dev libtinyxml2-dev
  coinor-libipopt-dev libnlopt-cxx-dev libglpk-dev pkg-config
)
# Tests and benchmarks only: GoogleTest, Google Benchmark, MuJoCo (an independent oracle),
# Chromium (runs the page of `somato view` headless).
TEST_PACKAGES=(libgtest-dev libgmock-dev googletest libbenchmark-dev libmujoco-dev chromium)
[[ "$MODE" == test ]] && PACKAGES+=("${TEST_PACKAGES[@]}")

install_packages() {
  if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "setup: dpkg-query not found (not Debian?): install these yourself and re-run:" >&2
    echo "  ${PACKAGES[*]}" >&2
    return 0
  fi
  local missing=() p
  for p in "${PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
      missing+=("$p")
    fi
  done
  ((${#missing[@]} == 0)) && return 0

  local sudo=()
  if [[ "$(id -u)" -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1; then
      sudo=(sudo)
    else
      echo "setup: missing packages and not root (and no sudo): ${missing[*]}" >&2
      exit 1
    fi
  fi
  echo "setup: installing ${missing[*]}"
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive \
    apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

configure_and_build() {
  local cache="$BUILD_DIR/CMakeCache.txt"
  if [[ -f "$cache" ]] && ! grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$' "$cache"; then
    echo "setup: $BUILD_DIR was configured with another generator; remove it and re-run" >&2
    exit 1
  fi
  # The demo configures without the test options' dependencies only when the build tree is new;
  # a tree that was configured for the tests keeps them (and builds just the program).
  local options=()
  if [[ "$MODE" == demo && ! -f "$cache" ]]; then
    options=(-DSOMATO_BUILD_TESTS=OFF -DSOMATO_BUILD_BENCHMARKS=OFF -DSOMATO_BUILD_EXAMPLES=OFF)
  elif [[ "$MODE" == test ]]; then
    options=(-DSOMATO_BUILD_TESTS=ON -DSOMATO_BUILD_BENCHMARKS=ON -DSOMATO_BUILD_EXAMPLES=ON)
  fi
  cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release --log-level=WARNING \
    "${options[@]}"
  if [[ "$MODE" == demo ]]; then
    cmake --build "$BUILD_DIR" -j "$JOBS" --target somato
  else
    cmake --build "$BUILD_DIR" -j "$JOBS"
  fi
}

install_packages
configure_and_build
