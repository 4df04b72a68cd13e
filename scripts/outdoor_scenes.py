"""Write the outdoor accuracy scenes and their probes, and check the probes' clearance.

    python3 scripts/outdoor_scenes.py [--check-only]

Writes scripts/scenes/outdoor.toml (ground, a box, a floating two-sided plate and Spot
under a uniform sky and a sun at 40 degrees), outdoor-sky.toml (the same geometry under
the same sky, no sun, every reflectance 0: a probe's irradiance is then exactly the sky
it sees), outdoor-sun.toml (the sun alone, reflectances kept: the split by source) and
their probe files (the same probes). One geometry definition writes all the TOMLs, so
that they cannot drift apart.

The Spot probes are where rays along chosen axes first hit the mesh (found with
Mitsuba; the triangle's geometric normal). The belly and "under the belly" probes are
found with a vertical ray through the same point.

Clearance check, for every probe at resolution 256 (voxel = 6 / 256 here): points on
rings of 1 to 10 voxels around the probe, in its tangent plane, are cast back onto the
surface along -n; the probe's clearance is the largest ring radius up to which every
ring point (a) lands on the same object within two voxels of the tangent plane (curved meshes bend away from it) (the
surface's edges, and other objects in contact, are farther) and (b) has the same sun
visibility as the probe (shadow edges are farther). It is printed per probe and stored
in the probe file; the brief asks for at least 3 voxels at 256.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba as mi  # noqa: E402

mi.set_variant("scalar_rgb")
import mitsuba_scene as ms  # noqa: E402

SCENES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scenes")

# Geometry (y up, ground y = 0, metres).
GROUND = 3.0  # the ground quad is [-3, 3]^2: voxel 6 / 256 = 23 mm at resolution 256
BOX = ([-1.9, 0.0, -0.5], [-1.1, 0.8, 0.3])
PLATE_Y, PLATE = 1.0, ([-1.6, -2.2], [-0.8, -1.4])  # x, z ranges
SPOT_T = [0.5, 0.736784, 0.2]  # Spot's lowest point (y = -0.736784) on the ground
SUN_ELEV, SUN_AZ = 40.0, 210.0  # degrees; azimuth from +x towards +z of the towards-sun vector
SUN_E, SUN_COL = 10.0, [1.0, 0.95, 0.85]
SKY_L = [0.35, 0.45, 0.6]
MATS = {"ground": [0.5, 0.5, 0.5], "box": [0.7, 0.45, 0.3], "plate": [0.6, 0.6, 0.6],
        "hide": [0.8, 0.62, 0.45]}


def sun_dir() -> list[float]:
    e, a = math.radians(SUN_ELEV), math.radians(SUN_AZ)
    return [math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)]


def fmt(v) -> str:
    return "[" + ", ".join("%.9g" % x for x in v) + "]"


SETTINGS = "[voxels]\nresolution = 128\n\n[solver]\ndirections = 4000\nbounces = 8\n"


def materials_toml(mats: dict, sky_only: bool) -> str:
    """The `[[materials]]` tables of `mats` (name: reflectance), every reflectance 0 in
    a sky-only variant (its probes' irradiance is then the sky they see)."""
    return "".join(f'[[materials]]\nname = "{k}"\nreflectance = {fmt([0, 0, 0] if sky_only else v)}\n\n'
                   for k, v in mats.items())


def toml(variant: str) -> str:
    """variant: "full" (sky and sun), "sky" (sky only, reflectance 0: the sky's
    visibility), "sun" (sun only, reflectances kept: its direct light and bounces)."""
    sky_only = variant == "sky"
    (x0, z0), (x1, z1) = PLATE
    g = GROUND
    head = ("# Sky-only variant of outdoor.toml (written by scripts/outdoor_scenes.py): the same\n"
            "# geometry and sky, no sun, every reflectance 0, so a probe's irradiance is the sky\n"
            "# it sees (its sky visibility times pi L) and nothing else.\n") if sky_only else (
            "# Sun-only variant of outdoor.toml (written by scripts/outdoor_scenes.py): the same\n"
            "# geometry, materials and sun, no sky: the sun's direct light and its bounces.\n") if variant == "sun" else (
            "# Outdoor scene for the Mitsuba comparison (written by scripts/outdoor_scenes.py; edit\n"
            "# that, not this): a 6 x 6 ground, a box standing on it, a floating two-sided plate and\n"
            "# Spot (OBJ, ../shared/data/meshes/spot.obj) under a uniform sky and a sun at 40 degrees\n"
            "# elevation. y up; paths are relative to this file (scripts/scenes/).\n")
    mats = materials_toml(MATS, sky_only)
    sun = "" if sky_only else (f"[sun]\ndirection = {fmt(sun_dir())}  # towards the sun: elevation {SUN_ELEV:g}, "
                               f"azimuth {SUN_AZ:g} from +x towards +z\nirradiance = {SUN_E:g}\ncolour = {fmt(SUN_COL)}\n")
    return f"""{head}{SETTINGS}
{mats}# objects[0]: ground, lit upwards.
[[objects]]
type = "quad"
material = "ground"
vertices = [[{-g}, 0, {-g}], [{-g}, 0, {g}], [{g}, 0, {g}], [{g}, 0, {-g}]]

# objects[1]: the box, standing on the ground.
[[objects]]
type = "box"
material = "box"
min = {fmt(BOX[0])}
max = {fmt(BOX[1])}

# objects[2]: the floating plate, two-sided, at y = {PLATE_Y:g} (vertices counter-clockwise from above).
[[objects]]
type = "quad"
material = "plate"
two_sided = true
vertices = [[{x0}, {PLATE_Y}, {z0}], [{x0}, {PLATE_Y}, {z1}], [{x1}, {PLATE_Y}, {z1}], [{x1}, {PLATE_Y}, {z0}]]

# objects[3]: Spot, its hooves on the ground.
[[objects]]
type = "mesh"
path = "../../../shared/data/meshes/spot.obj"
material = "hide"
translate = {fmt(SPOT_T)}

{"" if variant == "sun" else f"[sky]{chr(10)}radiance = {fmt(SKY_L)}{chr(10)}up = [0, 1, 0]{chr(10)}"}
{sun}
[camera]
position = [-0.6, 2.3, -4.0]
look_at = [-0.4, 0.5, 0.1]
up = [0, 1, 0]
fov = 50
width = 160
height = 120
"""


def spot_hit(scene, origin, direction):
    ray = mi.Ray3f(mi.Point3f(origin), mi.Vector3f(direction))
    si = scene.ray_intersect(ray)
    if not si.is_valid():
        raise SystemExit(f"ray {origin} {direction} misses")
    n = np.array(si.n, float)  # geometric normal
    if n @ np.array(direction) > 0:
        n = -n
    return np.array(si.p, float), n / np.linalg.norm(n), si


def probe_list(scene) -> list[dict]:
    s = SPOT_T
    P = []

    def ground(name, x, z):
        P.append(dict(name=name, position=[x, 0.0, z], normal=[0.0, 1.0, 0.0]))

    ground("ground open (control)", 2.2, -2.2)
    ground("ground open, back-left", -2.3, 2.2)
    ground("ground in box shadow", -0.76, 0.33)
    ground("ground under plate (sunlit)", -1.2, -1.8)
    ground("ground in plate shadow", -0.17, -1.2)
    ground("ground between box and Spot", -0.5, -0.6)
    ground("ground in Spot shadow", 1.6, 0.9)
    # Under Spot: in the belly's shadow (belly 0.30 above), and a sunlit patch under
    # the rump where the sun passes between the legs (body 0.83 above); both from a
    # scan for the largest clearance.
    ground("ground under Spot belly (shadow)", 0.75, 0.5)
    ground("ground under Spot rump (sunlit)", 0.5, -0.15)
    bx, bz = s[0] + 0.1, s[2] + 0.3
    P.append(dict(name="box +x face (facing Spot)", position=[BOX[1][0], 0.4, -0.1], normal=[1.0, 0.0, 0.0]))
    P.append(dict(name="box top", position=[-1.5, BOX[1][1], -0.1], normal=[0.0, 1.0, 0.0]))
    P.append(dict(name="box -x face (sunlit)", position=[BOX[0][0], 0.4, -0.1], normal=[-1.0, 0.0, 0.0]))
    P.append(dict(name="box -z face (sunlit)", position=[-1.5, 0.4, BOX[0][2]], normal=[0.0, 0.0, -1.0]))
    cx, cz = (PLATE[0][0] + PLATE[1][0]) / 2, (PLATE[0][1] + PLATE[1][1]) / 2
    P.append(dict(name="plate top", position=[cx, PLATE_Y, cz], normal=[0.0, 1.0, 0.0]))
    P.append(dict(name="plate bottom", position=[cx, PLATE_Y, cz], normal=[0.0, -1.0, 0.0]))
    # Chosen from a scan of axis rays for the largest clearance (curvature and shadow
    # edges of the mesh itself).
    for name, o, d in [
        ("Spot rump top (sunlit)", [s[0], 3.0, s[2] - 0.5], [0, -1, 0]),
        ("Spot -x flank (sunlit)", [-2.5, 0.8, s[2] + 0.3], [1, 0, 0]),
        ("Spot -x flank low (sunlit)", [-2.5, 0.6, s[2] + 0.2], [1, 0, 0]),
        ("Spot +x flank (self-shadowed)", [3.0, 0.8, s[2] + 0.3], [-1, 0, 0]),
        ("Spot belly (ray up)", [bx, 0.01, bz], [0, 1, 0]),
    ]:
        p, n, _ = spot_hit(scene, o, d)
        P.append(dict(name=name, position=[round(float(x), 6) for x in p], normal=[round(float(x), 6) for x in n]))
    return P


def sun_visible(scene, p, n, sun) -> bool:
    o = p + 1e-4 * n
    return bool(not scene.ray_test(mi.Ray3f(mi.Point3f(o.tolist()), mi.Vector3f(sun.tolist())))) and n @ sun > 0


def clearance(scene, pr, voxel, sun, max_vox=10) -> tuple[float, str]:
    """Largest ring radius (voxels) with every ring point on the same object near the
    tangent plane and with the probe's sun visibility; the reason it stops."""
    p, n = np.array(pr["position"]), np.array(pr["normal"])
    back = 0.5 * voxel
    _, _, si0 = spot_hit(scene, (p + back * n).tolist(), (-n).tolist())
    shape0 = si0.shape
    lit0 = sun_visible(scene, p, n, sun) if sun is not None else None
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 0, 1.0])
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    for r in range(1, max_vox + 1):
        for k in range(24):
            ang = 2 * math.pi * k / 24
            q = p + r * voxel * (math.cos(ang) * t1 + math.sin(ang) * t2)
            ray = mi.Ray3f(mi.Point3f((q + back * n).tolist()), mi.Vector3f((-n).tolist()))
            si = scene.ray_intersect(ray)
            if not si.is_valid() or si.shape != shape0 or si.t > back + 2 * voxel:
                return r - 1, "surface edge / other object"
            if sun is not None:
                qq = np.array(si.p, float)
                nn = np.array(si.n, float)
                if nn @ n < 0:
                    nn = -nn
                if sun_visible(scene, qq, nn, sun) != lit0:
                    return r - 1, "shadow edge"
    return max_vox, ""


