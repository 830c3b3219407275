# KUKA LBR iiwa 14 R820: the default arm of the simulated cell.
# Standard DH (A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)); q = 0 is the arm
# upright. Agrees with iiwa14.urdf beside this file (tests/kinematics prove it):
# joint axes at q = 0 are z, y, z, -y, z, y, z in the base frame.
# Strict: unknown keys and out-of-range values are errors. Units: mm, deg, deg/s.
name: kuka-lbr-iiwa-14-r820
joints:
  - {d_mm: 360, a_mm: 0, alpha_deg: -90, min_deg: -170, max_deg: 170, max_velocity_deg_s: 85}
  - {d_mm: 0,   a_mm: 0, alpha_deg: 90,  min_deg: -120, max_deg: 120, max_velocity_deg_s: 85}
  - {d_mm: 420, a_mm: 0, alpha_deg: 90,  min_deg: -170, max_deg: 170, max_velocity_deg_s: 100}
  - {d_mm: 0,   a_mm: 0, alpha_deg: -90, min_deg: -120, max_deg: 120, max_velocity_deg_s: 75}
  - {d_mm: 400, a_mm: 0, alpha_deg: -90, min_deg: -170, max_deg: 170, max_velocity_deg_s: 130}
  - {d_mm: 0,   a_mm: 0, alpha_deg: 90,  min_deg: -120, max_deg: 120, max_velocity_deg_s: 135}
  - {d_mm: 126, a_mm: 0, alpha_deg: 0,   min_deg: -175, max_deg: 175, max_velocity_deg_s: 135}
# DH frame 7 -> the media flange (DH frame 7 already sits on the flange face).
flange: {xyz_mm: [0, 0, 0], rpy_deg: [0, 0, 0]}
# Flange -> tool centre point: the gripper holding ObjectM (set per cell).
tool: {xyz_mm: [0, 0, 0], rpy_deg: [0, 0, 0]}
