"""Translate a voxrad scene TOML into a Mitsuba 3 scene (variant scalar_rgb).

Supported objects: quad, triangle, box and mesh (OBJ only; `scale` then
`translate`, as voxrad places meshes), and the light from outside: `[sky]` (a
`constant` emitter, or an `envmap` for a gradient) and `[sun]` (a `directional`
emitter); see light_from_outside. Materials become `diffuse` BSDFs (wrapped
in `twosided` for two-sided objects); an emitting material becomes an `area`
emitter of radiance E / pi (voxrad's `emission` is the exitance E). The camera
is voxrad's pinhole (vertical fov, pixel centres at +0.5, box filter).

Orientation: voxrad lights the side that (v1 - v0) x (v2 - v0) points to; a Mitsuba
triangle's front (its emitting side, and the side a one-sided `diffuse` reflects
from) is the same right-hand-rule side, so the vertex order is kept as it is.
Light arriving at the back of a one-sided surface is absorbed in both.

Usage as a module:
    import mitsuba_scene as ms
    scene_dict, info = ms.scene_dict("crates/voxrad/scenes/cornell.toml", spp=64)
    scene = mi.load_dict(scene_dict)
Run as a script it prints a summary of the translation.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import tomllib

import mitsuba as mi
import numpy as np

if mi.variant() is None:
    mi.set_variant("scalar_rgb")

# Folder for the triangle files written from the TOML's primitives (one per object).
_TMP = None


# Shade meshes with voxrad's corner normals (reference.py --voxrad-normals) instead of
# the vertex normals Mitsuba computes: the two conventions differ on a noisy scan.
VOXRAD_NORMALS = False

# voxrad's crease for corner normals (geom::triangle::CREASE, cos 40 degrees).
_CREASE = 0.766


def _tmpdir() -> str:
    global _TMP
    if _TMP is None:
        _TMP = tempfile.mkdtemp(prefix="voxrad-mitsuba-")
    return _TMP


def load_toml(path: str) -> dict:
    with open(path, "rb") as f:
        return tomllib.load(f)


def _write_obj(name: str, verts: list, faces: list) -> str:
    """An OBJ of flat triangles (no normals: Mitsuba takes the winding's normal)."""
    path = os.path.join(_tmpdir(), name + ".obj")
    with open(path, "w") as f:
        for v in verts:
            f.write("v %.9g %.9g %.9g\n" % tuple(v))
        for a, b, c in faces:
            f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))
    return path


def _box_triangles(lo, hi):
    """The 12 triangles of an axis-aligned box, counter-clockwise seen from outside."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    quads = [
        # -x, +x
        [(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)],
        [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)],
        # -y, +y
        [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],
        [(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)],
        # -z, +z
        [(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)],
        [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
    ]
    verts, faces = [], []
    for q in quads:
        b = len(verts)
        verts += q
        faces += [(b, b + 1, b + 2), (b, b + 2, b + 3)]
    return verts, faces


def _voxrad_normals_obj(name: str, mpath: str, scale: float, translate) -> str:
    """The OBJ at `mpath`, scaled and moved, rewritten with voxrad's shading normals
    (geom::bvh::corner_normals): each corner takes the area-weighted mean normal of the
    triangles sharing its vertex (welded by position) that turn from its own by less
    than 40 degrees. Polygons are fanned into triangles, as voxrad's reader does."""
    verts, faces = [], []
    with open(mpath) as f:
        for line in f:
            p = line.split()
            if not p:
                continue
            if p[0] == "v":
                verts.append([float(x) for x in p[1:4]])
            elif p[0] == "f":
                idx = [int(x.split("/")[0]) for x in p[1:]]
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                faces += [(idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1)]
    v = np.array(verts, float) * scale + np.array(translate, float)
    t = np.array(faces, np.int64)
    # Weld by position, as voxrad does.
    _, weld = np.unique(v, axis=0, return_inverse=True)
    weld = weld.reshape(-1)
    cross = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    length = np.linalg.norm(cross, axis=1)
    keep = length > 0
    t, cross, length = t[keep], cross[keep], length[keep]
    unit = cross / length[:, None]
    around: dict[int, list[int]] = {}
    for i, tri in enumerate(t):
        for c in tri:
            around.setdefault(int(weld[c]), []).append(i)
    path = os.path.join(_tmpdir(), name + ".obj")
    with open(path, "w") as f:
        for x in v:
            f.write("v %.9g %.9g %.9g\n" % tuple(x))
        for i, tri in enumerate(t):
            for c in tri:
                js = np.array(around[int(weld[c])])
                ok = js[unit[js] @ unit[i] >= _CREASE]
                n = cross[ok].sum(0)
                norm = np.linalg.norm(n)
                n = n / norm if norm > 0 else unit[i]
                f.write("vn %.9g %.9g %.9g\n" % tuple(n))
        for i, tri in enumerate(t):
            a, b, c = (int(x) + 1 for x in tri)
            f.write("f %d//%d %d//%d %d//%d\n" % (a, 3 * i + 1, b, 3 * i + 2, c, 3 * i + 3))
    return path


