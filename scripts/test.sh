#!/usr/bin/env bash
# Quick start, command 2: installs the Debian packages, builds everything (warnings as errors) and
# runs the whole test suite through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD_DIR=${BUILD_DIR:-build} bash scripts/build.sh -DMEDMESH_WERROR=ON -DMEDMESH_BUILD_TESTS=ON "$@"
ctest --test-dir "${BUILD_DIR:-build}" --output-on-failure -j "${JOBS:-$(nproc)}"
