#!/usr/bin/env bash
# bringup/rt-check and bringup/can-setup on whatever machine runs the tests:
# rt-check prints a line for every item and the summary, exits 0 or 1 to match
# it, says whether the kernel has SocketCAN (AF_CAN) as python finds it, and
# refuses a bad --bitrate with 2; can-setup's --dry-run commands (bitrate and
# restart-ms for can*, modprobe / ip link add for vcan*), its refusals of bad
# bitrates, and a real vcan bring-up: it works where the kernel has vcan (the
# interface is deleted afterwards) and fails with the "no vcan module" message
# where it has not; without root, it says it needs root. As nobody too (when
# the tests run as root), rt-check still answers every item.
set -uo pipefail
: "${1:?usage: rt_check_test.sh BIN_DIR}"  # the build's bin dir: not needed here
src=$(cd "$(dirname "$0")/../.." && pwd)
rt_check=$src/bringup/rt-check
can_setup=$src/bringup/can-setup
fail=0
ok() { echo "ok: $1"; }
bad() { echo "FAIL: $1"; fail=1; }
check() {  # check DESCRIPTION EXPECTED_RC PATTERN -- COMMAND...
  local what=$1 want=$2 pattern=$3; shift 4
  local out rc
  out=$("$@" 2>&1); rc=$?
  if [ "$rc" != "$want" ] || ! grep -q -- "$pattern" <<< "$out"; then
    bad "$what: rc $rc (expected $want), output:"; echo "$out"
  else ok "$what"; fi
}
# A vcan name of our own, so an existing vcan0 is never touched.
vname=vcanrt$$
vname=${vname:0:15}
cleanup() { ip link show dev "$vname" > /dev/null 2>&1 && ip link delete dev "$vname" 2> /dev/null; true; }
trap cleanup EXIT

items=(kernel "isolated CPUs" "CPU governor" "RT throttling" memlock "RT priority" SCHED_FIFO
       AF_CAN "CAN [^:]*" "clock source" irqbalance "time sync")
