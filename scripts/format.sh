#!/usr/bin/env bash
# Formats the project's C++ sources with .clang-format (Debian clang-format); --check lists the
# files that differ and fails instead of changing them.
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' | grep -v '^web/')
if [ "${1:-}" = "--check" ]; then
  clang-format --dry-run --Werror "${files[@]}"
else
  clang-format -i "${files[@]}"
fi
