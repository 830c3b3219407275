%YAML:1.0
---
# The paper's stereo rig (Nammoto et al. 2013; docs/paper.md,
# "Stereo extrinsics"), in OpenCV's stereo calibration format: R, T map a point
# from the left camera frame into the right one (p_R = R p_L + T), T in mm.
# R is the transpose of the paper's R_R^L after the printed sign error is fixed
# and the matrix orthonormalised (SVD); T = -R T_R^L. Baseline 334.05 mm,
# optical axes verged 39.5 deg. The paper gives no intrinsics: 640x480 pixels,
# f = 800 px, principal point at the centre, no distortion (the simulated cell's).
image_width: 640
image_height: 480
K1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
K2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 0.818231023, -0.311225737, -0.483359632,
           0.100028182, 0.905035453, -0.413406811,
           0.566120443, 0.289912692, 0.771659429 ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 235.502776, 215.030687, 99.457977 ]
