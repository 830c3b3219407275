#!/usr/bin/env python3
"""Writes the cell's part models into this folder: a plug, a jack and a CD with a
printed label, as OBJ + MTL + PNG texture (small files; Python's standard
library only). Units: millimetres (each part's .yaml says so). Deterministic:
running it again gives the same bytes.

    hw/models/parts/make_parts.py [OUT_DIR]

Frames: each part's origin is where the estimator tracks it (the plug's tip
centre, the jack's socket mouth, the CD's centre); z points out of the jack's
and the CD's mating face, and from the plug's tip back along its pin. The textures carry a random-looking but fixed pattern, so the appearance
model has gradients everywhere on the part.
"""
import math
import os
import struct
import sys
import zlib

TEX = 256


def png(path, pixels, w, h):
    raw = b"".join(b"\x00" + bytes(pixels[y * w * 3:(y + 1) * w * 3]) for y in range(h))

    def chunk(kind, data):
        c = kind + data
        return struct.pack(">I", len(data)) + c + struct.pack(">I", zlib.crc32(c) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


class Rng:
    def __init__(self, seed):
        self.s = seed

    def next(self):  # LCG, 31 bits
        self.s = (1103515245 * self.s + 12345) & 0x7FFFFFFF
        return self.s / 0x7FFFFFFF


def blob_texture(seed, base, ink):
    """Soft blobs and stripes of `ink` on `base`: texture with gradients everywhere."""
    r = Rng(seed)
    blobs = [(r.next() * TEX, r.next() * TEX, 6 + r.next() * 22, r.next()) for _ in range(40)]
    px = []
    for y in range(TEX):
        for x in range(TEX):
            t = 0.15 * (0.5 + 0.5 * math.sin(x * 0.21 + 1.7 * math.sin(y * 0.05)))
            for bx, by, br, bw in blobs:
                d2 = (x - bx) ** 2 + (y - by) ** 2
                if d2 < 9 * br * br:
                    t += bw * math.exp(-d2 / (2 * br * br))
            t = min(1.0, t)
            px += [int(base[i] + (ink[i] - base[i]) * t) for i in range(3)]
    return px


def label_texture(seed):
    """A CD label: coloured rings, a title band of 'letters', the clear hub."""
    r = Rng(seed)
    letters = [(r.next(), r.next()) for _ in range(24)]
    px = []
    c = (TEX - 1) / 2
    for y in range(TEX):
        for x in range(TEX):
            u, v = (x - c) / c, (y - c) / c
            rad = math.hypot(u, v)
            ang = math.atan2(v, u)
            if rad < 0.25:
                col = (200, 200, 205)  # clear plastic hub
            else:
                ring = 0.5 + 0.5 * math.sin(rad * 38 + 2 * math.sin(ang * 3))
                col = (int(40 + 180 * ring), int(60 + 90 * (1 - ring)), int(150 + 80 * ring))
                if 0.45 < v < 0.62 and abs(u) < 0.6:  # title band with block letters
                    k = int((u + 0.6) / 1.2 * len(letters))
                    a, b = letters[min(k, len(letters) - 1)]
                    if (x * 7 + int(a * 9)) % 11 < 6 and (y + int(b * 5)) % 7 < 5:
                        col = (250, 245, 230)
                    else:
                        col = (20, 20, 30)
            px += list(col)
    return px


class Mesh:
    def __init__(self):
        self.v, self.vt, self.vn, self.f = [], [], [], []

    def quad(self, corners, uvs, normal):
        base_v, base_t = len(self.v), len(self.vt)
        self.v += corners
        self.vt += uvs
        self.vn.append(normal)
        n = len(self.vn)
        a, b, c, d = (base_v + 1 + i for i in range(4))
        ta, tb, tc, td = (base_t + 1 + i for i in range(4))
        self.f.append(((a, ta, n), (b, tb, n), (c, tc, n)))
        self.f.append(((a, ta, n), (c, tc, n), (d, td, n)))

    def box(self, lo, hi, uv_scale=1.0, skip=()):
        (x0, y0, z0), (x1, y1, z1) = lo, hi
        faces = {
            "+z": ([(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], (0, 0, 1)),
            "-z": ([(x0, y1, z0), (x1, y1, z0), (x1, y0, z0), (x0, y0, z0)], (0, 0, -1)),
            "+x": ([(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)], (1, 0, 0)),
            "-x": ([(x0, y1, z0), (x0, y0, z0), (x0, y0, z1), (x0, y1, z1)], (-1, 0, 0)),
            "+y": ([(x1, y1, z0), (x0, y1, z0), (x0, y1, z1), (x1, y1, z1)], (0, 1, 0)),
            "-y": ([(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)], (0, -1, 0)),
        }
        for i, (name, (corners, n)) in enumerate(faces.items()):
            if name in skip:
                continue
            # Each face gets its own tile of the texture (2 x 3 atlas).
            u0, v0 = (i % 2) * 0.5, (i // 2) / 3
            uvs = [(u0, v0), (u0 + 0.5 * uv_scale, v0), (u0 + 0.5 * uv_scale, v0 + uv_scale / 3),
                   (u0, v0 + uv_scale / 3)]
            self.quad(corners, uvs, n)

    def write(self, folder, name, texture_px):
        with open(os.path.join(folder, name + ".mtl"), "w") as m:
            m.write("# %s (hw/models/parts/make_parts.py)\nnewmtl %s\nKd 1 1 1\nKa 0 0 0\nKs 0.2 0.2 0.2\n"
                    "Ns 20\nmap_Kd %s.png\n" % (name, name, name))
        with open(os.path.join(folder, name + ".obj"), "w") as o:
            o.write("# %s, millimetres (hw/models/parts/make_parts.py)\nmtllib %s.mtl\nusemtl %s\n"
                    % (name, name, name))
            for x, y, z in self.v:
                o.write("v %.4f %.4f %.4f\n" % (x, y, z))
            for u, v in self.vt:
                o.write("vt %.5f %.5f\n" % (u, v))
            for x, y, z in self.vn:
                o.write("vn %.5f %.5f %.5f\n" % (x, y, z))
            for tri in self.f:
                o.write("f " + " ".join("%d/%d/%d" % c for c in tri) + "\n")
        png(os.path.join(folder, name + ".png"), texture_px, TEX, TEX)


def plug():
    m = Mesh()
    # z runs from the tip back along the pin, so that at the identity relative
    # rotation the plug stands over the jack's socket ready to go in (the
    # paper's Table I goal, (10, 10, 10) mm and (0, 0, 0) deg, is then a pose
    # above the jack rather than one inside it).
    m.box((-10, -6, 8), (10, 6, 30))  # grip body, 20 x 12 x 22 mm
    m.box((-4, -2.5, 0), (4, 2.5, 8))  # the pin block that goes in, tip at z = 0
    return m


def jack():
    m = Mesh()
    # 40 x 30 x 20 mm block whose +z face has an 8.4 x 5.4 mm socket, 8 mm deep.
    hx, hy, d = 4.2, 2.7, 8.0
    m.box((-20, -15, -20), (20, 15, 0), skip=("+z",))
    top = [((-20, -15), (20, -hy)), ((-20, hy), (20, 15)), ((-20, -hy), (-hx, hy)),
           ((hx, -hy), (20, hy))]
    for (x0, y0), (x1, y1) in top:
        uv = lambda x, y: (0.5 + x / 80.0, 0.5 + y / 80.0)
        m.quad([(x0, y0, 0), (x1, y0, 0), (x1, y1, 0), (x0, y1, 0)],
               [uv(x0, y0), uv(x1, y0), uv(x1, y1), uv(x0, y1)], (0, 0, 1))
    # Socket walls (facing inwards) and floor.
    m.quad([(-hx, -hy, -d), (hx, -hy, -d), (hx, -hy, 0), (-hx, -hy, 0)],
           [(0.1, 0.1), (0.2, 0.1), (0.2, 0.2), (0.1, 0.2)], (0, 1, 0))
    m.quad([(hx, hy, -d), (-hx, hy, -d), (-hx, hy, 0), (hx, hy, 0)],
           [(0.1, 0.1), (0.2, 0.1), (0.2, 0.2), (0.1, 0.2)], (0, -1, 0))
    m.quad([(-hx, hy, -d), (-hx, -hy, -d), (-hx, -hy, 0), (-hx, hy, 0)],
           [(0.1, 0.1), (0.2, 0.1), (0.2, 0.2), (0.1, 0.2)], (1, 0, 0))
    m.quad([(hx, -hy, -d), (hx, hy, -d), (hx, hy, 0), (hx, -hy, 0)],
           [(0.1, 0.1), (0.2, 0.1), (0.2, 0.2), (0.1, 0.2)], (-1, 0, 0))
    m.quad([(-hx, -hy, -d), (-hx, hy, -d), (hx, hy, -d), (hx, -hy, -d)],
           [(0.1, 0.1), (0.1, 0.2), (0.2, 0.2), (0.2, 0.1)], (0, 0, 1))
    return m


def cd(segments=96):
    m = Mesh()
    r_out, r_in, t = 60.0, 7.5, 1.2
    for k in range(segments):
        a0, a1 = 2 * math.pi * k / segments, 2 * math.pi * (k + 1) / segments
        c0, s0, c1, s1 = math.cos(a0), math.sin(a0), math.cos(a1), math.sin(a1)
        uv = lambda r, c, s: (0.5 + 0.5 * r * c / r_out, 0.5 + 0.5 * r * s / r_out)
        # Label side (+z) and the plain underside (-z), as annulus segments.
        m.quad([(r_in * c0, r_in * s0, t), (r_out * c0, r_out * s0, t), (r_out * c1, r_out * s1, t),
                (r_in * c1, r_in * s1, t)],
               [uv(r_in, c0, s0), uv(r_out, c0, s0), uv(r_out, c1, s1), uv(r_in, c1, s1)], (0, 0, 1))
        m.quad([(r_in * c1, r_in * s1, 0), (r_out * c1, r_out * s1, 0), (r_out * c0, r_out * s0, 0),
                (r_in * c0, r_in * s0, 0)],
               [(0.5, 0.5)] * 4, (0, 0, -1))
        # Rim and hole walls.
        cm, sm = math.cos((a0 + a1) / 2), math.sin((a0 + a1) / 2)
        m.quad([(r_out * c0, r_out * s0, 0), (r_out * c1, r_out * s1, 0), (r_out * c1, r_out * s1, t),
                (r_out * c0, r_out * s0, t)], [(0.99, 0.5)] * 4, (cm, sm, 0))
        m.quad([(r_in * c1, r_in * s1, 0), (r_in * c0, r_in * s0, 0), (r_in * c0, r_in * s0, t),
                (r_in * c1, r_in * s1, t)], [(0.5, 0.5)] * 4, (-cm, -sm, 0))
    return m


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    os.makedirs(out, exist_ok=True)
    plug().write(out, "plug", blob_texture(1, (200, 60, 40), (30, 20, 15)))
    jack().write(out, "jack", blob_texture(2, (70, 80, 90), (230, 220, 120)))
    cd().write(out, "cd", label_texture(3))
    print("make_parts: wrote plug, jack and cd (obj, mtl, png) to", out)


if __name__ == "__main__":
    main()
