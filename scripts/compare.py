"""Compare a voxrad solve and render with the Mitsuba references of reference.py.

    python3 scripts/compare.py scripts/scenes/cornell.probes.json \
        --voxrad target/release/voxrad --refs /work/refs/cornell \
        --results scripts/results/cornell --work /work/refs/cornell-vx --label current \
        -- --tolerance 1e-4

Everything after `--` is passed to both `voxrad solve` and `voxrad render` (e.g.
`--directions-scheme plain --resolution 192 --directions 8000 --tolerance 1e-4`).

Runs, one after the other (never concurrently, so that times are fair):
  1. `voxrad render SCENE --width W --height H --exr WORK/voxrad.exr FLAGS`: the
     solve + render wall time, measured around the process;
  2. `voxrad solve SCENE --npy WORK/npy --stats WORK/solve-stats.json --probes
     WORK/probe-points.json --probes-out WORK/probe-values.json FLAGS`: the radiosity
     per voxel side, and at each probe's point, for the probes;
  3. unless --no-mitsuba, Mitsuba at each --ladder spp, timed (scene load + render)
     in this process, right after voxrad, so both see the same machine load; with
     --no-mitsuba the ladder's stored renders and times (RESULTS-mitsuba-ladder.json)
     are used.

Probe rule: voxrad's B at a probe p with normal n is the unweighted mean of the B of
the voxel sides whose normal is within 25 degrees of n (dot > 0.9), whose centre is
within 1 voxel of the probe's plane ((c - p).n) and within --radius voxels (default 2)
of p along the plane. Relative error = voxrad / Mitsuba - 1, on the mean of the three
channels ("B") and per channel. "At point" is what `voxrad solve --probes` reads at p:
the smooth look's reconstruction there (interpolated voxels, and the small emitters'
direct light by shadow rays at p itself), the value an image shows at p.

Quantity: what the reference's probe JSON says it holds ("quantity", radiosity unless
reference.py ran with --irradiance); for irradiance, voxrad's irradiance.npy and the
probes' "irradiance" are compared instead of its radiosity (the sky-only scene, whose
reflectances are 0). --no-image compares the probes only (no render, no ladder).

Image error: relative RMSE = sqrt(mean over pixels (v - r)^2) / mean(r), on the
luminance Y = 0.2126 R + 0.7152 G + 0.0722 B, against the reference image; "all" is
every pixel, "no emitter" leaves out the pixels that see an emitter and a one-pixel rim
around them (common.emitter_mask; --mask-grow pixels, 3 by default, and also 1 in
"no em. rim 1"), where the few anti-aliasing samples per pixel of either program, and
voxrad's smooth look (which blends the lamp's voxels into the ceiling's over its
2-voxel interpolation tent, about 2 pixels at 256x256), dominate the error. The reference's own noise (its per-pixel standard
error) is also subtracted in quadrature ("-noise" columns).

Equal time: Mitsuba's error at voxrad's wall time, interpolated log-log between ladder
rows (extrapolated from the nearest two). Equal error: the Mitsuba wall time that
reaches voxrad's error, the same way. Writes RESULTS-voxrad-LABEL.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402


def run(cmd: list[str]) -> float:
    print("$ " + " ".join(cmd), flush=True)
    t = time.perf_counter()
    subprocess.run(cmd, check=True)
    return time.perf_counter() - t


def probe_value(pos, nrm, rad, p, n, voxel, radius):
    d = pos - p
    along = d @ n
    tang = np.linalg.norm(d - along[:, None] * n[None, :], axis=1)
    sel = (nrm @ n > 0.9) & (np.abs(along) <= 1.0 * voxel) & (tang <= radius * voxel)
    if not sel.any():
        return None, 0
    return rad[sel].mean(0), int(sel.sum())


def loglog(xs, ys, x):
    """Interpolate y(x) log-log through the points (sorted by x), extrapolating with
    the two nearest."""
    xs, ys = np.log(np.asarray(xs, float)), np.log(np.asarray(ys, float))
    o = np.argsort(xs)
    xs, ys = xs[o], ys[o]
    lx = np.log(x)
    i = int(np.clip(np.searchsorted(xs, lx) - 1, 0, len(xs) - 2))
    t = (lx - xs[i]) / (xs[i + 1] - xs[i])
    return float(np.exp(ys[i] + t * (ys[i + 1] - ys[i])))


def main() -> None:
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        k = argv.index("--")
        argv, extra = argv[:k], argv[k + 1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("probes")
    ap.add_argument("--voxrad", required=True, help="path to the voxrad binary")
    ap.add_argument("--refs", required=True, help="folder reference.py wrote the EXRs to")
    ap.add_argument("--results", required=True, help="prefix of reference.py's JSON results")
    ap.add_argument("--work", required=True, help="folder for voxrad's outputs (outside the repository)")
    ap.add_argument("--out-json", help="where to write the comparison (default RESULTS-voxrad-LABEL.json)")
    ap.add_argument("--label", default="run", help="name of this voxrad configuration in the output JSON")
    ap.add_argument("--radius", type=float, default=2.0, help="probe radius, in voxels")
    ap.add_argument("--mask-grow", type=int, default=3, help="pixels the emitter mask is grown by ('no emitter')")
    ap.add_argument("--ladder", default="4,16,64,256,1024", help="Mitsuba spp to time beside voxrad")
    ap.add_argument("--no-mitsuba", action="store_true", help="use the stored ladder instead of re-timing Mitsuba")
    ap.add_argument("--skip-voxrad", action="store_true", help="reuse WORK's outputs (times from WORK/times.json)")
    ap.add_argument("--no-image", action="store_true",
                    help="probes only: no voxrad render, no image comparison, no Mitsuba ladder (a reference "
                         "without an image, e.g. reference.py --skip-image)")
    a = ap.parse_args(argv)

    spec = common.load_probes(a.probes)
    toml = spec["scene"]
    with open(a.results + "-probes.json") as f:
        pj = json.load(f)
    probes = pj["probes"]
    # What the reference's probes hold (reference.py --irradiance: H, for a scene with
    # every reflectance 0); voxrad's matching quantity is read from its outputs.
    quantity = pj.get("quantity", "radiosity")
    if not a.no_image:
        ref = common.read_exr(os.path.join(a.refs, "reference.exr"))
        ref_se = common.read_exr(os.path.join(a.refs, "reference_stderr.exr"))
        ref_var = (ref_se @ common.LUM) ** 2
        H, W = ref.shape[:2]
    thr = common.emitter_luminance_threshold(toml)
    os.makedirs(a.work, exist_ok=True)
    exr = os.path.join(a.work, "voxrad.exr")
    times_path = os.path.join(a.work, "times.json")

    if not a.skip_voxrad:
        t_render = None
        if not a.no_image:
            t_render = run([a.voxrad, "render", toml, "--width", str(W), "--height", str(H), "--exr", exr,
                            "-o", os.path.join(a.work, "voxrad.png"), "--stats",
                            os.path.join(a.work, "render-stats.json"), "-q"] + extra)
        points = os.path.join(a.work, "probe-points.json")
        with open(points, "w") as f:
            json.dump([dict(name=pr["name"], point=pr["position"], normal=pr["normal"]) for pr in probes], f)
        t_solve = run([a.voxrad, "solve", toml, "--npy", os.path.join(a.work, "npy"), "-o",
                       os.path.join(a.work, "voxrad.ply"), "--stats", os.path.join(a.work, "solve-stats.json"),
                       "--probes", points, "--probes-out", os.path.join(a.work, "probe-values.json"),
                       "-q"] + extra)
        with open(times_path, "w") as f:
            json.dump({"render_wall_s": t_render, "solve_wall_s": t_solve, "flags": extra}, f)
    with open(times_path) as f:
        times = json.load(f)
    with open(os.path.join(a.work, "solve-stats.json")) as f:
        st = json.load(f)
    voxel = st["voxel_size"]
    npy = os.path.join(a.work, "npy")
    pos = np.load(f"{npy}/positions.npy").astype(np.float64)
    nrm = np.load(f"{npy}/normals.npy").astype(np.float64)
    rad = np.load(f"{npy}/{quantity}.npy").astype(np.float64)
    with open(os.path.join(a.work, "probe-values.json")) as f:
        at_point = {v["name"]: v[quantity] for v in json.load(f)}

    rtxt = "no render" if times.get("render_wall_s") is None else \
        f"render (solve + render) {times['render_wall_s']:.1f} s wall"
    print(f"\nvoxrad {' '.join(extra) or '(scene defaults)'}: {st['voxels']} voxels, {st['directions']} directions, "
          f"{st['bounces']} bounces, voxel {voxel:.4g}; {rtxt}, solve process {times['solve_wall_s']:.1f} s wall, "
          f"solve alone {st['seconds']['solve']:.1f} s; quantity compared: {quantity}")
    print(f"\nprobes (radius {a.radius} voxels):")
    print(f"{'probe':34s} {'Mitsuba B':>10s} {'+-':>7s} {'voxrad B':>10s} {'n':>4s} {'err B':>8s} {'err R':>8s} {'err G':>8s} {'err B(lue)':>10s} {'at point':>9s} {'err':>8s}")
    prow = []
    for pr in probes:
        p, n = np.array(pr["position"]), np.array(pr["normal"])
        mB = np.array(pr["B"])
        v, cnt = probe_value(pos, nrm, rad, p, n, voxel, a.radius)
        if v is None:
            print(f"{pr['name']:34s} no voxel side found")
            prow.append(dict(name=pr["name"], voxrad=None))
            continue
        e = v.mean() / mB.mean() - 1
        ec = v / mB - 1
        pt = at_point.get(pr["name"])
        pe = None if pt is None else float(np.mean(pt) / mB.mean() - 1)
        prow.append(dict(name=pr["name"], mitsuba_B=mB.tolist(), mitsuba_rel_stderr=pr["rel_stderr_mean"],
                         voxrad_B=v.tolist(), sides=cnt, rel_err_mean=float(e), rel_err_rgb=ec.tolist(),
                         point_B=pt, point_rel_err_mean=pe))
        ptxt = "     none" if pt is None else f"{np.mean(pt):9.4f} {pe * 100:+7.2f}%"
        print(f"{pr['name']:34s} {mB.mean():10.4f} {pr['rel_stderr_mean'] * 100:6.2f}% {v.mean():10.4f} {cnt:4d} "
              f"{e * 100:+7.2f}% {ec[0] * 100:+7.2f}% {ec[1] * 100:+7.2f}% {ec[2] * 100:+9.2f}% {ptxt}")
    emitters = {p["name"] for p in spec["probes"] if p.get("emitter")}
    errs = [abs(r["rel_err_mean"]) for r in prow if r.get("voxrad_B") is not None and r["name"] not in emitters]
    print(f"non-emitter probes: worst |err B| {max(errs) * 100:.2f} %, mean {np.mean(errs) * 100:.2f} %, "
          f"{sum(e <= 0.02 for e in errs)} of {len(errs)} within 2 %, {sum(e <= 0.03 for e in errs)} within 3 %")
    perrs = [abs(r["point_rel_err_mean"]) for r in prow
             if r.get("point_rel_err_mean") is not None and r["name"] not in emitters]
    if perrs:
        print(f"at the points (voxrad solve --probes): worst |err B| {max(perrs) * 100:.2f} %, "
              f"median {np.median(perrs) * 100:.2f} %, "
              f"mean {np.mean(perrs) * 100:.2f} %, {sum(e <= 0.02 for e in perrs)} of {len(perrs)} within 2 %, "
              f"{sum(e <= 0.03 for e in perrs)} within 3 %")
    summary = dict(quantity=quantity,
                   sides_worst=float(max(errs)), sides_median=float(np.median(errs)), sides_mean=float(np.mean(errs)),
                   point_worst=float(max(perrs)) if perrs else None,
                   point_median=float(np.median(perrs)) if perrs else None,
                   point_mean=float(np.mean(perrs)) if perrs else None)
    if a.no_image:
        out = dict(label=a.label, voxrad=a.voxrad, flags=extra, stats={k: st[k] for k in
                   ("voxels", "directions", "bounces", "resolution", "voxel_size", "seconds")},
                   times=times, probe_radius_voxels=a.radius, probes=prow, summary=summary)
        path = a.out_json or f"{a.results}-voxrad-{a.label}.json"
        with open(path, "w") as f:
            json.dump(out, f, indent=1)
        print(f"\nwrote {path}")
        return

    vx = common.read_exr(exr)
    ve = common.image_errors(vx, ref, thr, ref_var, a.mask_grow)

    # Mitsuba ladder: re-timed now, or the stored one.
    rows = []
    if not a.no_mitsuba:
        import mitsuba as mi

        mi.set_variant("scalar_rgb")
        import mitsuba_scene as ms

        for spp in [int(x) for x in a.ladder.split(",")]:
            t = time.perf_counter()
            d, _ = ms.scene_dict(toml, spp=spp, width=W, height=H, seed=2000 + spp)
            img = np.array(mi.render(mi.load_dict(d), spp=spp, seed=2000 + spp), dtype=np.float64)
            s = time.perf_counter() - t
            rows.append(dict(spp=spp, seconds=s, **common.image_errors(img, ref, thr, ref_var, a.mask_grow)))
    else:
        with open(a.results + "-mitsuba-ladder.json") as f:
            lad = json.load(f)
        for r in lad["rows"]:
            img = common.read_exr(os.path.join(a.refs, f"mitsuba_spp{r['spp']}.exr"))
            rows.append(dict(spp=r["spp"], seconds=r["seconds"], **common.image_errors(img, ref, thr, ref_var, a.mask_grow)))

    keys = [("rel_rmse_lum", "all"), ("rel_rmse_lum_minus_ref_noise", "all -noise"),
            ("rel_rmse_lum_no_emitter_rim1", "no em. rim 1"),
            ("rel_rmse_lum_no_emitter", "no emitter"), ("rel_rmse_lum_no_emitter_minus_ref_noise", "no em. -noise")]
    print(f"\nimage {W}x{H}, relative RMSE of the luminance vs the reference "
          f"({ve['masked_pixels']} pixels of emitter and a {a.mask_grow}-pixel rim left out in 'no emitter', "
          f"a 1-pixel rim in 'no em. rim 1'):")
    print(f"{'renderer':22s} {'wall s':>8s} " + " ".join(f"{h:>14s}" for _, h in keys))
    print(f"{'voxrad':22s} {times['render_wall_s']:8.2f} " + " ".join(f"{ve[k]:14.4f}" for k, _ in keys))
    for r in rows:
        print(f"{'Mitsuba ' + str(r['spp']) + ' spp':22s} {r['seconds']:8.2f} " + " ".join(f"{r[k]:14.4f}" for k, _ in keys))

    t_vx = times["render_wall_s"]
    cmp = {}
    print("\nequal time / equal error (log-log interpolation over the Mitsuba rows):")
    for k, h in keys:
        ts = [r["seconds"] for r in rows]
        es = [max(r[k], 1e-12) for r in rows]
        e_at_t = loglog(ts, es, t_vx)
        t_at_e = loglog(es, ts, max(ve[k], 1e-12))
        cmp[k] = dict(mitsuba_error_at_voxrad_time=e_at_t, mitsuba_time_at_voxrad_error=t_at_e)
        print(f"  {h:14s}: voxrad {ve[k]:.4f} in {t_vx:.1f} s; Mitsuba in {t_vx:.1f} s: {e_at_t:.4f}; "
              f"Mitsuba to reach {ve[k]:.4f}: {t_at_e:.1f} s")

    out = dict(label=a.label, voxrad=a.voxrad, flags=extra, stats={k: st[k] for k in
               ("voxels", "directions", "bounces", "resolution", "voxel_size", "seconds")},
               times=times, probe_radius_voxels=a.radius, probes=prow, summary=summary, image=ve,
               mitsuba_rows=rows, mitsuba_retimed=not a.no_mitsuba, equal=cmp)
    path = a.out_json or f"{a.results}-voxrad-{a.label}.json"
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
