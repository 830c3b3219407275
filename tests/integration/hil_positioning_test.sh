#!/usr/bin/env bash
# Hardware in the loop, closed: fakecan-hub (two CAN buses), cell-sim (seven
# simulated CiA 402 drives on them, the arm's kinematics from the drives'
# actual positions, the plug in the hand and the jack on its fixture rendered
# by the stereo rig into shared memory), servo-controller on its CANopen
# backend and vision-server reading the frames, all separate processes on
# their real interfaces. Two tasks:
#   relative (CI, a few seconds of cell time): teach the plug's pose relative
#     to the jack where it stands, ask for 3 mm more along the jack's x, servo;
#     cell-sim's ground truth must show the plug moved by (3, 0, 0) mm in the
#     jack's frame (within 0.3 mm, 0.5 deg), the run settled and held;
#   table1: the paper's Table I goal, (10, 10, 10) mm, (0, 0, 0) deg relative to
#     the jack, judged against the target (0.1 mm, 0.05 deg per axis);
#     VVS_HIL_GUARD="MM DEG" (CI): fail only beyond this, reporting a trial
#     between the target and the guard as outside the target;
#   tracking: the Table II experiment: the jack moves along the Table II path
#     (14 s) while the hand keeps the taught relative pose; the tracking error
#     over time (cell-sim's truth), the jack's speed and the image rate are
#     printed, and the error must stay bounded (5 mm, 3 deg);
#   fault: the relative move, but a fault strikes while the arm servoes
#     (VVS_HIL_FAULT): drive (default): cell-sim's joint 5 raises EMCY 0x7305;
#     bus: fakecan-hub takes can1 bus-off for 300 ms (CANopen only). The
#     controller stops, vision-server stops all motion and exits 3 naming the
#     reason; a restarted vision-server re-enables the drives and completes the
#     move without a jump (the drives' following error stays small).
#     vision: vision-server is killed (SIGKILL) while servoing: the
#     controller's watchdog stops the arm and holds, saying why in its log; a
#     restarted vision-server completes the move.
#     controller: servo-controller is killed (SIGKILL): vision-server stops on
#     the telemetry's silence (exit 3), the drives' heartbeat consumers stop
#     the arm; a new controller configures them and the next run completes.
#     cell: cell-sim is killed (the cell loses power): the controller stops on
#     the lost bus (exit 3 with its reason); cell-sim again from the joints
#     where the arm stood, and a new controller, complete the move.
#   camera: the relative move with an event in cell-sim's cameras while the
#     arm servoes (VVS_HIL_FAULT): dropout (default), the cameras dark for
#     1.5 s; occlusion, a bar in front of the plug for 1.5 s; leave, the jack
#     leaves the view and comes back (3 s). vision-server holds (camera lost,
#     ObjectM or ObjectF lost), then completes the move.
# Both: no drive loses power while moving; figures are printed either way.
# BACKEND modbus puts cell-sim's drives behind a Modbus TCP gateway instead.
# VVS_HIL_GAIN, VVS_HIL_FINE_GAIN, VVS_HIL_MAX_STEP_MM, VVS_HIL_MAX_STEP_DEG tune
# the servo (0.3, no fine approach, and steps of 5 mm / 2 deg; table1: fine gain
# 0.1 within 1 mm / 0.5 deg, steps of 1.5 mm / 0.5 deg, which keeps the plug
# tracked on the 70 mm, 30 deg approach). VVS_HIL_FEED_FORWARD_MS: ObjectF's
# velocity feed-forward time constant (tracking: 250 ms; 0: off, the others). VVS_HIL_METHOD picks the estimator (ours);
# VVS_HIL_START="x y z roll pitch yaw" (mm, deg) where the plug starts in the
# jack's frame (the cell's start_m_in_f); VVS_HIL_FRAMES bounds each run (600);
# VVS_HIL_OTG: the controller's trajectory generator, project (default) or paper.
# VVS_HIL_OUT=DIR keeps the CSVs and outputs there with result.txt (one line:
# task backend method start, the final error per axis, settled or unsettled,
# and pass or FAIL), for
# bringup/cell-experiments.
#   hil_positioning_test.sh BIN_DIR [relative|table1|tracking|fault|camera] [TRIALS] [canopen|modbus]
set -euo pipefail
bin=$(cd "${1:?usage: hil_positioning_test.sh BIN_DIR [relative|table1] [TRIALS]}" && pwd)
task=${2:-relative}
trials=${3:-1}
backend=${4:-canopen}
step_mm=5 step_deg=2 settle_mm=0.1 settle_deg=0.1 fine_gain=0
otg_mode=${VVS_HIL_OTG:-project}
# table1 settles at a quarter of its target (0.1 mm, 0.05 deg): the run ends the
# first frame the last 10 estimates' mean is within, and with the fine gain's
# slow approach that mean is then still on the side it came from (at half the
# target, 0.01-0.02 deg of rx remained in every run).
[ "$task" = table1 ] && { step_mm=1.5; step_deg=0.5; settle_mm=0.025; settle_deg=0.0125; fine_gain=0.1; }
src=$(cd "$(dirname "$0")/../.." && pwd)
name=hil-positioning
[ -z "${VVS_HIL_OUT:-}" ] || { mkdir -p "$VVS_HIL_OUT"; VVS_HIL_OUT=$(cd "$VVS_HIL_OUT" && pwd); }
. "$(dirname "$0")/cell_common.sh"
cd "$work"

