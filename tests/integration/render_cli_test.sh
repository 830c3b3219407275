#!/usr/bin/env bash
# vvs-render: renders the shipped parts for the paper rig's cameras into PNG
# files (colour, 16-bit depth, mask) with a plausible summary, and refuses bad
# input with a clear message and exit status 2.
set -euo pipefail
bin=${1:?usage: render_cli_test.sh BIN_DIR}
src=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/vvs-render-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail=0
rig="$src/hw/models/cameras/paper-stereo.yaml"
png() { [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ]; }
for cam in left right; do
  out=$("$bin/vvs-render" --calibration "$rig" --camera $cam --part "$src/hw/models/parts/plug.yaml" \
        --pose 0,0,400,20,30,0 --out "$work/plug-$cam")
  echo "$out"
  pixels=$(echo "$out" | grep -o 'part_pixels=[0-9]*' | cut -d= -f2)
  zmin=$(echo "$out" | grep -o 'depth_mm=\[[^,]*' | cut -d[ -f2)
  if [ "${pixels:-0}" -gt 1000 ] && awk -v z="$zmin" 'BEGIN { exit !(z > 330 && z < 420) }'; then
    echo "ok: $cam camera: $pixels part pixels, nearest depth $zmin mm"
  else echo "FAIL: $cam camera: implausible render ($out)"; fail=1; fi
  for f in color depth mask; do
    png "$work/plug-$cam-$f.png" || { echo "FAIL: $cam $f is not a PNG"; fail=1; }
  done
done
out=$("$bin/vvs-render" --calibration "$rig" --part "$src/hw/models/parts/cd.yaml" --pose 0,0,400,150,0,0 \
      --window 200,100,240,240 --out "$work/cd")
echo "$out" | grep -q "240x240 window at (200, 100)" && echo "ok: window" || { echo "FAIL: window: $out"; fail=1; }
check_error() {  # check_error WHAT PATTERN ARGS...
  local what=$1 pattern=$2; shift 2
  local rc=0
  "$bin/vvs-render" "$@" > /dev/null 2> "$work/err" || rc=$?
  if [ $rc -eq 2 ] && grep -q "$pattern" "$work/err"; then echo "ok: $what"
  else echo "FAIL: $what: rc $rc, $(cat "$work/err")"; fail=1; fi
}
sed 's/data: \[ 800\., 0\., 319\.5, 0\., 800\./data: [ -800., 0., 319.5, 0., 800./' "$rig" > "$work/bad-rig.yaml"
check_error "broken calibration" "K1: focal lengths must be positive" \
  --calibration "$work/bad-rig.yaml" --part "$src/hw/models/parts/plug.yaml" --pose 0,0,400,0,0,0 --out "$work/x"
check_error "missing part" "no such" \
  --calibration "$rig" --part "$work/absent.yaml" --pose 0,0,400,0,0,0 --out "$work/x"
check_error "short pose" "expected 6 comma-separated numbers" \
  --calibration "$rig" --part "$src/hw/models/parts/plug.yaml" --pose 0,0,400 --out "$work/x"
[ $fail -eq 0 ] || exit 1
echo "vvs-render: all checks passed"
