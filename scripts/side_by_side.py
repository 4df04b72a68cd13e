"""Two linear EXR renders of one camera side by side in one sRGB PNG, same exposure.

    python3 scripts/side_by_side.py LEFT.exr RIGHT.exr OUT.png [--scale 3] [--exposure 1]

For docs/validation.md's outdoor picture: Mitsuba's reference on the left, voxrad's
render on the right. Exposure multiplies both; pixels are repeated `--scale` times so
that shadow edges stay visible.
"""

import argparse

import numpy as np
from PIL import Image

from common import read_exr


def srgb(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear, 0.0, 1.0)
    c = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return (c * 255 + 0.5).astype(np.uint8)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("left")
    ap.add_argument("right")
    ap.add_argument("out")
    ap.add_argument("--scale", type=int, default=3)
    ap.add_argument("--exposure", type=float, default=1.0)
    args = ap.parse_args()
    left, right = read_exr(args.left)[..., :3], read_exr(args.right)[..., :3]
    if left.shape != right.shape:
        raise SystemExit(f"the images differ in size: {left.shape} and {right.shape}")
    gap = np.ones((left.shape[0], 4, 3))
    both = np.concatenate([left * args.exposure, gap, right * args.exposure], axis=1)
    both = np.repeat(np.repeat(both, args.scale, axis=0), args.scale, axis=1)
    Image.fromarray(srgb(both)).save(args.out)


if __name__ == "__main__":
    main()
