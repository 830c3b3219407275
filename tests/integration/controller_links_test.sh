#!/usr/bin/env bash
# The controller runs on an RT box without OpenCV, OpenGL/EGL or assimp:
# its binary must not depend on any of them.
set -euo pipefail
exe=${1:?usage: controller_links_test.sh SERVO_CONTROLLER}
deps=$(ldd "$exe")
if echo "$deps" | grep -Ei 'libopencv|libGL|libEGL|libepoxy|libassimp|libgbm'; then
  echo "FAIL: $exe links host-only libraries (above)"; exit 1
fi
echo "$deps" | grep -q libprotobuf || { echo "FAIL: ldd output looks wrong:"; echo "$deps"; exit 1; }
echo "ok: $exe links none of OpenCV, OpenGL/EGL, epoxy, assimp"
