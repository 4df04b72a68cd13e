"""Convergence of the plates' form factor with the number of directions.

    python convergence.py [PLOT.png]

Two directly opposed black unit squares one apart, the lower emitting 1: the receiver's
mean irradiance is the form factor, 0.19982 exactly (Howell, C-11). The error falls as
the sphere of directions gets finer, down to what the voxels resolve.
"""

import math
import pathlib
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import voxrad


def exact(x: float = 1.0, y: float = 1.0) -> float:
    a, b = 1 + x * x, 1 + y * y
    return (2 / (math.pi * x * y)) * (
        math.log(math.sqrt(a * b / (1 + x * x + y * y)))
        + x * math.sqrt(b) * math.atan(x / math.sqrt(b))
        + y * math.sqrt(a) * math.atan(y / math.sqrt(a))
        - x * math.atan(x)
        - y * math.atan(y)
    )


def main(plot: pathlib.Path) -> None:
    scene = voxrad.load("plates")
    f = exact()
    rows: list[tuple[int, float]] = []
    for requested in [10, 30, 100, 200, 500, 1200, 2000, 3500]:
        s = scene.solve(resolution=48, directions=requested, bounces=1)
        if rows and s.directions == rows[-1][0]:
            continue  # the same sphere of directions as the last
        got = float(s.irradiance[s.material == 1, 0].mean())
        rows.append((s.directions, abs(got - f) / f))
        print(f"{s.directions:5d} directions: F = {got:.5f}, error {rows[-1][1]:.2%}")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.loglog([d for d, _ in rows], [e for _, e in rows], "o-")
    ax.set_xlabel("directions")
    ax.set_ylabel("relative error of the form factor")
    ax.set_title("plates: receiver irradiance vs F = 0.19982 (48 voxels)")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(plot, dpi=100)
    assert rows[-1][1] < 0.03 and rows[-1][1] < rows[0][1]


if __name__ == "__main__":
    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(tempfile.mkdtemp()) / "convergence.png"
    main(out)
