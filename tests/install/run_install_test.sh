#!/usr/bin/env bash
# Installs the build tree BUILD_DIR into a temporary prefix, then configures, builds and runs the
# consumer project (tests/install/consumer) against that prefix with find_package(wheelleg) only:
# no path into the source or build tree reaches the consumer.
set -euo pipefail
BUILD_DIR=${1:?usage: run_install_test.sh BUILD_DIR}
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
WORK=$(mktemp -d /tmp/wheelleg_install_test.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
echo "== install $BUILD_DIR into $WORK/prefix"
cmake --install "$BUILD_DIR" --prefix "$WORK/prefix" >"$WORK/install.log"
echo "== the exported link interfaces name targets, never a path of this machine"
if grep -nE 'INTERFACE_LINK_LIBRARIES "([^"]*;)?/' "$WORK/prefix/lib/cmake/wheelleg/"wheellegTargets*.cmake; then
  echo "FAIL: absolute path in an exported INTERFACE_LINK_LIBRARIES (above)"
  exit 1
fi
echo "== configure the consumer"
cmake -S "$HERE/consumer" -B "$WORK/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$WORK/prefix" ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER}
echo "== build the consumer"
cmake --build "$WORK/build"
echo "== run the consumer on the installed preset"
"$WORK/build/consumer" "$WORK/prefix/share/wheelleg/config/dm_balance.yaml"
echo "== the installed tool runs too"
"$WORK/prefix/bin/wheelleg" lqr --robot "$WORK/prefix/share/wheelleg/config/dm_balance.yaml" --leg-length 0.14 >/dev/null
