#!/usr/bin/env bash
# Checks that two voxrad binaries give byte-identical results: the PLY of every built-in
# scene and every example (at a small resolution), every export format of the Cornell
# box, the Cornell probe values, and rendered PNGs of both looks and the false colour.
#
#   scripts/same-results.sh BEFORE_BINARY AFTER_BINARY [WORK_DIR]
#
# Build the earlier binary from a worktree, for example
#   git worktree add ../before 137107d && (cd ../before && cargo build --release -p voxrad-cli)
#   scripts/same-results.sh ../before/target/release/voxrad target/release/voxrad
# Examples whose inputs are missing (../shared/data, or examples/derived/ before
# examples/make-derived.sh) are skipped, and said so; so are the examples named in SKIP
# (space-separated stems, e.g. SKIP=lamps for one the earlier binary cannot read). Exits 1 on the first difference.
set -euo pipefail
before="$(realpath "$1")"
after="$(realpath "$2")"
root="$(cd "$(dirname "$0")/.." && pwd)"
work="${3:-$(mktemp -d)}"
mkdir -p "$work/before" "$work/after"
small=(--resolution 40 --directions 300 --bounces 3 -q)

# run NAME ARGS...: runs both binaries with ARGS, writing into their own folders; every
# `@` in ARGS is replaced by that folder.
run() {
    local name="$1"
    shift
    for side in before after; do
        local bin="$before"
        [ "$side" = after ] && bin="$after"
        local args=("${@//@/$work/$side}")
        (cd "$root" && "$bin" "${args[@]}") || {
            echo "FAIL: $name: $side exited $?" >&2
            exit 1
        }
    done
}

scenes=(cornell furnace plates)
for example in "$root"/examples/*.toml; do
    # Examples read ../shared/data or examples/derived: skip those that are absent.
    if [[ " ${SKIP:-} " == *" $(basename "$example" .toml) "* ]]; then
        echo "skip $(basename "$example"): in SKIP"
        continue
    fi
    missing=$({ grep -oE 'path = "[^"]+"' "$example" || true; } | sed 's/path = "//; s/"$//' |
        while read -r p; do [ -e "$(dirname "$example")/$p" ] || echo "$p"; done)
    if [ -n "$missing" ]; then
        echo "skip $(basename "$example"): missing $(echo "$missing" | tr '\n' ' ')"
        continue
    fi
    scenes+=("$example")
done
for scene in "${scenes[@]}"; do
    name=$(basename "$scene" .toml)
    run "$name" solve "$scene" "${small[@]}" -o "@/$name.ply"
done
run exports solve cornell "${small[@]}" -o @/cornell.vox --baked-mesh @/baked.glb --npy @/npy
run gltf solve cornell "${small[@]}" -o @/cornell.gltf --baked-mesh @/baked.ply
run ascii solve plates "${small[@]}" --ascii -o @/plates-ascii.ply
run conserve solve cornell "${small[@]}" --conserve --remainder -o @/conserve.ply
# Points on the floor, ceiling, back wall, side walls and the short block's top.
cat >"$work/points.json" <<'JSON'
[{"name": "floor", "point": [278, 0, 280], "normal": [0, 1, 0]},
 {"name": "ceiling", "point": [100, 548.8, 100], "normal": [0, -1, 0]},
 {"name": "back", "point": [278, 274, 559.2], "normal": [0, 0, -1]},
 {"name": "red", "point": [551, 274, 280], "normal": [-1, 0, 0]},
 {"name": "green", "point": [0, 274, 280], "normal": [1, 0, 0]},
 {"name": "short top", "point": [185, 165, 169], "normal": [0, 1, 0]}]
JSON
run probes solve cornell --resolution 64 --directions 600 --bounces 4 -q \
    --probes "$work/points.json" --probes-out @/probes.json -o @/probes.ply
run render render cornell --resolution 48 --directions 400 --bounces 3 -q \
    --width 96 --height 96 -o @/cornell.png --exr @/cornell.exr
run voxels render cornell "${small[@]}" --look voxels --width 64 --height 64 -o @/voxels.png
run falsecolour render cornell "${small[@]}" --false-color --width 64 --height 64 -o @/fc.png

status=0
count=0
while IFS= read -r -d '' file; do
    rel="${file#"$work/before/"}"
    count=$((count + 1))
    if ! cmp -s "$file" "$work/after/$rel"; then
        echo "DIFFERENT: $rel"
        status=1
    fi
done < <(find "$work/before" -type f -print0 | sort -z)
if [ "$status" = 0 ]; then
    echo "identical: $count files ($work)"
fi
exit "$status"
