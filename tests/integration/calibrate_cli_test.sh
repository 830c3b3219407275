#!/usr/bin/env bash
# vvs-calibrate: synthetic board images with known ground truth (synth), then
# stereo and hand-eye calibration from them recover it; and the refusals (too
# few views, mixed image sizes, degenerate robot motion, bad board, broken
# poses file) exit with 2 and say what is wrong, while a view without the
# board is skipped with a warning naming the file.
set -euo pipefail
bin=${1:?usage: calibrate_cli_test.sh BIN_DIR}
src=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/vvs-calibrate-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail=0
cal="$bin/vvs-calibrate"
board=chessboard:9x6:25
ok() { echo "ok: $1"; }
bad() { echo "FAIL: $1"; fail=1; }
# near VALUE TARGET TOLERANCE: |VALUE - TARGET| <= TOLERANCE
near() { awk -v v="$1" -v t="$2" -v e="$3" 'BEGIN { d = v - t; if (d < 0) d = -d; exit !(d <= e) }'; }
# A flat grey PGM image of W x H pixels (no board in it).
grey() { { printf 'P5\n%d %d\n255\n' "$2" "$3"; head -c $(($2 * $3)) /dev/zero | tr '\0' 'Z'; } > "$1"; }

"$cal" synth --board $board --rig "$src/hw/models/cameras/paper-stereo.yaml" --k1 -0.1 --views 14 \
  --poses 8 --out "$work/synth" > /dev/null

out=$("$cal" stereo --board $board --pairs "$work/synth/stereo" --out "$work/rig.yaml")
echo "$out" | tail -5
fx=$(echo "$out" | sed -n 's/^left camera: *fx \([0-9.]*\).*/\1/p')
k1=$(echo "$out" | sed -n 's/^left camera:.*k1 \([-0-9.]*\).*/\1/p')
rms=$(echo "$out" | sed -n 's/^stereo: .*RMS \([0-9.]*\) px.*/\1/p')
baseline=$(echo "$out" | sed -n 's/.*baseline \([0-9.]*\) mm.*/\1/p')
if near "$fx" 800 4 && near "$k1" -0.1 0.01 && near "$rms" 0 0.3 && near "$baseline" 334.05 0.5
then ok "stereo: fx $fx, k1 $k1, baseline $baseline mm, RMS $rms px"
else bad "stereo: fx '$fx' k1 '$k1' baseline '$baseline' RMS '$rms'"; fi
[ "$(echo "$out" | grep -c '^view-[0-9]*\.png *54 ')" = 14 ] && ok "per-view errors" || bad "per-view rows"
for key in image_width image_height K1 D1 K2 D2 R T; do
  grep -q "^$key:" "$work/rig.yaml" || bad "rig.yaml lacks $key"
done

out=$("$cal" hand-eye --board $board --rig "$work/rig.yaml" --poses "$work/synth/hand-eye/poses.csv" \
      --images "$work/synth/hand-eye" --out "$work/c2b.yaml")
echo "$out" | tail -4
read -r x y z < <(echo "$out" | sed -n 's/^base_T_camL: *\[\([-0-9.]*\), \([-0-9.]*\), \([-0-9.]*\)\] mm.*/\1 \2 \3/p')
# The synthetic camera stands at (1100, 100, 900) mm in the base frame.
if near "$x" 1100 1 && near "$y" 100 1 && near "$z" 900 1 && grep -q '^base_T_camL:' "$work/c2b.yaml"
then ok "hand-eye: camera at ($x, $y, $z) mm"
else bad "hand-eye: camera at ($x, $y, $z)"; fi
# ... and the line to paste into the vision server's config, in its units.
cx=$(echo "$out" | sed -n "s/^for the vision server's config: camera_to_base: {position_mm: \[\([-0-9.]*\),.*rpy_deg: \[.*\]}$/\1/p")
near "${cx:-0}" 1100 1 && ok "config line (x $cx mm)" || bad "no camera_to_base config line"

check_error() {  # check_error WHAT PATTERN ARGS...
  local what=$1 pattern=$2; shift 2
  local rc=0
  "$cal" "$@" > /dev/null 2> "$work/err" || rc=$?
  if [ $rc -eq 2 ] && grep -q -- "$pattern" "$work/err"; then ok "$what"
  else bad "$what: rc $rc, $(cat "$work/err")"; fi
}

mkdir -p "$work/few/left" "$work/few/right"
for n in 00 01 02; do
  cp "$work/synth/stereo/left/view-$n.png" "$work/few/left/"
  cp "$work/synth/stereo/right/view-$n.png" "$work/few/right/"
done
check_error "too few views" "left camera: the board was found in 3 of 3 views, need at least 6" \
  stereo --board $board --pairs "$work/few" --out "$work/x.yaml"

cp -r "$work/synth/stereo" "$work/blank"
grey "$work/blank/left/blank.pgm" 640 480
grey "$work/blank/right/blank.pgm" 640 480
rc=0
"$cal" stereo --board $board --pairs "$work/blank" --out "$work/x.yaml" > /dev/null 2> "$work/err" || rc=$?
if [ $rc -eq 0 ] && grep -q "warning: .*left/blank.pgm: board not found" "$work/err"
then ok "a view without the board is skipped, naming the file"
else bad "blank view: rc $rc, $(cat "$work/err")"; fi

grey "$work/blank/right/blank.pgm" 320 240
check_error "mixed image sizes" "right/blank.pgm: 320x240 pixels, but" \
  stereo --board $board --pairs "$work/blank" --out "$work/x.yaml"

check_error "ambiguous chessboard" "one odd and one even" \
  stereo --board chessboard:8x6:25 --pairs "$work/synth/stereo" --out "$work/x.yaml"

"$cal" synth --board $board --rig "$src/hw/models/cameras/paper-stereo.yaml" --views 1 --poses 6 \
  --one-axis --out "$work/axis" > /dev/null
check_error "rotations about one axis" "rotations between poses are all about one axis" \
  hand-eye --board $board --rig "$work/rig.yaml" --poses "$work/axis/hand-eye/poses.csv" \
  --images "$work/axis/hand-eye" --out "$work/x.yaml"

sed '3s/,[^,]*$/,oops/' "$work/synth/hand-eye/poses.csv" > "$work/bad.csv"
check_error "broken poses file" "bad.csv:3: qz: 'oops' is not a finite number" \
  hand-eye --board $board --rig "$work/rig.yaml" --poses "$work/bad.csv" \
  --images "$work/synth/hand-eye" --out "$work/x.yaml"

rm "$work/synth/hand-eye/pose-03.png"
check_error "missing image" "pose-03.png: no such image" \
  hand-eye --board $board --rig "$work/rig.yaml" --poses "$work/synth/hand-eye/poses.csv" \
  --images "$work/synth/hand-eye" --out "$work/x.yaml"

"$cal" print --board charuco:8x6:30:18:DICT_4X4_50 --out "$work/board.png" | grep -q "dpi" \
  && ok "print" || bad "print"

[ $fail -eq 0 ] || exit 1
echo "vvs-calibrate: all checks passed"
