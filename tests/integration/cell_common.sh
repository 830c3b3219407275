# Sourced by the hardware-in-the-loop scripts (canopen_cell_test.sh,
# modbus_cell_test.sh): a work folder, process clean-up, waiting for a line,
# the servo-controller / vision-server configurations, and one test stream.
# Needs: bin (the binaries), src (the repository), name (for the folder).
. "$(dirname "${BASH_SOURCE[0]}")/../support/processes.sh"
fail=0
base=$((20000 + RANDOM % 20000))  # servo-controller's port; vision-server's is base + 1

link() { printf 'link:\n  bind_port: %s\n  peer_port: %s\n  key_file: link.key\n' "$1" "$2"; }

# write_configs DRIVES_YAML: servo-controller.yaml with that drives: section,
# vision-server.yaml with a 150-command test stream, and the link key.
write_configs() {
  { link "$base" "$((base + 1))"
    printf 'robot: %s/hw/models/robots/iiwa14.yaml\n' "$src"
    # VVS_MAX_IMAGE_CYCLE_MS: a slower estimator's image cycle (the paper's on llvmpipe).
    # The joints' acceleration limit is the simulated drives' (1000 deg/s²), as a
    # cell's controller is set to what its drives can do.
    printf 'control: {period_ms: 1.0, max_step_mm: 20, max_step_deg: 5, max_image_cycle_ms: %s,\n' \
      "${VVS_MAX_IMAGE_CYCLE_MS:-200}"
    printf '          max_joint_acceleration_deg_s2: 1000}\n'
    printf 'telemetry: {rate_hz: 100}\n'
    printf 'realtime: {priority: %s, cpu: -1, lock_memory: true}\n' "${VVS_RT_PRIORITY:-50}"
    printf '%s\n' "$1"
  } > "$work/servo-controller.yaml"
  { link "$((base + 1))" "$base"
    echo 'test_stream: {commands: 150, cycle_ms: 10, jitter_percent: 20, step_mm: [0.1, -0.05, 0.05], step_deg: [0.02, 0.02, 0.05]}'
  } > "$work/vision-server.yaml"
  "$bin/vvs-keygen" --force "$work/link.key" > /dev/null
}

start_controller() {  # servo-controller on the drives; ready once it listens
  "$bin/servo-controller" --config "$work/servo-controller.yaml" \
    > "$work/controller.out" 2> "$work/controller.log" &
  ctl_pid=$!; pids+=("$ctl_pid")
  wait_for "$work/controller.out" "listening on" || { cat "$work/controller.log"; exit 1; }
}

stream() {  # stream N WHAT: one vision-server test stream, acknowledged or FAIL
  "$bin/vision-server" --config "$work/vision-server.yaml" --test-stream > "$work/vs$1.out" 2>&1 || true
  if grep -q " acknowledged=yes" "$work/vs$1.out"; then echo "ok: $2"
  else echo "FAIL: $2"; cat "$work/vs$1.out"; fail=1; fi
}
