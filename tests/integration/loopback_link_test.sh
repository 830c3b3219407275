#!/usr/bin/env bash
# Runs bringup/loopback-demo (the README's main job) and checks what it printed:
# every genuine command applied and acknowledged, every replay and forgery
# refused and counted under its reason, none applied.
set -euo pipefail
bin=${1:?usage: loopback_link_test.sh BIN_DIR}
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d /tmp/vvs-link-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
"$here/../../bringup/loopback-demo" "$bin" "$work" > "$work/demo.out" 2>&1 || {
  cat "$work/demo.out"; echo "FAIL: loopback-demo exited non-zero"; exit 1; }

fail=0
expect() {  # expect FILE KEY VALUE
  local got
  got=$(grep -o "[ ]$2=[^ ]*" "$1" | head -n1 | cut -d= -f2)
  if [ "$got" != "$3" ]; then echo "FAIL: $(basename "$1"): $2 is '$got', expected '$3'"; fail=1
  else echo "ok: $(basename "$1"): $2=$3"; fi
}
ctl="$work/controller.out"
for run in 1 2; do
  expect "$work/vision-server-$run.out" acknowledged yes
  expect "$work/vision-server-$run.out" controller_refused 0
done
# Each stream is an enable, 100 servo commands and a hold; the relay replays the first.
expect "$work/attack.out" relayed 102
expect "$ctl" accepted 204
expect "$ctl" refused 0
expect "$ctl" last_sequence 102
expect "$ctl" state holding
expect "$ctl" fault none
expect "$ctl" replayed 102
expect "$ctl" truncated 2
expect "$ctl" oversized 1
expect "$ctl" bad_magic 1
expect "$ctl" bad_version 1
expect "$ctl" bad_length 1
expect "$ctl" unknown_key 1
expect "$ctl" bad_mac 3
expect "$ctl" stale_session 0
expect "$ctl" rejected 112
# The hand moved as asked, through the trajectory generator and IK: along the
# asked direction (every packet points the same way), by about the asked length.
# The length depends on packet timing (paper mode reaches each Δp at T + Δt, and a
# later packet cuts the segment short), so only a wide band is checked, never time.
along() {  # along FILE KEY X Y Z
  local v
  v=$(grep -o "$2=\[[^]]*\]" "$1" | head -n1 | tr -d '[]' | cut -d= -f2)
  if awk -v v="$v" -v x="$3" -v y="$4" -v z="$5" 'BEGIN { split(v, a, ", ");
      dot = a[1]*x + a[2]*y + a[3]*z; na = sqrt(a[1]^2 + a[2]^2 + a[3]^2); nb = sqrt(x*x + y*y + z*z);
      exit !(na > 0 && dot / (na * nb) > 0.999 && na / nb > 0.6 && na / nb < 1.2) }'; then
    echo "ok: $(basename "$1"): $2=[$v] along [$3, $4, $5]"
  else echo "FAIL: $(basename "$1"): $2=[$v], expected along [$3, $4, $5] within 0.6x..1.2x"; fail=1; fi
}
along "$work/vision-server-1.out" hand_moved_mm 10 -5 2
along "$work/vision-server-2.out" hand_moved_mm 10 -5 2
along "$ctl" hand_moved_mm 20 -10 4
grep -q "must not be accessible by group or others" "$work/loose/error.txt" ||
  { echo "FAIL: loose key file not refused"; fail=1; }
# Rejections are logged at a limited rate: 101 replays in a burst are not 101 lines.
lines=$(grep -c "rejected datagram.*: replayed" "$work/controller.log" || true)
if [ "$lines" -lt 1 ] || [ "$lines" -gt 5 ]; then echo "FAIL: $lines log lines for 101 replays"; fail=1
else echo "ok: 101 replays logged in $lines line(s)"; fi
[ $fail -eq 0 ] || { echo "--- demo output"; cat "$work/demo.out"; exit 1; }
echo "loopback link: all checks passed"
