"""Write the third outdoor accuracy scene (a MagicaVoxel monument on a ground) and its probes.

    python3 scripts/outdoor_monument.py [--check-only]

Writes scripts/scenes/monument.toml: `../shared/data/vox/monu1.vox` (a 126 x 126 x 118
voxel statue, one material) standing on a 6 x 6 ground, its voxels aligned with the
scene's grid at resolution 256 (and 128), under a uniform sky and a sun at about 45
degrees; monument-sky.toml (the sky alone, every reflectance 0) and monument-sun.toml
(the sun alone), from one geometry definition, and their probe file. The scene is z up,
as the file is. Where the other outdoor scenes have meshes, this one is a voxel solid:
steps, overhangs and narrow gaps at the voxel's scale.

Probes are chosen by scans, each keeping what is at least 5 voxels (at 256) from every
surface and sun-shadow edge (outdoor_scenes.py's clearance check): on the ground, the
open control, the most sheltered sunlit and shadowed points, and points under an
overhang; on the statue, where horizontal rays from each side and rays down meet it.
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
from outdoor_bunny import patch_probe  # noqa: E402
from outdoor_scenes import SETTINGS, clearance, fmt, materials_toml, sun_visible, write_and_check  # noqa: E402

SCENES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scenes")
STEM = "monument"

GROUND = 3.0
VOXEL = 2 * GROUND / 256  # the scene's voxel at 256, and the file's
MODEL = 126  # cells along x and y
TRANSLATE = [-MODEL / 2 * VOXEL, -MODEL / 2 * VOXEL, 0.0]
SUN = [-0.5, -0.6, 0.62]  # towards the sun, z up (normalised below)
SUN_E, SUN_COL = 10.0, [1.0, 0.95, 0.85]
SKY_L = [0.35, 0.45, 0.6]
MATS = {"ground": [0.5, 0.5, 0.5], "stone": [0.7, 0.66, 0.6]}
MIN_CLEARANCE = 5


def sun_dir() -> list[float]:
    s = np.array(SUN, float)
    return (s / np.linalg.norm(s)).tolist()


def toml(variant: str) -> str:
    sky_only = variant == "sky"
    g = GROUND
    what = {"full": "under a uniform sky and a sun",
            "sky": "under the sky alone, every reflectance 0 (a probe's irradiance is its sky visibility\n"
                   "# times pi L)",
            "sun": "under the sun alone, reflectances kept (its direct light and bounces)"}[variant]
    head = ("# Outdoor scene for the Mitsuba comparison (written by scripts/outdoor_monument.py; edit\n"
            "# that, not this): the MagicaVoxel monument ../shared/data/vox/monu1.vox on a 6 x 6 ground,\n"
            f"# {what}. z up, as the file is; its voxels are the scene's at resolution 256.\n")
    mats = materials_toml(MATS, sky_only)
    sun = "" if sky_only else (f"[sun]\ndirection = {fmt(sun_dir())}  # towards the sun\n"
                               f"irradiance = {SUN_E:g}\ncolour = {fmt(SUN_COL)}\n")
    sky = "" if variant == "sun" else f"[sky]\nradiance = {fmt(SKY_L)}\nup = [0, 0, 1]\n"
    return f"""{head}{SETTINGS}
{mats}# objects[0]: ground, lit upwards (+z).
[[objects]]
type = "quad"
material = "ground"
vertices = [[{-g}, {-g}, 0], [{g}, {-g}, 0], [{g}, {g}, 0], [{-g}, {g}, 0]]

# objects[1]: the monument, one material, standing on the ground.
[[objects]]
type = "vox"
path = "../../../shared/data/vox/monu1.vox"
material = "stone"
voxel_size = {VOXEL:.9g}
translate = {fmt(TRANSLATE)}

