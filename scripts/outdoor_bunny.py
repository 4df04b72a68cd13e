"""Write the second outdoor accuracy scene (the Stanford bunny by a wall) and its probes.

    python3 scripts/outdoor_bunny.py [--check-only]

Writes scripts/scenes/bunny-yard.toml: a 6 x 6 ground, a long wall (a 4.8 x 1.2 x 0.3
box) with a two-sided canopy along part of its front, and the Stanford bunny
(../shared/data/meshes/stanford-bunny.obj, scaled to about 1.08 tall) standing half a
metre in front of the wall, under a uniform sky and a sun at 45 degrees that grazes the
wall's front. Also bunny-yard-sky.toml (the sky alone, every reflectance 0: a probe's
irradiance is exactly the sky it sees) and bunny-yard-sun.toml (the sun alone,
reflectances kept), from one geometry definition, and their probe file (the same probes
for the three). Where the first scene (outdoor_scenes.py) has a box, a floating plate
and Spot, this one has what its users build: a wall with a sheltered foot and an
overhang, and a scanned mesh close to a wall.

The probe clearance check is outdoor_scenes.py's: rings of 1 to 10 voxels (6 / 256)
around each probe stay on its surface and in its sun visibility.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba as mi  # noqa: E402

mi.set_variant("scalar_rgb")
from outdoor_scenes import SETTINGS, clearance, fmt, materials_toml, write_and_check  # noqa: E402

SCENES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scenes")
STEM = "bunny-yard"

# Geometry (y up, ground y = 0, metres).
GROUND = 3.0
WALL = ([-2.4, 0.0, 0.6], [2.4, 1.2, 0.9])
CANOPY_Y, CANOPY = 1.0, ([-2.2, 0.1], [-0.9, 0.6])  # x, z ranges: it meets the wall's front
BUNNY_SCALE = 7.0
# The bunny's file spans x [-0.0947, 0.0610], y [0.0330, 0.1873], z [-0.0619, 0.0588]:
# scaled by 7 its base stands on the ground, its middle at (0.3, -, -0.3).
BUNNY_T = [0.3 + 0.1173, -0.0330 * BUNNY_SCALE, -0.3 + 0.0109]
SUN_ELEV, SUN_AZ = 45.0, 200.0  # towards-sun azimuth from +x towards +z: from -x, a little -z
SUN_E, SUN_COL = 10.0, [1.0, 0.95, 0.85]
SKY_L = [0.35, 0.45, 0.6]
MATS = {"ground": [0.5, 0.5, 0.5], "wall": [0.75, 0.72, 0.65], "canopy": [0.55, 0.6, 0.65],
        "bunny": [0.8, 0.8, 0.8]}


def sun_dir() -> list[float]:
    e, a = math.radians(SUN_ELEV), math.radians(SUN_AZ)
    return [math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)]


def toml(variant: str) -> str:
    """variant: "full" (sky and sun), "sky" (sky only, reflectance 0), "sun" (sun only)."""
    sky_only = variant == "sky"
    (x0, z0), (x1, z1) = CANOPY
    g = GROUND
    what = {"full": "under a uniform sky and a sun at 45 degrees",
            "sky": "under the sky alone, every reflectance 0 (a probe's irradiance is its sky visibility\n"
                   "# times pi L)",
            "sun": "under the sun alone, reflectances kept (its direct light and bounces)"}[variant]
    head = ("# Outdoor scene for the Mitsuba comparison (written by scripts/outdoor_bunny.py; edit\n"
            "# that, not this): a 6 x 6 ground, a long wall with a canopy, and the Stanford bunny\n"
            f"# (../shared/data/meshes/stanford-bunny.obj) half a metre in front of it, {what}.\n"
            "# y up; paths are relative to this file (scripts/scenes/).\n")
    mats = materials_toml(MATS, sky_only)
    sun = "" if sky_only else (f"[sun]\ndirection = {fmt(sun_dir())}  # towards the sun: elevation {SUN_ELEV:g}, "
                               f"azimuth {SUN_AZ:g} from +x towards +z\nirradiance = {SUN_E:g}\ncolour = {fmt(SUN_COL)}\n")
    sky = "" if variant == "sun" else f"[sky]\nradiance = {fmt(SKY_L)}\nup = [0, 1, 0]\n"
    return f"""{head}{SETTINGS}
{mats}# objects[0]: ground, lit upwards.
[[objects]]
type = "quad"
material = "ground"
vertices = [[{-g}, 0, {-g}], [{-g}, 0, {g}], [{g}, 0, {g}], [{g}, 0, {-g}]]

# objects[1]: the wall, standing on the ground.
[[objects]]
type = "box"
material = "wall"
min = {fmt(WALL[0])}
max = {fmt(WALL[1])}

# objects[2]: the canopy, two-sided, at y = {CANOPY_Y:g}, its back edge on the wall's front.
[[objects]]
type = "quad"
material = "canopy"
two_sided = true
vertices = [[{x0}, {CANOPY_Y}, {z0}], [{x0}, {CANOPY_Y}, {z1}], [{x1}, {CANOPY_Y}, {z1}], [{x1}, {CANOPY_Y}, {z0}]]

# objects[3]: the bunny, its base on the ground.
[[objects]]
type = "mesh"
path = "../../../shared/data/meshes/stanford-bunny.obj"
material = "bunny"
scale = {BUNNY_SCALE:g}
translate = {fmt(BUNNY_T)}

