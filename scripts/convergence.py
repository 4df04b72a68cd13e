"""Convergence of voxrad's form factor between two parallel opposed unit squares one
unit apart (the built-in scene `plates`) against the analytic value (Howell C-11,
F = 0.19982), (a) against voxel resolution at fixed directions, (b) against the
direction count at fixed resolution.

    python3 scripts/convergence.py --voxrad target/release/voxrad --out /work/refs/convergence.png \
        --json scripts/results/convergence-current.json -- --threads 2

Everything after `--` goes to every `voxrad solve` (e.g. `--directions-scheme plain`).

F is measured as in docs/validation.md "Form factors": the receiver's area-weighted mean
irradiance for an emitter of exitance 1, one bounce. Both squares are black, so the only
light absorbed anywhere is what the receiver gathers from the emitter, and the run's
`--stats` gives it directly: F = power.absorbed / power.emitted (emitted = 1 x area, the
receiver's area equals the emitter's). Relative error = F / F_exact - 1.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402


def parallel_squares(a: float = 1.0, b: float = 1.0, c: float = 1.0) -> float:
    """Howell C-11: directly opposed parallel rectangles a x b at distance c."""
    x, y = a / c, b / c
    t = math.log(math.sqrt((1 + x * x) * (1 + y * y) / (1 + x * x + y * y)))
    t += x * math.sqrt(1 + y * y) * math.atan(x / math.sqrt(1 + y * y))
    t += y * math.sqrt(1 + x * x) * math.atan(y / math.sqrt(1 + x * x))
    t -= x * math.atan(x) + y * math.atan(y)
    return 2 * t / (math.pi * x * y)


def measure(voxrad: str, res: int, dirs: int, extra: list[str], tmp: str) -> dict:
    stats = os.path.join(tmp, "stats.json")
    cmd = [voxrad, "solve", "plates", "--resolution", str(res), "--directions", str(dirs), "--bounces", "1",
           "--stats", stats, "-o", os.path.join(tmp, "plates.ply"), "-q"] + extra
    t = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall = time.perf_counter() - t
    with open(stats) as f:
        st = json.load(f)
    p = st["power"]
    return dict(resolution=res, directions_asked=dirs, directions=st["directions"], voxels=st["voxels"],
                F=p["absorbed"][0] / p["emitted"][0], wall_s=wall)


def main() -> None:
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        k = argv.index("--")
        argv, extra = argv[:k], argv[k + 1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--voxrad", required=True, help="path to the voxrad binary")
    ap.add_argument("--out", required=True, help="PNG to write")
    ap.add_argument("--json", help="also write the measurements here")
    ap.add_argument("--resolutions", default="8,12,16,24,32,48,64,96,128,192,256")
    ap.add_argument("--fixed-directions", type=int, default=4000)
    ap.add_argument("--directions", default="100,250,500,1000,2000,4000,8000,16000,32000")
    ap.add_argument("--fixed-resolution", type=int, default=64)
    ap.add_argument("--label", default="", help="title suffix (e.g. the voxrad flags)")
    a = ap.parse_args(argv)

    exact = parallel_squares()
    tmp = tempfile.mkdtemp(prefix="voxrad-conv-")
    by_res, by_dir = [], []
    for r in [int(x) for x in a.resolutions.split(",")]:
        m = measure(a.voxrad, r, a.fixed_directions, extra, tmp)
        m["rel_err"] = m["F"] / exact - 1
        by_res.append(m)
        print(f"resolution {r:4d}, {m['directions']:6d} directions: F = {m['F']:.5f} ({m['rel_err'] * 100:+.2f} %), {m['wall_s']:.1f} s", flush=True)
    for d in [int(x) for x in a.directions.split(",")]:
        m = measure(a.voxrad, a.fixed_resolution, d, extra, tmp)
        m["rel_err"] = m["F"] / exact - 1
        by_dir.append(m)
        print(f"resolution {a.fixed_resolution:4d}, {m['directions']:6d} directions: F = {m['F']:.5f} ({m['rel_err'] * 100:+.2f} %), {m['wall_s']:.1f} s", flush=True)

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for axis, rows, key, xlabel, fixed in (
        (ax[0], by_res, "resolution", "voxels along the side of the scene (resolution)",
         f"{by_res[0]['directions']} directions"),
        (ax[1], by_dir, "directions", "sphere directions", f"resolution {a.fixed_resolution}"),
    ):
        xs = [m[key] for m in rows]
        es = [abs(m["rel_err"]) * 100 for m in rows]
        axis.loglog(xs, es, "-", color="0.6", lw=1)
        pos = [(x, e) for x, e, m in zip(xs, es, rows) if m["rel_err"] >= 0]
        neg = [(x, e) for x, e, m in zip(xs, es, rows) if m["rel_err"] < 0]
        if pos:
            axis.loglog(*zip(*pos), "o", color="tab:red", label="F above exact")
        if neg:
            axis.loglog(*zip(*neg), "s", color="tab:blue", label="F below exact")
        axis.set_xlabel(xlabel)
        axis.set_ylabel("|F / F_exact - 1|  (%)")
        axis.set_title(f"parallel unit squares, {fixed}")
        axis.yaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        axis.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        axis.grid(True, which="both", alpha=0.3)
        axis.legend()
    fig.suptitle(f"voxrad form factor vs Howell C-11 (F = {exact:.5f}) {a.label}".strip())
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(exact=exact, flags=extra, voxrad=a.voxrad, by_resolution=by_res, by_directions=by_dir), f, indent=1)
        print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
