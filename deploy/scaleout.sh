#!/usr/bin/env bash
# Aggregate rays per second through HAProxy with 1, 2 and 3 pathkd-servers on this
# machine (server/README.md, "Running several servers"):
#   deploy/scaleout.sh [BUILD_DIR] [-- pathkd-replay flags]
# Each run starts N servers and HAProxy (deploy/haproxy.cfg with this run's ports) on
# loopback, replays the procedural scene with 12 clients for 10 s through the balancer,
# prints the replay's summary line, and stops everything.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
shift || true
[[ "${1:-}" == "--" ]] && shift
replay_flags=("$@")
((${#replay_flags[@]})) || replay_flags=(--clients 12 --seconds 10)
work="$(mktemp -d /tmp/pathkd-scaleout-XXXXXX)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

for n in 1 2 3; do
  servers=()
  for i in $(seq 1 "$n"); do
    port="$(free_port)"
    "$build/server/pathkd-server" --listen "127.0.0.1:$port" --log-level warn >"$work/server$i.log" 2>&1 &
    pids+=($!)
    servers+=("127.0.0.1:$port")
  done
  for s in "${servers[@]}"; do
    until python3 -c "import socket,sys; socket.create_connection(('127.0.0.1',int(sys.argv[1])),1)" "${s#*:}" 2>/dev/null; do sleep 0.2; done
  done
  front="$(free_port)"
  awk -v front="$front" -v list="${servers[*]}" '
    $1 == "bind" { print "    bind 127.0.0.1:" front; next }
    $1 == "server" { if (!done) { n = split(list, s, " "); for (i = 1; i <= n; ++i) print "    server pathkd" i " " s[i]; done = 1 } next }
    { print }' deploy/haproxy.cfg >"$work/haproxy.cfg"
  haproxy -db -f "$work/haproxy.cfg" >"$work/haproxy.log" 2>&1 &
  hp=$!
  pids+=("$hp")
  sleep 2  # two passing health checks
  "$build/clients/replay/pathkd-replay" --server "127.0.0.1:$front" "${replay_flags[@]}" \
    --json "$work/replay$n.json" >"$work/replay$n.log" 2>&1 || { cat "$work/replay$n.log"; exit 1; }
  python3 - "$n" "$work/replay$n.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[2]))
print(f"{sys.argv[1]} server(s): {s['clients']} clients, {s['frames']} frames, "
      f"{s['rays_per_second']:.3g} rays/s, fps per client {s['fps']:.2f}, "
      f"build p50 {s['build_ms_p50']:.1f} ms, misordered {s['misordered']}, errors {s['error_replies']}")
PY
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  pids=()
done
