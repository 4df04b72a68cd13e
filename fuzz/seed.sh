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
