#!/usr/bin/env bash
# medmeshd under wrk: requests/s and p50/p95/p99 latency of POST /v1/optimize with a ~100k-face
# Draco upload at 1, 2, 4 and 8 connections, and the service's overhead against `medmesh optimize`
# on the same input and model (same thread count: --workers 1 --threads-per-job = all cores).
# Set BENCH_CONNECTIONS="" to measure only the overhead; BENCH_PIPELINE=cascade runs the paper's
# cascade (?pipeline=cascade, --pipeline cascade) instead of the default pipeline.
#   bench/server_wrk.sh [BUILD_DIR] [SECONDS_PER_RUN]     (BENCH_WORKERS=2: two workers of nproc/2 threads)
# wrk counts only requests that finish within the run, so runs should last many request latencies.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build}" && pwd)"
seconds="${2:-30}"
cli="$build/cli/medmesh"
server="$build/server/medmeshd"
model="${MEDMESH_MODEL:-$root/models/default.mmodel.json}"
command -v wrk >/dev/null || { echo "wrk is not installed (apt-get install wrk)" >&2; exit 1; }
[[ -x "$cli" && -x "$server" && -f "$model" ]] || { echo "need $cli, $server and $model" >&2; exit 1; }
pipeline="${BENCH_PIPELINE:-}"
query="${pipeline:+?pipeline=$pipeline}"
work="$(mktemp -d)"
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT

# Input: the coarse (staircase) surface of a synthetic blob, ~100k faces, as Draco.
"$cli" synth "$work/synth" --count 1 --kinds blob --hr-spacing 0.33 --seed 3 >/dev/null 2>&1
"$cli" convert "$work/synth/synth_blob_000/coarse.ply" "$work/in.drc" >/dev/null 2>&1
faces=$("$cli" inspect --json "$work/in.drc" 2>/dev/null | jq -r '.faces // empty' || true)
echo "input: $(stat -c %s "$work/in.drc") bytes of Draco${faces:+, $faces faces}; model $(basename "$model");" \
  "pipeline ${pipeline:-default}; $(nproc) cores"

models="$work/models"
mkdir -p "$models" && cp "$model" "$models/"
workers="${BENCH_WORKERS:-1}"
echo "medmeshd: --workers $workers --threads-per-job $(($(nproc) / workers))"
"$server" --port 0 --port-file "$work/port" --models "$models" --workers "$workers" --threads-per-job "$(($(nproc) / workers))" \
  --queue 16 --log-level warn 2>"$work/server.log" &
pid=$!
for _ in $(seq 200); do [[ -s "$work/port" ]] && break; sleep 0.05; done
port=$(cat "$work/port")
rss_mib() { awk -v key="$1:" '$1 == key { printf "%.0f", $2 / 1024 }' "/proc/$pid/status"; }
echo "medmeshd idle RSS $(rss_mib VmRSS) MiB (models loaded, no request yet)"

cat >"$work/post.lua" <<LUA
local f = assert(io.open("$work/in.drc", "rb"))
wrk.method = "POST"
wrk.body = f:read("*a")
f:close()
wrk.headers["Content-Type"] = "application/x-draco"
function done(summary, latency, requests)
  local s = summary.duration / 1e6
  io.write(string.format("RESULT %d %.3f %.3f %.3f %.3f %d %d\n", summary.requests, summary.requests / s,
    latency:percentile(50) / 1e6, latency:percentile(95) / 1e6, latency:percentile(99) / 1e6,
    summary.errors.status, summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout))
end
LUA
post() {
  curl -fsS -o /dev/null -w '%{time_total}' -H 'Content-Type: application/x-draco' --data-binary @"$work/in.drc" \
    "http://127.0.0.1:$port/v1/optimize$query"
}
post >/dev/null  # warm-up

# Overhead: the CLI (its total_seconds: model load, decode, optimise, encode) and one request to the
# service (curl's total), alternated so that both see the same background load; medians of 7.
cli_times=() server_times=()
for _ in 1 2 3 4 5 6 7; do
  cli_times+=("$("$cli" optimize "$work/in.drc" "$work/cli.drc" --model "$model" ${pipeline:+--pipeline "$pipeline"} --json 2>/dev/null | jq -r .total_seconds)")
  server_times+=("$(post)")
done
cli_median=$(printf '%s\n' "${cli_times[@]}" | sort -g | sed -n 4p)
server_median=$(printf '%s\n' "${server_times[@]}" | sort -g | sed -n 4p)
echo "medmesh optimize median ${cli_median} s; POST /v1/optimize median ${server_median} s ->" \
  "overhead $(echo "scale=2; 100 * ($server_median - $cli_median) / $cli_median" | bc) %"

printf '%-12s %9s %8s %9s %9s %9s %s\n' connections requests req/s p50_s p95_s p99_s errors
for c in ${BENCH_CONNECTIONS-1 2 4 8}; do
  line=$(wrk -t1 -c"$c" -d"${seconds}s" --timeout 120s -s "$work/post.lua" "http://127.0.0.1:$port/v1/optimize$query" | grep '^RESULT')
  read -r _ n rps p50 p95 p99 status_err sock_err <<<"$line"
  printf '%-12s %9s %8s %9s %9s %9s %s\n' "$c" "$n" "$rps" "$p50" "$p95" "$p99" "status=$status_err socket=$sock_err"
done
echo "medmeshd peak RSS $(rss_mib VmHWM) MiB, RSS after the runs $(rss_mib VmRSS) MiB"
