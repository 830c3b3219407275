"""Re-renders a vvs sequence (docs/sequences.md) photoreally with Blender Cycles.

The poses come from the source sequence (vvs-synth's poses.csv); the images do not:
they are path-traced here from the parts' OBJ meshes, so our own renderer
(host/render/PartRenderer) never touched them. Run headless:

  blender -b --factory-startup --python-exit-code 1 --python render_photoreal.py -- \
      --from SRC_DIR --out OUT_DIR [--frames N] [--every K] [--appearance untextured|textured]
      [--gripper] [--motion-blur] [--noise SIGMA [SIGMA_R]] [--samples 32] [--seed 0] [--masks]
      [--light-size 0.35] [--name NAME] [--resume]

OUT_DIR gets poses.csv (the written frames, renumbered), rig.yaml and models/
(copied), left/ right/ (8-bit grey PNGs), masks/ with --masks, look.yaml (how the
images look: sequence.yaml's reader refuses unknown keys) and, last,
sequence.yaml. See docs/sequences.md, "Photoreal sequences (Blender Cycles)".
"""
import argparse
import os
import re
import shutil
import sys
import time

import bpy
import numpy as np
from mathutils import Matrix, Quaternion, Vector

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pngio  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REPO_PARTS = os.path.normpath(os.path.join(HERE, "..", "..", "hw", "models", "parts"))
UNIT_M = {"mm": 0.001, "cm": 0.01, "m": 1.0, "inch": 0.0254}

# The look. Materials: what real connectors are made of (untextured), or the
# parts' own textures under some specular (textured).
UNTEXTURED = {
    "plug": dict(base=(0.50, 0.50, 0.48), roughness=0.35, specular=0.5, metallic=0.0),
    "jack": dict(base=(0.06, 0.06, 0.065), roughness=0.2, specular=0.5, metallic=0.0),
    "cd": dict(base=(0.85, 0.86, 0.88), roughness=0.12, specular=0.5, metallic=1.0),
}
OTHER_PART = dict(base=(0.5, 0.5, 0.5), roughness=0.4, specular=0.5, metallic=0.0)
TEXTURED = dict(roughness=0.4, specular=0.5, metallic=0.0)
GRIPPER = dict(base=(0.55, 0.56, 0.58), roughness=0.3, specular=0.5, metallic=1.0)
# One large area light above (-y) and to the right (+x) of the left camera, about
# 0.5 m from its line of sight, aimed at the parts; a weak uniform world fills in.
LIGHT_AT = (0.30, -0.40, 0.20)
LIGHT_AIM = (0.0, 0.0, 0.55)
WORLD_STRENGTH = 0.12
BACKGROUND_Z = 0.9  # m in front of the left camera, as vvs-synth's background plane


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="render_photoreal.py", description=__doc__.split("\n")[0])
    p.add_argument("--from", dest="src", required=True, help="source sequence folder")
    p.add_argument("--out", required=True, help="new sequence folder")
    p.add_argument("--frames", type=int, default=0, help="frames to write (0: all)")
    p.add_argument("--every", type=int, default=1, help="take every K-th source frame")
    p.add_argument("--appearance", choices=("untextured", "textured"), default="untextured")
    p.add_argument("--gripper", action="store_true", help="a two-finger gripper holds the M part")
    p.add_argument("--motion-blur", action="store_true",
                   help="motion blur from the neighbouring frames' poses, shutter 0.5 frame")
    p.add_argument("--noise", type=float, nargs="+", default=[2.0],
                   help="Gaussian noise sigma in grey levels: one value, or left right")
    p.add_argument("--samples", type=int, default=32, help="Cycles samples per pixel")
    p.add_argument("--seed", type=int, default=0, help="Cycles and noise seed")
    p.add_argument("--masks", action="store_true", help="also write each part's visible mask")
    p.add_argument("--light-size", type=float, default=0.35,
                   help="area light edge in m (soft shadows; 0.02: nearly hard)")
    p.add_argument("--name", default="", help="sequence name (default: SOURCE-photoreal-APPEARANCE)")
    p.add_argument("--resume", action="store_true",
                   help="keep the frames an interrupted run with the same options wrote")
    a = p.parse_args(argv)
    if a.every < 1 or a.frames < 0 or a.samples < 1 or min(a.noise) < 0 or len(a.noise) > 2:
        p.error("--every >= 1, --frames >= 0, --samples >= 1, one or two --noise >= 0")
    return a


