#!/usr/bin/env bash
# somato's two entry points. Both first run tools/setup.sh (packages + build into build/): the
# demo builds the library and the program only, the tests also build the test suite.
#
#   bash tools/run.sh demo   # human53 + a synthetic motion -> wire lengths, speeds, tensions in out/demo
#   bash tools/run.sh test   # the whole test suite (CTest)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${SOMATO_BUILD_DIR:-$ROOT/build}"
export SOMATO_BUILD_DIR="$BUILD_DIR"

usage() {
  echo "usage: bash tools/run.sh demo|test" >&2
  exit 2
}

[[ $# -eq 1 ]] || usage

case "$1" in
  demo)
    bash "$ROOT/tools/setup.sh" demo
    cd "$ROOT"
    somato="$BUILD_DIR/bin/somato"
    model=models/human53.xml
    out=out/demo
    mkdir -p "$out"
    # The motion's generalized speeds go to motion_speeds.sto: `kinematics` writes the wires'
    # lengthening speeds to $out/speeds.sto.
    "$somato" motion synth --model "$model" --duration 2 --rate 100 \
      --out "$out/motion.sto" --speeds-out "$out/motion_speeds.sto"
    "$somato" kinematics --model "$model" --pose "$out/motion.sto" \
      --speeds "$out/motion_speeds.sto" --out "$out"
    # Inverse dynamics and force distribution (the physiological preset: muscles within F_max,
    # passive tissues at their path-law tension, reserves): the tension of every muscle,
    # tendon and ligament and the force of every cartilage per frame.
    "$somato" distribute --model "$model" --motion "$out/motion.sto" --out "$out"
    echo "demo: results in $ROOT/$out:"
    ls -l "$out"
    ;;
  test)
    bash "$ROOT/tools/setup.sh" test
    ctest --test-dir "$BUILD_DIR" --output-on-failure -j2
    ;;
  *)
    usage
    ;;
esac
