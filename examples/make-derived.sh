#!/usr/bin/env bash
# Writes the inputs that spot-ply.toml, spot-glb.toml and phantom-volume.toml read into
# examples/derived/ (or the folder given): Spot baked by voxrad itself as PLY and GLB,
# and a labelled phantom volume as .npy (python3, standard library only).
#   examples/make-derived.sh [OUT_DIR]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$here/derived}"
voxrad="${VOXRAD:-$here/../target/release/voxrad}"
mkdir -p "$out"
quick=(--resolution "${RESOLUTION:-96}" --directions "${DIRECTIONS:-1000}" --bounces 3 -q)
"$voxrad" solve "$here/spot.toml" "${quick[@]}" -o "$out/spot-voxels.ply" --baked-mesh "$out/spot.ply"
"$voxrad" solve "$here/spot.toml" "${quick[@]}" -o "$out/spot-voxels.glb" --baked-mesh "$out/spot.glb"
python3 - "$out/phantom.npy" <<'PY'
import struct, sys
n = 96
def label(x, y, z):
    # Thick walls, floor and ceiling; open towards -z, where the camera is.
    if x < 4 or x >= n - 4 or y < 4 or y >= n - 4 or z >= n - 4:
        return 4 if (y >= n - 4 and 36 <= x < 60 and 36 <= z < 60) else 1
    r2 = (x - 48) ** 2 + (y - 34) ** 2 + (z - 52) ** 2
    if r2 < 12 ** 2:
        return 3
    if r2 < 22 ** 2:
        return 2
    return 0
# The reader indexes the array [x, y, z]: in C order z varies fastest.
data = bytes(label(x, y, z) for x in range(n) for y in range(n) for z in range(n))
header = "{'descr': '|u1', 'fortran_order': False, 'shape': (%d, %d, %d), }" % (n, n, n)
header += " " * (63 - (10 + len(header)) % 64) + "\n"
with open(sys.argv[1], "wb") as f:
    f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + data)
PY
