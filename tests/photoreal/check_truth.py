#!/usr/bin/env python3
"""Checks a photoreal set's ground truth against its pictures, independently of our
C++ and of the renderer: for every frame with masks, projects each part's OBJ
triangles at its poses.csv pose through rig.yaml's K, R, T (our own pinhole
projection), z-buffers them at pixel centres (so parts hide each other as they
should), removes what Blender's gripper mask covers, and compares the result with
Blender's mask of the part: IoU and the mean distance between the two
silhouettes' boundaries (px). Exit 1 if any IoU < --min-iou or the mean boundary
offset > --max-offset; 2 on bad input.

    check_truth.py SET_DIR [--min-iou 0.97] [--max-offset 0.3] [--offset-px DX DY]

--offset-px shifts our projection (a deliberate error): the check must then fail.
Needs numpy only (python3-numpy).
"""
import argparse
import os
import re
import sys

import numpy as np

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pngio  # noqa: E402

UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "inch": 0.0254}
REPO_PARTS = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                           "hw", "models", "parts"))


def fail(msg):
    print("check_truth: " + msg, file=sys.stderr)
    sys.exit(2)


def opencv_matrix(text, name):
    m = re.search(r"\b%s:\s*!!opencv-matrix(.*?)data:\s*\[(.*?)\]" % name, text, re.S)
    if not m:
        fail("rig.yaml has no %s" % name)
    rows = int(re.search(r"rows:\s*(\d+)", m.group(1)).group(1))
    cols = int(re.search(r"cols:\s*(\d+)", m.group(1)).group(1))
    return np.array(m.group(2).replace(",", " ").split(), float).reshape(rows, cols)


def parts_of(sequence_yaml):
    """[(name, description)] from sequence.yaml's parts list."""
    out, name = [], None
    for line in open(sequence_yaml):
        m = re.match(r"\s*-?\s*(name|description):\s*(.+?)\s*$", line.split("#")[0])
        if not m or not line.startswith(" "):
            continue
        if m.group(1) == "name":
            name = m.group(2).strip('"')
        else:
            out.append((name, m.group(2).strip('"')))
    return out


def triangles(description, name):
    """The part's OBJ as an (n, 3, 3) array of triangle corners in metres."""
    if not os.path.exists(description):
        description = os.path.join(REPO_PARTS, name + ".yaml")
    text = open(description).read()
    mesh = re.search(r"^mesh:\s*(\S+)", text, re.M).group(1)
    unit = re.search(r"^unit:\s*(\S+)", text, re.M)
    scale = UNITS[unit.group(1) if unit else "mm"]
    verts, tris = [], []
    for line in open(os.path.join(os.path.dirname(description), mesh)):
        s = line.split()
        if s and s[0] == "v":
            verts.append([float(x) for x in s[1:4]])
        elif s and s[0] == "f":
            idx = [int(c.split("/")[0]) for c in s[1:]]
            idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
            for j in range(1, len(idx) - 1):  # a fan: any convex polygon
                tris.append((idx[0], idx[j], idx[j + 1]))
    return np.array(verts)[np.array(tris)] * scale


def quat_matrix(w, x, y, z):
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def zbuffer(tri_cam_list, K, w, h, offset):
    """Label image (part index + 1, 0: none) of the nearest triangle at each pixel
    centre (OpenCV: pixel (u, v) is centred at integer u, v)."""
    depth = np.full((h, w), np.inf)
    label = np.zeros((h, w), np.int32)
    for part, tri in enumerate(tri_cam_list):
        z = tri[..., 2]
        if (z <= 0).any():
            fail("a triangle behind the camera")
        u = K[0, 0] * tri[..., 0] / z + K[0, 1] * tri[..., 1] / z + K[0, 2] + offset[0]
        v = K[1, 1] * tri[..., 1] / z + K[1, 2] + offset[1]
        for (u0, u1, u2), (v0, v1, v2), (z0, z1, z2) in zip(u, v, z):
            area = (u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0)
            if abs(area) < 1e-12:
                continue
            xa, xb = max(int(np.ceil(min(u0, u1, u2))), 0), min(int(np.floor(max(u0, u1, u2))), w - 1)
            ya, yb = max(int(np.ceil(min(v0, v1, v2))), 0), min(int(np.floor(max(v0, v1, v2))), h - 1)
            if xa > xb or ya > yb:
                continue
            X, Y = np.meshgrid(np.arange(xa, xb + 1, dtype=float), np.arange(ya, yb + 1, dtype=float))
            b0 = ((u1 - X) * (v2 - Y) - (u2 - X) * (v1 - Y)) / area
            b1 = ((u2 - X) * (v0 - Y) - (u0 - X) * (v2 - Y)) / area
            b2 = 1 - b0 - b1
            inside = (b0 >= 0) & (b1 >= 0) & (b2 >= 0)
            # 1/z is affine in the image: perspective-correct depth.
            zz = 1.0 / (b0 / z0 + b1 / z1 + b2 / z2)
            d = depth[ya:yb + 1, xa:xb + 1]
            nearer = inside & (zz < d)
            d[nearer] = zz[nearer]
            label[ya:yb + 1, xa:xb + 1][nearer] = part + 1
    return label