if [ "$backend" = modbus ]; then
  gw_port=$((base + 2))
  write_configs "$(printf 'otg: {mode: %s}\ndrives:\n  backend: modbus\n  modbus:\n    uri: tcp://127.0.0.1:%s\n    cycle_ms: 2' "$otg_mode" "$gw_port")"
else
  "$bin/fakecan-hub" --port 0 > hub.out 2>&1 &
  pids+=($!)
  wait_for hub.out "listening on"
  hub_port=$(grep -o 'listening on [^,]*' hub.out | sed 's/.*://')
  write_configs "otg: {mode: $otg_mode}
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
fi
shm="/vvs-hil-$base"
sed "s#shared_memory: /vvs-frames-cell#shared_memory: $shm#; s#\\.\\./#$src/hw/models/#g" \
  "$src/hw/models/cells/paper-cell.yaml" > cell.yaml
# The tracking run holds the plug 25 mm over the socket, tilted as at the
# Table I start: 60 mm away the jack's 81 deg turn swings it out of view, and
# at the Table I goal itself it covers the jack in the left image and the path
# bends the wrist through 100 deg. Here, tracked ideally at the cell's arm
# angle, every joint stays 25 deg inside its limits, the wrist 18 deg from
# straight, and the plug 59 px inside the left image.
[ "$task" = tracking ] && : "${VVS_HIL_START:=10 10 25 -15 10 20}"
[ -z "${VVS_HIL_START:-}" ] || {
  read -r sx sy sz sr sp sw <<< "$VVS_HIL_START"
  sed -i "s#^start_m_in_f:.*#start_m_in_f: {position_mm: [$sx, $sy, $sz], rpy_deg: [$sr, $sp, $sw]}#" cell.yaml
}
fault_kind=${VVS_HIL_FAULT:-drive}
[ "$task" = camera ] && fault_kind=${VVS_HIL_FAULT:-dropout}
[ "$fault_kind" = bus ] && [ "$backend" = modbus ] && { echo "FAIL: bus faults are fakecan-hub's (CANopen)"; exit 1; }
printf 'events:\n  - {at_s: 0.0, drive_fault: {joint: 5, code: "0x7305"}}\n' > fault.yaml
printf 'events:\n  - {at_s: 0.0, object_f_motion: table2}\n' > tracking.yaml
case "$fault_kind" in
  occlusion) printf 'events:\n  - {at_s: 0.0, occlusion_ms: 1500}\n' > camera.yaml ;;
  leave) printf 'events:\n  - {at_s: 0.0, object_f_motion: leave-view}\n' > camera.yaml ;;
  *) printf 'events:\n  - {at_s: 0.0, camera_dropout_ms: 1500}\n' > camera.yaml ;;
esac
script=()
[ "$task" = fault ] && [ "$fault_kind" = drive ] && script=(--script fault.yaml --script-on-sigusr1)
[ "$task" = tracking ] && script=(--script tracking.yaml --script-on-sigusr1)
[ "$task" = camera ] && script=(--script camera.yaml --script-on-sigusr1)
frames=${VVS_HIL_FRAMES:-600}
"$bin/cell-sim" --cell cell.yaml --controller-config servo-controller.yaml --truth truth.csv \
  "${script[@]}" > cell.out 2> cell.log &
cell_pid=$!; pids+=("$cell_pid")
wait_for cell.out "ready"
start_controller
echo "ok: cell-sim's drives ($backend) enabled by servo-controller; frames in $shm"

