"""Mitsuba 3 references for a voxrad scene: a high-spp image, probe radiosities and
an error-vs-time ladder of lower-spp renders.

    python3 scripts/reference.py scripts/scenes/cornell.probes.json \
        --out /work/refs/cornell --results scripts/results/cornell \
        --width 256 --height 256 --spp 4096 --passes 8 \
        --probe-spp 65536 --probe-target 0.002 --probe-max-batches 24 \
        --ladder 4,16,64,256,1024

Writes
  OUT/reference.exr            linear RGB radiance, mean of --passes renders (seeds 0..)
  OUT/reference_stderr.exr     per-pixel standard error of that mean (std of passes / sqrt)
  OUT/mitsuba_sppN.exr         one render per ladder spp (seed 1000 + N)
  RESULTS-probes.json          probe points, normals, B = pi L and its standard error
  RESULTS-reference.json       the reference's settings, time and own noise
  RESULTS-mitsuba-ladder.json  spp, wall seconds (load + render) and relative RMSE vs the reference
Each part can be skipped (--skip-image, --skip-probes, --skip-ladder); the ladder needs
the reference image.

Integrator: `path`, max_depth -1 (unbounded, Russian roulette from depth 5): the
converged solution. --max-depth k+1 gives the k-bounce solution voxrad computes from
B(0) = E with --bounces k.

Probes: a `radiancemeter` at p + d n looking along -n (d = 1e-3 of the scene's
bounding-box diagonal), so it sees the surface at p; B = pi L for a diffuse surface
(emission included). Batches of --probe-spp samples with distinct seeds are run until the
standard error of the mean over batches, relative to the mean (channel average), is
below --probe-target, or --probe-max-batches.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba as mi  # noqa: E402

mi.set_variant("scalar_rgb")
import common  # noqa: E402
import mitsuba_scene as ms  # noqa: E402


def write_exr(path: str, a: np.ndarray) -> None:
    # Bitmap.write is synchronous (mi.util.write_bitmap's async write can hang at exit).
    mi.Bitmap(np.ascontiguousarray(a, dtype=np.float32)).write(path)


def render_image(toml: str, w: int, h: int, spp: int, seed: int, max_depth: int,
                 irradiance: bool = False) -> tuple[np.ndarray, float]:
    t = time.perf_counter()
    d, _ = ms.scene_dict(toml, spp=spp, width=w, height=h, max_depth=max_depth, seed=seed, irradiance=irradiance)
    scene = mi.load_dict(d)
    img = np.array(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)
    return img, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("probes", help="probe file (scripts/scenes/*.probes.json), naming the scene TOML")
    ap.add_argument("--out", required=True, help="folder for the EXR files (outside the repository)")
    ap.add_argument("--results", required=True, help="prefix of the JSON results, e.g. scripts/results/cornell")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--spp", type=int, default=4096, help="reference samples per pixel, in all")
    ap.add_argument("--passes", type=int, default=8, help="independent passes the reference spp is split into")
    ap.add_argument("--max-depth", type=int, default=-1)
    ap.add_argument("--irradiance", action="store_true",
                    help="probes and image hold the irradiance H, not B: for a scene whose reflectances are all 0 "
                         "(mitsuba_scene.scene_dict's irradiance mode); the JSON says quantity = irradiance")
    ap.add_argument("--probe-spp", type=int, default=65536, help="samples per probe batch")
    ap.add_argument("--probe-target", type=float, default=0.002, help="relative standard error to reach")
    ap.add_argument("--probe-min-batches", type=int, default=8)
    ap.add_argument("--probe-max-batches", type=int, default=32)
    ap.add_argument("--ladder", default="4,16,64,256,1024", help="spp of the error-vs-time renders")
    ap.add_argument("--voxrad-normals", action="store_true",
                    help="shade meshes with voxrad's corner normals (area-weighted, 40-degree crease) "
                         "instead of Mitsuba's own vertex normals")
    ap.add_argument("--skip-image", action="store_true")
    ap.add_argument("--skip-probes", action="store_true")
    ap.add_argument("--skip-ladder", action="store_true")
    a = ap.parse_args()

    ms.VOXRAD_NORMALS = a.voxrad_normals
    spec = common.load_probes(a.probes)
    toml = spec["scene"]
    os.makedirs(a.out, exist_ok=True)
    os.makedirs(os.path.dirname(os.path.abspath(a.results)), exist_ok=True)
    base = {
        "scene": os.path.relpath(toml, os.path.dirname(os.path.abspath(a.results))),
        "mitsuba": mi.__version__,
        "variant": mi.variant(),
        "integrator": {"type": "path", "max_depth": 2 if a.irradiance else a.max_depth},
        # radiosity: B = pi L of a radiancemeter; irradiance: the same meter on the scene
        # with reflectance 1 everywhere and one reflection (scene_dict's irradiance mode).
        "quantity": "irradiance" if a.irradiance else "radiosity",
        "mesh_normals": "voxrad" if a.voxrad_normals else "mitsuba",
    }

    ref_path = os.path.join(a.out, "reference.exr")
    var_path = os.path.join(a.out, "reference_stderr.exr")
    if not a.skip_image:
        per = a.spp // a.passes
        imgs, secs = [], 0.0
        for k in range(a.passes):
            img, s = render_image(toml, a.width, a.height, per, k, a.max_depth, a.irradiance)
            imgs.append(img)
            secs += s
            print(f"reference pass {k + 1}/{a.passes}: {per} spp, {s:.1f} s", flush=True)
        stack = np.stack(imgs)
        ref = stack.mean(0)
        se = stack.std(0, ddof=1) / np.sqrt(a.passes)
        write_exr(ref_path, ref)
        write_exr(var_path, se)
        yr = ref @ common.LUM
        yse = (stack @ common.LUM).std(0, ddof=1) / np.sqrt(a.passes)
        info = dict(base, width=a.width, height=a.height, spp=per * a.passes, passes=a.passes,
                    seconds=secs, exr=ref_path,
                    own_rel_rmse_noise_lum=float(np.sqrt(np.mean(yse ** 2)) / np.mean(yr)),
                    mean_rgb=ref.mean((0, 1)).tolist())
        with open(a.results + "-reference.json", "w") as f:
            json.dump(info, f, indent=1)
        print(f"reference: {a.width}x{a.height}, {per * a.passes} spp, {secs:.0f} s; "
              f"own noise (rel. RMSE of the mean, luminance) {info['own_rel_rmse_noise_lum']:.2e}", flush=True)

    if not a.skip_probes:
        doc = ms.load_toml(toml)
        pts = []
        for pr in spec["probes"]:
            p, n = common.probe_geometry(toml, pr)
            pts.append((pr, p, n))
        # Offset from the bounding box of all probe points and TOML vertices.
        allv = [v for o in doc["objects"] if "vertices" in o for v in o["vertices"]] + [p.tolist() for _, p, _ in pts]
        allv = np.array(allv, float)
        offset = 1e-3 * float(np.linalg.norm(allv.max(0) - allv.min(0)))
        d, _ = ms.scene_dict(toml, spp=16, width=8, height=8, max_depth=a.max_depth, irradiance=a.irradiance)
        sensors = []
        for i, (pr, p, n) in enumerate(pts):
            d[f"probe_{i}"] = {
                "type": "radiancemeter",
                "origin": (p + offset * n).tolist(),
                "direction": (-n).tolist(),
                "film": {"type": "hdrfilm", "width": 1, "height": 1, "rfilter": {"type": "box"},
                         "pixel_format": "rgb"},
                "sampler": {"type": "independent", "sample_count": a.probe_spp},
            }
        t0 = time.perf_counter()
        scene = mi.load_dict(d)
        sensors = scene.sensors()
        # sensors()[0] is the camera; the probes follow in the dict's order? Match by origin.
        probe_sensor = []
        for pr, p, n in pts:
            want = p + offset * n
            best = min(range(len(sensors)), key=lambda j: np.linalg.norm(
                np.array(sensors[j].world_transform().translation()) - want))
            probe_sensor.append(best)
        results = []
        for i, ((pr, p, n), si) in enumerate(zip(pts, probe_sensor)):
            t = time.perf_counter()
            vals = []
            while True:
                seed = 10_000 * (i + 1) + len(vals)
                L = np.array(mi.render(scene, sensor=si, spp=a.probe_spp, seed=seed), dtype=np.float64).reshape(-1)[:3]
                vals.append(np.pi * L)
                if len(vals) >= a.probe_min_batches:
                    v = np.array(vals)
                    rel = v.mean(1).std(ddof=1) / np.sqrt(len(v)) / v.mean(1).mean()
                    if rel < a.probe_target or len(vals) >= a.probe_max_batches:
                        break
            v = np.array(vals)
            B = v.mean(0)
            se = v.std(0, ddof=1) / np.sqrt(len(v))
            rel = float(v.mean(1).std(ddof=1) / np.sqrt(len(v)) / v.mean(1).mean())
            r = dict(name=pr["name"], spec={k: pr[k] for k in pr if k != "name"},
                     position=p.tolist(), normal=n.tolist(), B=B.tolist(), B_stderr=se.tolist(),
                     B_mean=float(B.mean()), rel_stderr_mean=rel,
                     rel_stderr_rgb=(se / np.maximum(B, 1e-30)).tolist(),
                     spp=a.probe_spp * len(vals), seconds=time.perf_counter() - t)
            results.append(r)
            print(f"probe {pr['name']:32s} B = {B.round(4).tolist()} +- {rel * 100:.2f} %  "
                  f"({r['spp']} spp, {r['seconds']:.1f} s)", flush=True)
        out = dict(base, offset=offset, probe_rule="radiancemeter at position + offset * normal looking along -normal; B = pi L; "
                   "stderr = std over batches / sqrt(batches)", seconds=time.perf_counter() - t0, probes=results)
        with open(a.results + "-probes.json", "w") as f:
            json.dump(out, f, indent=1)

    if not a.skip_ladder:
        ref = common.read_exr(ref_path)
        se = common.read_exr(var_path)
        ref_var = (se @ common.LUM) ** 2  # approximate: channels' errors taken as fully correlated
        thr = common.emitter_luminance_threshold(toml)
        rows = []
        for spp in [int(x) for x in a.ladder.split(",")]:
            img, s = render_image(toml, ref.shape[1], ref.shape[0], spp, 1000 + spp, a.max_depth, a.irradiance)
            write_exr(os.path.join(a.out, f"mitsuba_spp{spp}.exr"), img)
            e = common.image_errors(img, ref, thr, ref_var)
            rows.append(dict(spp=spp, seconds=s, **e))
            print(f"mitsuba {spp:5d} spp {s:7.2f} s  rel RMSE lum {e['rel_rmse_lum']:.4f}  "
                  f"(no emitter {e['rel_rmse_lum_no_emitter']:.4f})", flush=True)
        with open(a.results + "-mitsuba-ladder.json", "w") as f:
            json.dump(dict(base, width=ref.shape[1], height=ref.shape[0], reference=ref_path,
                           emitter_mask_threshold=thr, rows=rows), f, indent=1)


if __name__ == "__main__":
    main()
