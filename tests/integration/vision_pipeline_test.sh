#!/usr/bin/env bash
# The camera pipeline end to end with the real binaries, over the real
# authenticated loopback link: vvs-synth writes a static plug/jack sequence,
# vision-server teaches on it and streams one command per frame to
# servo-controller --dry-run.
#   1. taught on frame 0: every frame servoes, every command is accepted, the
#      final hold is acknowledged, the hand barely moves (the error is noise),
#      and the per-frame CSV, the controller CSV and the overlay are written;
#   2. a taught pose 4 mm away: the error is 4 mm on every frame, the hand moves
#      as commanded (through OTG and IK), 40 x gain x 4 mm in all;
#   3. a black image pair: teach refuses (both parts lost), the taught file is unchanged;
#   4. the controller's step limit below the server's: the controller faults,
#      vision-server stops all motion at once and exits 3 with the reason; a
#      restarted vision-server re-enables the controller and runs cleanly;
#   5. a right camera that stops delivering: the source fails by name, the run
#      ends in an acknowledged hold, exit 1;
#   6. shared-memory frames (vvs-shm-play, as the cell simulator publishes them)
#      with a 1.5 s camera dropout: the server holds ("camera lost") and servoes
#      again when frames return; the writer's orderly end ends the run cleanly.
set -euo pipefail
bin=$(cd "${1:?usage: vision_pipeline_test.sh BIN_DIR}" && pwd)
src=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/vvs-pipeline-test.XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$work"; }
trap cleanup EXIT
base=$((20000 + RANDOM % 20000))
ctl_port=$base host_port=$((base + 1))
fail=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*"; fail=1; }

value() { grep -o "[ ]$2=[^ ]*" "$1" | head -n1 | cut -d= -f2; }
vec() { grep -o "$2=\[[^]]*\]" "$1" | head -n1 | cut -d= -f2 | tr -d '[],'; }
expect() {  # expect FILE KEY VALUE
  local got; got=$(value "$1" "$2")
  if [ "$got" = "$3" ]; then ok "$(basename "$1"): $2=$3"; else bad "$(basename "$1"): $2 is '$got', expected '$3'"; fi
}
check() {  # check WHAT AWK-CONDITION VALUES...: the condition over v[1..n]
  local what=$1 cond=$2; shift 2
  if awk -v vals="$*" "BEGIN { n = split(vals, v, \" \"); exit !($cond) }"; then ok "$what: $*"
  else bad "$what: $* fails $cond"; fi
}

cd "$work"
"$bin/vvs-keygen" --force link.key > /dev/null
"$bin/vvs-synth" --scene plug-jack --motion static --frames 40 --fps 25 --noise 2 --out seq > synth.out 2>&1 ||
  { cat synth.out; echo "FAIL: vvs-synth"; exit 1; }