def _vox_cells(path: str) -> tuple[np.ndarray, tuple]:
    """The occupied cells of a MagicaVoxel file of one model and no scene graph (its
    SIZE and XYZI chunks), and its size; others are refused."""
    import struct
    with open(path, "rb") as f:
        b = f.read()
    if b[:4] != b"VOX ":
        raise SystemExit(f"{path}: not a MagicaVoxel file")
    i, size, cells = 20, None, None  # past "VOX ", the version and MAIN's header
    while i + 12 <= len(b):
        cid = b[i:i + 4]
        n, m = struct.unpack("<ii", b[i + 4:i + 12])
        body = b[i + 12:i + 12 + n]
        if cid == b"SIZE":
            if size is not None:
                raise SystemExit(f"{path}: several models: only one-model files are translated")
            size = struct.unpack("<iii", body[:12])
        elif cid == b"XYZI":
            count = struct.unpack("<i", body[:4])[0]
            cells = np.frombuffer(body[4:4 + 4 * count], dtype=np.uint8).reshape(count, 4)[:, :3].astype(np.int64)
        elif cid in (b"nTRN", b"nGRP", b"nSHP"):
            raise SystemExit(f"{path}: a scene graph: only one-model files are translated")
        i += 12 + n + m
    if size is None or cells is None:
        raise SystemExit(f"{path}: no SIZE/XYZI chunks")
    return cells, size


def _vox_triangles(path: str, voxel_size: float, translate) -> tuple[list, list]:
    """The faces of a .vox solid that no other of its voxels covers, as triangles
    counter-clockwise seen from outside: voxel (i, j, k) spans translate + voxel_size *
    [i, i+1] x [j, j+1] x [k, k+1], the file's axes kept (z up), as voxrad places it."""
    cells, size = _vox_cells(path)
    occ = np.zeros(tuple(s + 2 for s in size), bool)
    occ[cells[:, 0] + 1, cells[:, 1] + 1, cells[:, 2] + 1] = True
    # Per axis and sign, the unit cube's face, counter-clockwise from outside (as
    # _box_triangles).
    unit = {
        (0, -1): [(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)],
        (0, 1): [(1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)],
        (1, -1): [(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)],
        (1, 1): [(0, 1, 0), (0, 1, 1), (1, 1, 1), (1, 1, 0)],
        (2, -1): [(0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)],
        (2, 1): [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
    }
    t = np.array(translate, float)
    verts, faces = [], []
    for (axis, sign), quad in unit.items():
        step = np.zeros(3, np.int64)
        step[axis] = sign
        nb = cells + 1 + step
        open_ = ~occ[nb[:, 0], nb[:, 1], nb[:, 2]]
        for c in cells[open_]:
            b = len(verts)
            verts += [(t + voxel_size * (c + np.array(q))).tolist() for q in quad]
            faces += [(b, b + 1, b + 2), (b, b + 2, b + 3)]
    return verts, faces


def _bsdf(mat: dict, two_sided: bool) -> dict:
    d = {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(mat["reflectance"])}}
    if two_sided:
        d = {"type": "twosided", "material": d}
    return d


def camera_dict(cam: dict, width: int, height: int, spp: int, seed: int = 0) -> dict:
    """voxrad's camera: fov is vertical, image y down, box filter over each pixel."""
    T = mi.ScalarTransform4f
    return {
        "type": "perspective",
        "fov_axis": "y",
        "fov": float(cam.get("fov", 40.0)),
        "near_clip": 1e-3,
        "far_clip": 1e7,
        "to_world": T().look_at(
            origin=list(map(float, cam["position"])),
            target=list(map(float, cam["look_at"])),
            up=list(map(float, cam.get("up", [0, 1, 0]))),
        ),
        "film": {
            "type": "hdrfilm",
            "width": int(width),
            "height": int(height),
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
            "component_format": "float32",
        },
        "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
    }


