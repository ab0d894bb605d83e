#!/usr/bin/env bash
# Replicas on one Redis (docs/scaling.md), measured with real processes:
#   throughput: the same JOBS jobs through one replica pinned to one core, then through two replicas
#               pinned to one core each; prints the speed-up (target >= 1.8);
#   soak:       two replicas, 8 clients for SOAK_WARMUP_S then SOAK_S seconds, mixed inputs (masks and
#               meshes of three phantoms), each job posted to one replica, polled and fetched on the
#               other, its bytes compared with that input's single-process answer; RSS of each replica
#               and Redis memory sampled under load and at idle; at the end no key may outlive the TTL.
#   bench/redis_scale.sh [BUILD_DIR]   (BENCH=throughput|soak|both, JOBS=96, ROUNDS=3, SOAK_WARMUP_S=60,
#                                        SOAK_S=600)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build}" && pwd)"
mode="${BENCH:-both}"
jobs="${JOBS:-96}"
soak_s="${SOAK_S:-600}"
cli="$build/cli/medmesh"
server="$build/server/medmeshd"
command -v redis-server >/dev/null || { echo "redis-server is not installed (apt-get install redis-server)" >&2; exit 1; }
(($(nproc) >= 2)) || { echo "needs two cores" >&2; exit 1; }
work="$(mktemp -d)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do { kill -9 "$p" && wait "$p"; } 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT

