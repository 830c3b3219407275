#!/usr/bin/env bash
# The Debian packages: CPack builds vvs-controller, vvs-vision and
# vvs-tools from this build; their contents and dependencies are checked
# (dpkg-deb), the controller package unpacked into a temporary root (dpkg -x,
# via bringup/deploy --root) gives a servo-controller whose default config
# passes --check-config and that runs (--dry-run), tells systemd it is ready and
# pets its watchdog (sd_notify, to a socket of ours), and the units pass
# systemd-analyze verify.
#   packaging_test.sh BIN_DIR
set -euo pipefail
bin=$(cd "${1:?usage: packaging_test.sh BIN_DIR}" && pwd)
build=$(dirname "$bin")
src=$(cd "$(dirname "$0")/../.." && pwd)
name=packaging
. "$(dirname "$0")/cell_common.sh"  # the work folder, process clean-up, fail
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*"; fail=1; }

cpack --config "$build/CPackConfig.cmake" -B "$work/out" > "$work/cpack.log" 2>&1 ||
  { cat "$work/cpack.log"; echo "FAIL: cpack"; exit 1; }
for p in controller vision tools; do
  deb=$(ls "$work"/out/vvs-${p}_*.deb 2>/dev/null | head -1 || true)
  [ -n "$deb" ] && ok "package $(basename "$deb")" || { bad "no vvs-$p package"; continue; }
  dpkg-deb -c "$deb" | awk '{ print $6 }' | sed 's#^\./#/#' > "$work/$p.files"
  dpkg-deb -f "$deb" Depends > "$work/$p.depends"
  dpkg-deb --ctrl-tarfile "$deb" | tar -t > "$work/$p.control"
done
has() {  # has PACKAGE PATH...
  local p=$1; shift
  for f in "$@"; do grep -qx "$f" "$work/$p.files" && ok "vvs-$p has $f" || bad "vvs-$p lacks $f"; done
}
has controller /usr/bin/servo-controller /usr/bin/vvs-keygen /usr/bin/vvs-kin /usr/bin/vvs-candump \
  /usr/bin/vvs-rt-check /usr/bin/vvs-can-setup /etc/vvs/servo-controller.yaml \
  /etc/vvs/robots/iiwa14.yaml /usr/lib/systemd/system/servo-controller.service \
  /usr/share/doc/vvs-controller/operator-guide.md /usr/share/doc/vvs-controller/protocol.md
has vision /usr/bin/vision-server /usr/bin/vvs-calibrate /usr/bin/vvs-track /usr/bin/vvs-synth \
  /etc/vvs/vision-server.yaml /usr/share/vvs/parts/plug.yaml /usr/share/vvs/parts/jack.obj \
  /usr/share/vvs/cameras/paper-stereo.yaml /usr/lib/systemd/system/vision-server.service
has tools /usr/bin/fakecan-hub /usr/bin/fakecan-fault /usr/bin/sim-drives /usr/bin/cell-sim \
  /usr/share/vvs/cells/paper-cell.yaml /usr/share/vvs/robots/iiwa14.yaml