# ---------------------------------------------------------------- reading the source

def read_sequence_yaml(path):
    """The subset of YAML that vvs writes: top-level scalars and the parts list."""
    top, parts = {}, []
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].rstrip()
            if not line.strip():
                continue
            m = re.match(r"^(\s*)(- )?(\w+):\s*(.*)$", line)
            if not m:
                raise ValueError(f"{path}: cannot read '{line}'")
            indent, dash, key, value = m.groups()
            value = value.strip().strip('"')
            if not indent and not dash:
                top[key] = value
            else:
                if dash:
                    parts.append({})
                parts[-1][key] = value
    top["parts"] = parts
    return top


def read_rig(path):
    """OpenCV FileStorage YAML: image size, K1 D1 K2 D2 R T."""
    text = open(path).read()

    def matrix(name):
        m = re.search(name + r":\s*!!opencv-matrix\s*rows:\s*(\d+)\s*cols:\s*(\d+)\s*dt:\s*\w+\s*"
                      r"data:\s*\[([^\]]*)\]", text)
        if not m:
            raise ValueError(f"{path}: no matrix {name}")
        rows, cols = int(m.group(1)), int(m.group(2))
        return np.array([float(v) for v in m.group(3).replace(",", " ").split()]).reshape(rows, cols)

    def integer(name):
        m = re.search(r"^" + name + r":\s*(\d+)", text, re.M)
        if not m:
            raise ValueError(f"{path}: no {name}")
        return int(m.group(1))

    rig = {k: matrix(k) for k in ("K1", "D1", "K2", "D2", "R", "T")}
    rig["width"], rig["height"] = integer("image_width"), integer("image_height")
    return rig


def read_poses(path):
    """poses.csv -> (header, {frame: (time_s, {part: (t, q_wxyz)})}) in file order."""
    frames = {}
    with open(path) as f:
        header = f.readline()
        for line in f:
            if not line.strip():
                continue
            c = line.strip().split(",")
            k = int(c[0])
            entry = frames.setdefault(k, (float(c[1]), {}))
            entry[1][c[2]] = (tuple(float(v) for v in c[3:6]), tuple(float(v) for v in c[6:10]))
    return header, frames


def read_part(description, name):
    """The part's yaml -> (obj path, metres per mesh unit). Falls back to the repository's
    hw/models/parts when the sequence was written on another machine."""
    path = description if os.path.exists(description) else os.path.join(REPO_PARTS, name + ".yaml")
    mesh, unit = None, "mm"
    for line in open(path):
        line = line.split("#", 1)[0]
        m = re.match(r"^(mesh|unit):\s*(\S+)", line)
        if m:
            if m.group(1) == "mesh":
                mesh = m.group(2)
            else:
                unit = m.group(2)
    if mesh is None or unit not in UNIT_M:
        raise ValueError(f"{path}: needs mesh: and unit: ({', '.join(UNIT_M)})")
    return os.path.join(os.path.dirname(path), mesh), UNIT_M[unit]