{sky}
{sun}
[camera]
position = [4.5, -5.5, 3.5]
look_at = [0, 0, 0.9]
up = [0, 0, 1]
fov = 45
width = 160
height = 120
"""


def hits(scene, o, d) -> bool:
    return bool(scene.ray_test(mi.Ray3f(mi.Point3f(list(map(float, o))), mi.Vector3f(list(map(float, d))))))


def sky_view(scene, p, n, rays=256) -> float:
    """The share of a cosine-weighted hemisphere about n seen open from p (a fixed
    stratified set of directions)."""
    t1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    k = int(math.sqrt(rays))
    open_ = 0
    for i in range(k):
        for j in range(k):
            u, v = (i + 0.5) / k, (j + 0.5) / k
            r, phi = math.sqrt(u), 2 * math.pi * v
            d = r * math.cos(phi) * t1 + r * math.sin(phi) * t2 + math.sqrt(1 - u) * n
            open_ += not hits(scene, p + 1e-4 * n, d)
    return open_ / (k * k)


def ground_probes(scene, sun) -> list[dict]:
    up = np.array([0.0, 0, 1])
    cands = []
    for x in np.arange(-2.7, 2.71, 0.1):
        for y in np.arange(-2.7, 2.71, 0.1):
            p = np.array([x, y, 0.0])
            if hits(scene, p + [0, 0, 1e-4], up * 0.5 * VOXEL):
                continue  # under a voxel standing on the ground: not a surface
            pr = dict(position=[round(float(x), 3), round(float(y), 3), 0.0], normal=[0.0, 0.0, 1.0])
            c, _ = clearance(scene, pr, VOXEL, sun)
            if c < MIN_CLEARANCE:
                continue
            over = hits(scene, p + [0, 0, 1e-4], up)
            cands.append((pr, sun_visible(scene, p, up, sun), over, c))
    print(f"{len(cands)} ground candidates with clearance >= {MIN_CLEARANCE}")
    # Sky views only for the candidates near the statue (the far ones are open).
    near = [c for c in cands if max(abs(c[0]["position"][0]), abs(c[0]["position"][1])) < 2.0]
    views = [(sky_view(scene, np.array(pr["position"]), up), pr, lit, over) for pr, lit, over, _ in near]
    chosen = []

    def take(name, pick):
        if pick is None:
            print("no candidate for", name)
            return
        pr = dict(pick)
        pr["name"] = name
        chosen.append(pr)

    far = [pr for pr, lit, over, c in cands if lit and c >= 10 and pr["position"][0] > 2.0 and pr["position"][1] < -2.0]
    take("ground open (control)", far[0] if far else None)
    lit_views = sorted((v for v in views if v[2] and not v[3]), key=lambda v: v[0])
    dark_views = sorted((v for v in views if not v[2] and not v[3]), key=lambda v: v[0])
    over_views = sorted((v for v in views if v[3]), key=lambda v: v[0])
    take("ground sunlit, most sheltered", lit_views[0][1] if lit_views else None)
    take("ground sunlit near the statue", lit_views[len(lit_views) // 4][1] if lit_views else None)
    take("ground in shadow, most sheltered", dark_views[0][1] if dark_views else None)
    take("ground in shadow, half open", dark_views[len(dark_views) // 2][1] if dark_views else None)
    take("ground under an overhang", over_views[len(over_views) // 2][1] if over_views else None)
    for pr in chosen:
        print(f"  {pr['name']}: {pr['position']}")
    return chosen


def statue_probes(scene, sun) -> list[dict]:
    P = []
    h = 118 * VOXEL
    c = MODEL / 2 * VOXEL
    rays = [
        ("statue top face (ray down)", [0.0, 0.0, 4.0], [0, 0, -1], (0, 1)),
        ("statue -x side, low", [-3.5, 0.0, 0.15 * h], [1, 0, 0], (1, 2)),
        ("statue -x side, high", [-3.5, 0.0, 0.55 * h], [1, 0, 0], (1, 2)),
        ("statue +x side, low", [3.5, 0.0, 0.15 * h], [-1, 0, 0], (1, 2)),
        ("statue -y side, low", [0.0, -3.5, 0.15 * h], [0, 1, 0], (0, 2)),
        ("statue -y side, high", [0.0, -3.5, 0.55 * h], [0, 1, 0], (0, 2)),
        ("statue +y side, low", [0.0, 3.5, 0.15 * h], [0, -1, 0], (0, 2)),
    ]
    for name, o, d, (ua, va) in rays:
        best = None
        for du in np.linspace(-0.8 * c, 0.8 * c, 17):
            for dv in np.linspace(-0.1 * h if va == 2 else -0.8 * c, 0.1 * h if va == 2 else 0.8 * c, 17 if va != 2 else 7):
                oo = list(o)
                oo[ua] += du
                oo[va] += dv
                pr = patch_probe(scene, oo, d, (ua, va))
                if pr is None or abs(pr["position"][2]) < 2 * VOXEL:
                    continue  # missed, or met the ground
                cl, _ = clearance(scene, pr, VOXEL, sun)
                key = (min(cl, 8), -(du * du + dv * dv))
                if best is None or key > best[0]:
                    best = (key, pr)
        if best is None or best[0][0] < MIN_CLEARANCE:
            print("no clear probe for", name)
            continue
        pr = best[1]
        pr["name"] = name
        P.append(pr)
    return P


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check-only", action="store_true", help="check the stored probe files, write nothing")
    a = ap.parse_args()
    sun = np.array(sun_dir())
    comment = ("Probe points with their lit-side normal (written by scripts/outdoor_monument.py), chosen by "
               "scans: ground points by sun and sky visibility, statue points where axis rays meet it (a ray down: "
               "the horizontal face with the largest clearance). `sunlit`: the sun reaches the point (Mitsuba "
               "shadow ray); `clearance_voxels_256`: rings of up to that many voxels (6 / 256) around the probe "
               "stay on the same surface and in the same sun visibility (10 = checked no further).")
    probes = lambda scene: ground_probes(scene, sun) + statue_probes(scene, sun)  # noqa: E731
    write_and_check(STEM, toml, probes, sun, VOXEL, comment, a.check_only, width=34)


if __name__ == "__main__":
    main()
