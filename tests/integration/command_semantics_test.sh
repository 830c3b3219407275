#!/usr/bin/env bash
# What a command does to the arm (docs/protocol.md), checked by an independent
# sender written from the documentation alone (independent_sender.py): single SERVO
# commands from rest, streams (T = the sending period, T longer than it, ended by
# HOLD), and HOLD/SERVO refused while disabled or faulted. Against
# servo-controller --dry-run in both OTG modes (paper, project): two configurations
# copied from bringup/config/servo-controller.yaml that differ only in otg.mode.
# Usage: command_semantics_test.sh BIN_DIR
#   VVS_SCENARIOS=a1,b1  runs only those; VVS_KEEP_WORK=1 keeps the work folder.
set -euo pipefail
bin=$(cd "${1:?usage: command_semantics_test.sh BIN_DIR}" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
work=$(mktemp -d /tmp/vvs-command-semantics.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  if [ -n "${VVS_KEEP_WORK:-}" ]; then echo "work folder kept: $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT
base=$((20000 + RANDOM % 20000))  # as cell_common.sh: a random base, then base + n
# Telemetry rate: the sender sees the hand only at this rate and widens every
# estimate by it (amax/rate for speeds, 2 jmax/rate for accelerations).
telemetry_hz=${VVS_TELEMETRY_HZ:-250}
export PYTHONDONTWRITEBYTECODE=1

# A Python with the protobuf runtime (Debian's python3-protobuf is /usr/bin/python3's).
py=
for cand in python3 /usr/bin/python3; do
  if command -v "$cand" > /dev/null && "$cand" -c 'import google.protobuf' 2> /dev/null; then
    py=$cand; break
  fi
done
[ -n "$py" ] || { echo "FAIL: no python3 with google.protobuf (apt-get install python3-protobuf)"; exit 1; }
mkdir -p "$work/pb2"
protoc --python_out="$work/pb2" -I "$src/proto" "$src/proto/vvs.proto"
"$py" "$here/independent_sender.py" selftest

"$bin/vvs-keygen" --force "$work/link.key" > /dev/null

wait_for() {  # wait_for FILE PATTERN
  for _ in $(seq 150); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  echo "FAIL: timed out waiting for '$2' in $1"; cat "$1"; return 1
}

# write_config MODE CTL_PORT HOST_PORT: the example, with this cell's link, an
# absolute robot path, telemetry at $telemetry_hz Hz, and the OTG mode; limits untouched.
write_config() {
  sed -e "s|^\(  bind_port:\) *[0-9]*|\1 $2|" \
      -e "s|^\(  peer_port:\) *[0-9]*|\1 $3|" \
      -e "s|^\(  key_file:\) *[^ ]*|\1 $work/link.key|" \
      -e "s|^robot: *[^ ]*|robot: $src/hw/models/robots/iiwa14.yaml|" \
      -e "s|^\(  mode:\) *[a-z]*|\1 $1|" \
      -e "s|^\(  priority:\) *[0-9]*|\1 ${VVS_RT_PRIORITY:-50}|" \
      -e "s|^\(  rate_hz:\) *[0-9]*|\1 $telemetry_hz|" \
      "$src/bringup/config/servo-controller.yaml" > "$work/servo-controller-$1.yaml"
  grep -q "^  mode: $1 " "$work/servo-controller-$1.yaml" ||
    { echo "FAIL: otg.mode not set in the config copy"; exit 1; }
}

fail=0
n=0
for mode in paper project; do
  ctl_port=$((base + 2 * n)) host_port=$((base + 2 * n + 1)); n=$((n + 1))
  write_config "$mode" "$ctl_port" "$host_port"
  echo "== otg.mode $mode: servo-controller --dry-run on 127.0.0.1:$ctl_port, telemetry to $host_port"
  "$bin/servo-controller" --config "$work/servo-controller-$mode.yaml" --check-config > /dev/null
  "$bin/servo-controller" --config "$work/servo-controller-$mode.yaml" --dry-run \
    > "$work/controller-$mode.out" 2> "$work/controller-$mode.log" &
  ctl_pid=$!; pids+=("$ctl_pid")
  wait_for "$work/controller-$mode.out" "listening on" || { cat "$work/controller-$mode.log"; exit 1; }
  rc=0
  "$py" "$here/independent_sender.py" --port "$ctl_port" --bind-port "$host_port" \
    --key "$work/link.key" --config "$work/servo-controller-$mode.yaml" --pb2-dir "$work/pb2" --dump-dir "$work/telemetry" \
    ${VVS_SCENARIOS:+--scenarios "$VVS_SCENARIOS"} | tee "$work/sender-$mode.out" || rc=$?
  kill -TERM "$ctl_pid"; wait "$ctl_pid" || true
  grep summary "$work/controller-$mode.out" || true
  if [ "$rc" -ne 0 ]; then
    fail=1
    echo "--- controller log ($mode)"; tail -n 40 "$work/controller-$mode.log"
  fi
done
# The figures, one line per scenario and mode: displacement, overshoot past the
# command / sum (at rest and at the peak), or the rest's distance from the hand at
# HOLD, and the documented bound they are checked against.
fig() { grep -o " $1=[^ ]*" <<< "$2" | head -n1 | cut -d= -f2 || true; }
echo
printf '%-8s %-32s %-6s %10s %10s %12s %10s %10s\n' mode scenario result moved_mm \
  rest_over peak_over/hold bound_mm watchdog
for mode in paper project; do
  grep -E '^(PASS|FAIL) [ab]' "$work/sender-$mode.out" 2>/dev/null | while read -r line; do
    name=$(cut -d' ' -f2 <<< "$line")
    peak=$(fig peak_overshoot_mm "$line"); [ -n "$peak" ] || peak="$(fig rest_from_hold_mm "$line")(H)"
    printf '%-8s %-32s %-6s %10s %10s %12s %10s %10s\n' "$mode" "$name" "${line%% *}" \
      "$(fig moved_mm "$line")" "$(fig overshoot_mm "$line")" "$peak" "$(fig bound_mm "$line")" \
      "$(fig watchdog_ms "$line")"
  done || true
done
[ $fail -eq 0 ] || { echo "command semantics: FAILED"; exit 1; }
echo "command semantics: all checks passed (paper and project)"
