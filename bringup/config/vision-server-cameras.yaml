# vision-server configuration with the camera pipeline (`vision-server run`,
# `vision-server teach`): every key, with its range. Strict: unknown keys and
# out-of-range values are errors. Units: mm, deg, ms. Relative paths are
# relative to this file.
link:
  bind_address: 127.0.0.1     # where controller telemetry arrives
  bind_port: 47002            # [0, 65535]
  peer_address: 127.0.0.1     # the servo controller
  peer_port: 47001            # [1, 65535]
  key_file: link.key          # mode 0600 (make it: vvs-keygen)
calibration: ../../hw/models/cameras/paper-stereo.yaml  # stereo calibration (vvs-calibrate stereo)
# Σ_L in the robot base frame: R_L of the PBVS law. Inline, or instead the file
# `vvs-calibrate hand-eye` writes:  camera_to_base_file: camera_to_base.yaml
camera_to_base: {position_mm: [600, 0, 1000], rpy_deg: [180, 0, 90]}
cameras:
  source: video               # video | sequence | shared_memory
  left: /dev/video0           # video: a V4L2 device (or its number), a file, or a
  right: /dev/video1          #   printf pattern such as left/%06d.png
  # sequence: /path/to/seq    # sequence: a folder as vvs-synth writes it
  # shared_memory: /vvs-frames-cell  # shared_memory: the cell simulator's frames
  fps: 25                     # video: asked of live devices; frame times of recordings, [0.1, 1000]
  realtime: true              # recorded sources: pace at their rate (false: as fast as estimated)
  max_skew_ms: 5              # video, live devices: pairs further apart are dropped, [0, 1000]
  timeout_ms: 1000            # no pair this long: the camera is lost, hold, [10, 60000]
  # first_frame: 0            # sequence only: where to start, [0, 1e7]
  # frames: 0                 # sequence only: how many (0: all), [0, 1e7]
  # A key the chosen source does not use is refused, not ignored.
parts:                        # initial: pose (position_mm, rpy_deg in Σ_L) | base_pose (the
                              #   same in the base frame, e.g. a fixture) | hand (M only:
  M:                          #   from the controller's hand pose and hand_T_m) |
    description: ../../hw/models/parts/plug.yaml  # sequence_truth (sequence sources)
    initial: hand
  F:
    description: ../../hw/models/parts/jack.yaml
    initial: base_pose        # the fixture, in the base frame
    position_mm: [454.4, 17.7, 255.1]
    rpy_deg: [-30.09, 4.33, 177.50]
estimator:
  method: ours                # ours (alias gn) | paper-wls | paper-hybrid | paper-hybrid-lsq
  settings: {}                # the method's options by name, typed, e.g. {levels: 2}
pbvs:
  gain: 0.3                   # λ per command, [0.001, 1]
  fine_gain: 0                # λ at the goal, falling linearly from gain inside fine_mm /
  fine_mm: 1                  #   fine_deg: averages the estimates' noise at rest; [0, gain],
  fine_deg: 0.5               #   0: off
  feed_forward_tau_ms: 0      # ObjectF's velocity (smoothed over this) moves the goal in
  feed_forward_min_mm_s: 1    #   each command and predicts ObjectF: a moving jack is
  feed_forward_min_deg_s: 0.5 #   tracked without lag; 0: off; slower than both: at rest
  orientation_error: so3      # so3 | paper (the paper's angle arithmetic)
  taught_pose: taught.yaml    # written by `vision-server teach`
  hand_T_m: {position_mm: [0, 0, 100], rpy_deg: [0, 0, 0]}  # the grasp: ObjectM in the hand frame
  max_step_mm: 5              # per command, [0.001, 100]; keep below the controller's max_step_mm
  max_step_deg: 1             # [0.001, 30]; likewise max_step_deg
  max_position_std_mm: 1      # quality gate: a less certain estimate sends HOLD, [0.0001, 100]
  max_rotation_std_deg: 0.5   # [0.0001, 30]
  settle_mm: 0.1              # mean |e| of the last N frames below both: settled
                              #   (run --until-settled N stops there), [0, 100]
  settle_deg: 0.05            # [0, 30]
  cycle_window: 10            # T: moving average over this many image cycles, [1, 1000]
  min_image_cycle_ms: 1       # the controller's control.min_image_cycle_ms: a shorter T is
                              #   sent as this, [0.1, 1000]
  max_image_cycle_ms: 200     # the controller's control.max_image_cycle_ms: a longer T holds
                              #   (it would refuse the SERVO), [1, 5000]
  max_hand_disagreement_mm: 5 # ObjectM's estimated motion vs the hand's: HOLD past it,
                              #   [0, 1000]; 0: off (ObjectM not in the hand: sequences)
overlay:
  mode: auto                  # off | auto (a window if there is a display, else images) |
  path: overlay               #   window | images (a folder of PNGs) | video (an MJPG .avi)
  every: 5                    # draw every n-th frame, [1, 10000]
telemetry:
  frames_csv: frames.csv      # one line per frame (docs/architecture.md lists the columns)
  controller_csv: controller.csv  # one line per controller telemetry message
egl_platform: auto            # auto | device (NVIDIA) | surfaceless (Mesa)
log_level: info
