#!/usr/bin/env bash
# Hardware in the loop, Modbus: sim-modbus-drives (a 7-axis CiA 402 gateway on
# Modbus TCP), servo-controller on its Modbus backend and vision-server
# --test-stream, separate processes on their real interfaces. Checks: the axes
# are enabled and move as asked; an injected axis fault stops the arm with the
# decoded reason; an ENABLE resets it and servoing resumes.
set -euo pipefail
bin=${1:?usage: modbus_cell_test.sh BIN_DIR}
src=$(cd "$(dirname "$0")/../.." && pwd)
name=modbus-cell
. "$(dirname "$0")/cell_common.sh"
start_deg="5,30,-10,-75,10,45,-5"
"$bin/sim-modbus-drives" --port 0 --watchdog-ms 500 --start-deg "$start_deg" --fault-axis 3 --fault-code 0x7305 \
  > "$work/gateway.out" 2>&1 &
gw_pid=$!; pids+=("$gw_pid")
wait_for "$work/gateway.out" "listening on"
gw_port=$(grep -o 'listening on [^ ,]*' "$work/gateway.out" | sed 's/.*://')
write_configs "$(printf 'drives:\n  backend: modbus\n  modbus:\n    uri: tcp://127.0.0.1:%s\n    cycle_ms: 2' "$gw_port")"
start_controller
echo "ok: servo-controller configured and enabled 7 axes over Modbus TCP"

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
