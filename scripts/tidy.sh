#!/usr/bin/env bash
# clang-tidy (.clang-tidy) on the C++ sources of core/, server/ and cli/ whose code changed since
# BASE (default HEAD~10): a file whose change is only whitespace or line breaks (a reformat) is
# skipped. Configures its own build folder (TIDY_BUILD_DIR, default build-tidy; nothing is compiled)
# with unity batches off, so that the compile database names every source file.
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:-HEAD~10}
build=${TIDY_BUILD_DIR:-build-tidy}
git rev-parse --verify -q "$base^{commit}" >/dev/null || base=$(git rev-list --max-parents=0 HEAD | tail -1)
changed=()
while IFS= read -r f; do
  [ -f "$f" ] || continue
  if git cat-file -e "$base:$f" 2>/dev/null &&
     cmp -s <(git show "$base:$f" | tr -d '[:space:]') <(tr -d '[:space:]' < "$f"); then
    continue
  fi
  changed+=("$f")
done < <(git diff --name-only "$base" HEAD -- 'core/*.cpp' 'server/*.cpp' 'cli/*.cpp')
echo "tidy: ${#changed[@]} changed source files since $(git rev-parse --short "$base")"
((${#changed[@]})) || exit 0
cmake -S . -B "$build" -G Ninja -DMEDMESH_UNITY_BUILD=OFF -DMEDMESH_BUILD_TESTS=OFF -DMEDMESH_BUILD_BENCH=OFF \
  >/dev/null
printf '%s\n' "${changed[@]}" | xargs -P "$(nproc)" -n 1 clang-tidy -p "$build" --quiet
