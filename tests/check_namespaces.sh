#!/usr/bin/env bash
# Every file under core/medmesh/<folder>/ declares namespace medmesh::<folder> (or a nested one of
# it; nested blocks such as `namespace detail` are relative to it); files directly in core/medmesh/
# declare medmesh. Prints each file that does not.
set -euo pipefail
core="$1/core/medmesh"
bad=0
while IFS= read -r file; do
  rel="${file#"$core"/}"
  folder=$(dirname "$rel")
  want="medmesh"
  [ "$folder" != "." ] && want="medmesh::$folder"
  while IFS= read -r ns; do
    case "$ns" in
      "$want" | "$want"::*) ;;
      *) echo "$rel: namespace $ns, expected $want"; bad=1 ;;
    esac
  done < <(grep -oE '^namespace medmesh[A-Za-z_:]* \{' "$file" | awk '{print $2}')
done < <(find "$core" -name '*.hpp' -o -name '*.cpp')
exit "$bad"
