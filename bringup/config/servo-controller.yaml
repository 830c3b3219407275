# servo-controller configuration (example for the simulated cell on one machine).
# Strict: unknown keys and out-of-range values are errors. Units: mm, deg, ms.
link:
  bind_address: 127.0.0.1     # where servo commands arrive; loopback by default
  bind_port: 47001            # [0, 65535]
  peer_address: 127.0.0.1     # the vision server, for telemetry
  peer_port: 47002            # [1, 65535]
  key_file: link.key          # relative to this file; mode 0600 (make it: vvs-keygen)
  max_datagram_bytes: 1400    # [122, 65507]; 1400 avoids IP fragmentation
robot: ../../hw/models/robots/iiwa14.yaml  # .yaml (DH) or .urdf; relative to this file
control:
  period_ms: 1.0              # control cycle Δt, [0.125, 10]
  max_step_mm: 20             # largest displacement per packet, [0.01, 100]
  max_step_deg: 5             # largest rotation per packet, [0.01, 30]
  min_image_cycle_ms: 1       # T outside [min, max] is refused; [0.1, 1000]
  max_image_cycle_ms: 200     # [1, 5000]
  max_command_age_ms: 1000    # |own clock - send time| limit, [1, 60000]; needs synced clocks
  watchdog_cycles: 3          # no command for this many T while servoing: stop, hold; [1, 100]
  joint_deceleration_deg_s2: 300  # joint-space stop when the Cartesian path is lost
  joint_limit_margin_deg: 1   # commands stay this far inside the robot's joint limits, [0, 10]
  # max_joint_acceleration_deg_s2: 3000  # what the drives can do: the generator plans
  #                           #   within 0.8 of it; IK joints changing speed faster stop
  #                           #   the arm (a singularity ahead); [0, 100000], 0: off
  workspace:                  # the hand must stay in this box (base frame)
    min_mm: [-1000, -1000, 0]
    max_mm: [1000, 1000, 1400]
otg:
  mode: paper                 # paper: equations (15)-(16); project: jerk-bounded, period-estimating
  max_velocity_mm_s: 250      # limits of both modes and of every stop
  max_acceleration_mm_s2: 2000
  max_jerk_mm_s3: 50000
  max_angular_velocity_deg_s: 60
  max_angular_acceleration_deg_s2: 450
  max_angular_jerk_deg_s3: 11000
realtime:
  priority: 80                # SCHED_FIFO; 0 = do not ask. Not granted: warning + telemetry flag
  cpu: -1                     # pin the control thread to this CPU; -1 = no pinning
  lock_memory: true
drives:                       # the joint drives (not used with --dry-run)
  backend: canopen            # CiA 402 drives in cyclic synchronous position mode
  canopen:
    sync_period_ms: 2         # bus cycle, a multiple of period_ms; drives interpolate (0x60C2)
    heartbeat_ms: 50          # drives' heartbeat (0x1017); lost after 2.5 periods
    max_bus_load: 0.70        # worst-case load ceiling per bus (bit stuffing included)
    # 7 drives at 2 ms need two 1 Mbit/s buses (one bus: 84 %); see docs/protocol.md
    buses:
      - uri: socketcand://127.0.0.1:29536/can0   # or socketcan:can0 on a CAN interface
        bitrate: 1000000
        joints: [1, 2, 3, 4]  # node id = joint number unless node_ids: is given
      - uri: socketcand://127.0.0.1:29536/can1
        bitrate: 1000000
        joints: [5, 6, 7]
  # Or a Modbus drive gateway (register map: docs/protocol.md), instead of canopen:
  #   backend: modbus
  #   modbus: {uri: "tcp://192.168.0.10:502", cycle_ms: 2}   # or uri: rtu:/dev/ttyUSB0
  # Per-joint scaling, both backends (defaults: 2^20 counts/rev, gear 100, +1, 0 deg):
  #   joints: [{counts_per_rev: 1048576, gear_ratio: 100, direction: 1, offset_deg: 0}, ...]
dry_run:                      # --dry-run: loopback drives (measured = set-point after a lag)
  start_joints_deg: [0, 30, 0, -75, 0, 45, 0]
  lag_ms: 5
telemetry:
  rate_hz: 50                 # [10, 1000]; vision-server takes 0.5 s of silence for a lost controller
log_level: info               # trace | debug | info | warn | error
