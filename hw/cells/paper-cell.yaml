# The simulated cell of the paper's experiments (cell-sim): the iiwa 14 holding
# the plug (ObjectM) over the jack (ObjectF), watched by the paper's stereo rig.
# Strict: unknown keys and out-of-range values are errors. Units: mm, deg.
# Relative paths are relative to this file. The drives come from the
# servo-controller configuration cell-sim is given (its drives: section).
robot: ../robots/iiwa14.yaml
stereo: ../cameras/paper-stereo.yaml
# Σ_L, the left camera, in the robot base frame: above and in front of the
# arm, looking down at the parts 0.5 m away (the paper's working distance).
camera_to_base: {position_mm: [644.241, -222.483, 651.091], rpy_deg: [148.4333, -17.2294, -169.6859]}
# ObjectM in the hand (tool) frame: 100 mm below the flange, its textured face up.
grasp: {position_mm: [0, 0, 100], rpy_deg: [180, 0, 0]}
object_m: ../parts/plug.yaml
object_f:
  description: ../parts/jack.yaml
  # On a tilted fixture, where the left camera sees it 0.5 m away.
  position_mm: [454.437, 17.680, 255.116]
  rpy_deg: [-30.0947, 4.3288, 177.4952]
  motion: static              # static | table2 | table2-fast | leave-view | approach (Σ_L)
  motion_start_s: 0           # when the motion starts, s after the first frame
# The arm at power-on: the plug 60 mm beside the jack, in view of both cameras, the
# hand 516 mm out, so that the Table II path (the hand 120 mm further out and down)
# and the Table I approach (60 mm in) both stay well inside the arm's reach.
start_joints_deg: [0, 28.678, 0, -99.409, 0, 51.913, 0]
cameras:
  fps: 25                     # frame rate, [1, 200]
  noise: [2, 2]               # sensor noise σ per camera, grey levels, [0, 50]
  supersample: 3              # each pixel integrates n x n samples, [1, 8]
  seed: 1
  shared_memory: /vvs-frames-cell  # where vision-server's `source: shared_memory` reads
