#!/usr/bin/env bash
# Camera pipeline benchmark: vision-server against
# servo-controller --dry-run over the authenticated loopback link, on a
# synthetic plug/jack sequence played at its frame rate like a camera (the jack
# moves along the Table II motion). Open loop: the images never show the hand
# move, so the error never shrinks; a gain of 0.001 keeps the dry-run arm's
# accumulated motion within its workspace for the whole sequence. Prints one Markdown row per estimator:
# frames estimated and dropped, SERVO/HOLD, median estimate time, T, and the
# capture-to-send latency (median, p99) from the per-frame CSV.
#   tests/bench/pipeline_benchmark.sh [BIN_DIR] [WORK_DIR] [FPS] [METHODS...]
set -euo pipefail
bin=$(cd "${1:-build/bin}" && pwd)
work=${2:-/tmp/vvs-pipeline-bench}
fps=${3:-25}
shift $(($# < 3 ? $# : 3)) || true
methods=("$@")
[ ${#methods[@]} -gt 0 ] || methods=(ours)
src=$(cd "$(dirname "$0")/../.." && pwd)
mkdir -p "$work"
cd "$work"
seq=pj-table2-$fps
[[ -f $seq/sequence.yaml ]] || "$bin/vvs-synth" --scene plug-jack --motion table2 --fps "$fps" --noise 2 \
  --out "$seq" > /dev/null 2>&1
[[ -f link.key ]] || "$bin/vvs-keygen" link.key > /dev/null
port=$((20000 + RANDOM % 20000))
cat > controller.yaml <<YAML
link: {bind_port: $port, peer_port: $((port + 1)), key_file: link.key}
robot: $src/hw/models/robots/iiwa14.yaml
control: {period_ms: 1.0, max_step_mm: 20, max_step_deg: 5}
telemetry: {rate_hz: 100}
dry_run: {start_joints_deg: [0, 30, 0, -75, 0, 45, 0], lag_ms: 5}
YAML
"$bin/servo-controller" --config controller.yaml --dry-run > controller.out 2>&1 &
ctl=$!
trap 'kill $ctl 2>/dev/null || true' EXIT
sleep 1
server() {  # server METHOD TAUGHT
  cat <<YAML
link: {bind_port: $((port + 1)), peer_port: $port, key_file: link.key}
calibration: $seq/rig.yaml
camera_to_base: {position_mm: [600, 0, 1000], rpy_deg: [180, 0, 90]}
cameras: {source: sequence, sequence: $seq}
parts:
  M: {description: $src/hw/models/parts/plug.yaml, initial: sequence_truth}
  F: {description: $src/hw/models/parts/jack.yaml, initial: sequence_truth}
estimator: {method: $1}
pbvs: {gain: 0.001, taught_pose: $2, hand_T_m: {position_mm: [0, 0, 100], rpy_deg: [0, 0, 0]},
       max_hand_disagreement_mm: 0}  # the sequence's plug is in no hand
telemetry: {frames_csv: frames-$1.csv}
YAML
}
server ours taught.yaml > teach.yaml
"$bin/vision-server" --config teach.yaml teach > teach.out 2>&1 || { cat teach.out; exit 1; }

pct() {  # pct COLUMN P FILE: the P-th percentile of a CSV column (nearest rank)
  awk -F, -v col="$1" 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == col) c = i; next } { print $c }' "$3" |
    sort -g | awk -v p="$2" '{ v[n++] = $1 } END { i = int(p / 100 * (n - 1) + 0.5); printf "%.2f", v[i] }'
}
echo "| estimator | frames estimated / dropped | SERVO / HOLD | median estimate ms | median T ms | capture-to-send latency median / p99 ms | max truth error M, F mm |"
echo "|---|---|---|---|---|---|---|"
for m in "${methods[@]}"; do
  server "$m" taught.yaml > "server-$m.yaml"
  out=$("$bin/vision-server" --config "server-$m.yaml" run 2>&1 | grep summary) || true
  get() { echo "$out" | grep -o "[ ]$1=[^ ]*" | head -n1 | cut -d= -f2; }
  csv=frames-$m.csv
  maxm=$(awk -F, 'NR > 1 && $(NF-3) > x { x = $(NF-3) } END { printf "%.3f", x }' "$csv")
  maxf=$(awk -F, 'NR > 1 && $(NF-1) > x { x = $(NF-1) } END { printf "%.3f", x }' "$csv")
  echo "| $m | $(get frames) / $(get dropped_stale) | $(get servo) / $(get hold) | $(get estimate_ms) | $(pct T_ms 50 "$csv") | $(pct latency_ms 50 "$csv") / $(pct latency_ms 99 "$csv") | $maxm, $maxf |"
done