def shapes(path: str, reflectance: float | None = None) -> tuple[dict, list]:
    """Mitsuba shape dicts for every object of the TOML, and a list of notes.
    `reflectance`: every material's reflectance replaced by this grey (the irradiance
    mode of scene_dict)."""
    doc = load_toml(path)
    base = os.path.dirname(os.path.abspath(path))
    mats = {m["name"]: m for m in doc.get("materials", [])}
    out, notes = {}, []
    stem = os.path.splitext(os.path.basename(path))[0]
    for i, obj in enumerate(doc.get("objects", [])):
        kind = obj["type"]
        mname = obj.get("material")
        two = bool(obj.get("two_sided", False))
        name = f"{stem}_{i}_{kind}"
        if kind in ("quad", "triangle"):
            v = [list(map(float, p)) for p in obj["vertices"]]
            f = [(0, 1, 2)] if kind == "triangle" else [(0, 1, 2), (0, 2, 3)]
            shape = {"type": "obj", "filename": _write_obj(name, v, f), "face_normals": True}
        elif kind == "box":
            v, f = _box_triangles(obj["min"], obj["max"])
            shape = {"type": "obj", "filename": _write_obj(name, v, f), "face_normals": True}
        elif kind == "vox":
            vpath = obj["path"]
            if not os.path.isabs(vpath):
                vpath = os.path.normpath(os.path.join(base, vpath))
            if mname is None:
                raise SystemExit(f"{path}: objects[{i}]: give the vox a material (palettes are not translated)")
            if int(obj.get("frame", 0)) != 0:
                raise SystemExit(f"{path}: objects[{i}]: only frame 0 is translated")
            v, f = _vox_triangles(vpath, float(obj.get("voxel_size", 1.0)), obj.get("translate", [0, 0, 0]))
            shape = {"type": "obj", "filename": _write_obj(name, v, f), "face_normals": True}
        elif kind == "mesh":
            mpath = obj["path"]
            if not os.path.isabs(mpath):
                mpath = os.path.normpath(os.path.join(base, mpath))
            if not mpath.lower().endswith(".obj"):
                raise SystemExit(f"{path}: objects[{i}]: only OBJ meshes are translated, got {mpath}")
            if mname is None:
                raise SystemExit(f"{path}: objects[{i}]: give the mesh a material (MTL colours are not translated)")
            s = float(obj.get("scale", 1.0))
            t = list(map(float, obj.get("translate", [0, 0, 0])))
            T = mi.ScalarTransform4f
            if VOXRAD_NORMALS:
                # The OBJ's own normals replaced by voxrad's, written with the transform applied.
                shape = {"type": "obj", "filename": _voxrad_normals_obj(name, mpath, s, t), "face_normals": False}
            else:
                shape = {
                    "type": "obj",
                    "filename": mpath,
                    # Shading normals interpolated from the vertices, as voxrad shades a mesh
                    # (its direct light at each pixel); primitives stay flat, as in voxrad.
                    "face_normals": False,
                    "to_world": T().translate(t) @ T().scale(s),
                }
        else:
            raise SystemExit(f"{path}: objects[{i}]: type {kind!r} is not translated")
        mat = mats[mname]
        if reflectance is not None:
            mat = dict(mat, reflectance=[reflectance] * 3)
        shape["bsdf"] = _bsdf(mat, two)
        e = [float(x) for x in mat.get("emission", [0, 0, 0])]
        if any(x > 0 for x in e):
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": [x / math.pi for x in e]}}
            if two:
                notes.append(f"objects[{i}]: two-sided emitter emits on its front only in Mitsuba")
        out[name] = shape
    out.update(light_from_outside(doc, path, notes))
    return out, notes


# Rows of the gradient sky's bitmap (latitude-longitude, constant along a row): the
# gradient is linear in sin(elevation), not in the row's angle, and the envmap
# interpolates bilinearly between row centres, so the rows must be fine. At 2048 rows
# the interpolation error is below 1e-6 of (zenith - horizon) (second derivative of
# cos over a row of pi / 2048 radians), far under a probe reference's noise.
_SKY_ROWS = 2048


def _sky_bitmap(zenith, horizon) -> "mi.Bitmap":
    # Row i covers polar angle theta = pi (i + 0.5) / rows from the envmap's +y axis
    # (Mitsuba's latitude-longitude convention: v = theta / pi, top row straight up).
    theta = np.pi * (np.arange(_SKY_ROWS) + 0.5) / _SKY_ROWS
    t = np.maximum(np.cos(theta), 0.0)  # sin(elevation), 0 on and below the horizon
    z, h = np.array(zenith, float), np.array(horizon, float)
    rows = h[None, :] + (z - h)[None, :] * t[:, None]
    img = np.repeat(rows[:, None, :], 4, axis=1).astype(np.float32)
    return mi.Bitmap(img)


def _frame_with_y(up) -> "mi.ScalarTransform4f":
    """A rotation taking +y (the envmap's zenith) to `up`; the turn about `up` is
    arbitrary, the gradient being the same at every azimuth."""
    u = np.array(up, float) / np.linalg.norm(up)
    a = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(u, a)
    x /= np.linalg.norm(x)
    z = np.cross(x, u)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, u, z
    return mi.ScalarTransform4f(m.tolist())


