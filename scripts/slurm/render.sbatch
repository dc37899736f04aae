#!/usr/bin/env bash
#SBATCH --job-name=luch-render
#SBATCH --ntasks=1
#
# One tile of a luch frame, as one task of a Slurm job array: task I renders tile I of N into
# TILES_DIR/tile_I.exr with JSON log lines on stdout. scripts/slurm/submit sends the whole array
# and the merge after it; this script is also what re-runs a failed tile.
#
# Usage:
#   LUCH=/path/to/luch sbatch --array=0-<N-1> render.sbatch SCENE N TILES_DIR [LUCH_RENDER_FLAGS...]
#
# Task I runs
#   $LUCH render SCENE --tile I/N -o TILES_DIR/tile_I.exr --log-format json LUCH_RENDER_FLAGS...
# LUCH is the luch binary (default: `luch` on PATH); sbatch exports the submitting shell's
# environment, LUCH included. Arguments go positionally so that flags holding spaces or commas
# reach luch unchanged (sbatch --export splits its list at commas). Paths should be absolute or
# relative to the job's working directory (sbatch --chdir; submit uses TILES_DIR).
#
# Re-running tile 3 alone (same arguments, only the array changes):
#   LUCH=/path/to/luch sbatch --array=3 render.sbatch SCENE N TILES_DIR [LUCH_RENDER_FLAGS...]
# TILES_DIR/resubmit, written by submit, does that and points the pending merge job at it.
set -euo pipefail

fail() {
    echo "render.sbatch: $*" >&2
    exit 1
}

if [ $# -lt 3 ]; then
    fail "usage: sbatch --array=0-<N-1> render.sbatch SCENE N TILES_DIR [LUCH_RENDER_FLAGS...]"
fi
scene=$1
tiles=$2
tiles_dir=$3
shift 3

if ! [[ $tiles =~ ^[1-9][0-9]*$ ]]; then
    fail "N must be a positive integer, got '$tiles'"
fi
task=${SLURM_ARRAY_TASK_ID:-}
if ! [[ $task =~ ^[0-9]+$ ]]; then
    fail "SLURM_ARRAY_TASK_ID is not set: submit this script as a job array (sbatch --array=0-$((tiles - 1)))"
fi
if [ "$task" -ge "$tiles" ]; then
    fail "array task $task is not a tile of $tiles (tiles are 0 to $((tiles - 1)))"
fi
luch=${LUCH:-luch}
if ! command -v "$luch" >/dev/null 2>&1; then
    fail "luch binary '$luch' not found on $(hostname): set LUCH to its path"
fi
if [ ! -d "$tiles_dir" ]; then
    fail "tiles directory '$tiles_dir' does not exist on $(hostname)"
fi

exec "$luch" render "$scene" --tile "$task/$tiles" -o "$tiles_dir/tile_$task.exr" --log-format json "$@"
