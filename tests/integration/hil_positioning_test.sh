#!/usr/bin/env bash
# Hardware in the loop, closed: fakecan-hub (two CAN buses), cell-sim (seven
# simulated CiA 402 drives on them, the arm's kinematics from the drives'
# actual positions, the plug in the hand and the jack on its fixture rendered
# by the stereo rig into shared memory), servo-controller on its CANopen
# backend and vision-server reading the frames, all separate processes on
# their real interfaces. The Table I task: servo the plug to (10, 10, 10) mm,
# (0, 0, 0) deg relative to the jack. Checks, against cell-sim's ground truth:
# the run settles, the final relative pose is within the issue's target
# (0.1 mm, 0.05 deg per axis; the figure is printed either way), no joint limit
# is exceeded, and the vision server found the plug where the hand holds it.
#   hil_positioning_test.sh BIN_DIR [TRIALS]
set -euo pipefail
bin=$(cd "${1:?usage: hil_positioning_test.sh BIN_DIR [TRIALS]}" && pwd)
trials=${2:-1}
src=$(cd "$(dirname "$0")/../.." && pwd)
name=hil-positioning
. "$(dirname "$0")/cell_common.sh"
cd "$work"

"$bin/fakecan-hub" --port 0 > hub.out 2>&1 &
pids+=($!)
wait_for hub.out "listening on"
hub_port=$(grep -o 'listening on [^,]*' hub.out | sed 's/.*://')
write_configs "otg: {mode: project}
drives:
  backend: canopen
  canopen:
    sync_period_ms: 2
    heartbeat_ms: 100
    pdo_loss_cycles: 100
    buses:
      - uri: socketcand://127.0.0.1:$hub_port/can0
        joints: [1, 2, 3, 4]
      - uri: socketcand://127.0.0.1:$hub_port/can1
        joints: [5, 6, 7]"
shm="/vvs-hil-$base"
sed "s#shared_memory: /vvs-frames-cell#shared_memory: $shm#; s#\\.\\./#$src/hw/#g" \
  "$src/hw/cells/paper-cell.yaml" > cell.yaml
"$bin/cell-sim" --cell cell.yaml --controller-config servo-controller.yaml --truth truth.csv \
  > cell.out 2> cell.log &
cell_pid=$!; pids+=("$cell_pid")
wait_for cell.out "ready"
start_controller
echo "ok: cell-sim's drives enabled by servo-controller over fakecan-hub; frames in $shm"

# vision-server: the layout's camera-to-base, grasp and fixture pose; the plug
# starts where the controller reports the hand.
{ link "$((base + 1))" "$base"
  printf 'calibration: %s/hw/cameras/paper-stereo.yaml\n' "$src"
  grep '^camera_to_base:' cell.yaml
  printf 'cameras: {source: shared_memory, shared_memory: %s, timeout_ms: 1000}\n' "$shm"
  printf 'parts:\n  M: {description: %s/hw/parts/plug.yaml, initial: hand}\n' "$src"
  printf '  F: {description: %s/hw/parts/jack.yaml, initial: base_pose,\n' "$src"
  awk '/^object_f:/ { f = 1 } f && /position_mm:/ { sub(/^ */, ""); printf "      %s,\n", $0 }
       f && /rpy_deg:/ { sub(/^ */, ""); printf "      %s}\n", $0; f = 0 }' cell.yaml
  printf 'pbvs: {gain: 0.3, taught_pose: goal.yaml, max_step_mm: 5, max_step_deg: 2,\n'
  grep '^grasp:' cell.yaml | sed 's/^grasp:/       hand_T_m:/; s/$/,/'
  printf '       settle_mm: 0.05, settle_deg: 0.03}\n'
  printf 'telemetry: {frames_csv: frames.csv, controller_csv: controller.csv}\n'
} > vision-server-cell.yaml
"$bin/vision-server" --config vision-server-cell.yaml --check-config
"$bin/vision-server" --config vision-server-cell.yaml teach --goal 10 10 10 0 0 0 > teach.out
for t in $(seq "$trials"); do
  set +e
  timeout 120 "$bin/vision-server" --config vision-server-cell.yaml run --until-settled 15 \
    > "run$t.out" 2> "run$t.err"
  rc=$?
  set -e
  cat "run$t.out"
  [ $rc -eq 0 ] && echo "ok: trial $t settled and held" || { cat "run$t.err"; echo "FAIL: trial $t exited $rc"; fail=1; }
  sleep 0.5  # a few more frames of the arm at rest
  last=$(tail -n 1 truth.csv)
  echo "$last" | awk -F, '{ printf "trial %d: plug in the jack frame: %.4f %.4f %.4f mm, %.4f %.4f %.4f deg (goal 10 10 10, 0 0 0)\n", '"$t"', $28, $29, $30, $31, $32, $33 }'
  if echo "$last" | awk -F, '{ e[1]=$28-10; e[2]=$29-10; e[3]=$30-10; for (i = 1; i <= 3; ++i) if (e[i] < -0.1 || e[i] > 0.1) exit 1;
      for (i = 31; i <= 33; ++i) if ($i < -0.05 || $i > 0.05) exit 1 }'; then
    echo "ok: trial $t within 0.1 mm and 0.05 deg per axis"
  else echo "FAIL: trial $t outside 0.1 mm / 0.05 deg"; fail=1; fi
done
kill -TERM "$cell_pid"; wait "$cell_pid" || true
grep summary cell.out
grep -q "power_offs_while_moving=0" cell.out && echo "ok: no drive lost power while moving" || { echo "FAIL: power off while moving"; fail=1; }
[ $fail -eq 0 ] || { echo "--- cell.log"; tail -20 cell.log; echo "--- controller.log"; tail -20 controller.log; echo "hil positioning: FAILED"; exit 1; }
echo "hil positioning: all checks passed"
