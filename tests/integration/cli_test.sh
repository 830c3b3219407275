#!/usr/bin/env bash
# The binaries' command lines: --help, --check-config on good and broken files
# (the error names file and key, nothing starts), and vvs-keygen's refusal to
# overwrite a key.
set -uo pipefail
bin=${1:?usage: cli_test.sh BIN_DIR}
src=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d /tmp/vvs-cli-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
fail=0
check() {  # check DESCRIPTION EXPECTED_RC PATTERN -- COMMAND...
  local what=$1 want=$2 pattern=$3; shift 4
  local out rc
  out=$("$@" 2>&1); rc=$?
  if [ "$rc" != "$want" ] || ! grep -q -- "$pattern" <<< "$out"; then
    echo "FAIL: $what: rc $rc (expected $want), output:"; echo "$out"; fail=1
  else echo "ok: $what"; fi
}

cp "$src/bringup/config/"*.yaml "$work/"
# The example names the robot relative to bringup/config.
sed -i "s|^robot: .*|robot: $src/hw/models/robots/iiwa14.yaml|" "$work/servo-controller.yaml"
check "keygen writes a key" 0 "key id" -- "$bin/vvs-keygen" "$work/link.key"
check "keygen keeps an existing key" 1 "pass --force" -- "$bin/vvs-keygen" "$work/link.key"
for exe in servo-controller vision-server; do
  check "$exe --help" 0 "--check-config" -- "$bin/$exe" --help
  check "$exe needs --config" 106 "config is required" -- "$bin/$exe"
  check "$exe --check-config on the example" 0 "is valid" -- \
    "$bin/$exe" --config "$work/$exe.yaml" --check-config
  sed 's/^log_level: info/log_level: info\nlog_levle: debug/' "$work/$exe.yaml" > "$work/typo-$exe.yaml"
  check "$exe refuses an unknown key" 2 "typo-$exe.yaml: log_levle: unknown key" -- \
    "$bin/$exe" --config "$work/typo-$exe.yaml" --check-config
  sed 's/peer_port: .*/peer_port: 70000/' "$work/$exe.yaml" > "$work/range-$exe.yaml"
  check "$exe refuses an out-of-range port" 2 "link.peer_port: expected an integer in \[1, 65535\], got 70000" -- \
    "$bin/$exe" --config "$work/range-$exe.yaml" --check-config
  check "$exe refuses a missing file" 2 "no such config file" -- \
    "$bin/$exe" --config "$work/absent.yaml" --check-config
  printf 'link: [unclosed\n' > "$work/broken-$exe.yaml"
  check "$exe refuses broken YAML" 2 "not valid YAML" -- \
    "$bin/$exe" --config "$work/broken-$exe.yaml" --check-config
done
# Drives: a configuration without a drives: section can only run --dry-run; a bus
# nobody serves is named; a bus-load budget the bus cannot carry is refused up front.
sed '/^drives:/,/^dry_run:/{/^dry_run:/!d}' "$work/servo-controller.yaml" > "$work/no-drives.yaml"
check "servo-controller without a drives: section" 2 "has no drives: section" -- \
  "$bin/servo-controller" --config "$work/no-drives.yaml"
sed "s|127.0.0.1:29536|127.0.0.1:9|" "$work/servo-controller.yaml" > "$work/no-hub.yaml"
check "servo-controller names the CAN bus it cannot reach" 1 "can0.*127.0.0.1:9" -- \
  "$bin/servo-controller" --config "$work/no-hub.yaml"
sed -e 's|joints: \[1, 2, 3, 4\]|joints: [1, 2, 3, 4, 5, 6, 7]|' -e '/\/can1$/,/joints: \[5, 6, 7\]/d' \
  "$work/servo-controller.yaml" > "$work/one-bus.yaml"
check "servo-controller refuses 7 drives at 2 ms on one bus" 2 "above the 70 % ceiling.*a second bus" -- \
  "$bin/servo-controller" --config "$work/one-bus.yaml" --check-config
exit $fail
