# vision-server configuration (example for the simulated cell on one machine).
# Strict: unknown keys and out-of-range values are errors. Units: mm, deg, ms.
link:
  bind_address: 127.0.0.1     # where controller telemetry arrives
  bind_port: 47002            # [0, 65535]
  peer_address: 127.0.0.1     # the servo controller
  peer_port: 47001            # [1, 65535]
  key_file: link.key          # relative to this file; mode 0600 (make it: vvs-keygen)
  max_datagram_bytes: 1400    # [122, 65507]
# Scripted command stream for --test-stream (link check; stands in for the cameras).
test_stream:
  commands: 100               # [1, 1000000], followed by one hold
  cycle_ms: 10                # nominal image cycle, [1, 1000]
  jitter_percent: 50          # uniform ±, [0, 90]
  step_mm: [0.1, -0.05, 0.02] # displacement per command, each [-10, 10]
  step_deg: [0, 0, 0.01]      # rotation vector per command, each [-5, 5]
  ack_timeout_ms: 2000        # wait for the controller's acknowledgement, [10, 60000]
log_level: info