# No test or benchmark binary is shipped, and nothing is in two packages.
grep -hE '/(test_|bench_)[^/]*$' "$work"/*.files && bad "a test or benchmark binary is packaged" ||
  ok "no test or benchmark binaries"
dups=$(cat "$work"/*.files | grep -v '/$' | sort | uniq -d)
[ -z "$dups" ] && ok "no file in two packages" || bad "in two packages: $dups"
# The controller depends only on what it links: no OpenCV, OpenGL/EGL, assimp.
echo "vvs-controller Depends: $(cat "$work/controller.depends")"
grep -qiE 'opencv|libegl|libgl|libepoxy|assimp' "$work/controller.depends" &&
  bad "vvs-controller depends on host libraries" || ok "vvs-controller depends on no host library"
for lib in libsystemd0 libsodium libprotobuf libmodbus libyaml-cpp; do
  grep -q "$lib" "$work/controller.depends" && ok "vvs-controller depends on $lib" ||
    bad "vvs-controller lacks the dependency on $lib"
done
grep -q 'libopencv' "$work/vision.depends" && ok "vvs-vision depends on OpenCV" || bad "vvs-vision: no OpenCV"
for f in ./postinst ./conffiles; do
  grep -qx "$f" "$work/controller.control" && ok "vvs-controller has $f" || bad "vvs-controller lacks $f"
done

# Unpacked into a root: the default config is valid and the controller runs.
root=$work/root
"$src/bringup/deploy" --package "$(ls "$work"/out/vvs-controller_*.deb)" --root "$root" > "$work/deploy.out" 2>&1 &&
  grep -q "is valid" "$work/deploy.out" && ok "the default config passes --check-config: $(grep -o 'is valid.*' "$work/deploy.out")" ||
  { cat "$work/deploy.out"; bad "bringup/deploy --root"; }
grep -q "socketcan:can0" "$root/etc/vvs/servo-controller.yaml" && ok "the packaged config drives socketcan:can0" ||
  bad "the packaged config does not name socketcan:can0"
# Under a notify socket of ours, as systemd runs it (Type=notify, WatchdogSec).
python3 - "$work/notify.sock" > "$work/notify.out" 2>&1 <<'PY' &
import socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(sys.argv[1])
s.settimeout(20)
got = []
end = time.time() + 20
while time.time() < end and not ("READY=1" in got and "WATCHDOG=1" in got):
    try:
        msg = s.recv(4096).decode()
    except socket.timeout:
        break
    for line in msg.split("\n"):
        if line:
            got.append(line.split("=")[0] + "=" + line.split("=", 1)[1][:60])
print("\n".join(got))
PY
pids+=($!)
for _ in $(seq 50); do [ -S "$work/notify.sock" ] && break; sleep 0.1; done
NOTIFY_SOCKET=$work/notify.sock WATCHDOG_USEC=400000 \
  "$root/usr/bin/servo-controller" --config "$root/etc/vvs/servo-controller.yaml" --dry-run \
  > "$work/ctl.out" 2> "$work/ctl.log" &
ctl=$!; pids+=("$ctl")
for _ in $(seq 100); do grep -q "WATCHDOG=1" "$work/notify.out" 2>/dev/null && break; sleep 0.1; done
wait "${pids[0]}" 2>/dev/null || true
grep -q "listening on" "$work/ctl.out" && ok "the unpacked servo-controller runs: $(head -1 "$work/ctl.out")" ||
  { cat "$work/ctl.log"; bad "the unpacked servo-controller did not start"; }
grep -q "^READY=1" "$work/notify.out" && ok "it reported READY=1 ($(grep '^STATUS=' "$work/notify.out" | head -1))" ||
  { cat "$work/notify.out"; bad "no READY=1 on the notify socket"; }
grep -q "^WATCHDOG=1" "$work/notify.out" && ok "it pets the watchdog while the loop runs" ||
  bad "no WATCHDOG=1 on the notify socket"
kill -TERM "$ctl"; wait "$ctl" 2>/dev/null || true

# The packaged vision-server.yaml is valid too, its absolute paths taken into
# the unpacked root (the key from the controller, as the guide says to copy it).
dpkg-deb -x "$(ls "$work"/out/vvs-vision_*.deb)" "$root"
sed "s#/usr/share/vvs/#$root/usr/share/vvs/#g; s#/var/lib/vvs/#$work/var/#g; s#key_file: link.key#key_file: $root/etc/vvs/link.key#" \
  "$root/etc/vvs/vision-server.yaml" > "$work/vision-server.yaml"
"$bin/vision-server" --config "$work/vision-server.yaml" --check-config > "$work/vs-check.out" 2>&1 &&
  ok "the packaged vision-server.yaml passes --check-config: $(grep -o 'is valid.*' "$work/vs-check.out")" ||
  { cat "$work/vs-check.out"; bad "the packaged vision-server.yaml"; }
grep -q "taught_pose: /var/lib/vvs/taught.yaml" "$root/etc/vvs/vision-server.yaml" &&
  ok "vision-server writes to /var/lib/vvs" || bad "the packaged vision-server.yaml writes elsewhere"

# The units, against the binaries they start (in the unpacked roots) and
# this system's own units (the targets they order against).
cp -rn /usr/lib/systemd/system/. "$root/usr/lib/systemd/system/"
for unit in servo-controller vision-server; do
  if systemd-analyze verify --root="$root" "/usr/lib/systemd/system/$unit.service" > "$work/$unit.verify" 2>&1 &&
     ! grep -qi "$unit" "$work/$unit.verify"; then
    ok "$unit.service passes systemd-analyze verify"
  else
    cat "$work/$unit.verify"; bad "$unit.service: systemd-analyze verify"
  fi
done
# ... and the check can fail: a unit starting a missing binary is refused.
sed 's#^ExecStart=/usr/bin/servo-controller#ExecStart=/usr/bin/no-such-controller#' \
  "$root/usr/lib/systemd/system/servo-controller.service" > "$root/usr/lib/systemd/system/broken.service"
systemd-analyze verify --root="$root" /usr/lib/systemd/system/broken.service > "$work/broken.verify" 2>&1 &&
  bad "systemd-analyze verify accepted a unit with a missing ExecStart binary" ||
  ok "systemd-analyze verify refuses a missing binary: $(grep -o 'no-such-controller.*' "$work/broken.verify" | head -1)"
[ $fail -eq 0 ] || { echo "packaging: FAILED"; exit 1; }
echo "packaging: all checks passed"
