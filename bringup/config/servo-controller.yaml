# servo-controller configuration (example for the simulated cell on one machine).
# Strict: unknown keys and out-of-range values are errors. Units: mm, deg, ms.
link:
  bind_address: 127.0.0.1     # where servo commands arrive; loopback by default
  bind_port: 47001            # [0, 65535]
  peer_address: 127.0.0.1     # the vision server, for telemetry
  peer_port: 47002            # [1, 65535]
  key_file: link.key          # relative to this file; mode 0600 (make it: vvs-keygen)
  max_datagram_bytes: 1400    # [122, 65507]; 1400 avoids IP fragmentation
control:
  period_ms: 1.0              # control cycle Δt, [0.125, 10]
  max_step_mm: 20             # largest displacement per packet, [0.01, 100]
  max_step_deg: 5             # largest rotation per packet, [0.01, 30]
  min_image_cycle_ms: 1       # T outside [min, max] is refused; [0.1, 1000]
  max_image_cycle_ms: 200     # [1, 5000]
  max_command_age_ms: 1000    # |own clock - send time| limit, [1, 60000]; needs synced clocks
telemetry:
  rate_hz: 50                 # [1, 1000]
log_level: info               # trace | debug | info | warn | error