# vision-server: the layout's camera-to-base, grasp and fixture pose; the plug
# starts where the controller reports the hand.
{ link "$((base + 1))" "$base"
  printf 'calibration: %s/hw/models/cameras/paper-stereo.yaml\n' "$src"
  grep '^camera_to_base:' cell.yaml
  printf 'cameras: {source: shared_memory, shared_memory: %s, timeout_ms: 1000}\n' "$shm"
  printf 'parts:\n  M: {description: %s/hw/models/parts/plug.yaml, initial: hand}\n' "$src"
  printf '  F: {description: %s/hw/models/parts/jack.yaml, initial: base_pose,\n' "$src"
  awk '/^object_f:/ { f = 1 } f && /position_mm:/ { sub(/^ */, ""); printf "      %s,\n", $0 }
       f && /rpy_deg:/ { sub(/^ */, ""); printf "      %s}\n", $0; f = 0 }' cell.yaml
  # Ours: the templates integrate each pixel as cell-sim's cameras do (cameras.supersample).
  method=${VVS_HIL_METHOD:-ours}
  settings=()
  [ "$method" = ours ] && settings+=("template_supersample: $(awk '/^ *supersample:/ { print $2 }' cell.yaml)")
  # VVS_HIL_SETTINGS: more estimator settings as YAML, e.g. "estimate_light: false".
  [ -n "${VVS_HIL_SETTINGS:-}" ] && settings+=("$VVS_HIL_SETTINGS")
  printf 'estimator: {method: %s, settings: {%s}}\n' "$method" "$(IFS=,; echo "${settings[*]}")"
  printf 'pbvs: {gain: %s, fine_gain: %s, taught_pose: goal.yaml, max_step_mm: %s, max_step_deg: %s,\n' \
    "${VVS_HIL_GAIN:-0.3}" "${VVS_HIL_FINE_GAIN:-$fine_gain}" "${VVS_HIL_MAX_STEP_MM:-$step_mm}" \
    "${VVS_HIL_MAX_STEP_DEG:-$step_deg}"
  grep '^grasp:' cell.yaml | sed 's/^grasp:/       hand_T_m:/; s/$/,/'
  # Settled: the mean of the last 10 frames within the tolerance as the
  # estimates see it.
  # T's limit: the controller's (cell_common.sh).
  printf '       settle_mm: %s, settle_deg: %s, feed_forward_tau_ms: %s, max_image_cycle_ms: %s}\n' \
    "$settle_mm" "$settle_deg" \
    "${VVS_HIL_FEED_FORWARD_MS:-$([ "$task" = tracking ] && echo 250 || echo 0)}" \
    "${VVS_MAX_IMAGE_CYCLE_MS:-200}"
  printf 'telemetry: {frames_csv: frames.csv, controller_csv: controller.csv}\n'
  # VVS_HIL_OVERLAY=N: every N-th frame's outlines as PNGs in the work folder's overlay/.
  [ -z "${VVS_HIL_OVERLAY:-}" ] || printf 'overlay: {mode: images, path: overlay, every: %s}\n' "$VVS_HIL_OVERLAY"
} > vision-server-cell.yaml
"$bin/vision-server" --config vision-server-cell.yaml --check-config
col() {  # col NAME: that column of truth.csv's last line
  awk -F, -v name="$1" 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == name) c = i; next } { v = $c } END { print v }' truth.csv
}
servoing() {  # vision-server has sent three SERVO commands of this run
  local n; n=$(grep -c SERVO frames.csv 2>/dev/null) || n=0; [ "$n" -ge 3 ]
}
relative() { echo "$(col m_in_f_x_mm) $(col m_in_f_y_mm) $(col m_in_f_z_mm) $(col m_in_f_roll_deg) $(col m_in_f_pitch_deg) $(col m_in_f_yaw_deg)"; }
for t in $(seq "$trials"); do
  if [ "$task" = table1 ]; then
    "$bin/vision-server" --config vision-server-cell.yaml teach --goal 10 10 10 0 0 0 > teach.out
    goal="10 10 10 0 0 0"
  else
    "$bin/vision-server" --config vision-server-cell.yaml teach --out taught.yaml > teach.out 2>&1 ||
      { cat teach.out; echo "FAIL: teach"; exit 1; }
    awk -F'[][, ]+' '/^translation_m:/ { printf "translation_m: [%.9f, %s, %s]\n", $2 + 0.003, $3, $4; next } { print }' \
      taught.yaml > goal.yaml
    read -r x y z r p w <<< "$(relative)"
    goal="$(awk -v x="$x" -v y="$y" -v z="$z" -v r="$r" -v p="$p" -v w="$w" 'BEGIN { printf "%.4f %.4f %.4f %.4f %.4f %.4f", x + 3, y, z, r, p, w }')"
  fi
  if [ "$task" = tracking ]; then
    "$bin/vision-server" --config vision-server-cell.yaml teach --out goal.yaml > teach.out 2>&1 ||
      { cat teach.out; echo "FAIL: teach"; exit 1; }
    read -r x0 y0 z0 r0 p0 w0 <<< "$(relative)"
    start_line=$(wc -l < truth.csv)
    "$bin/vision-server" --config vision-server-cell.yaml run > "run$t.out" 2> "run$t.err" &
    vs_pid=$!
    for _ in $(seq 300); do servoing && break; sleep 0.1; done
    kill -USR1 "$cell_pid"  # the jack starts along the Table II path
    sleep 16                 # 14 s of motion, then 2 s at rest
    kill -INT "$vs_pid" 2>/dev/null || true  # (it may have stopped on its own: a fault)
    set +e; wait "$vs_pid"; rc=$?; set -e
    cat "run$t.out"
    [ $rc -eq 0 ] && echo "ok: trial $t tracked and ended in an acknowledged hold" ||
      { cat "run$t.err"; echo "FAIL: trial $t exited $rc"; fail=1; }
    # The error of the relative pose over time, from cell-sim's truth: the goal is
    # where it stood when taught.
    tail -n +"$((start_line + 1))" truth.csv | awk -F, -v x0="$x0" -v y0="$y0" -v z0="$z0" \
        -v r0="$r0" -v p0="$p0" -v w0="$w0" '
      function wrap(a) { while (a > 180) a -= 360; while (a < -180) a += 360; return a }
      { dp = sqrt(($28 - x0)^2 + ($29 - y0)^2 + ($30 - z0)^2)
        dr = sqrt(wrap($31 - r0)^2 + wrap($32 - p0)^2 + wrap($33 - w0)^2)
        n++; sp += dp; sr += dr; if (dp > mp) mp = dp; if (dr > mr) mr = dr
        if (n > 1) { v = sqrt(($21 - fx)^2 + ($22 - fy)^2 + ($23 - fz)^2) / ($3 - ft); if (v > mv) mv = v }
        fx = $21; fy = $22; fz = $23; ft = $3; lp = dp; lr = dr }
      END { printf "tracking over %d frames: position error mean %.3f max %.3f final %.3f mm; orientation mean %.3f max %.3f final %.3f deg; jack speed max %.1f mm/s\n", n, sp / n, mp, lp, sr / n, mr, lr, mv
            exit !(mp < 5 && mr < 3) }' > "tracking$t.txt" && tr_ok=1 || tr_ok=0
    cat "tracking$t.txt"
    [ -z "${VVS_HIL_OUT:-}" ] || echo "$task $backend $method $(sed 's/^tracking over //' "tracking$t.txt") $([ $tr_ok -eq 1 ] && echo pass || echo FAIL)" >> "$VVS_HIL_OUT/result.txt"
    [ $tr_ok -eq 1 ] && echo "ok: trial $t tracking error bounded (5 mm, 3 deg)" ||
      { echo "FAIL: trial $t tracking error above 5 mm / 3 deg"; fail=1; }
    grep -o "T_ms=[0-9.]*" "run$t.out" | sed 's/^/image cycle: /'
    continue
  fi
  if [ "$task" = fault ]; then
    # Servoing, then the drive fault: motion stops with the drive's reason.
    "$bin/vision-server" --config vision-server-cell.yaml run --frames "$frames" > "fault$t.out" 2> "fault$t.err" &
    vs_pid=$!
    for _ in $(seq 300); do servoing && break; sleep 0.1; done
    if [ "$fault_kind" = vision ]; then
      kill -KILL "$vs_pid"
    elif [ "$fault_kind" = controller ]; then
      kill -KILL "$ctl_pid"
    elif [ "$fault_kind" = cell ]; then
      kill -KILL "$cell_pid"
    elif [ "$fault_kind" = bus ]; then
      "$bin/fakecan-fault" --port "$hub_port" can1 bus-off-ms 300 > bus-fault.out 2>&1 ||
        { cat bus-fault.out; echo "FAIL: fakecan-fault"; fail=1; }
    else
      kill -USR1 "$cell_pid"
    fi
    set +e; timeout 60 tail --pid="$vs_pid" -f /dev/null; wait "$vs_pid"; frc=$?; set -e
    cat "fault$t.out" "fault$t.err"
    if [ "$fault_kind" = vision ]; then
      for _ in $(seq 50); do grep -q "no command for .* while servoing: stopped, holding" controller.log && break; sleep 0.1; done
      grep -q "no command for .* while servoing: stopped, holding" controller.log &&
        echo "ok: the controller's watchdog stopped the arm: $(grep -o 'no command for .*' controller.log | head -1)" ||
        { echo "FAIL: no watchdog stop in the controller's log"; fail=1; }
    elif [ $frc -eq 3 ]; then echo "ok: vision-server stopped motion on the controller's fault (exit 3)"
    else echo "FAIL: vision-server exited $frc after the fault, expected 3"; fail=1; fi
    reason="joint 5.*EMCY 0x7305 position encoder error"
    [ "$fault_kind" = bus ] && reason="can1"
    [ "$fault_kind" = controller ] && reason="the controller went silent"
    [ "$fault_kind" = cell ] && reason="drive bus lost"
    if [ "$fault_kind" != vision ]; then
      grep -q "motion stopped: the controller reported a fault: .*$reason" "fault$t.err" &&
        echo "ok: the reason reached vision-server: $(grep -o 'reported a fault: .*' "fault$t.err" | head -1)" ||
        { echo "FAIL: no '$reason' in the stop reason"; fail=1; }
    fi
    [ "$fault_kind" = bus ] && sleep 1  # the bus is back; the controller re-enables on ENABLE
    if [ "$fault_kind" = controller ]; then
      # Without their master the drives' heartbeat consumers stop the arm: the
      # joints in cell-sim's truth stand still, then a new controller configures
      # the drives again (they are in FAULT) and the next run re-enables them.
      sleep 0.5
      grep -q "cell-sim: drives fault,fault,fault,fault,fault,fault,fault" cell.log &&
        echo "ok: every drive's heartbeat consumer tripped: the drives are in FAULT (cell-sim)" ||
        { grep "cell-sim: drives" cell.log | tail -3; echo "FAIL: the drives did not fault without their master"; fail=1; }
      still=$(tail -n 6 truth.csv | awk -F, 'NR == 1 { for (i = 4; i <= 10; ++i) q[i] = $i; next }
        { for (i = 4; i <= 10; ++i) { d = $i - q[i]; if (d < 0) d = -d; if (d > m) m = d } } END { printf "%.5f", m }')
      awk -v m="$still" 'BEGIN { exit !(m < 0.001) }' &&
        echo "ok: the drives stopped the arm without their master (joints moved $still deg over the last 5 frames)" ||
        { echo "FAIL: the arm still moves without its controller ($still deg over 5 frames)"; fail=1; }
      start_controller
    fi
    if [ "$fault_kind" = cell ]; then
      # The cell lost power and comes back with the arm where it stopped: cell-sim
      # again, from the last joints its truth shows, then a new controller (the
      # drives booted afresh and must be configured).
      q=$(tail -n 1 truth.csv | cut -d, -f4-10 | sed 's/,/, /g')
      sed "/^start_m_in_f:/d; s#^start_joints_deg:.*#start_joints_deg: [$q]#" cell.yaml > cell-restart.yaml
      kill -TERM "$ctl_pid" 2>/dev/null || true; wait "$ctl_pid" 2>/dev/null || true
      cp truth.csv truth-before.csv
      "$bin/cell-sim" --cell cell-restart.yaml --controller-config servo-controller.yaml --truth truth.csv \
        > cell.out 2> cell.log &
      cell_pid=$!; pids+=("$cell_pid")
      wait_for cell.out "ready"
      start_controller
    fi
  fi
  if [ "$task" = camera ]; then
    # The cameras go dark for 1.5 s once the arm servoes: HOLD, then on to the goal.
    ( for _ in $(seq 300); do servoing && break; sleep 0.1; done; kill -USR1 "$cell_pid" ) &
  fi
  set +e
  timeout 300 "$bin/vision-server" --config vision-server-cell.yaml run --until-settled 10 \
    --frames "$frames" > "run$t.out" 2> "run$t.err"
  rc=$?
  set -e
  cat "run$t.out"
  if [ $rc -eq 0 ] && grep -q " settled_run=10 " "run$t.out"; then echo "ok: trial $t settled and held"
  else cat "run$t.err"; echo "FAIL: trial $t exited $rc without settling"; fail=1; fi
  if [ "$task" = camera ]; then
    case "$fault_kind" in
      occlusion) held="ObjectM_[a-z]*" what="while the bar hid the plug" ;;
      leave) held="ObjectF_[a-z]*" what="once the jack left the view" ;;
      *) held="camera_lost" what="while the cameras were dark" ;;
    esac
    grep -q "holds=\[.*$held:[1-9]" "run$t.out" && echo "ok: held $what: $(grep -o 'holds=\[[^]]*\]' "run$t.out")" ||
      { echo "FAIL: no $held hold $what"; fail=1; }
  fi
  sleep 0.5  # a few more frames of the arm at rest
  got=$(relative)
  echo "trial $t: plug in the jack's frame $got (mm, deg); goal $goal"
  tol_mm=0.1 tol_deg=0.05
  # The relative move's check is the loop's: position as asked; orientation
  # within 0.5 deg (the estimates' orientation bias, ~0.2-0.3 deg here, is
  # what table1's 0.05 deg target is about: docs/benchmarks.md).
  [ "$task" = table1 ] || { tol_mm=0.3; tol_deg=0.5; }
  within=pass
  outside() {  # outside MM DEG: the trial's error exceeds MM or DEG on an axis
    awk -v g="$goal" -v v="$got" -v tm="$1" -v td="$2" 'BEGIN { split(g, a, " "); split(v, b, " ");
      for (i = 1; i <= 6; ++i) { d = b[i] - a[i]; if (i > 3) { while (d > 180) d -= 360; while (d < -180) d += 360 }
        printf "%s%.4f", i == 1 ? "error: " : " ", d; if (d < 0) d = -d; if (d > (i <= 3 ? tm : td)) bad = 1 }
      print ""; exit !bad }'
  }
  errline=$(outside 1e9 1e9 || true)
  # exit 0: outside, 1: within; anything else (awk failed) counts as outside.
  r=0; outside "$tol_mm" "$tol_deg" > /dev/null || r=$?
  [ $r -eq 1 ] || within=FAIL
  echo "$errline"
  # VVS_HIL_GUARD="MM DEG": fail only beyond this guard, and report a trial
  # between the target and the guard as outside the target (CI: the estimator
  # misses the table1 orientation target in about one trial in five under the
  # cell's lamp; bringup/cell-experiments reports every trial against the target).
  guard=${VVS_HIL_GUARD:-"$tol_mm $tol_deg"}
  r=0; outside $guard > /dev/null || r=$?
  if [ $within = pass ]; then echo "ok: trial $t within $tol_mm mm and $tol_deg deg per axis"
  elif [ $r -eq 1 ]; then
    echo "note: trial $t outside the target $tol_mm mm / $tol_deg deg, within the guard $guard"
  else echo "FAIL: trial $t outside $tol_mm mm / $tol_deg deg"; fail=1; fi
  settled=settled
  [ $rc -eq 0 ] && grep -q " settled_run=10 " "run$t.out" || { settled=unsettled; within=FAIL; }
  [ -z "${VVS_HIL_OUT:-}" ] ||
    echo "$task $backend $method ${VVS_HIL_START:-default} ${errline#error: } $settled $within" >> "$VVS_HIL_OUT/result.txt"
done
kill -TERM "$cell_pid"; wait "$cell_pid" || true
grep summary cell.out
grep -q "power_offs_while_moving=0" cell.out && echo "ok: no drive lost power while moving" || { echo "FAIL: power off while moving"; fail=1; }
# No jump, whatever happened: a set-point jump would show as following error.
following=$(grep -o "max_following_error_deg=[0-9.]*" cell.out | cut -d= -f2)
awk -v f="$following" 'BEGIN { exit !(f < 0.5) }' && echo "ok: drives' largest following error $following deg" ||
  { echo "FAIL: following error $following deg (a jump?)"; fail=1; }
if [ -n "${VVS_HIL_OUT:-}" ]; then
  cp truth.csv frames.csv controller.csv cell.out ./*.out "$VVS_HIL_OUT/" 2>/dev/null || true
  cp ./*.err "$VVS_HIL_OUT/" 2>/dev/null || true
  [ -d overlay ] && cp -r overlay "$VVS_HIL_OUT/"
fi
[ $fail -eq 0 ] || { echo "--- cell.log"; tail -20 cell.log; echo "--- controller.log"; tail -20 controller.log; echo "hil positioning: FAILED"; exit 1; }
echo "hil positioning: all checks passed"