def light_from_outside(doc: dict, path: str, notes: list) -> dict:
    """Mitsuba emitters for the TOML's [sky] and [sun].

    [sky]: voxrad gathers radiance horizon + (zenith - horizon) max(0, sin elevation)
    along each direction that leaves the scene. A uniform sky (`radiance`, or zenith ==
    horizon) is a `constant` emitter, exact. A gradient becomes an `envmap` whose rows
    hold that function of elevation (see _SKY_ROWS), turned so that its zenith is
    voxrad's `up` (default: the camera's `up`, as voxrad's parser does).

    [sun]: voxrad's `direction` points from the scene towards the sun; Mitsuba's
    `directional` emitter takes the direction the light travels, so it gets the
    opposite. voxrad's `irradiance` (times `colour`) is the W/m^2 on a surface facing
    the sun, which is exactly Mitsuba's `irradiance` parameter."""
    out = {}
    sky = doc.get("sky")
    if sky is not None:
        if "radiance" in sky:
            zen = hor = [float(x) for x in sky["radiance"]]
        else:
            zen = [float(x) for x in sky["zenith"]]
            hor = [float(x) for x in sky["horizon"]]
        if zen == hor:
            out["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": zen}}
        else:
            up = sky.get("up", doc.get("camera", {}).get("up", [0, 1, 0]))
            out["sky"] = {"type": "envmap", "bitmap": _sky_bitmap(zen, hor),
                          "to_world": _frame_with_y([float(x) for x in up])}
            notes.append(f"[sky] gradient as a {_SKY_ROWS}-row envmap")
    sun = doc.get("sun")
    if sun is not None:
        d = [float(x) for x in sun["direction"]]
        n = math.sqrt(sum(x * x for x in d))
        if n == 0:
            raise SystemExit(f"{path}: sun.direction must be nonzero")
        col = [float(x) for x in sun.get("colour", sun.get("color", [1.0, 1.0, 1.0]))]
        e = float(sun["irradiance"])
        out["sun"] = {"type": "directional", "direction": [-x / n for x in d],
                      "irradiance": {"type": "rgb", "value": [e * c for c in col]}}
    return out


def scene_dict(path: str, spp: int = 64, width: int | None = None, height: int | None = None,
               max_depth: int = -1, seed: int = 0, sensor: dict | None = None,
               irradiance: bool = False) -> tuple[dict, dict]:
    """A dict for mi.load_dict: the TOML's shapes, a `path` integrator of the given
    max_depth (-1: unbounded, Russian roulette from depth 5) and voxrad's camera at
    the TOML's size (or width/height), or `sensor` if given.

    irradiance=True: what a meter reads is then the irradiance H instead of B. Allowed
    only for a scene whose reflectances are all 0 and which emits nothing itself (its
    light comes from [sky]/[sun]): there H is the direct light alone, so every surface
    is given reflectance 1 and the path stops after one reflection (max_depth 2),
    and B = 1 * H_direct = H exactly (voxrad's B would be 0)."""
    doc = load_toml(path)
    if irradiance:
        for m in doc.get("materials", []):
            if any(float(x) != 0 for x in m.get("reflectance", [0, 0, 0])) or \
                    any(float(x) != 0 for x in m.get("emission", [0, 0, 0])):
                raise SystemExit(f"{path}: material {m['name']!r}: the irradiance mode needs every reflectance "
                                 "and emission 0 (then H is the sky's and sun's direct light only)")
        if any(o["type"] == "mesh" and "material" not in o for o in doc.get("objects", [])):
            raise SystemExit(f"{path}: the irradiance mode needs every mesh to name a material")
        max_depth = 2
    cam = dict(doc.get("camera", {}))
    if "position" not in cam or "look_at" not in cam:
        raise SystemExit(f"{path}: give [camera] position and look_at (the defaults are not reproduced)")
    w = width or int(cam.get("width", 512))
    h = height or int(cam.get("height", 512))
    sh, notes = shapes(path, reflectance=1.0 if irradiance else None)
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": int(max_depth)}}
    d.update(sh)
    d["sensor"] = sensor if sensor is not None else camera_dict(cam, w, h, spp, seed)
    return d, {"width": w, "height": h, "notes": notes, "camera": cam}


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: mitsuba_scene.py SCENE.toml")
    d, info = scene_dict(sys.argv[1])
    for k, v in d.items():
        if isinstance(v, dict) and "filename" in v:
            print(k, v["filename"], "emitter" if "emitter" in v else "")
    print(info)
    mi.load_dict(d)
    print("loaded OK")
