"""Bake a MagicaVoxel model under a sky and a sun, and plot its irradiance histogram.

    python bake_vox.py [OUT_DIR]

Writes OUT_DIR/tower.vox (the model: a stepped tower on a slab, made here so that the
example needs no download), OUT_DIR/tower-baked.vox (its voxels coloured by the light
they reflect), OUT_DIR/tower.png and OUT_DIR/tower-histogram.png.
"""

import pathlib
import struct
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")  # files only, no window
import matplotlib.pyplot as plt
import numpy as np

import voxrad


def write_vox(path: pathlib.Path, colours: np.ndarray, palette: list[tuple[int, int, int]]) -> None:
    """A MagicaVoxel file of one model: `colours` (x, y, z) of palette indices, 0 empty."""

    def chunk(tag: bytes, content: bytes, children: bytes = b"") -> bytes:
        return tag + struct.pack("<ii", len(content), len(children)) + content + children

    xyz = np.argwhere(colours > 0)
    voxels = b"".join(struct.pack("<4B", x, y, z, colours[x, y, z]) for x, y, z in xyz)
    rgba = b"".join(struct.pack("<4B", r, g, b, 255) for r, g, b in palette)
    rgba += b"\0\0\0\xff" * (256 - len(palette))
    body = (
        chunk(b"SIZE", struct.pack("<3i", *colours.shape))
        + chunk(b"XYZI", struct.pack("<i", len(xyz)) + voxels)
        + chunk(b"RGBA", rgba)
    )
    path.write_bytes(b"VOX " + struct.pack("<i", 150) + chunk(b"MAIN", b"", body))


def tower() -> np.ndarray:
    """A 24 x 24 slab (colour 1) with a stepped tower (colour 2) on it; z is up."""
    m = np.zeros((24, 24, 16), dtype=np.uint8)
    m[:, :, 0] = 1
    for step, half in enumerate([6, 4, 2]):
        m[12 - half : 12 + half, 12 - half : 12 + half, 1 + 5 * step : 6 + 5 * step] = 2
    return m


def main(out: pathlib.Path) -> None:
    write_vox(out / "tower.vox", tower(), [(200, 200, 190), (180, 90, 60)])
    scene = voxrad.Scene.from_toml(
        """
[[objects]]
type = "vox"
path = "tower.vox"
voxel_size = 0.5
""",
        path=out / "scene.toml",  # relative paths are read from its folder
    )
    scene.sky = voxrad.Sky(zenith=[0.3, 0.45, 0.9], horizon=[0.8, 0.85, 0.9], up=[0, 0, 1])
    scene.sun = voxrad.Sun(direction=[1, 0.6, 1.5], irradiance=[900, 850, 760])
    scene.camera = voxrad.Camera([28, -16, 22], [6, 6, 3], up=[0, 0, 1], fov=35, width=320, height=240)
    solution = scene.solve(directions=400, bounces=4)
    solution.save(out / "tower-baked.vox")
    solution.save(out / "tower.png", tone_map="aces", exposure=-7)

    # Luminance of the irradiance per voxel side: sunlit tops and walls, shaded rest.
    h = solution.irradiance @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.hist(h, bins=60, color="tab:orange")
    ax.set_xlabel("irradiance (W/m²)")
    ax.set_ylabel("voxel sides")
    ax.set_title(f"{len(solution)} voxel sides of tower.vox")
    fig.tight_layout()
    fig.savefig(out / "tower-histogram.png", dpi=100)
    lit = int((h > 500).sum())
    print(f"{len(solution)} sides, {lit} in the sun, median {np.median(h):.0f} W/m²")
    assert 0 < lit < len(solution), "some sides face the sun and some do not"


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(tempfile.mkdtemp()))