{sky}
{sun}
[camera]
position = [0.2, 2.0, -4.2]
look_at = [0.0, 0.5, 0.3]
up = [0, 1, 0]
fov = 50
width = 160
height = 120
"""


VOXEL = 2 * GROUND / 256


def patch_probe(scene, origin, direction, axes) -> dict | None:
    """The probe where the ray from `origin` along `direction` first meets the bunny,
    with the normal of the least-squares plane through the hits of a 5 x 5 patch of
    parallel rays two voxels apart (None where a ray of the patch misses, or meets
    another object)."""
    si = scene.ray_intersect(mi.Ray3f(mi.Point3f(origin), mi.Vector3f(direction)))
    if not si.is_valid():
        return None
    p, shape = np.array(si.p, float), si.shape
    pts = []
    for i in range(-2, 3):
        for j in range(-2, 3):
            oo = list(origin)
            oo[axes[0]] += 2 * VOXEL * i
            oo[axes[1]] += 2 * VOXEL * j
            ray = mi.Ray3f(mi.Point3f(oo), mi.Vector3f(direction))
            sj = scene.ray_intersect(ray)
            if not sj.is_valid() or sj.shape != shape:
                return None
            pts.append(np.array(sj.p, float))
    pts = np.array(pts)
    _, _, vt = np.linalg.svd(pts - pts.mean(0))
    n = vt[2]
    if n @ np.array(direction, float) > 0:
        n = -n
    return dict(position=[round(float(x), 6) for x in p], normal=[round(float(x), 6) for x in n])


def probe_list(scene) -> list[dict]:
    P = []
    bx, bz = 0.3, -0.3  # the bunny's middle

    def ground(name, x, z):
        P.append(dict(name=name, position=[x, 0.0, z], normal=[0.0, 1.0, 0.0]))

    def face(name, p, n):
        P.append(dict(name=name, position=p, normal=n))

    ground("ground open (control)", 2.2, -2.2)
    ground("ground at the wall's foot, front", 1.6, 0.45)
    ground("ground behind the wall (its shadow)", -0.4, 1.0)
    ground("ground under the canopy", -1.5, 0.35)
    ground("ground between bunny and wall", 0.25, 0.4)
    ground("ground in the bunny's shadow", 0.85, -0.15)
    ground("ground beside the bunny (sunlit)", -0.55, -0.55)
    face("wall front facing the bunny", [0.3, 0.45, WALL[0][2]], [0.0, 0.0, -1.0])
    face("wall front, open", [1.8, 0.6, WALL[0][2]], [0.0, 0.0, -1.0])
    face("wall front under the canopy", [-1.5, 0.5, WALL[0][2]], [0.0, 0.0, -1.0])
    face("wall back (shadowed)", [0.0, 0.6, WALL[1][2]], [0.0, 0.0, 1.0])
    face("wall top", [1.5, WALL[1][1], 0.75], [0.0, 1.0, 0.0])
    cx, cz = (CANOPY[0][0] + CANOPY[1][0]) / 2, (CANOPY[0][1] + CANOPY[1][1]) / 2
    face("canopy top", [cx, CANOPY_Y, cz], [0.0, 1.0, 0.0])
    face("canopy bottom", [cx, CANOPY_Y, cz], [0.0, -1.0, 0.0])
    # The scan's own normals are noisy at the voxel's scale: each bunny probe takes the
    # normal of the plane through the hits of nearby parallel rays (a 5 x 5 patch, 2
    # voxels apart), and of a small grid of candidate rays the one whose clearance is
    # largest (nearest the nominal ray on ties).
    for name, o, d, (ua, va) in [
        ("bunny back (ray down)", [bx - 0.1, 3.0, bz], [0, -1, 0], (0, 2)),
        ("bunny -x flank (sunlit)", [-2.5, 0.35, bz], [1, 0, 0], (1, 2)),
        ("bunny +x flank (self-shadowed)", [3.0, 0.35, bz], [-1, 0, 0], (1, 2)),
        ("bunny front (-z)", [bx, 0.3, -3.0], [0, 0, 1], (0, 1)),
        ("bunny rear, facing the wall", [bx - 0.1, 0.3, 0.55], [0, 0, -1], (0, 1)),
    ]:
        best = None
        for du in np.linspace(-0.2, 0.2, 11):
            for dv in np.linspace(-0.2, 0.2, 11):
                oo = list(o)
                oo[ua] += du
                oo[va] += dv
                pr = patch_probe(scene, oo, d, (ua, va))
                if pr is None:
                    continue
                c, _ = clearance(scene, pr, VOXEL, np.array(sun_dir()))
                key = (c, -(du * du + dv * dv))
                if best is None or key > best[0]:
                    best = (key, pr)
        pr = best[1]
        pr["name"] = name
        P.append(pr)
    return P


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check-only", action="store_true", help="check the stored probe files, write nothing")
    a = ap.parse_args()
    sun = np.array(sun_dir())
    comment = ("Probe points with their lit-side normal (written by scripts/outdoor_bunny.py). Ground probes "
               "at y = 0; the bunny probes are where rays along axes first hit the mesh in Mitsuba, with the "
               "triangle's geometric normal. `sunlit`: the sun reaches the point (Mitsuba shadow ray); "
               "`clearance_voxels_256`: rings of up to that many voxels (6 / 256) around the probe stay on "
               "the same surface and in the same sun visibility (10 = checked no further).")
    write_and_check(STEM, toml, probe_list, sun, VOXEL, comment, a.check_only, width=38)


if __name__ == "__main__":
    main()