check_report() {  # check_report WHO RC OUTPUT: every item, the summary, rc to match
  local who=$1 rc=$2 out=$3 item missing=() summary
  for item in "${items[@]}"; do
    grep -q -E -- "^(ok   |FIX  |--   )$item: " <<< "$out" || missing+=("$item")
  done
  if [ ${#missing[@]} -eq 0 ]; then ok "rt-check ($who): a line for each of the ${#items[@]} items"
  else bad "rt-check ($who): no line for: ${missing[*]}"; echo "$out"; fi
  summary=$(grep -E '^rt-check: [0-9]+ ok, [0-9]+ to fix, [0-9]+ not applicable$' <<< "$out")
  if [ -z "$summary" ]; then bad "rt-check ($who): no summary line"
  elif { [ "$rc" = 0 ] && grep -q ' 0 to fix' <<< "$summary"; } ||
       { [ "$rc" = 1 ] && ! grep -q ' 0 to fix' <<< "$summary"; }; then
    ok "rt-check ($who): exit status $rc matches '$summary'"
  else bad "rt-check ($who): exit status $rc with '$summary'"; fi
  if grep -v -q -E -- '^(ok   |FIX  |--   |rt-check: )' <<< "$out"; then
    bad "rt-check ($who): stray lines:"; grep -v -E -- '^(ok   |FIX  |--   |rt-check: )' <<< "$out"
  fi
}

# ---- rt-check on this machine
out=$("$rt_check" 2>&1); rc=$?
echo "$out"
check_report "$(id -un)" "$rc" "$out"
# SocketCAN: rt-check says what a raw AF_CAN socket says here.
if python3 -c 'import socket; socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)' 2> /dev/null; then
  if grep -q '^ok   AF_CAN: ' <<< "$out"; then ok "rt-check: AF_CAN present"
  else bad "rt-check: AF_CAN works here but rt-check says otherwise"; fi
else
  if grep -q '^FIX  AF_CAN: this kernel has NO SocketCAN' <<< "$out"; then ok "rt-check: says this kernel has no AF_CAN"
  else bad "rt-check: AF_CAN fails here but rt-check does not say so"; fi
fi
quiet=$("$rt_check" --quiet 2>&1); qrc=$?
if [ "$qrc" = "$rc" ] && ! grep -q -E -- '^(ok   |--   )' <<< "$quiet" && [ "$(tail -1 <<< "$quiet")" = "$(tail -1 <<< "$out")" ]
then ok "rt-check --quiet: only FIX lines and the summary"
else bad "rt-check --quiet (rc $qrc):"; echo "$quiet"; fi
check "rt-check --bitrate abc" 2 "bitrate wants a positive integer" -- "$rt_check" --bitrate abc
check "rt-check --bitrate 2000000" 2 "up to 1000000" -- "$rt_check" --bitrate 2000000
check "rt-check unknown option" 2 "unknown argument" -- "$rt_check" --frob
check "rt-check --help" 0 "Usage: bringup/rt-check" -- "$rt_check" --help

# ---- can-setup: the commands (--dry-run runs nothing, needs no root)
out=$("$can_setup" --dry-run can0 500000 2> /dev/null); rc=$?
if [ $rc = 0 ] && grep -q '^ip link set can0 down$' <<< "$out" &&
   grep -q '^ip link set can0 type can bitrate 500000 restart-ms 100$' <<< "$out" &&
   grep -q '^ip link set can0 up$' <<< "$out"
then ok "can-setup --dry-run can0 500000: down, bitrate 500000 restart-ms 100, up"
else bad "can-setup --dry-run can0 500000 (rc $rc):"; echo "$out"; fi
out=$("$can_setup" --dry-run can1 2> /dev/null)
if grep -q 'bitrate 1000000 restart-ms 100' <<< "$out"; then ok "can-setup: 1000000 by default"
else bad "can-setup default bitrate: $out"; fi
out=$("$can_setup" --dry-run "$vname" 2> /dev/null); rc=$?
want_modprobe=1
[ -d /sys/module/vcan ] && want_modprobe=0  # built in or loaded: nothing to load
if [ $rc = 0 ] && grep -q "^ip link add dev $vname type vcan$" <<< "$out" &&
   grep -q "^ip link set $vname up$" <<< "$out" &&
   { [ $want_modprobe = 0 ] || grep -q '^modprobe vcan$' <<< "$out"; }
then ok "can-setup --dry-run $vname: modprobe vcan, ip link add ... type vcan, up"
else bad "can-setup --dry-run $vname (rc $rc):"; echo "$out"; fi
check "can-setup bitrate 2000000" 2 "up to 1000000" -- "$can_setup" --dry-run can0 2000000
check "can-setup bitrate x" 2 "bitrate must be a positive integer" -- "$can_setup" --dry-run can0 x
check "can-setup vcan with a bitrate" 2 "no bitrate" -- "$can_setup" --dry-run vcan0 500000
check "can-setup without an interface" 2 "which interface" -- "$can_setup" --dry-run
check "can-setup --help" 0 "Usage: bringup/can-setup" -- "$can_setup" --help

# ---- can-setup for real, on a vcan of our own
capeff=$(awk '/^CapEff:/ { print $2 }' /proc/self/status)
kernel_vcan=no  # does this kernel offer vcan? (a loaded/built-in module, or one modprobe can load)
if [ -d /sys/module/vcan ] || { command -v modprobe > /dev/null && modprobe -n -q vcan 2> /dev/null; }; then
  kernel_vcan=yes
fi
out=$("$can_setup" "$vname" 2>&1); rc=$?
if ! (((0x$capeff >> 12) & 1)); then  # no CAP_NET_ADMIN: not root
  if [ $rc = 1 ] && grep -q "needs root" <<< "$out"; then ok "can-setup $vname as $(id -un): needs root"
  else bad "can-setup $vname without root: rc $rc"; echo "$out"; fi
elif [ $rc = 0 ]; then
  if ip link show dev "$vname" | grep -q '[<,]UP[,>]'; then ok "can-setup $vname: the kernel has vcan, $vname is up"
  else bad "can-setup $vname: rc 0 but the interface is not up"; ip link show dev "$vname"; fi
  if ip link delete dev "$vname"; then ok "deleted $vname"; else bad "cannot delete $vname"; fi
elif [ $rc = 1 ] && grep -q "this kernel has no vcan module (no CAN support); SocketCAN cannot be used here, use the socketcand URI of fakecan-hub instead" <<< "$out"; then
  if [ $kernel_vcan = no ]; then ok "can-setup $vname: this kernel has no vcan, and it says so (exit 1)"
  else bad "can-setup $vname: says no vcan module, but /sys/module/vcan or modprobe -n says there is one"; echo "$out"; fi
else
  bad "can-setup $vname: rc $rc (kernel vcan: $kernel_vcan)"; echo "$out"
fi
if (((0x$capeff >> 12) & 1)) && ! ip link show dev "rtnocan$$" > /dev/null 2>&1; then
  check "can-setup on a missing adapter" 1 "no such interface: rtnocan$$: is the adapter's driver loaded" -- \
    "$can_setup" "rtnocan$$" 250000
fi

# ---- as nobody (when root): rt-check answers without root; can-setup says it needs root
if [ "$(id -u)" = 0 ] && command -v setpriv > /dev/null &&
   setpriv --reuid=65534 --regid=65534 --clear-groups test -x "$rt_check" 2> /dev/null; then
  nobody=(setpriv --reuid=65534 --regid=65534 --clear-groups)
  out=$("${nobody[@]}" "$rt_check" 2>&1); rc=$?
  check_report nobody "$rc" "$out"
  check "can-setup as nobody" 1 "needs root" -- "${nobody[@]}" "$can_setup" "$vname"
else
  echo "ok: (not root, or the repository is not readable by nobody: no run as nobody)"
fi

[ $fail -eq 0 ] || exit 1
echo "rt-check / can-setup: all checks passed"
