#!/usr/bin/env bash
# One medmeshd at saturation for SOAK_S seconds (reliability issue): 8 clients on loopback, each
# looping over mixed inputs and calls — synchronous optimize and asynchronous jobs (some with an
# Idempotency-Key, some deleted, the rest left to expire), masks and meshes of four phantoms and a
# Draco mesh — with a queue small enough that 503 backpressure happens. Every 200 answer
# is compared with that input's known bytes; every other status is counted. RSS, open descriptors
# and threads of the service are sampled every 10 s; growth is the last fifth of the samples
# against the second fifth (the first is the warm-up).
#   bench/soak.sh [BUILD_DIR]     (SOAK_S=1800, CLIENTS=8)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build}" && pwd)"
soak_s="${SOAK_S:-1800}"
clients="${CLIENTS:-8}"
cli="$build/cli/medmesh"
server="$build/server/medmeshd"
for tool in curl jq python3; do command -v "$tool" >/dev/null || { echo "$tool is not installed" >&2; exit 1; }; done
work="$(mktemp -d)"
pid=""
trap '[[ -n $pid ]] && { kill -9 "$pid" && wait "$pid"; } 2>/dev/null; rm -rf "$work"' EXIT

"$cli" synth "$work/synth" --count 4 --kinds blob,vessels,torus,bone --seed 17 >/dev/null 2>&1
inputs=() types=() queries=()
for d in "$work"/synth/*/; do
  inputs+=("$d/coarse_mask.nii.gz") types+=("application/gzip") queries+=("")
  inputs+=("$d/coarse.ply") types+=("application/x-ply") queries+=("?pipeline=cascade")
done
"$cli" convert "${inputs[1]}" "$work/mesh.drc" >/dev/null 2>&1
inputs+=("$work/mesh.drc") types+=("application/x-draco") queries+=("?stages=1")

"$server" --port 0 --port-file "$work/port" --workers 2 --threads-per-job 1 --queue 4 --job-ttl-s 20 \
  --log-level warn 2>"$work/log" &
pid=$!
for _ in $(seq 400); do [[ -s "$work/port" ]] && break; sleep 0.05; done
url="http://127.0.0.1:$(cat "$work/port")"
known=()
for i in "${!inputs[@]}"; do
  known+=("$(curl -fsS -H "Content-Type: ${types[$i]}" --data-binary @"${inputs[$i]}" "$url/v1/optimize${queries[$i]}" |
    sha256sum | cut -c1-64)")
done
echo "soak: ${#inputs[@]} inputs ($(stat -c %s "${inputs[@]}" | tr '\n' ' ')bytes), $clients clients, ${soak_s} s"

end=$(($(date +%s) + soak_s))
client() {  # one line per call: "<kind> <status> ok|mismatch"
  local n=$1 k=0
  while (($(date +%s) < end)); do
    local i=$(((n * 5 + k) % ${#inputs[@]})) kind=$(((n + k) % 3)) code body
    k=$((k + 1))
    if ((kind == 0)); then  # synchronous
      code=$(curl -sS -o "$work/body.$n" -w '%{http_code}' -H "Content-Type: ${types[$i]}" \
        --data-binary @"${inputs[$i]}" "$url/v1/optimize${queries[$i]}")
      if [[ $code == 200 ]]; then
        [[ $(sha256sum <"$work/body.$n" | cut -c1-64) == "${known[$i]}" ]] && echo "sync 200 ok" || echo "sync 200 mismatch"
      else
        echo "sync $code"
        [[ $code == 503 ]] && sleep 0.5
      fi
      continue
    fi
    local key=()
    ((kind == 2)) && key=(-H "Idempotency-Key: soak-$n-$k")
    code=$(curl -sS -o "$work/job.$n" -w '%{http_code}' "${key[@]}" -H "Content-Type: ${types[$i]}" \
      --data-binary @"${inputs[$i]}" "$url/v1/jobs${queries[$i]}")
    if [[ $code != 202 ]]; then
      echo "job-submit $code"
      [[ $code == 503 ]] && sleep 0.5
      continue
    fi
    local id s
    id=$(jq -r .id <"$work/job.$n")
    if ((kind == 2)); then  # the retry a client makes after a lost answer: the same job
      [[ $(curl -sS "${key[@]}" -H "Content-Type: ${types[$i]}" --data-binary @"${inputs[$i]}" \
        "$url/v1/jobs${queries[$i]}" | jq -r .id) == "$id" ]] || echo "job-retry other-job"
    fi
    while :; do
      s=$(curl -sS "$url/v1/jobs/$id" | jq -r '.state // "missing"')
      [[ $s == queued || $s == running ]] || break
      sleep 0.2
    done
    if [[ $s != succeeded ]]; then echo "job-state $s"; continue; fi
    code=$(curl -sS -o "$work/body.$n" -w '%{http_code}' "$url/v1/jobs/$id/result")
    if [[ $code == 200 && $(sha256sum <"$work/body.$n" | cut -c1-64) == "${known[$i]}" ]]; then
      echo "job 200 ok"
    else
      echo "job $code mismatch"
    fi
    ((k % 2)) && curl -sS -o /dev/null -X DELETE "$url/v1/jobs/$id"  # the rest expire
  done
}
for n in $(seq "$clients"); do client "$n" >"$work/client.$n" & done
samples="$work/samples"
: >"$samples"
while (($(date +%s) < end)); do
  echo "$(date +%s) $(awk '/VmRSS/ {print $2}' "/proc/$pid/status") $(ls "/proc/$pid/fd" | wc -l)" \
    "$(awk '/Threads/ {print $2}' "/proc/$pid/status")" >>"$samples"
  sleep 10
done
wait $(jobs -p | grep -v "^$pid$") 2>/dev/null || true
kill -0 "$pid" || { echo "soak: medmeshd died" >&2; exit 1; }
cat "$work"/client.* | sort | uniq -c | sed 's/^/soak outcomes: /'
python3 - "$samples" <<'PY'
import sys
rows = [list(map(int, l.split())) for l in open(sys.argv[1]) if l.strip()]
w = max(1, len(rows) // 5)
step = max(1, len(rows) // 10)
print("soak: samples (s, RSS KiB, fds, threads):", "; ".join(f"{r[0] - rows[0][0]} {r[1]} {r[2]} {r[3]}" for r in rows[::step]))
for col, name in ((1, "RSS KiB"), (2, "open descriptors"), (3, "threads")):
    early = sum(r[col] for r in rows[w:2 * w]) / w
    late = sum(r[col] for r in rows[-w:]) / w
    print(f"soak: {name}: {early:.1f} -> {late:.1f} ({100 * (late / early - 1):+.1f} % after warm-up; "
          f"min {min(r[col] for r in rows[w:])}, max {max(r[col] for r in rows[w:])}; {len(rows)} samples)")
PY
grep -c '"level":"error"' "$work/log" | sed 's/^/soak: error records in the service log: /' || true
