#!/usr/bin/env bash
# CiA 402 conformance of the simulated drives: fakecan-hub on a free port,
# sim-drives (seven nodes: joints 1-4 on can0, 5-7 on can1) from a minimal
# servo-controller YAML, and cia402_drive.py as the only master, against
# node 1 on can0 and node 5 on can1 (one after the other). Every process it
# starts is stopped on exit; exits non-zero if a suite run fails.
# Usage: cia402_drive_test.sh BIN_DIR    (VVS_KEEP_WORK=1 keeps the temp folder)
set -uo pipefail
bin=${1:?usage: cia402_drive_test.sh BIN_DIR}
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
python=${VVS_PYTHON:-/usr/bin/python3}   # Debian's, with python3-can; not a pyenv shim
name=cia402-conformance
. "$here/../support/processes.sh"

"$bin/fakecan-hub" --port 0 > "$work/hub.out" 2>&1 &
pids+=($!)
wait_for "$work/hub.out" "listening on" $! || exit 1
hub_port=$(grep -o 'listening on [^,]*' "$work/hub.out" | sed 's/.*://')

cat > "$work/servo-controller.yaml" <<EOF
robot: $src/hw/models/robots/iiwa14.yaml
control: {period_ms: 1.0, max_step_mm: 20, max_step_deg: 5}
drives:
  backend: canopen
  canopen:
    sync_period_ms: 2
    heartbeat_ms: 50
    buses:
      - uri: socketcand://127.0.0.1:$hub_port/can0
        joints: [1, 2, 3, 4]
      - uri: socketcand://127.0.0.1:$hub_port/can1
        joints: [5, 6, 7]
EOF
"$bin/sim-drives" --config "$work/servo-controller.yaml" > "$work/drives.out" 2>&1 &
pids+=($!)
wait_for "$work/drives.out" "ready" $! || exit 1

fail=0
for target in "can0 1" "can1 5"; do
  set -- $target
  echo "--- cia402_drive.py socketcand:127.0.0.1:$hub_port:$1 $2"
  timeout 50 "$python" "$here/cia402_drive.py" "socketcand:127.0.0.1:$hub_port:$1" "$2" \
    --master-id 0x7F --sync-ms 2 || fail=1
done
if [ $fail -ne 0 ]; then
  echo "--- sim-drives output"; tail -20 "$work/drives.out"
  echo "cia402 conformance: FAILED"; exit 1
fi
echo "cia402 conformance: all checks passed"