controller_config() {  # controller_config MAX_STEP_MM
  printf 'link: {bind_port: %s, peer_port: %s, key_file: link.key}\n' "$ctl_port" "$host_port"
  printf 'robot: %s/hw/models/robots/iiwa14.yaml\n' "$src"
  printf 'control: {period_ms: 1.0, max_step_mm: %s, max_step_deg: 5}\n' "$1"
  printf 'telemetry: {rate_hz: 100}\nrealtime: {priority: 0, cpu: -1, lock_memory: false}\n'
  printf 'dry_run: {start_joints_deg: [0, 30, 0, -75, 0, 45, 0], lag_ms: 5}\n'
}
truth='initial: sequence_truth'
sequence='{source: sequence, sequence: seq}'
free='{source: sequence, sequence: seq, realtime: false}'
server_config() {  # server_config TAUGHT [CAMERAS [M_START F_START]]
  printf 'link: {bind_port: %s, peer_port: %s, key_file: link.key}\n' "$host_port" "$ctl_port"
  printf 'calibration: seq/rig.yaml\n'
  printf 'camera_to_base: {position_mm: [600, 0, 1000], rpy_deg: [180, 0, 90]}\n'
  printf 'cameras: %s\n' "${2:-$sequence}"
  printf 'parts:\n  M: {description: %s/hw/models/parts/plug.yaml, %s}\n' "$src" "${3:-$truth}"
  printf '  F: {description: %s/hw/models/parts/jack.yaml, %s}\n' "$src" "${4:-$truth}"
  printf 'pbvs: {gain: 0.2, taught_pose: %s, max_step_mm: 5,\n' "$1"
  printf '       hand_T_m: {position_mm: [0, 0, 100], rpy_deg: [0, 0, 0]},\n'
  printf '       max_hand_disagreement_mm: 0}\n'  # the sequence's plug is in no hand
  printf 'telemetry: {frames_csv: frames.csv, controller_csv: controller.csv}\n'
  printf 'overlay: {mode: images, path: overlay, every: 10}\n'
}
start_controller() {  # start_controller MAX_STEP_MM NAME
  controller_config "$1" > "$2.yaml"
  "$bin/servo-controller" --config "$2.yaml" --dry-run > "$2.out" 2> "$2.log" &
  ctl_pid=$!; pids+=("$ctl_pid")
  for _ in $(seq 100); do grep -q "listening on" "$2.out" && return 0; sleep 0.1; done
  cat "$2.out" "$2.log"; echo "FAIL: the controller did not start"; exit 1
}
stop_controller() { kill -TERM "$ctl_pid"; wait "$ctl_pid" || true; }
run_server() {  # run_server CONFIG OUT [ARGS]: sets rc
  local config=$1 out=$2; shift 2
  set +e; "$bin/vision-server" --config "$config" "$@" > "$out" 2> "${out%.out}.err"; rc=$?; set -e
}

echo "== 1. taught on frame 0, streamed to the controller"
# Free-running: every frame is estimated, as fast as the estimator goes.
server_config taught.yaml "$free" > server.yaml
"$bin/vision-server" --config server.yaml --check-config
printf 'estimator: {method: ours, settings: {levls: 2}}\n' | cat server.yaml - > bad-settings.yaml
if "$bin/vision-server" --config bad-settings.yaml --check-config 2> bad-settings.err; then
  bad "a misspelt estimator setting was accepted"
else
  grep -q "bad-settings.yaml: estimator.settings.levls: unknown key" bad-settings.err &&
    ok "$(cat bad-settings.err)" || bad "unclear refusal: $(cat bad-settings.err)"
fi
run_server server.yaml teach.out teach
[ $rc -eq 0 ] && ok "teach stored taught.yaml" || { cat teach.out teach.err; bad "teach exited $rc"; }
cat teach.out
[ -s taught-left.png ] && [ -s taught-right.png ] && ok "teach stored its images" || bad "no teach images"
check "taught pose against the truth (mm, deg)" "v[1] < 0.1 && v[2] < 0.1" \
  "$(value teach.out truth_error_mm)" "$(value teach.out truth_error_deg)"
start_controller 20 controller
run_server server.yaml run1.out run
cat run1.out
[ $rc -eq 0 ] && ok "run exited 0" || { cat run1.err; bad "run exited $rc"; }
expect run1.out frames 40
expect run1.out servo 40
expect run1.out sent 42
expect run1.out acknowledged yes
expect run1.out controller_accepted 42
expect run1.out controller_refused 0
expect run1.out controller_state SUPERVISOR_STATE_HOLDING
expect run1.out rejected 0
# The controller reports each applied command's capture-to-motion latency.
check "capture-to-motion latency measured (samples, median ms)" "v[1] > 10 && v[2] > 0 && v[2] <= v[3]" \
  "$(value run1.out capture_to_motion_samples)" "$(value run1.out capture_to_motion_ms)" \
  "$(value run1.out capture_to_motion_p99_ms)"