def read_obj(path):
    """v, vt, vn, f (any polygon, v/vt/vn indices, negative ones too), map_Kd of its mtl."""
    v, vt, vn, faces, mtllib = [], [], [], [], None
    for line in open(path):
        s = line.split()
        if not s:
            continue
        if s[0] == "v":
            v.append(tuple(map(float, s[1:4])))
        elif s[0] == "vt":
            vt.append(tuple(map(float, s[1:3])))
        elif s[0] == "vn":
            vn.append(tuple(map(float, s[1:4])))
        elif s[0] == "f":
            face = []
            for corner in s[1:]:
                idx = (corner.split("/") + ["", ""])[:3]

                def resolve(i, n):
                    return None if i == "" else (int(i) - 1 if int(i) > 0 else n + int(i))
                face.append((resolve(idx[0], len(v)), resolve(idx[1], len(vt)), resolve(idx[2], len(vn))))
            faces.append(face)
        elif s[0] == "mtllib":
            mtllib = os.path.join(os.path.dirname(path), " ".join(s[1:]))
    texture = None
    if mtllib and os.path.exists(mtllib):
        for line in open(mtllib):
            s = line.split()
            if s and s[0] == "map_Kd":
                texture = os.path.join(os.path.dirname(mtllib), " ".join(s[1:]))
    return v, vt, vn, faces, texture


# ---------------------------------------------------------------- building the scene

def clear_scene():
    # The factory scene's cube, camera and light go; so does everything they reference.
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.lights,
                       bpy.data.cameras, bpy.data.images, bpy.data.worlds, bpy.data.textures):
        for block in list(collection):
            collection.remove(block)


def mesh_from_obj(name, obj_path, scale):
    v, vt, vn, faces, texture = read_obj(obj_path)
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(scale * c for c in p) for p in v], [], [[c[0] for c in f] for f in faces])
    if vt and all(c[1] is not None for f in faces for c in f):
        uv = me.uv_layers.new(name="UVMap")
        uv.data.foreach_set("uv", [x for f in faces for c in f for x in vt[c[1]]])
    me.validate()
    me.update()
    if vn and all(c[2] is not None for f in faces for c in f) and len(me.loops) == sum(map(len, faces)):
        # The OBJ's own normals (flat per face for our parts) rather than Blender's guess.
        me.use_auto_smooth = True
        me.polygons.foreach_set("use_smooth", [True] * len(me.polygons))
        me.normals_split_custom_set([vn[c[2]] for f in faces for c in f])
    return me, texture