# Inputs: the coarse mask and the staircase surface of three phantoms (six inputs, 0.1–1.5 s each).
"$cli" synth "$work/synth" --count 3 --kinds blob,vessels,torus --seed 5 >/dev/null 2>&1
inputs=() types=()
for d in "$work"/synth/*/; do
  inputs+=("$d/coarse_mask.nii.gz") types+=("application/gzip")
  inputs+=("$d/coarse.ply") types+=("application/x-ply")
done

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
password="bench-$(od -An -N8 -tx1 /dev/urandom | tr -d ' \n')"
redis_port=$(free_port)
redis-server --port "$redis_port" --bind 127.0.0.1 --save "" --appendonly no --requirepass "$password" \
  --maxmemory 2gb --maxmemory-policy noeviction >/dev/null &
pids+=($!)
rcli() { redis-cli -p "$redis_port" -a "$password" --no-auth-warning "$@"; }
for _ in $(seq 100); do [[ $(rcli ping 2>/dev/null) == PONG ]] && break; sleep 0.05; done

# start_replica NAME CPU PREFIX [flags…]: a replica pinned to one core; sets port_NAME and pid_NAME.
start_replica() {
  local name=$1 cpu=$2 prefix=$3
  shift 3
  rm -f "$work/port.$name"
  MEDMESHD_REDIS_PASSWORD="$password" taskset -c "$cpu" "$server" --port 0 --port-file "$work/port.$name" \
    --workers 1 --threads-per-job 1 --queue 256 --log-level warn --redis "redis://127.0.0.1:$redis_port" \
    --redis-prefix "$prefix" "$@" 2>"$work/log.$name" &
  local pid=$!
  pids+=("$pid")
  for _ in $(seq 400); do [[ -s "$work/port.$name" ]] && break; sleep 0.05; done
  printf -v "port_$name" '%s' "$(cat "$work/port.$name")"
  printf -v "pid_$name" '%s' "$pid"
}
stop_replica() { kill "$1" 2>/dev/null || true; wait "$1" 2>/dev/null || true; }
state() { curl -sS "http://127.0.0.1:$1/v1/jobs/$2" | jq -r '.state // "missing"'; }

# The known answers: each input once, synchronously, by a replica of its own.
start_replica ref 0 ref
known=()
for i in "${!inputs[@]}"; do
  known+=("$(curl -fsS -H "Content-Type: ${types[$i]}" --data-binary @"${inputs[$i]}" \
    "http://127.0.0.1:$port_ref/v1/optimize" | sha256sum | cut -c1-64)")
done
stop_replica "$pid_ref"
echo "inputs: ${#inputs[@]} (3 phantoms × mask and mesh); redis-server $(redis-server --version | awk '{print $3}')"

# run_batch PORT… : submits JOBS jobs round robin over the ports, waits for all, checks every result;
# prints the wall seconds.
run_batch() {
  local ports=("$@") ids=() idx=() posts=() t0 t1
  for ((j = 0; j < jobs; j++)); do
    local i=$((j % ${#inputs[@]}))
    ((j)) && posts+=(--next)
    posts+=(-fsS -H "Content-Type: ${types[$i]}" --data-binary @"${inputs[$i]}"
      "http://127.0.0.1:${ports[$((j % ${#ports[@]}))]}/v1/jobs")
    idx+=("$i")
  done
  # One curl for all the posts: a process per job would take its CPU from the replicas' cores.
  t0=$(date +%s.%N)
  mapfile -t ids < <(curl "${posts[@]}" | jq -r .id)
  ((${#ids[@]} == jobs)) || { echo "only ${#ids[@]} of $jobs jobs were accepted" >&2; exit 1; }
  local pending=$jobs
  while ((pending > 0)); do
    sleep 0.25
    pending=$(rcli xlen "$prefix:queue")
  done
  t1=$(date +%s.%N)
  for ((j = 0; j < jobs; j++)); do
    local got
    got=$(curl -fsS "http://127.0.0.1:${ports[0]}/v1/jobs/${ids[$j]}/result" | sha256sum | cut -c1-64)
    [[ $got == "${known[${idx[$j]}]}" ]] || { echo "job ${ids[$j]}: result differs from the single-process answer" >&2; exit 1; }
  done
  echo "$t1 - $t0" | bc -l
}

if [[ $mode == throughput || $mode == both ]]; then
  # Rounds alternate the two set-ups so that both see the same background load; the median of the
  # per-round speed-ups is the result.
  start_replica one 0 one
  start_replica a 0 two
  start_replica b 1 two
  prefix=one && run_batch "$port_one" >/dev/null  # warm-up: page cache, models
  prefix=two && run_batch "$port_a" "$port_b" >/dev/null
  ratios=()
  for ((round = 1; round <= ${ROUNDS:-3}; round++)); do
    stop_replica "$pid_a" && stop_replica "$pid_b"  # idle replicas cost nothing, but keep one set at a time
    prefix=one && t_one=$(run_batch "$port_one")
    stop_replica "$pid_one"
    start_replica a 0 two && start_replica b 1 two
    prefix=two && t_two=$(run_batch "$port_a" "$port_b")
    start_replica one 0 one
    ratios+=("$(echo "$t_one / $t_two" | bc -l)")
    printf 'throughput round %d: %d jobs, 1 replica on 1 core %.2f s, 2 replicas on 1 core each %.2f s, speed-up %.2f\n' \
      "$round" "$jobs" "$t_one" "$t_two" "${ratios[-1]}"
  done
  stop_replica "$pid_one" && stop_replica "$pid_a" && stop_replica "$pid_b"
  printf 'throughput: median speed-up %.2f over %d rounds (target >= 1.8)\n' \
    "$(printf '%s\n' "${ratios[@]}" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}')" "${#ratios[@]}"
fi

if [[ $mode == soak || $mode == both ]]; then
  prefix=soak
  ttl=15
  start_replica a 0 soak --job-ttl-s "$ttl"
  start_replica b 1 soak --job-ttl-s "$ttl"
  rss() { awk '/VmRSS/ {print $2}' "/proc/$1/status"; }
  redis_mem() { rcli info memory | awk -F: '/^used_memory:/ {print $2}' | tr -d '\r'; }
  redis_clients() { rcli info clients | awk -F: '/^connected_clients:/ {print $2}' | tr -d '\r'; }
  heap() { curl -fsS "http://127.0.0.1:$1/metrics" | awk '/^medmesh_heap_in_use_bytes / {printf "%d", $2 / 1024}'; }
  # With no job in flight: RSS (KiB), Redis memory, Redis connections, heap in use (KiB) of A and B.
  idle() { echo "$(rss "$pid_a") $(rss "$pid_b") $(redis_mem) $(redis_clients) $(heap "$port_a") $(heap "$port_b")"; }
  client() {  # client N END: loops until END; one line per job: ok | mismatch | lost | busy
    local n=$1 end=$2 k=0
    while (($(date +%s) < end)); do
      local i=$(((n * 7 + k) % ${#inputs[@]})) post=$port_a poll=$port_b id s
      ((k % 2)) && post=$port_b poll=$port_a
      k=$((k + 1))
      id=$(curl -sS -H "Content-Type: ${types[$i]}" --data-binary @"${inputs[$i]}" "http://127.0.0.1:$post/v1/jobs" |
        jq -r '.id // empty')
      [[ -z $id ]] && { echo busy; sleep 1; continue; }
      while :; do
        s=$(state "$poll" "$id")
        [[ $s == queued || $s == running ]] || break
        sleep 0.2
      done
      if [[ $s != succeeded ]]; then echo "lost $s"; continue; fi
      if [[ $(curl -fsS "http://127.0.0.1:$post/v1/jobs/$id/result" | sha256sum | cut -c1-64) == "${known[$i]}" ]]; then
        echo ok
      else
        echo mismatch
      fi
      ((k % 3 == 0)) && curl -fsS -X DELETE "http://127.0.0.1:$poll/v1/jobs/$id" >/dev/null  # the rest expire
    done
  }
  clients() {  # clients SECONDS TAG: 8 clients in parallel, their outcomes in client.TAG.N
    local end=$(($(date +%s) + $1)) n
    for n in 1 2 3 4 5 6 7 8; do client "$n" "$end" >"$work/client.$2.$n" & done
    while (($(date +%s) < end)); do
      [[ $2 == soak.* ]] && echo "$(date +%s) $(rss "$pid_a") $(rss "$pid_b") $(redis_mem)" >>"$samples"
      sleep 10
    done
    wait $(jobs -p | grep -v -e "$pid_a" -e "$pid_b" -e "${pids[0]}") 2>/dev/null || true
  }
  samples="$work/samples"
  : >"$samples"
  idle_empty=$(idle)
  # Warm-up under the soak's own load (every script cached, the stream and group made, the
  # connection pools and heaps at their working size), then the idle baseline once every job expired.
  clients "${SOAK_WARMUP_S:-60}" warmup
  sleep $((ttl + 3))
  idle_before=$(idle)
  # The soak in phases, each followed by an idle snapshot: a leak grows phase after phase, a heap
  # that reached its working size (whole 2 MiB huge pages, server/main.cpp) steps and stays.
  phases=${SOAK_PHASES:-5}
  idle_phases=()
  for ((phase = 1; phase <= phases; phase++)); do
    clients $((soak_s / phases)) "soak.$phase"
    sleep $((ttl + 3))
    idle_phases+=("$(idle)")
  done
  idle_after=${idle_phases[-1]}
  left=$(rcli --scan --pattern 'soak:job:*' | wc -l)
  cat "$work"/client.warmup.* | sort | uniq -c | sed 's/^/soak warm-up outcomes: /'
  cat "$work"/client.soak.*.* | sort | uniq -c | sed 's/^/soak outcomes: /'
  # Under load RSS moves with the jobs in flight at each sample: the median of the second fifth of
  # the samples against the median of the last fifth. The idle snapshots (no job in flight, every
  # key expired) show what stays.
  python3 - "$samples" "$idle_empty" "$idle_before" "$idle_after" "${idle_phases[@]}" <<'PY'
import statistics, sys
rows = [list(map(int, l.split())) for l in open(sys.argv[1]) if l.strip()]
idle = [list(map(int, a.split())) for a in sys.argv[2:5]]
phases = [list(map(int, a.split())) for a in sys.argv[5:]]
w = max(1, len(rows) // 5)
step = max(1, len(rows) // 10)
print("soak: samples (s, RSS A KiB, RSS B KiB, Redis B):",
      "; ".join(f"{r[0] - rows[0][0]} {r[1]} {r[2]} {r[3]}" for r in rows[::step]))
for col, name in ((1, "replica A RSS"), (2, "replica B RSS"), (3, "Redis used_memory")):
    early = statistics.median(r[col] for r in rows[w:2 * w])
    late = statistics.median(r[col] for r in rows[-w:])
    top = max(r[col] for r in rows[w:])
    print(f"soak: {name} under load: {early:.0f} -> {late:.0f} ({100 * (late / early - 1):+.1f} %; "
          f"max {top}; {len(rows)} samples)")
for col, name in ((0, "replica A RSS KiB"), (1, "replica B RSS KiB"), (2, "Redis used_memory B")):
    e, b, a = idle[0][col], idle[1][col], idle[2][col]
    steps = ", ".join(str(p[col]) for p in phases)
    print(f"soak: {name} idle: at start {e}, after the warm-up {b}, after each soak phase {steps} "
          f"({100 * (a / b - 1):+.1f} % over the warm-up; last phase {100 * (a / phases[0][col] - 1):+.1f} % over the first)")
for col, name in ((4, "replica A heap in use KiB"), (5, "replica B heap in use KiB")):
    steps = ", ".join(str(p[col]) for p in phases)
    print(f"soak: {name} idle: at start {idle[0][col]}, after the warm-up {idle[1][col]}, after each soak phase {steps}")
print(f"soak: Redis connections idle: at start {idle[0][3]}, after the warm-up {idle[1][3]}, after the soak {idle[2][3]}")
PY
  echo "soak: job keys left after TTL: $left"
fi
