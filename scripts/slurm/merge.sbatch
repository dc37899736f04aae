#!/usr/bin/env bash
#SBATCH --job-name=luch-merge
#SBATCH --ntasks=1
#
# The last step of a tiled luch frame: assembles TILES_DIR/tile_0.exr .. tile_<N-1>.exr into
# OUTPUT (.png or .exr), bit-identical to a one-process render. scripts/slurm/submit sends it
# with --dependency=afterok on the render array, so it starts once every tile has succeeded.
#
# Usage:
#   LUCH=/path/to/luch sbatch [--dependency=afterok:<render job>] merge.sbatch OUTPUT N TILES_DIR
#
# It runs `$LUCH merge TILES_DIR/tile_0.exr ... TILES_DIR/tile_<N-1>.exr -o OUTPUT
# --log-format json`: the files of TILES_DIR/tile_*.exr, but naming exactly the N tiles of this
# frame, so that a tile left over from an earlier submission with a larger N is not swept in
# and a missing one is reported by name. luch merge checks that the tiles belong together and
# writes nothing if they do not. LUCH is the luch binary (default: `luch` on PATH).
set -euo pipefail

fail() {
    echo "merge.sbatch: $*" >&2
    exit 1
}

if [ $# -ne 3 ]; then
    fail "usage: sbatch merge.sbatch OUTPUT N TILES_DIR"
fi
output=$1
tiles=$2
tiles_dir=$3

if ! [[ $tiles =~ ^[1-9][0-9]*$ ]]; then
    fail "N must be a positive integer, got '$tiles'"
fi
luch=${LUCH:-luch}
if ! command -v "$luch" >/dev/null 2>&1; then
    fail "luch binary '$luch' not found on $(hostname): set LUCH to its path"
fi

files=()
for ((i = 0; i < tiles; i++)); do
    files+=("$tiles_dir/tile_$i.exr")
done
exec "$luch" merge "${files[@]}" -o "$output" --log-format json
