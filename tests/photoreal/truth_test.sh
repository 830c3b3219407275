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
for set in ci-pj-static-untextured ci-pj-gripper-untextured; do
  "$py" "$here/check_truth.py" "$out/$set" || fail=1
done
# The check must see a half-pixel error in the projection (the usual pixel-centre slip).
if "$py" "$here/check_truth.py" "$out/ci-pj-static-untextured" --offset-px 0.5 0.5 >/dev/null; then
  echo "FAIL: check_truth.py accepts a projection shifted by half a pixel"; fail=1
else
  echo "ok: check_truth.py refuses a projection shifted by (0.5, 0.5) px"
fi
exit $fail
