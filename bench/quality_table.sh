#!/usr/bin/env bash
# The quality benchmark of the learned cascade against every comparison method, on held-out pairs
# (folders written by `medmesh synth`, never used in training), both ways a user calls medmesh:
#   mesh mode: medmesh optimize coarse.ply   vs the mesh filters on the same MC mesh
#   mask mode: medmesh optimize coarse_mask.nii.gz (the slice-aware default; "medmesh cascade" is
#              --pipeline cascade)   vs the filters, mask-side shape interpolation (linear and cubic) and
#              the constrained higher-order implicit alone (`medmesh mc --interpolate implicit`)
# and an oracle row: the pair's high-resolution mask through Marching Cubes and the same windowed
# sinc, i.e. what is left when nothing is missing between the slices. In mesh mode "medmesh" is the
# default (the slice-aware path when the MC mesh's grid is recovered), "medmesh cascade" the paper's.
# Last, per case: the mesh-mode default's mean distance and normal error over the mask mode's.
# Usage: bench/quality_table.sh WORKDIR PAIRS_DIR... [-- optimize flags, e.g. --model FILE]
# (MEDMESH=path/to/medmesh). Prints per-mode Markdown tables (means) and the per-case ratio of the
# cascade's mean distance to the best other method's on that case.
set -euo pipefail
BIN=${MEDMESH:-$(dirname "$0")/../build/cli/medmesh}
WORK=$1
shift
PAIR_ROOTS=()
while (($#)) && [[ $1 != -- ]]; do PAIR_ROOTS+=("$1"); shift; done
[[ ${1:-} == -- ]] && shift
OPTIMIZE_FLAGS=("$@")
# QUALITY_FILTERS narrows the comparison for quick experiments (empty: none); the published table
# uses them all.
read -r -a FILTERS <<< "${QUALITY_FILTERS-taubin hc windowed-sinc bilateral laplacian-cot laplacian unilateral hc-cot staircase-laplacian}"
mkdir -p "$WORK"
results="$WORK/results.jsonl"
[[ ${QUALITY_TABLE_ONLY:-0} == 1 ]] || : > "$results"

now() { date +%s.%N; }
record() {  # modes method case seconds eval.json  (modes: comma-separated)
  local mode
  for mode in ${1//,/ }; do
    jq -c --arg mode "$mode" --arg m "$2" --arg c "$3" --argjson t "$4" '{mode:$mode, method:$m, case:$c, seconds:$t,
       mean:.distance.mean, p95:.distance.p95, hausdorff:.distance.hausdorff,
       volume_ratio:.volume.ratio, normal_deg:.normals.mean_deg, flips:.flipped_faces,
       aspect_below_02:.aspect.share_below_0_2}' "$5" >> "$results"
  done
}
run_eval() {  # modes method case seconds result [input]
  local out="$WORK/$3/eval-${2// /_}-${1//,/_}.json" extra=()
  [[ -n ${6:-} ]] && extra=(--input "$6")
  # Flips need the input's face array; where the result's differs (optimize cleaned the input: merged
  # or dropped faces), they are not counted (null) rather than the whole row lost.
  "$BIN" eval "$5" "$WORK/$3/reference.ply" --json --no-self-intersections --samples "${EVAL_SAMPLES:-30000}" "${extra[@]}" > "$out" 2>/dev/null ||
    "$BIN" eval "$5" "$WORK/$3/reference.ply" --json --no-self-intersections --samples "${EVAL_SAMPLES:-30000}" > "$out" 2>/dev/null
  record "$1" "$2" "$3" "$4" "$out"
}

dirs=()
# QUALITY_TABLE_ONLY=1: print the tables of an existing WORKDIR/results.jsonl (e.g. merged runs).
[[ ${QUALITY_TABLE_ONLY:-0} == 1 ]] && PAIR_ROOTS=()
for root in "${PAIR_ROOTS[@]}"; do
  if [[ -f $root/meta.json ]]; then dirs+=("$root"); else for d in "$root"/*/; do dirs+=("${d%/}"); done; fi
done
for dir in "${dirs[@]}"; do
  c=$(basename "$dir")
  mkdir -p "$WORK/$c"
  cp "$dir/reference.ply" "$WORK/$c/reference.ply"
  input="$dir/coarse.ply"
  run_eval mesh,mask "input (MC)" "$c" 0 "$input"
  for m in "${FILTERS[@]}"; do
    t0=$(now); "$BIN" smooth "$input" "$WORK/$c/$m.ply" --method "$m" 2>/dev/null; t1=$(now)
    run_eval mesh,mask "$m" "$c" "$(echo "$t1 - $t0" | bc -l)" "$WORK/$c/$m.ply" "$input"
  done
  for interpolation in sdf catmull-rom; do
    for smooth in none windowed-sinc; do
      name="$interpolation-interpolation"; extra=()
      [[ $interpolation == sdf ]] || name="cubic-sdf-interpolation"
      if [[ $smooth != none ]]; then name="$name+$smooth"; extra=(--smooth "$smooth"); fi
      t0=$(now); "$BIN" mc "$dir/coarse_mask.nii.gz" "$WORK/$c/$name.ply" --interpolate "$interpolation" "${extra[@]}" 2>/dev/null; t1=$(now)
      run_eval mask "$name" "$c" "$(echo "$t1 - $t0" | bc -l)" "$WORK/$c/$name.ply"
    done
  done
  t0=$(now); "$BIN" mc "$dir/coarse_mask.nii.gz" "$WORK/$c/constrained-implicit.ply" --interpolate implicit 2>/dev/null; t1=$(now)
  run_eval mask "constrained-implicit" "$c" "$(echo "$t1 - $t0" | bc -l)" "$WORK/$c/constrained-implicit.ply"
  if [[ -f $dir/hr_mask.nii.gz ]]; then
    "$BIN" mc "$dir/hr_mask.nii.gz" "$WORK/$c/oracle.ply" --smooth windowed-sinc 2>/dev/null
    run_eval mask "oracle (high-res mask)" "$c" 0 "$WORK/$c/oracle.ply"
  fi
  t0=$(now); "$BIN" optimize "$dir/coarse_mask.nii.gz" "$WORK/$c/medmesh-cascade-mask.ply" --pipeline cascade "${OPTIMIZE_FLAGS[@]}" 2>/dev/null; t1=$(now)
  run_eval mask "medmesh cascade" "$c" "$(echo "$t1 - $t0" | bc -l)" "$WORK/$c/medmesh-cascade-mask.ply"
  t0=$(now); "$BIN" optimize "$input" "$WORK/$c/medmesh-cascade-mesh.ply" --pipeline cascade "${OPTIMIZE_FLAGS[@]}" 2>/dev/null; t1=$(now)
  run_eval mesh "medmesh cascade" "$c" "$(echo "$t1 - $t0" | bc -l)" "$WORK/$c/medmesh-cascade-mesh.ply" "$input"
  t0=$(now); "$BIN" optimize "$input" "$WORK/$c/medmesh-mesh.ply" "${OPTIMIZE_FLAGS[@]}" 2>/dev/null; t1=$(now)
  run_eval mesh medmesh "$c" "$(echo "$t1 - $t0" | bc -l)" "$WORK/$c/medmesh-mesh.ply" "$input"
  t0=$(now); "$BIN" optimize "$dir/coarse_mask.nii.gz" "$WORK/$c/medmesh-mask.ply" "${OPTIMIZE_FLAGS[@]}" 2>/dev/null; t1=$(now)
  run_eval mask medmesh "$c" "$(echo "$t1 - $t0" | bc -l)" "$WORK/$c/medmesh-mask.ply"
done

echo "pairs: $(jq -rs 'map(.case) | unique | length' "$results"); work dir $WORK"
for mode in mesh mask; do
  echo
  echo "### $mode mode"
  echo
  echo "| method | mean dist mm | p95 mm | Hausdorff mm | volume ratio | normal err deg | flips | q<0.2 share | time s |"
  echo "|---|---|---|---|---|---|---|---|---|"
  jq -rs --arg mode "$mode" 'map(select(.mode == $mode)) | group_by(.method) | map({m: .[0].method,
      mean: (map(.mean)|add/length), p95: (map(.p95)|add/length), h: (map(.hausdorff)|add/length),
      v: (map(.volume_ratio)|add/length), deg: (map(.normal_deg)|add/length), flips: (map(.flips // 0)|add), unchecked: (map(select(.flips == null))|length),
      q: (map(.aspect_below_02 // 0)|add/length), t: (map(.seconds)|add/length)}) | sort_by(.mean) | .[] |
    "| \(.m) | \(.mean*1000|round/1000) | \(.p95*1000|round/1000) | \(.h*1000|round/1000) | \(.v*10000|round/10000) | \(.deg*100|round/100) | \(.flips)\(if .unchecked > 0 then " (\(.unchecked) unchecked)" else "" end) | \(.q*1000|round/1000) | \(.t*100|round/100) |"' "$results"
  echo
  echo "per case: medmesh mean / best other mean (method), medmesh normal / best other normal, medmesh volume ratio"
  echo "  (oracle: medmesh mean / oracle mean)"
  jq -rs --arg mode "$mode" 'map(select(.mode == $mode and .method != "input (MC)")) | group_by(.case) | .[] |
    (map(select(.method == "medmesh"))[0]) as $me | (map(select(.method != "medmesh" and (.method | startswith("oracle") | not))) | min_by(.mean)) as $best |
    (map(select(.method != "medmesh" and (.method | startswith("oracle") | not))) | min_by(.normal_deg)) as $bestn |
    (map(select(.method | startswith("oracle")))[0]) as $oracle |
    "  \(.[0].case): \($me.mean/$best.mean*1000|round/1000) (\($best.method)), \($me.normal_deg/$bestn.normal_deg*1000|round/1000) (\($bestn.method)), \($me.volume_ratio*10000|round/10000)\(if $oracle then ", oracle \($me.mean/$oracle.mean*100|round/100)" else "" end)"' "$results"
  jq -rs --arg mode "$mode" 'map(select(.mode == $mode and .method != "input (MC)")) | group_by(.case) |
    map((map(select(.method == "medmesh"))[0]) as $me | (map(select(.method != "medmesh" and (.method | startswith("oracle") | not))) | min_by(.mean)) as $best |
        (map(select(.method != "medmesh" and (.method | startswith("oracle") | not))) | min_by(.normal_deg)) as $bestn |
        {d: ($me.mean/$best.mean), n: ($me.normal_deg/$bestn.normal_deg), worse: ($me.mean > $best.mean)}) |
    "  mean over cases: distance ratio \(map(.d)|add/length*1000|round/1000), normal ratio \(map(.n)|add/length*1000|round/1000), cases worse than the best: \(map(select(.worse))|length)"' "$results"
done
echo
echo "mesh upload / mask upload, medmesh default: mean distance ratio, normal error ratio"
jq -rs 'map(select(.method == "medmesh")) | group_by(.case) | .[] | (map(select(.mode == "mesh"))[0]) as $mesh |
  (map(select(.mode == "mask"))[0]) as $mask | "  \(.[0].case): \($mesh.mean/$mask.mean*1000|round/1000), \($mesh.normal_deg/$mask.normal_deg*1000|round/1000)"' "$results"