check "hand moved (mm) by noise only" "v[1]^2 + v[2]^2 + v[3]^2 < 2^2" $(vec run1.out hand_moved_mm)
lines=$(($(wc -l < frames.csv) - 1))
[ "$lines" -eq 40 ] && ok "frames.csv has 40 frames" || bad "frames.csv has $lines frames"
[ "$(wc -l < controller.csv)" -gt 10 ] && ok "controller.csv logged telemetry" || bad "controller.csv is empty"
n=$(ls overlay/*.png 2>/dev/null | wc -l)
[ "$n" -eq 4 ] && ok "overlay drew every 10th of 40 frames" || bad "overlay wrote $n images, expected 4"

echo "== 2. the goal 4 mm away along ObjectF's x"
awk -F'[][, ]+' '/^translation_m:/ { printf "translation_m: [%.9f, %s, %s]\n", $2 + 0.004, $3, $4; next } { print }' \
  taught.yaml > offset.yaml
server_config offset.yaml > server-offset.yaml
run_server server-offset.yaml run2.out run
cat run2.out
[ $rc -eq 0 ] && ok "run exited 0" || { cat run2.err; bad "run exited $rc"; }
# At the sequence's frame rate, like a camera: a frame the estimator had no
# time for is dropped and counted (the first one waits for template renders).
check "every frame estimated or counted as dropped" "v[1] + v[2] == 40 && v[1] == v[3]" \
  "$(value run2.out frames)" "$(value run2.out dropped_stale)" "$(value run2.out servo)"
expect run2.out acknowledged yes
check "|e| of the last frame is the 4 mm offset" "sqrt(v[1]^2 + v[2]^2 + v[3]^2) > 3.8 && sqrt(v[1]^2 + v[2]^2 + v[3]^2) < 4.2" \
  $(vec run2.out last_error_mm)
check "commanded servo x 0.2 x 4 mm in all" "(n = sqrt(v[1]^2 + v[2]^2 + v[3]^2)) > v[4] * 0.76 && n < v[4] * 0.84" \
  $(vec run2.out commanded_mm) "$(value run2.out servo)"
# The dry-run arm follows through OTG and IK; the last segment may still be under way.
check "the hand moved as commanded" \
  "(d = v[1]*v[4] + v[2]*v[5] + v[3]*v[6]) > 0 && (na = sqrt(v[1]^2+v[2]^2+v[3]^2)) > 0 && (nb = sqrt(v[4]^2+v[5]^2+v[6]^2)) > 0 && d / (na*nb) > 0.995 && na / nb > 0.8 && na / nb < 1.1" \
  $(vec run2.out hand_moved_mm) $(vec run2.out commanded_mm)

echo "== 3. teach on a black pair is refused"
cp taught.yaml taught.before
printf 'P5\n640 480\n255\n' > black.pgm; head -c $((640 * 480)) /dev/zero >> black.pgm
run_server server.yaml teach-black.out teach --left black.pgm --right black.pgm
[ $rc -eq 1 ] && ok "teach refused (exit 1)" || bad "teach on black images exited $rc"
grep -q "refused (ObjectM lost); .*taught.yaml is unchanged" teach-black.err && ok "$(cat teach-black.err)" ||
  { cat teach-black.err; bad "no refusal message"; }
cmp -s taught.yaml taught.before && ok "taught.yaml unchanged" || bad "taught.yaml changed"
run_server server.yaml teach-goal.out teach --goal 10 10 10 0 0 0 --out goal.yaml
grep -q '^translation_m: \[0.01, 0.01, 0.01\]$' goal.yaml && grep -q '^rotation_wxyz: \[1, 0, 0, 0\]$' goal.yaml &&
  ok "teach --goal stored the Table I goal" || { cat teach-goal.out teach-goal.err goal.yaml; bad "teach --goal"; }
stop_controller

echo "== 4. a controller fault stops all motion"
start_controller 0.5 controller-strict
run_server server-offset.yaml run4.out run
cat run4.out run4.err
[ $rc -eq 3 ] && ok "run exited 3" || bad "run exited $rc, expected 3 (controller fault)"
grep -q "motion stopped: the controller reported a fault: displacement .* above the 0.500 mm per-packet limit" run4.err && ok "the reason is printed" ||
  bad "no fault reason on stderr"
check "the run stopped before the sequence ended" "v[1] < 40" "$(value run4.out frames)"
run_server server.yaml run4b.out run --frames 10
[ $rc -eq 0 ] && ok "a restarted vision-server re-enabled the controller" || { cat run4b.out run4b.err; bad "restart exited $rc"; }
expect run4b.out acknowledged yes
stop_controller

echo "== 5. the right camera stops"
mkdir -p cut/left cut/right
for k in $(seq 0 9); do f=$(printf '%06d.png' "$k"); cp "seq/left/$f" cut/left/; [ "$k" -lt 6 ] && cp "seq/right/$f" cut/right/; done
# Image files carry no ground truth: the parts start where the sequence put them.
server_config taught.yaml "{source: video, left: cut/left/%06d.png, right: cut/right/%06d.png, realtime: false}" \
  "initial: pose, position_mm: [-35, -5, 470], rpy_deg: [-150, -20, 0]" \
  "initial: pose, position_mm: [20, 10, 500], rpy_deg: [180, -25, 0]" > server-cut.yaml
start_controller 20 controller-cut
run_server server-cut.yaml run5.out run
cat run5.out run5.err
[ $rc -eq 1 ] && ok "run exited 1" || bad "run exited $rc, expected 1"
grep -q "camera source failed: the right stream ended at frame 6" run5.err && ok "the camera is named" ||
  bad "no camera failure on stderr"
expect run5.out frames 6
expect run5.out acknowledged yes
stop_controller

echo "== 6. shared-memory frames with a camera dropout"
shm="/vvs-test-$base"
server_config taught.yaml "{source: shared_memory, shared_memory: $shm, timeout_ms: 400}" \
  "initial: pose, position_mm: [-35, -5, 470], rpy_deg: [-150, -20, 0]" \
  "initial: pose, position_mm: [20, 10, 500], rpy_deg: [180, -25, 0]" > server-shm.yaml
start_controller 20 controller-shm
"$bin/vvs-shm-play" --sequence seq --name "$shm" --start-delay 1 --pause-at 20 --pause-ms 1500 > play.out 2>&1 &
play_pid=$!; pids+=("$play_pid")
run_server server-shm.yaml run6.out run
wait "$play_pid" || bad "vvs-shm-play failed: $(cat play.out)"
cat run6.out
[ $rc -eq 0 ] && ok "run exited 0 when the writer ended" || { cat run6.err; bad "run exited $rc"; }
check "frames estimated or dropped: all 40 published" "v[1] + v[2] == 40" \
  "$(value run6.out frames)" "$(value run6.out dropped_stale)"
check "the dropout was seen as lost camera time-outs" "v[1] >= 2" "$(value run6.out camera_timeouts)"
grep -q "holds=\[camera_lost:" run6.out && ok "held while the camera was lost" || bad "no camera-lost holds"
check "servoed on every frame it estimated" "v[1] == v[2]" "$(value run6.out servo)" "$(value run6.out frames)"
expect run6.out acknowledged yes
# T is the image cycle: a 1.5 s gap without images must not enter its average
# (in a 10-cycle average it alone would add 150 ms to the 40 ms frame period).
check "largest T in frames.csv (ms) shows no gap" "v[1] < 150" \
  "$(awk -F, 'NR > 1 && $7 > x { x = $7 } END { print x + 0 }' frames.csv)"
stop_controller

[ $fail -eq 0 ] || { echo "vision pipeline: FAILED"; exit 1; }
echo "vision pipeline: all checks passed"
