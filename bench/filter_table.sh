#!/usr/bin/env bash
# The "input vs each filter" table: generated pairs through the CLI alone —
#   medmesh synth → medmesh mc (coarse mask) → medmesh smooth --method M → medmesh eval vs reference
# plus the mask-side competitor (medmesh mc --interpolate sdf [--smooth windowed-sinc]).
# Usage: bench/filter_table.sh [WORKDIR] [synth flags...]   (MEDMESH=path/to/medmesh)
# Prints one Markdown table: means over the pairs of each metric.
set -euo pipefail
BIN=${MEDMESH:-$(dirname "$0")/../build/cli/medmesh}
WORK=${1:-$(mktemp -d /tmp/medmesh-filter-table-XXXX)}
shift || true
SYNTH_FLAGS=("$@")
((${#SYNTH_FLAGS[@]})) || SYNTH_FLAGS=(--count 6 --seed 2026 --k 4 --noise 0.5)
METHODS=(laplacian laplacian-cot taubin hc hc-cot bilateral unilateral windowed-sinc)
mkdir -p "$WORK"
"$BIN" synth "$WORK/pairs" "${SYNTH_FLAGS[@]}" --json > "$WORK/pairs.json"
results="$WORK/results.jsonl"
: > "$results"

now() { date +%s.%N; }
record() {  # method case seconds eval.json
  jq -c --arg m "$1" --arg c "$2" --argjson t "$3" '{method:$m, case:$c, seconds:$t,
     mean:.distance.mean, p95:.distance.p95, hausdorff:.distance.hausdorff,
     volume_ratio:.volume.ratio, normal_deg:.normals.mean_deg,
     aspect_below_02:.aspect.share_below_0_2}' "$4" >> "$results"
}

for dir in "$WORK"/pairs/*/; do
  case_name=$(basename "$dir")
  ref="$dir/reference.ply"
  t0=$(now); "$BIN" mc "$dir/coarse_mask.nii.gz" "$dir/input.ply" 2>/dev/null; t1=$(now)
  "$BIN" eval "$dir/input.ply" "$ref" --json > "$dir/eval-input.json"
  record "input (MC)" "$case_name" "$(echo "$t1 - $t0" | bc -l)" "$dir/eval-input.json"
  for m in "${METHODS[@]}"; do
    t0=$(now); "$BIN" smooth "$dir/input.ply" "$dir/$m.ply" --method "$m" 2>/dev/null; t1=$(now)
    "$BIN" eval "$dir/$m.ply" "$ref" --json --input "$dir/input.ply" > "$dir/eval-$m.json"
    record "$m" "$case_name" "$(echo "$t1 - $t0" | bc -l)" "$dir/eval-$m.json"
  done
  for smooth in none windowed-sinc; do
    name="sdf-interpolation"; extra=()
    if [[ $smooth != none ]]; then name="sdf-interpolation+$smooth"; extra=(--smooth "$smooth"); fi
    t0=$(now); "$BIN" mc "$dir/coarse_mask.nii.gz" "$dir/$name.ply" --interpolate sdf "${extra[@]}" 2>/dev/null; t1=$(now)
    "$BIN" eval "$dir/$name.ply" "$ref" --json > "$dir/eval-$name.json"
    record "$name" "$case_name" "$(echo "$t1 - $t0" | bc -l)" "$dir/eval-$name.json"
  done
done

echo "pairs: $(ls -d "$WORK"/pairs/*/ | wc -l) (synth ${SYNTH_FLAGS[*]}), work dir $WORK"
echo
echo "| method | mean dist mm | p95 mm | Hausdorff mm | volume ratio | normal err deg | q<0.2 share | time s |"
echo "|---|---|---|---|---|---|---|---|"
jq -rs 'group_by(.method) | map({m: .[0].method, n: length,
    mean: (map(.mean)|add/length), p95: (map(.p95)|add/length), h: (map(.hausdorff)|add/length),
    v: (map(.volume_ratio)|add/length), deg: (map(.normal_deg)|add/length),
    q: (map(.aspect_below_02 // 0)|add/length), t: (map(.seconds)|add/length)}) | sort_by(.mean) | .[] |
  "| \(.m) | \(.mean*1000|round/1000) | \(.p95*1000|round/1000) | \(.h*1000|round/1000) | \(.v*10000|round/10000) | \(.deg*100|round/100) | \(.q*1000|round/1000) | \(.t*100|round/100) |"' "$results"