def boundary(mask):
    """Pixels of the mask with a 4-neighbour outside it (or at the image edge)."""
    m = np.pad(mask, 1)
    inner = m[1:-1, 1:-1] & m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]
    return np.argwhere(mask & ~inner).astype(float)


def mean_boundary_distance(a, b):
    """Symmetric mean of each boundary pixel's distance to the other's nearest."""
    pa, pb = boundary(a), boundary(b)
    if len(pa) == 0 or len(pb) == 0:
        return float("inf")

    def one_way(p, q):
        d = []
        for i in range(0, len(p), 512):
            diff = p[i:i + 512, None, :] - q[None, :, :]
            d.append(np.sqrt((diff ** 2).sum(-1)).min(1))
        return np.concatenate(d).mean()
    return 0.5 * (one_way(pa, pb) + one_way(pb, pa))


def main():
    ap = argparse.ArgumentParser(description="photoreal set: masks against projected CAD")
    ap.add_argument("set_dir")
    ap.add_argument("--min-iou", type=float, default=0.97)
    ap.add_argument("--max-offset", type=float, default=0.3)
    ap.add_argument("--offset-px", type=float, nargs=2, default=(0.0, 0.0),
                    help="shift our projection (to see the check fail)")
    a = ap.parse_args()
    d = a.set_dir
    if not os.path.exists(os.path.join(d, "sequence.yaml")):
        fail(d + ": no sequence.yaml (not a complete sequence)")
    rig = open(os.path.join(d, "rig.yaml")).read()
    w = int(re.search(r"image_width:\s*(\d+)", rig).group(1))
    h = int(re.search(r"image_height:\s*(\d+)", rig).group(1))
    K = {"left": opencv_matrix(rig, "K1"), "right": opencv_matrix(rig, "K2")}
    for dist in ("D1", "D2"):
        if np.abs(opencv_matrix(rig, dist)).max() > 0:
            fail("lens distortion is not modelled here")
    R, T = opencv_matrix(rig, "R"), opencv_matrix(rig, "T").reshape(3) / 1000.0
    parts = parts_of(os.path.join(d, "sequence.yaml"))
    mesh = {name: triangles(desc, name) for name, desc in parts}
    poses = {}
    with open(os.path.join(d, "poses.csv")) as f:
        f.readline()
        for line in f:
            c = line.strip().split(",")
            if len(c) == 10:
                poses.setdefault(int(c[0]), {})[c[2]] = (np.array(c[3:6], float),
                                                          quat_matrix(*map(float, c[6:10])))
    rows, worst_iou, worst_off = [], 1.0, 0.0
    for frame in sorted(poses):
        for cam in ("left", "right"):
            mdir = os.path.join(d, "masks", cam)
            files = {n: os.path.join(mdir, "%06d_%s.png" % (frame, n)) for n, _ in parts}
            if not all(os.path.exists(p) for p in files.values()):
                continue
            tri_cam = []
            for name, _ in parts:
                t, Rp = poses[frame][name]
                p = mesh[name] @ Rp.T + t  # the left camera's frame
                if cam == "right":
                    p = p @ R.T + T
                tri_cam.append(p)
            label = zbuffer(tri_cam, K[cam], w, h, a.offset_px)
            gpath = os.path.join(mdir, "%06d_gripper.png" % frame)
            gripper = pngio.read(gpath) > 127 if os.path.exists(gpath) else np.zeros((h, w), bool)
            for i, (name, _) in enumerate(parts):
                ours_unoccluded = label == i + 1
                ours = ours_unoccluded & ~gripper
                theirs = pngio.read(files[name]) > 127
                union = (ours | theirs).sum()
                if union == 0:
                    continue  # out of view in both: nothing to compare
                iou = (ours & theirs).sum() / union
                off = mean_boundary_distance(ours, theirs)
                hidden = 1 - ours.sum() / max(1, ours_unoccluded.sum())
                rows.append((frame, cam, name, ours.sum(), theirs.sum(), iou, off, hidden))
                worst_iou, worst_off = min(worst_iou, iou), max(worst_off, off)
    if not rows:
        fail(d + ": no frame has masks (render with --masks)")
    print("frame camera part    ours_px blender_px    IoU  boundary_px  hidden_by_gripper")
    for r in rows:
        print("%5d %-6s %-6s %8d %10d %7.4f %10.3f %10.0f%%" % (*r[:7], 100 * r[7]))
    ious = np.array([r[5] for r in rows])
    offs = np.array([r[6] for r in rows])
    ok = worst_iou >= a.min_iou and worst_off <= a.max_offset
    print("check_truth: %s: %d masks, IoU mean %.4f min %.4f, boundary offset mean %.3f max %.3f px: %s"
          % (d, len(rows), ious.mean(), worst_iou, offs.mean(), worst_off,
             "ok" if ok else "FAIL (IoU >= %g, offset <= %g px)" % (a.min_iou, a.max_offset)))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
