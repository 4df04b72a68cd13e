#!/usr/bin/env python3
"""Writes the scenes of docs/performance.md's light-group measurement into a folder:
g1.toml, g2.toml, g4.toml and g8.toml, a closed room with eight small lamps, of which
G - 1 are declared as light groups and the rest fall to the built-in `emitters` group,
so that `voxrad solve gG.toml --light-groups` carries G groups.

    scripts/light-group-scenes.py OUT_DIR
"""
import os
import sys

WALLS = [
    [[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]],
    [[0, 1, 0], [0, 1, 1], [1, 1, 1], [1, 1, 0]],
    [[0, 0, 0], [0, 0, 1], [0, 1, 1], [0, 1, 0]],
    [[1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]],
    [[0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]],
    [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
]


def scene(declared):
    s = '[voxels]\nresolution = 96\n\n[solver]\ndirections = 2000\nbounces = 4\n\n'
    s += '[[materials]]\nname = "white"\nreflectance = [0.7, 0.7, 0.7]\n'
    for i in range(8):
        s += f'\n[[materials]]\nname = "lamp{i}"\nreflectance = [0.3, 0.3, 0.3]\n'
        s += f'emission = [{2 + i}.0, 3.0, {9 - i}.0]\n'
    for i in range(declared):
        s += f'\n[[lights]]\nname = "g{i}"\nmaterials = ["lamp{i}"]\n'
    for q in WALLS:
        s += f'\n[[objects]]\ntype = "quad"\nmaterial = "white"\nvertices = {q}\n'
    for i in range(8):
        x = 0.06 + 0.11 * i
        s += f'\n[[objects]]\ntype = "box"\nmin = [{x:.2f}, 0.0, 0.4]\n'
        s += f'max = [{x + 0.06:.2f}, 0.{1 + i % 3}, 0.5]\nmaterial = "lamp{i}"\n'
    return s


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    for g in (1, 2, 4, 8):
        with open(os.path.join(out, f"g{g}.toml"), "w") as f:
            f.write(scene(g - 1))


if __name__ == "__main__":
    main()