def write_and_check(stem: str, toml_of, probe_list, sun: np.ndarray, voxel: float, comment: str,
                    check_only: bool, width: int = 34) -> None:
    """Write the scene's full, sky-only and sun-only TOMLs (`toml_of(variant)`), find its
    probes (`probe_list(mitsuba scene)`) or read the stored ones (`check_only`), print
    each probe's sun visibility and clearance, and store them, with `comment`, as the
    three variants' probe files."""
    variants = {"full": stem, "sky": stem + "-sky", "sun": stem + "-sun"}
    if not check_only:
        for v, name in variants.items():
            with open(os.path.join(SCENES, name + ".toml"), "w") as f:
                f.write(toml_of(v))
    d, _ = ms.scene_dict(os.path.join(SCENES, stem + ".toml"), spp=1, width=4, height=4)
    scene = mi.load_dict(d)
    if check_only:
        with open(os.path.join(SCENES, stem + ".probes.json")) as f:
            probes = json.load(f)["probes"]
    else:
        probes = probe_list(scene)
    print(f"{'probe':{width}s} {'position':>28s} {'sun cos':>8s} {'lit':>4s} {'clearance (voxels at 256)':>26s}")
    for pr in probes:
        p, n = np.array(pr["position"]), np.array(pr["normal"])
        lit = sun_visible(scene, p, n, sun)
        c, why = clearance(scene, pr, voxel, sun)
        pr["sunlit"] = bool(lit)
        pr["clearance_voxels_256"] = int(c)
        print(f"{pr['name']:{width}s} {str(np.round(p, 3).tolist()):>28s} {float(n @ sun):8.3f} "
              f"{'yes' if lit else 'no':>4s} {c:6d} {why}")
    if not check_only:
        for name in variants.values():
            with open(os.path.join(SCENES, name + ".probes.json"), "w") as f:
                json.dump({"scene": name + ".toml", "comment": comment, "probes": probes}, f, indent=1)
        print("wrote", ", ".join(s + ".toml" for s in variants.values()), "in", SCENES, "and their probe files")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check-only", action="store_true", help="check the stored probe files, write nothing")
    a = ap.parse_args()
    comment = ("Probe points with their lit-side normal (written by scripts/outdoor_scenes.py). Ground probes "
               "at y = 0; the Spot probes are where rays along axes first hit the mesh in Mitsuba, with the "
               "triangle's geometric normal. `sunlit`: the sun reaches the point (Mitsuba shadow ray); "
               "`clearance_voxels_256`: rings of up to that many voxels (6 / 256) around the probe stay on "
               "the same surface and in the same sun visibility (10 = checked no further).")
    write_and_check("outdoor", toml, probe_list, np.array(sun_dir()), 2 * GROUND / 256, comment, a.check_only)


if __name__ == "__main__":
    main()
