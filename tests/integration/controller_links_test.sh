#!/usr/bin/env bash
# The controller runs on an RT box without OpenCV, OpenGL/EGL or assimp:
# its binary must not depend on any of them, and a controller-only build
# (VVS_BUILD_HOST=OFF) must not even look for them.
# Usage: controller_links_test.sh SERVO_CONTROLLER CMAKE_CACHE VVS_BUILD_HOST
set -euo pipefail
exe=${1:?usage: controller_links_test.sh SERVO_CONTROLLER CMAKE_CACHE VVS_BUILD_HOST}
cache=${2:?}
host=${3:?}
deps=$(ldd "$exe")
if echo "$deps" | grep -Ei 'libopencv|libGL|libEGL|libepoxy|libassimp|libgbm'; then
  echo "FAIL: $exe links host-only libraries (above)"; exit 1
fi
echo "$deps" | grep -q libprotobuf || { echo "FAIL: ldd output looks wrong:"; echo "$deps"; exit 1; }
echo "ok: $exe links none of OpenCV, OpenGL/EGL, epoxy, assimp"
case "$host" in
  OFF|off|0|FALSE|false|NO|no)
    if grep -Ei '^(OpenCV|EPOXY|EGL|assimp)[A-Za-z_]*:' "$cache"; then
      echo "FAIL: the controller-only configuration searched for host libraries (above)"; exit 1
    fi
    echo "ok: the controller-only configuration never looked for OpenCV, EGL, epoxy or assimp" ;;
esac
