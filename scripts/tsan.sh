#!/usr/bin/env bash
# The server and job tests under ThreadSanitizer (.ci/run): builds medmeshd, the CLI and the
# server_* tests into ${BUILD_DIR:-build-tsan} and runs them. Every process the tests start (each
# medmeshd, the CLI) writes its reports under one directory, so a race inside a server is caught
# even where the test talking to it passes; any report fails the run and is printed.
# TBB loops run on their calling thread in this build (CMakeLists.txt); tests/tsan.supp names the
# uninstrumented Debian libraries whose internals TSan cannot follow.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD_DIR:-build-tsan}
# -O1 -g1 as the other sanitizer builds.
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMEDMESH_WERROR=ON -DMEDMESH_BUILD_TESTS=ON \
  -DMEDMESH_BUILD_BENCH=OFF -DMEDMESH_SANITIZE=thread \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1" > /dev/null
mapfile -t server_tests < <(cd tests && ls server_*_test.cpp | sed 's/\.cpp$//')
cmake --build "$BUILD" -j "${JOBS:-$(nproc)}" --target medmeshd medmesh "${server_tests[@]}"

reports=$(mktemp -d)
trap 'rm -rf "$reports"' EXIT
# die_after_fork=0: the decode sandbox forks a multithreaded process (the child only decodes and
# exits). allocator_may_return_null: a capped allocation fails as it does in production.
export TSAN_OPTIONS="die_after_fork=0 allocator_may_return_null=1 second_deadlock_stack=1 log_path=$reports/tsan suppressions=$PWD/tests/tsan.supp"
status=0
ctest --test-dir "$BUILD" --output-on-failure -j "${JOBS:-$(nproc)}" -R '^(Server[A-Za-z]*|Jobs|JobStore|WorkerPool|RequestParsing|QueryParsing)\.' || status=1
if compgen -G "$reports/tsan*" > /dev/null; then
  echo "tsan: reports from $(ls "$reports" | wc -l) processes:" >&2
  cat "$reports"/tsan* >&2
  status=1
fi
exit $status
