#!/usr/bin/env bash
# Where rendering in tiles stops scaling (docs/BENCHMARKS.md, "Tiles, merge and devices"):
#   overhead SCENE [N...]  per tile of N: process wall time and peak memory, and from its profile
#                          the fixed costs (scene load, device open, grid build, upload,
#                          pipelines) against the frame's own wall time
#   merge SIDE N           N tiles of a SIDE×SIDE checkerboard, then `luch merge` to PNG and
#                          EXR: wall time and peak memory of each
#   devices SCENE          one frame on one device, then on lavapipe listed twice
#                          (--devices all), interleaved, three runs each
# Needs a release build (cargo build --release), GNU time and python3. Writes under
# ${FARM_BENCH_DIR:-target/farm-bench}.
set -euo pipefail
cd "$(dirname "$0")/.."
luch=${LUCH:-target/release/luch}
out=${FARM_BENCH_DIR:-target/farm-bench}
mkdir -p "$out"

# Process wall seconds and peak resident MiB of a command, as "WALL MIB".
timed() {
    /usr/bin/time -f "%e %M" -o "$out/time.txt" "$@" >/dev/null
    awk '{printf "%s %.0f\n", $1, $2 / 1024}' "$out/time.txt"
}

overhead() {
    local scene=$1
    shift
    # Warm Mesa's shader cache first.
    "$luch" render "$scene" -o "$out/warm.png" -q
    echo "| tiles | rows per tile | all tiles' processes s | per tile s | peak MiB | fixed s (load, open, grid, upload, pipelines) | frames s | fixed share | processes / one process |"
    echo "|---|---|---|---|---|---|---|---|---|"
    local one=""
    for n in "$@"; do
        : >"$out/tiles.txt"
        for ((i = 0; i < n; i++)); do
            read -r wall mib < <(timed "$luch" render "$scene" --tile "$i/$n" \
                -o "$out/tile.exr" -q --profile "$out/tile_$i.json")
            echo "$wall $mib $out/tile_$i.json" >>"$out/tiles.txt"
        done
        one=$(python3 - "$out/tiles.txt" "$n" "$one" <<'PY'
import json, sys
rows = [line.split() for line in open(sys.argv[1])]
n, one = int(sys.argv[2]), sys.argv[3]
names = ("scene load", "device open", "grid build", "upload", "pipelines")
fixed = {k: 0.0 for k in names}
walls, frames, peak = 0.0, 0.0, 0
for wall, mib, path in rows:
    p = json.load(open(path))
    for k in names:
        fixed[k] += sum(s["duration_ms"] for s in p["host"] if s["name"] == k) / 1e3
    frames += sum(f["wall_ms"] for f in p["frames"]) / 1e3
    walls += float(wall)
    peak = max(peak, int(mib))
    height = p["scene"]["height"]
total = sum(fixed.values())
one = float(one) if one else walls
parts = ", ".join(f"{fixed[k]:.2f}" for k in names)
print(f"| {n} | {height // n} | {walls:.2f} | {walls / n:.2f} | {peak} | {total:.2f} ({parts}) "
      f"| {frames:.2f} | {total / walls:.0%} | {walls / one:.2f} |", file=sys.stderr)
print(one)
PY
        )
    done
}

merge() {
    local side=$1 n=$2
    local scene="$out/checker.toml"
    cat >"$scene" <<'EOF'
background = [0.1, 0.2, 0.4]
ambient = [1.0, 1.0, 1.0]
[camera]
position = [0.0, 3.0, -6.0]
look_at = [0.0, 0.0, 4.0]
[render]
max_depth = 0
[materials.floor]
ambient = 1.0
diffuse = 0.0
specular = 0.0
checker = { colors = [[0.9, 0.9, 0.9], [0.1, 0.1, 0.1]], size = 0.5 }
[[objects]]
type = "plane"
point = [0.0, -1.0, 0.0]
normal = [0.0, 1.0, 0.0]
material = "floor"
EOF
    rm -f "$out"/big_tile_*.exr
    local start
    start=$(date +%s.%N)
    for ((i = 0; i < n; i++)); do
        "$luch" render "$scene" --width "$side" --height "$side" --tile "$i/$n" \
            -o "$out/big_tile_$i.exr" -q
    done
    echo "rendered $n tiles of ${side}x${side} in $(echo "$(date +%s.%N) - $start" | bc) s," \
        "$(du -cm "$out"/big_tile_*.exr | tail -1 | cut -f1) MiB of tile files"
    local tiles=()
    for ((i = 0; i < n; i++)); do tiles+=("$out/big_tile_$i.exr"); done
    for ext in png exr; do
        read -r wall mib < <(timed "$luch" merge "${tiles[@]}" -o "$out/big.$ext" -q)
        echo "merge to $ext: $wall s, peak $mib MiB, $(du -m "$out/big.$ext" | cut -f1) MiB written"
        rm -f "$out/big.$ext"
    done
}

devices() {
    local scene=$1
    local icd
    icd=$(ls /usr/share/vulkan/icd.d/lvp_icd*.json | head -1)
    cp "$icd" "$out/lvp_again.json"
    "$luch" render "$scene" -o "$out/one.png" -q
    for run in 1 2 3; do
        read -r one _ < <(timed "$luch" render "$scene" -o "$out/one.png" -q)
        read -r two _ < <(VK_ICD_FILENAMES="$icd:$out/lvp_again.json" timed "$luch" render \
            "$scene" --devices all -o "$out/two.png" -q)
        cmp -s "$out/one.png" "$out/two.png" && same=identical || same=DIFFERENT
        echo "run $run: one device $one s, two devices $two s, images $same"
    done
}

case "${1:-}" in
overhead) shift && overhead "$@" ;;
merge) shift && merge "$@" ;;
devices) shift && devices "$@" ;;
*)
    echo "usage: scripts/farm_bench.sh overhead SCENE N... | merge SIDE N | devices SCENE" >&2
    exit 1
    ;;
esac
