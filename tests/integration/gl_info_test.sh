#!/usr/bin/env bash
# vvs-gl-info: reports the context on this machine; exits 1 with a message naming what
# is missing (GL too old: Mesa's version override stands in for an old driver; a device
# index that does not exist; no EGL vendor at all).
set -uo pipefail
bin=${1:?usage: gl_info_test.sh BIN_DIR}
fail=0
check() {  # check DESCRIPTION EXPECTED_RC PATTERN -- COMMAND...
  local what=$1 want=$2 pattern=$3; shift 4
  local out rc
  out=$("$@" 2>&1); rc=$?
  if [ "$rc" != "$want" ] || ! grep -q -- "$pattern" <<< "$out"; then
    echo "FAIL: $what: rc $rc (expected $want), output:"; echo "$out"; fail=1
  else echo "ok: $what"; fi
}
check "auto reports the renderer" 0 "GL_RENDERER: " -- "$bin/vvs-gl-info"
check "auto reports compute" 0 "compute shaders: yes" -- "$bin/vvs-gl-info"
check "surfaceless" 0 "platform: surfaceless" -- "$bin/vvs-gl-info" --platform surfaceless
check "unknown platform" 105 "--platform" -- "$bin/vvs-gl-info" --platform x11
check "device out of range" 1 "EGL device platform" -- \
  "$bin/vvs-gl-info" --platform device --device 4096
# Mesa only: the override makes llvmpipe offer 3.3 at most.
if "$bin/vvs-gl-info" --platform surfaceless | grep -q "Mesa"; then
  check "GL below 4.5 is named" 1 "needs OpenGL 4.5 core, got 3.3 from " -- \
    env MESA_GL_VERSION_OVERRIDE=3.3 "$bin/vvs-gl-info" --platform surfaceless
fi
# libglvnd without a vendor library: no platform extension at all.
check "no EGL vendor" 1 "no usable headless OpenGL 4.5 context" -- \
  env __EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json "$bin/vvs-gl-info"
exit $fail
