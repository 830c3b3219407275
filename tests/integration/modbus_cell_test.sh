#!/usr/bin/env bash
# Hardware in the loop, Modbus: sim-modbus-drives (a 7-axis CiA 402 gateway on
# Modbus TCP), servo-controller on its Modbus backend and vision-server
# --test-stream, separate processes on their real interfaces. Checks: the axes
# are enabled and move as asked; an injected axis fault stops the arm with the
# decoded reason; an ENABLE resets it and servoing resumes.
set -euo pipefail
bin=${1:?usage: modbus_cell_test.sh BIN_DIR}
src=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/vvs-modbus-cell.XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$work"; }
trap cleanup EXIT
fail=0
wait_for() {  # wait_for FILE PATTERN
  for _ in $(seq 150); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  echo "FAIL: timed out waiting for '$2' in $1"; cat "$1"; return 1
}
start_deg="5,30,-10,-75,10,45,-5"
"$bin/sim-modbus-drives" --port 0 --watchdog-ms 500 --start-deg "$start_deg" --fault-axis 3 --fault-code 0x7305 \
  > "$work/gateway.out" 2>&1 &
gw_pid=$!; pids+=("$gw_pid")
wait_for "$work/gateway.out" "listening on"
gw_port=$(grep -o 'listening on [^ ,]*' "$work/gateway.out" | sed 's/.*://')
base=$((20000 + RANDOM % 20000))
link() { printf 'link:\n  bind_port: %s\n  peer_port: %s\n  key_file: link.key\n' "$1" "$2"; }
{ link "$base" "$((base + 1))"
  printf 'robot: %s/hw/robots/iiwa14.yaml\n' "$src"
  printf 'control: {period_ms: 1.0, max_step_mm: 20, max_step_deg: 5}\ntelemetry: {rate_hz: 100}\n'
  printf 'realtime: {priority: %s, cpu: -1, lock_memory: true}\n' "${VVS_RT_PRIORITY:-50}"
  printf 'drives:\n  backend: modbus\n  modbus:\n    uri: tcp://127.0.0.1:%s\n    cycle_ms: 2\n' "$gw_port"
} > "$work/servo-controller.yaml"
{ link "$((base + 1))" "$base"
  echo 'test_stream: {commands: 150, cycle_ms: 10, jitter_percent: 20, step_mm: [0.1, -0.05, 0.05], step_deg: [0.02, 0.02, 0.05]}'
} > "$work/vision-server.yaml"
"$bin/vvs-keygen" --force "$work/link.key" > /dev/null
"$bin/servo-controller" --config "$work/servo-controller.yaml" \
  > "$work/controller.out" 2> "$work/controller.log" &
ctl_pid=$!; pids+=("$ctl_pid")
wait_for "$work/controller.out" "listening on" || { cat "$work/controller.log"; exit 1; }
echo "ok: servo-controller configured and enabled 7 axes over Modbus TCP"

stream() {  # stream N WHAT
  "$bin/vision-server" --config "$work/vision-server.yaml" --test-stream > "$work/vs$1.out" 2>&1 || true
  grep -q " acknowledged=yes" "$work/vs$1.out" && echo "ok: $2" ||
    { echo "FAIL: $2"; cat "$work/vs$1.out"; fail=1; }
}
stream 1 "first stream acknowledged"
kill -USR1 "$gw_pid"
for _ in $(seq 100); do grep -q "0x7305" "$work/controller.log" && break; sleep 0.1; done
if grep -q "fault drive: a drive reported a fault: .*axis 3.*0x7305.*position encoder error" "$work/controller.log"; then
  echo "ok: axis fault reported with its decoded code"
else echo "FAIL: no decoded axis fault in the controller log"; fail=1; fi
stream 2 "re-enabled after the fault"
kill -TERM "$ctl_pid"; wait "$ctl_pid" || { echo "FAIL: servo-controller exit status"; fail=1; }
grep -q " state=holding" "$work/controller.out" || { echo "FAIL: controller not holding at the end"; fail=1; }
moved=$(grep -o 'hand_moved_mm=\[[^]]*\]' "$work/controller.out" | tr -d '[]' | cut -d= -f2)
awk -v v="$moved" 'BEGIN { split(v, a, ", "); exit !(sqrt(a[1]^2 + a[2]^2 + a[3]^2) > 15) }' &&
  echo "ok: the hand moved ($moved mm over two streams)" || { echo "FAIL: hand moved $moved mm"; fail=1; }
[ $fail -eq 0 ] || { echo "--- controller log"; tail -30 "$work/controller.log"; cat "$work/gateway.out"; exit 1; }
echo "modbus cell: all checks passed"
