"""Check mitsuba_scene.py's [sky] and [sun] translation against closed forms.

    python3 scripts/check_outdoor.py [--spp 262144]

A lone one-sided ground quad (reflectance rho) sees the whole upper hemisphere and
nothing else, so its radiosity is B = rho H with no interreflection:

  uniform sky L, sun E at elevation a:   H = pi L + E sin a
  gradient sky (zenith Z, horizon Hz):  H = pi Hz + (2 pi / 3) (Z - Hz)

(docs/scene-format.md; voxrad's B = E + rho H, method.md). Each case is measured with a
radiancemeter above the quad's centre (B = pi L) and compared with the formula, in
units of its own standard error (over --batches batches). The cases also fix the conventions:
a sun whose direction were not negated would light the quad's back (B = rho pi L
only), a gradient turned the wrong way would give pi Z - (2 pi / 3)(Z - Hz) instead.
One case has the zenith along +z and the ground in the xy plane (the envmap's turn).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba as mi  # noqa: E402

mi.set_variant("scalar_rgb")
import mitsuba_scene as ms  # noqa: E402

RHO = [0.5, 0.4, 0.3]


def toml_text(sky: str, sun: str, up_z: bool) -> str:
    if up_z:
        quad = "[[-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0]]"
        cam = "position = [0, -8, 4]\nlook_at = [0, 0, 0]\nup = [0, 0, 1]"
    else:
        quad = "[[-5, 0, -5], [-5, 0, 5], [5, 0, 5], [5, 0, -5]]"
        cam = "position = [0, 4, -8]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]"
    return f"""[[materials]]
name = "ground"
reflectance = {RHO}

[[objects]]
type = "quad"
material = "ground"
vertices = {quad}

[camera]
{cam}

{sky}
{sun}
"""


def measure(text: str, up: np.ndarray, spp: int, batches: int) -> tuple[np.ndarray, np.ndarray]:
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(text)
        path = f.name
    d, _ = ms.scene_dict(path, spp=4, width=4, height=4)
    d["meter"] = {"type": "radiancemeter", "origin": (1e-3 * up).tolist(), "direction": (-up).tolist(),
                  "film": {"type": "hdrfilm", "width": 1, "height": 1, "rfilter": {"type": "box"},
                           "pixel_format": "rgb"},
                  "sampler": {"type": "independent", "sample_count": spp}}
    scene = mi.load_dict(d)
    # The meter is the sensor at its origin (the camera is metres away).
    sens = scene.sensors()
    si = min(range(len(sens)), key=lambda j: np.linalg.norm(np.array(sens[j].world_transform().translation()) - 1e-3 * up))
    vals = np.array([np.pi * np.array(mi.render(scene, sensor=si, spp=spp, seed=s), float).reshape(-1)[:3]
                     for s in range(batches)])
    os.unlink(path)
    return vals.mean(0), vals.std(0, ddof=1) / np.sqrt(batches)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    # Small batches: Mitsuba's film sums a batch's samples in float32, and a sum of
    # 262 144 equal values (the sun alone, no noise) comes out 0.28 % high in green;
    # at 16 384 the error is 1e-4.
    ap.add_argument("--spp", type=int, default=16384, help="samples per batch")
    ap.add_argument("--batches", type=int, default=32)
    a = ap.parse_args()
    rho = np.array(RHO)
    elev = math.radians(40.0)
    # Towards the sun, at 40 degrees elevation, azimuth 210 degrees from +x in the ground plane.
    sun_y = [math.cos(elev) * math.cos(math.radians(210)), math.sin(elev), math.cos(elev) * math.sin(math.radians(210))]
    sun_z = [sun_y[0], sun_y[2], sun_y[1]]
    L = np.array([0.3, 0.5, 0.7])
    Z, Hz = np.array([0.2, 0.4, 0.9]), np.array([0.8, 0.7, 0.5])
    E, col = 3.0, np.array([1.0, 0.9, 0.7])
    fmt = lambda v: "[" + ", ".join("%.9g" % x for x in v) + "]"  # noqa: E731
    cases = [
        ("uniform sky (radiance)", f"[sky]\nradiance = {fmt(L)}", "", False, rho * np.pi * L),
        ("uniform sky (zenith == horizon)", f"[sky]\nzenith = {fmt(L)}\nhorizon = {fmt(L)}", "", False, rho * np.pi * L),
        ("sun alone", "", f"[sun]\ndirection = {fmt(sun_y)}\nirradiance = {E}\ncolour = {fmt(col)}", False,
         rho * E * col * math.sin(elev)),
        ("uniform sky + sun", f"[sky]\nradiance = {fmt(L)}", f"[sun]\ndirection = {fmt(sun_y)}\nirradiance = {E}",
         False, rho * (np.pi * L + E * math.sin(elev))),
        ("gradient sky, up +y", f"[sky]\nzenith = {fmt(Z)}\nhorizon = {fmt(Hz)}\nup = [0, 1, 0]", "", False,
         rho * (np.pi * Hz + 2 * np.pi / 3 * (Z - Hz))),
        ("gradient sky + sun, up +z", f"[sky]\nzenith = {fmt(Z)}\nhorizon = {fmt(Hz)}\nup = [0, 0, 1]",
         f"[sun]\ndirection = {fmt(sun_z)}\nirradiance = {E}", True,
         rho * (np.pi * Hz + 2 * np.pi / 3 * (Z - Hz) + E * math.sin(elev))),
    ]
    worst = 0.0
    for name, sky, sun, up_z, want in cases:
        up = np.array([0.0, 0.0, 1.0]) if up_z else np.array([0.0, 1.0, 0.0])
        got, se = measure(toml_text(sky, sun, up_z), up, a.spp, a.batches)
        rel = got / want - 1
        # In standard errors, with a floor of 1e-4 relative for the noiseless sun
        # (float32 sums, above).
        z = np.abs(got - want) / np.maximum(se, 1e-4 * want)
        worst = max(worst, float(z.max()))
        print(f"{name:34s} B = {np.round(got, 5).tolist()}  expected {np.round(want, 5).tolist()}  "
              f"rel {np.round(rel * 100, 3).tolist()} %  ({z.max():.1f} sigma)", flush=True)
    print(f"worst deviation {worst:.1f} standard errors: " + ("OK" if worst < 4 else "MISMATCH"))
    if worst >= 4:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
