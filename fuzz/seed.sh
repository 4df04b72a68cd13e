#!/usr/bin/env bash
# Seed each fuzz target's corpus from the real models in ../shared/data (not copied into
# the repository: the corpus folder is ignored) and from the project's own scene files.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
data="$here/../../shared/data"
corpus="$here/corpus"
mkdir -p "$corpus"/{scene,obj,ply,gltf,vox,volume}
cp "$here"/../crates/voxrad/scenes/*.toml "$corpus/scene/" 2>/dev/null || true
cp "$here"/../examples/*.toml "$corpus/scene/" 2>/dev/null || true
if [ -d "$data" ]; then
    cp "$data"/vox/*.vox "$corpus/vox/"
    cp "$data"/cornell-box/*.obj "$data"/cornell-box/*.mtl "$corpus/obj/"
    # The big meshes make slow seeds: their first 64 KiB keep the syntax.
    for m in "$data"/meshes/*.obj; do head -c 65536 "$m" > "$corpus/obj/$(basename "$m")"; done
else
    echo "seed.sh: $data is absent; seeding from the project's files only" >&2
fi
# PLY and glTF seeds: voxrad's own exports of the built-in Cornell box.
voxrad="$here/../target/release/voxrad"
if [ -x "$voxrad" ]; then
    tmp="$(mktemp -d)"
    "$voxrad" solve cornell --resolution 12 --directions 50 --bounces 1 -q -o "$tmp/v.glb" \
        --baked-mesh "$tmp/mesh.ply"
    "$voxrad" solve cornell --resolution 12 --directions 50 --bounces 1 -q -o "$tmp/v.gltf" \
        --baked-mesh "$tmp/mesh.glb"
    cp "$tmp"/*.glb "$tmp"/*.gltf "$corpus/gltf/"
    cp "$tmp"/*.ply "$corpus/ply/"
    rm -r "$tmp"
else
    echo "seed.sh: build voxrad (cargo build --release) to seed the PLY and glTF corpora" >&2
fi
# Volume seeds: a small .npy of each element type, and raw bytes.
python3 - "$corpus/volume" <<'PY'
import struct, sys
out = sys.argv[1]
def npy(name, descr, shape, data):
    header = "{'descr': '%s', 'fortran_order': False, 'shape': %s, }" % (descr, shape)
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    with open(f"{out}/{name}", "wb") as f:
        f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + data)
npy("u8.npy", "|u1", "(4, 3, 2)", bytes(i % 3 for i in range(24)))
npy("u16.npy", "<u2", "(2, 2, 2)", struct.pack("<8H", *range(8)))
npy("u16be.npy", ">u2", "(2, 2, 2)", struct.pack(">8H", *range(8)))
with open(f"{out}/raw.bin", "wb") as f:
    f.write(bytes([1, 1, 1, 0]) + bytes(i % 2 for i in range(8)))
PY
