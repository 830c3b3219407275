#!/usr/bin/env bash
# ctest photoreal_truth: make_sets.sh --ci (two tiny Blender Cycles sets) and
# check_truth.py on both: Blender's part masks against our own projection of the
# CAD at the poses.csv poses. Exit 77 (skipped) without blender.
#   tests/photoreal/truth_test.sh BIN_DIR [OUT_DIR]
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=${1:?usage: truth_test.sh BIN_DIR [OUT_DIR]}
out=${2:-$bin/../photoreal-ci}
"$here/make_sets.sh" "$bin" "$out" --ci
rc=$?
if [ $rc = 77 ]; then echo "photoreal_truth: skipped (no blender)"; exit 77; fi
[ $rc = 0 ] || exit $rc
py=
for p in python3 /usr/bin/python3; do
  if command -v "$p" >/dev/null && "$p" -c "import numpy" 2>/dev/null; then py=$p; break; fi
done
if [ -z "$py" ]; then echo "photoreal_truth: skipped (no python3 with numpy: apt-get install python3-numpy)"; exit 77; fi
fail=0
# Blender's masks match the projection exactly here (IoU 1, offset 0 px), so the
# test holds them to far tighter limits than check_truth.py's defaults.
strict=(--min-iou 0.999 --max-offset 0.05)
for set in ci-pj-static-untextured ci-pj-gripper-untextured; do
  "$py" "$here/check_truth.py" "$out/$set" "${strict[@]}" || fail=1
done
# The check must see a projection off by half a pixel (the usual pixel-centre
# slip) at its default limits, and off by 0.1 px at the test's.
refuses() {  # refuses DX DY [LIMITS...]
  if "$py" "$here/check_truth.py" "$out/ci-pj-static-untextured" --offset-px "$@" >/dev/null; then
    echo "FAIL: check_truth.py accepts a projection shifted by ($1, $2) px"; fail=1
  else
    echo "ok: check_truth.py refuses a projection shifted by ($1, $2) px"
  fi
}
refuses 0.5 0.5
refuses 0.1 0.1 "${strict[@]}"
exit $fail
