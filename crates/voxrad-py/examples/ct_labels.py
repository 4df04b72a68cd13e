"""View factors between the labels of a CT-like segmentation.

    python ct_labels.py

A 64^3 label volume holds a sphere (label 1, "lesion") above a slab (label 2, "bone").
Making label 1 a black emitter of exitance 1 and everything else black, the irradiance
on a label-2 voxel side is the view factor from that side to label 1, so its mean over
label 2's sides facing up, weighted by their area, is the view factor from the slab's
top to the sphere.
"""

import math

import numpy as np

import voxrad


def phantom(n: int = 64) -> np.ndarray:
    x, y, z = np.indices((n, n, n)) + 0.5
    labels = np.zeros((n, n, n), dtype=np.uint8)
    labels[(x - n / 2) ** 2 + (y - n / 2) ** 2 + (z - 0.7 * n) ** 2 < (0.15 * n) ** 2] = 1
    labels[:, :, 4:8] = 2
    return labels


def main() -> None:
    labels = phantom()
    scene = voxrad.Scene.from_labels(
        labels,
        {1: voxrad.Material("lesion", 0.0, emission=1.0), 2: voxrad.Material("bone", 0.0)},
        voxel_size=0.5,  # millimetres
    )
    solution = scene.solve(directions=2000, bounces=1)
    bone = solution.material == 1  # the index of the second material
    top = bone & (solution.normals[:, 2] > 0.99)
    # Area-weighted, as a view factor is: the power label 1 sends to the slab's top
    # over the top's area (here every such side carries a whole voxel face).
    a = solution.area[top]
    f = float((a * solution.irradiance[top, 0]).sum() / a.sum())
    # A sphere of radius r seen from a plane element at distance h below its centre,
    # directly under it: F = (r/h)^2. Averaged over the whole (finite) slab top it is less.
    # In millimetres: the sphere's centre is 22.4 up, the side centres 3.75 (half a
    # voxel inside the slab, whose top is at 4).
    r, h = 0.15 * 32, 0.7 * 32 - 3.75
    under = top & (np.linalg.norm(solution.positions[:, :2] - 16.0, axis=1) < 1.0)
    f_under = float(solution.irradiance[under, 0].mean())
    print(f"view factor slab top -> sphere: {f:.4f} (mean over {top.sum()} sides)")
    print(f"directly under the sphere: {f_under:.4f}, analytic (r/h)^2 = {(r / h) ** 2:.4f}")
    assert 0 < f < f_under
    # Within 15%: the sphere is a staircase of voxels, under 10 in radius.
    assert math.isclose(f_under, (r / h) ** 2, rel_tol=0.15)


if __name__ == "__main__":
    main()
