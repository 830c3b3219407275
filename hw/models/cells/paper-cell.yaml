# The simulated cell of the paper's experiments (cell-sim): the iiwa 14 holding
# the plug (ObjectM) over the jack (ObjectF), watched by the paper's stereo rig.
# Strict: unknown keys and out-of-range values are errors. Units: mm, deg.
# Relative paths are relative to this file. The drives come from the
# servo-controller configuration cell-sim is given (its drives: section).
robot: ../robots/iiwa14.yaml
stereo: ../cameras/paper-stereo.yaml
# Σ_L, the left camera, in the robot base frame: above the arm, looking out and
# down at the parts 0.5 m away (the paper's working distance). The parts face
# the cameras and so the robot: the hand reaches them pointing down and out,
# its elbow and wrist far from their limits and from the wrist's singularity
# (q4 -70 to -90 deg, q6 30-60 deg at the Table I poses, arm angle 40 deg).
camera_to_base: {position_mm: [530.889, 389.093, 711.091], rpy_deg: [148.4333, -17.2294, 10.3141]}
# ObjectM in the hand (tool) frame: its tip 100 mm out from the flange, pointing away from it.
grasp: {position_mm: [0, 0, 100], rpy_deg: [180, 0, 180]}
object_m: ../parts/plug.yaml
object_f:
  description: ../parts/jack.yaml
  # On a fixture 0.54 m from the left camera, its socket axis tilted 40 deg
  # from both cameras' lines of sight (and 48 deg from the vertical), so that
  # the cameras see the plug standing over it from the side, not end-on, and
  # low enough in both images that the Table II path stays in view.
  position_mm: [762.565, 83.305, 321.450]
  rpy_deg: [7.6680, -47.5282, -5.9088]
  motion: static              # static | table2 | table2-fast | leave-view | approach (Σ_L)
  motion_start_s: 0           # when the motion starts, s after the first frame
# The arm at power-on: the plug 60 mm above the jack's socket, beside and turned
# (Table I starts here), in view of both cameras. start_joints_deg chooses the
# elbow (arm angle and branch) of the hand pose that puts it there; without
# start_m_in_f the arm starts at start_joints_deg itself. Arm angle -30 deg:
# along the whole Table II path (tracked ideally, the elbow kept where it was,
# the plug held as the tracking run holds it) every joint stays 25 deg inside
# its limits and the wrist (q6) 18 deg from straight; at +40 deg q6 reached its
# limit 9.6 s into the path.
start_m_in_f: {position_mm: [-30, 25, 60], rpy_deg: [-15, 10, 20]}
start_joints_deg: [46.976, 41.630, -46.900, -87.941, 8.186, 22.961, 0.619]
cameras:
  fps: 25                     # frame rate, [1, 200]
  noise: [2, 2]               # sensor noise σ per camera, grey levels, [0, 50]
  supersample: 3              # each pixel integrates n x n samples, [1, 8]
  seed: 1
  shared_memory: /vvs-frames-cell  # where vision-server's `source: shared_memory` reads
  # How the cameras see the cell: not the estimators' own model (a light at the
  # camera, matte), so the loop is closed on images its renderer did not
  # predict. One directional lamp above the cameras (towards the lamp, robot
  # base frame; 31 deg from their line of sight), Blinn-Phong highlights on the
  # plastic. (With the lamp 57 deg off the line of sight, [0.4, 0.1, 1.0], the
  # faces' shading changes so much as the plug turns that ours lost it from two
  # of the three Table I start poses: docs/benchmarks.md.) Leave light_direction out for a light at the camera;
  # untextured: true draws each part in one colour (its texture's mean).
  look:
    light_direction: [-0.15, 0.2, 0.97]
    ambient: 0.3                # [0, 1]
    diffuse: 0.8                # [0, 2]
    specular: 0.25              # [0, 1], white highlights
    shininess: 30               # [1, 1000]
    untextured: false