def principled(name, base=(0.5, 0.5, 0.5), roughness=0.5, specular=0.5, metallic=0.0, texture=None):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*base, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Specular"].default_value = specular
    bsdf.inputs["Metallic"].default_value = metallic
    if texture:
        tex = mat.node_tree.nodes.new("ShaderNodeTexImage")
        tex.image = bpy.data.images.load(texture)
        tex.interpolation = "Linear"
        mat.node_tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def background_material():
    """A bench-top/wall look made by Blender's own procedural textures (not vvs-synth's):
    low-contrast noise blotches at two scales and a faint Voronoi speckle."""
    mat = bpy.data.materials.new("background")
    mat.use_nodes = True
    nt = mat.node_tree
    bsdf = nt.nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = 0.75
    bsdf.inputs["Specular"].default_value = 0.3
    coord = nt.nodes.new("ShaderNodeTexCoord")
    # 2D textures: the plane is flat, and 4D/3D noise costs a lot on every bounce.
    noise = nt.nodes.new("ShaderNodeTexNoise")
    noise.noise_dimensions = "2D"
    noise.inputs["Scale"].default_value = 12.0  # object space in m: blotches of a few cm
    noise.inputs["Detail"].default_value = 4.0
    noise.inputs["Roughness"].default_value = 0.55
    vor = nt.nodes.new("ShaderNodeTexVoronoi")
    vor.voronoi_dimensions = "2D"
    vor.inputs["Scale"].default_value = 160.0  # cells of ~6 mm: texture at the pixel scale
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].position, ramp.color_ramp.elements[0].color = 0.3, (0.16, 0.15, 0.13, 1)
    ramp.color_ramp.elements[1].position, ramp.color_ramp.elements[1].color = 0.7, (0.42, 0.40, 0.36, 1)
    mix = nt.nodes.new("ShaderNodeMixRGB")
    mix.blend_type = "MULTIPLY"
    mix.inputs["Fac"].default_value = 0.25
    speck = nt.nodes.new("ShaderNodeValToRGB")
    speck.color_ramp.elements[0].color = (0.6, 0.6, 0.6, 1)
    L = nt.links.new
    L(coord.outputs["Object"], noise.inputs["Vector"])
    L(coord.outputs["Object"], vor.inputs["Vector"])
    L(noise.outputs["Fac"], ramp.inputs["Fac"])
    L(vor.outputs["Distance"], speck.inputs["Fac"])
    L(ramp.outputs["Color"], mix.inputs["Color1"])
    L(speck.outputs["Color"], mix.inputs["Color2"])
    L(mix.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def emission_material(name, value):
    """For the mask pass: a flat emitter whose radiance is the object's index."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (float(value), 0.0, 0.0, 1.0)
    em.inputs["Strength"].default_value = 1.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return mat


def add_object(name, mesh, material):
    ob = bpy.data.objects.new(name, mesh)
    mesh.materials.append(material)
    bpy.context.scene.collection.objects.link(ob)
    ob.rotation_mode = "QUATERNION"
    return ob


def box_mesh(name, lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    verts = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
             (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.validate()
    me.update()
    return me


def gripper_boxes(v_m):
    """Palm and two fingers (part frame, m) around the back of a part whose tip is
    at z = 0 and whose body runs towards +z: fingers along the +-x faces over the
    back 60 %, the palm 10 mm behind the back face, narrower than the body in y so
    that the body stays partly visible through the gap."""
    v = np.array(v_m)
    lo, hi = v.min(axis=0), v.max(axis=0)
    length = hi[2] - lo[2]
    yw = 0.35 * (hi[1] - lo[1])
    f0, f1 = hi[2] - 0.6 * length, hi[2] + 0.010
    t = 0.003  # finger thickness
    return {
        "finger_a": ((hi[0], -yw, f0), (hi[0] + t, yw, f1)),
        "finger_b": ((lo[0] - t, -yw, f0), (lo[0], yw, f1)),
        "palm": ((lo[0] - t, -yw, f1), (hi[0] + t, yw, f1 + 0.008)),
    }


def camera_object(name, K, width, height, world_T_cv):
    """A Blender camera with the pinhole K (no skew, square pixels). OpenCV's camera
    frame (x right, y down, z forward) is Blender's (x right, y up, -z forward)
    rotated by diag(1, -1, -1)."""
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    if abs(fx - fy) > 1e-6 * fx or abs(K[0, 1]) > 1e-9:
        raise SystemExit(f"render_photoreal: {name}: only square pixels without skew (fx = fy)")
    cam = bpy.data.cameras.new(name)
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width = 36.0
    cam.lens = fx * 36.0 / width
    # Blender's image centre is at pixel (w/2 - 0.5, h/2 - 0.5) in OpenCV's
    # convention (pixel centres at integers); shifts are in units of the width.
    cam.shift_x = (width / 2 - 0.5 - cx) / width
    cam.shift_y = (cy - (height / 2 - 0.5)) / width
    cam.clip_start, cam.clip_end = 0.01, 20.0
    ob = bpy.data.objects.new(name, cam)
    bpy.context.scene.collection.objects.link(ob)
    ob.matrix_world = Matrix(world_T_cv.tolist()) @ Matrix.Diagonal((1, -1, -1, 1))
    return ob


def pose_matrix(t, q):
    m = Quaternion(q).normalized().to_matrix().to_4x4()
    m.translation = Vector(t)
    return m


# ---------------------------------------------------------------- rendering

def render_exr(scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    px = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[::-1]  # Blender's rows run bottom to top


def to_grey8(rgba_linear):
    """What 'Standard' view transform does (sRGB OETF), then luma with OpenCV's
    BGR2GRAY weights on the encoded values, rounded to 8 bits."""
    c = np.clip(rgba_linear[..., :3], 0.0, 1.0)
    srgb = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    grey = srgb @ np.array([0.299, 0.587, 0.114])
    return np.clip(np.rint(grey * 255.0), 0, 255)


def main():
    a = parse_args()
    t_start = time.time()
    src, out = os.path.abspath(a.src), os.path.abspath(a.out)
    if src == out:
        raise SystemExit("render_photoreal: --out must differ from --from")
    seq = read_sequence_yaml(os.path.join(src, "sequence.yaml"))
    rig_file = os.path.join(src, seq.get("calibration", "rig.yaml"))  # an absolute one stays
    rig = read_rig(rig_file)
    for d in ("D1", "D2"):
        if np.abs(rig[d]).max() > 0:
            raise SystemExit("render_photoreal: lens distortion is not rendered; the rig must have D = 0")
    header, poses = read_poses(os.path.join(src, "poses.csv"))
    src_frames = sorted(poses)
    picked = src_frames[::a.every]
    if a.frames:
        picked = picked[:a.frames]
    if not picked:
        raise SystemExit("render_photoreal: no frames selected")
    parts = seq["parts"]
    names = [p["name"] for p in parts]
    noise_l, noise_r = a.noise[0], a.noise[-1]

    # A stale sequence.yaml must not mark a re-run complete. Without --resume a
    # re-run starts from scratch; with it, the images already there are kept (each
    # PNG is written whole or not at all; frame n's noise and samples depend on n and
    # --seed only). The options must be the same as the interrupted run's.
    os.makedirs(out, exist_ok=True)
    for stale in ("sequence.yaml", "look.yaml"):
        if os.path.exists(os.path.join(out, stale)):
            os.remove(os.path.join(out, stale))
    for d in (("left", "right", "masks", ".render") if not a.resume else (".render",)):
        shutil.rmtree(os.path.join(out, d), ignore_errors=True)
    work = os.path.join(out, ".render")
    for d in ("left", "right", work) + ((os.path.join("masks", "left"), os.path.join("masks", "right"))
                                       if a.masks else ()):
        os.makedirs(os.path.join(out, d), exist_ok=True)

    clear_scene()
    scene = bpy.context.scene
    for ob in list(scene.collection.objects):
        scene.collection.objects.unlink(ob)
    scene.render.engine = "CYCLES"
    cy = scene.cycles
    cy.device = "CPU"
    cy.use_denoising = False  # Debian's Blender has no OpenImageDenoise
    for vl in scene.view_layers:
        vl.cycles.use_denoising = False
    cy.use_adaptive_sampling = False  # the same work in every pixel and frame
    cy.max_bounces, cy.diffuse_bounces, cy.glossy_bounces = 4, 2, 2
    cy.transmission_bounces, cy.volume_bounces, cy.transparent_max_bounces = 0, 0, 2
    cy.caustics_reflective = cy.caustics_refractive = False
    cy.sample_clamp_indirect = 10.0  # no fireflies from the metal's glossy bounces
    cy.blur_glossy = 1.0
    scene.render.use_persistent_data = True  # keep the BVH between frames
    scene.render.resolution_x, scene.render.resolution_y = rig["width"], rig["height"]
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    scene.render.film_transparent = False
    scene.render.dither_intensity = 0.0
    scene.render.use_compositing = scene.render.use_sequencer = False
    scene.display_settings.display_device = "sRGB"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure, scene.view_settings.gamma = 0.0, 1.0
    settings = scene.render.image_settings
    settings.file_format, settings.color_mode, settings.color_depth = "OPEN_EXR", "RGBA", "32"
    settings.exr_codec = "NONE"

    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (1, 1, 1, 1)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = WORLD_STRENGTH
    black = bpy.data.worlds.new("black")
    black.use_nodes = True
    black.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world

    # World = the left camera's OpenCV frame.
    left_cam = camera_object("left", rig["K1"], rig["width"], rig["height"], np.eye(4))
    right_T_left = np.eye(4)
    right_T_left[:3, :3], right_T_left[:3, 3] = rig["R"], rig["T"].reshape(3) / 1000.0
    right_cam = camera_object("right", rig["K2"], rig["width"], rig["height"], np.linalg.inv(right_T_left))

    light_data = bpy.data.lights.new("key", "AREA")
    light_data.shape, light_data.size = "SQUARE", a.light_size
    light_data.energy = 8.0  # W: the background about mid-grey, the plug not clipped
    light_data.cycles.cast_shadow = True
    light = bpy.data.objects.new("key", light_data)
    scene.collection.objects.link(light)
    aim = Vector(LIGHT_AIM) - Vector(LIGHT_AT)
    light.matrix_world = Matrix.Translation(LIGHT_AT) @ aim.to_track_quat("-Z", "Y").to_matrix().to_4x4()

    bg_me = bpy.data.meshes.new("background")
    bg_me.from_pydata([(-1.5, -1.5, 0), (1.5, -1.5, 0), (1.5, 1.5, 0), (-1.5, 1.5, 0)], [], [(0, 3, 2, 1)])
    bg_me.update()
    background = add_object("background", bg_me, background_material())
    background.location = (0, 0, BACKGROUND_Z)

    objects, beauty, mask_mat, materials_desc, vertices = {}, {}, {}, {}, {}
    for i, p in enumerate(parts):
        obj_path, scale = read_part(p["description"], p["name"])
        me, texture = mesh_from_obj(p["name"], obj_path, scale)
        vertices[p["name"]] = [tuple(v.co) for v in me.vertices]
        if a.appearance == "textured":
            if not texture or not os.path.exists(texture) or not me.uv_layers:
                raise SystemExit(f"render_photoreal: {obj_path}: no texture/UVs for --appearance textured")
            m = principled(p["name"] + "-textured", texture=texture, **TEXTURED)
            materials_desc[p["name"]] = dict(texture=os.path.basename(texture), **TEXTURED)
        else:
            look = UNTEXTURED.get(p["name"], OTHER_PART)
            m = principled(p["name"] + "-untextured", **look)
            materials_desc[p["name"]] = dict(look)
        objects[p["name"]] = add_object(p["name"], me, m)
        beauty[p["name"]] = m
        mask_mat[p["name"]] = emission_material(p["name"] + "-index", i + 1)

    grip = []
    held = next((p["name"] for p in parts if p.get("role") == "M"), None)
    if a.gripper:
        if held is None:
            raise SystemExit("render_photoreal: --gripper needs a part with role M")
        metal = principled("gripper", **GRIPPER)
        index = emission_material("gripper-index", len(parts) + 1)
        for name, (lo, hi) in gripper_boxes(vertices[held]).items():
            ob = add_object("gripper-" + name, box_mesh(name, lo, hi), metal)
            grip.append(ob)
            beauty[ob.name], mask_mat[ob.name], objects[ob.name] = metal, index, ob
    bg_index = emission_material("background-index", 0)
    beauty["background"], mask_mat["background"], objects["background"] = (
        background.data.materials[0], bg_index, background)

    def place(frame):
        """Poses of frame `frame` of the source (clamped to the sequence)."""
        k = min(max(frame, src_frames[0]), src_frames[-1])
        if k not in poses:
            k = min(src_frames, key=lambda f: abs(f - frame))
        at = {}
        for name in names:
            t, q = poses[k][1][name]
            at[name] = pose_matrix(t, q)
        for ob in grip:
            at[ob.name] = at[held]
        return at

    last_q = {}

    def keyframe(frame_src, blender_frame):
        for name, m in place(frame_src).items():
            ob = objects[name]
            ob.location = m.translation
            q = m.to_quaternion()
            if name in last_q and last_q[name].dot(q) < 0:
                q.negate()  # keep the keys on one hemisphere: no spin between them
            last_q[name] = q
            ob.rotation_quaternion = q
            ob.keyframe_insert("location", frame=blender_frame)
            ob.keyframe_insert("rotation_quaternion", frame=blender_frame)

    def set_mode(mask):
        for name, ob in objects.items():
            ob.data.materials[0] = mask_mat[name] if mask else beauty[name]
        light.hide_render = mask
        scene.world = black if mask else world
        cy.samples = 1 if mask else a.samples
        # Masks sample each pixel at its centre only (a box 0.01 px wide): the
        # exact silhouette at pixel centres, no anti-aliasing to threshold.
        scene.cycles.filter_type = "BOX" if mask else "BLACKMAN_HARRIS"
        scene.cycles.filter_width = 0.01 if mask else 1.5
        cy.max_bounces = 0 if mask else 4
        scene.render.use_motion_blur = a.motion_blur and not mask

    if a.motion_blur:
        scene.render.motion_blur_shutter = 0.5
        scene.cycles.motion_blur_position = "CENTER"

    cameras = (("left", left_cam, noise_l), ("right", right_cam, noise_r))
    rows, times = [], []

    def frame_files(n):
        files = [os.path.join(out, c, "%06d.png" % n) for c in ("left", "right")]
        if a.masks:
            extra = names + (["gripper"] if grip else [])
            files += [os.path.join(out, "masks", c, "%06d_%s.png" % (n, p)) for c in ("left", "right")
                      for p in extra]
        return files

    for n, k in enumerate(picked):
        t_frame = time.time()
        for name in names:
            t, q = poses[k][1][name]
            rows.append("%d,%.6f,%s,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n" % (n, poses[k][0], name, *t, *q))
        if a.resume and all(os.path.exists(f) for f in frame_files(n)):
            continue
        # Blender frame 10 + k so that k - 1 exists; keys at k - 1, k, k + 1 when blurred.
        bf = 10 + k
        for ob in objects.values():
            ob.animation_data_clear()
        last_q.clear()
        for d in ((-1, 0, 1) if a.motion_blur else (0,)):
            keyframe(k + d, bf + d)
        for ob in objects.values():
            if ob.animation_data and ob.animation_data.action:
                for fc in ob.animation_data.action.fcurves:
                    for kp in fc.keyframe_points:
                        kp.interpolation = "LINEAR"
        scene.frame_set(bf)
        cy.seed = a.seed * 100003 + k
        for cam_name, cam, sigma in cameras:
            scene.camera = cam
            set_mode(False)
            rgba = render_exr(scene, os.path.join(work, "beauty.exr"))
            grey = to_grey8(rgba)
            if sigma > 0:
                rng = np.random.default_rng([a.seed, n, 0 if cam_name == "left" else 1])
                grey = grey + rng.normal(0.0, sigma, grey.shape)
            img = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
            pngio.write_grey(os.path.join(out, cam_name, "%06d.png" % n), img)
            if a.masks:
                set_mode(True)
                index = np.rint(render_exr(scene, os.path.join(work, "mask.exr"))[..., 0]).astype(int)
                for i, name in enumerate(names):
                    pngio.write_grey(os.path.join(out, "masks", cam_name, "%06d_%s.png" % (n, name)),
                                     np.where(index == i + 1, 255, 0))
                if grip:
                    pngio.write_grey(os.path.join(out, "masks", cam_name, "%06d_gripper.png" % n),
                                     np.where(index == len(parts) + 1, 255, 0))
        times.append(time.time() - t_frame)
        print("render_photoreal: frame %d/%d (source %d) in %.1f s" % (n + 1, len(picked), k, times[-1]),
              file=sys.stderr, flush=True)

    with open(os.path.join(out, "poses.csv"), "w") as f:
        f.write(header)
        f.writelines(rows)
    shutil.copyfile(rig_file, os.path.join(out, "rig.yaml"))
    shutil.rmtree(os.path.join(out, "models"), ignore_errors=True)
    if os.path.isdir(os.path.join(src, "models")):
        shutil.copytree(os.path.join(src, "models"), os.path.join(out, "models"))
    shutil.rmtree(work, ignore_errors=True)

    name = a.name or "%s-photoreal-%s" % (seq["name"], a.appearance)
    fps = float(seq["fps"]) / a.every
    per_frame = sum(times) / max(1, len(times))

    def flow(d):
        return "{" + ", ".join("%s: %s" % (k, list(v) if isinstance(v, tuple) else v) for k, v in d.items()) + "}"
    look = [
        "# How the images of this sequence were made (render_photoreal.py); sequence.yaml",
        "# keeps vvs' keys only, its reader refuses others.",
        "renderer: blender-cycles",
        "blender_version: \"%s\"" % bpy.app.version_string,
        "source: %s" % src,
        "source_frames: {first: %d, every: %d, count: %d}" % (picked[0], a.every, len(picked)),
        "samples: %d" % a.samples,
        "pixel_filter: {type: blackman-harris, width_px: 1.5}",
        "light_paths: {max_bounces: 4, diffuse: 2, glossy: 2, clamp_indirect: 10}",
        "appearance: %s" % a.appearance,
        "materials:",
        *("  %s: %s" % (k, flow(v)) for k, v in materials_desc.items()),
        "light: {type: area, size_m: %g, power_w: %g, at_m: %s, aimed_at_m: %s, soft_shadows: %s}"
        % (a.light_size, light_data.energy, list(LIGHT_AT), list(LIGHT_AIM),
           "true" if a.light_size > 0.05 else "false"),
        "world: {uniform: %g}" % WORLD_STRENGTH,
        "background: {plane_z_m: %g, size_m: 3, texture: blender noise + voronoi}" % BACKGROUND_Z,
        "gripper: %s" % ("{holds: %s, material: %s}" % (held, flow(GRIPPER)) if grip else "false"),
        "motion_blur: %s" % ("{shutter_frames: 0.5, from: neighbouring source frames}" if a.motion_blur else "false"),
        "noise: {left: %g, right: %g, type: gaussian after 8-bit grey, seed: %d}" % (noise_l, noise_r, a.seed),
        "grey: {transfer: srgb (view Standard), weights: [0.299, 0.587, 0.114]}",
        "masks: %s" % ("{folder: masks, files: CAMERA/NNNNNN_PART.png, sampling: pixel centres, gripper: %s}"
                       % ("true" if grip else "false") if a.masks else "false"),
        "render_seconds_per_frame: %.2f" % per_frame,
    ]
    with open(os.path.join(out, "look.yaml"), "w") as f:
        f.write("\n".join(look) + "\n")
    # sequence.yaml: vvs' own keys, in the writer's order, and last (it marks the folder complete).
    y = ["# vvs photoreal stereo sequence (docs/sequences.md; look: look.yaml)",
         "name: %s" % name, "motion: %s" % seq.get("motion", ""), "calibration: rig.yaml",
         "fps: %s" % ("%g" % fps), "frames: %d" % len(picked),
         "noise_left: %g" % noise_l, "noise_right: %g" % noise_r,
         # vvs-synth's illumination change and occluder bar are not re-rendered.
         "illumination_change: false", "occlusion: false", "parts:"]
    for p in parts:
        y += ["  - name: %s" % p["name"], "    description: %s" % p["description"],
              "    role: \"%s\"" % p.get("role", "")]
    with open(os.path.join(out, "sequence.yaml.tmp"), "w") as f:
        f.write("\n".join(y) + "\n")
    os.replace(os.path.join(out, "sequence.yaml.tmp"), os.path.join(out, "sequence.yaml"))
    print("render_photoreal: wrote %s (%d frames, %.2f s per frame, %.0f s in all)"
          % (out, len(picked), per_frame, time.time() - t_start))


if __name__ == "__main__":
    main()
