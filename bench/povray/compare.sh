#!/usr/bin/env bash
# Render one scene with luch and with POV-Ray 3.7 on this machine and compare time and image.
#
#   bench/povray/compare.sh [SCENE.toml [OUT_DIR]]
#   bench/povray/compare.sh --all [OUT_DIR]
#
# SCENE defaults to scenes/whitted.toml, OUT_DIR to target/povray. --all compares every scene of
# SCENES below in turn, each in OUT_DIR/NAME, and ends with a table of the wall-time ratios. The scene is rendered at its
# own resolution and depth, without antialiasing, RUNS times by each renderer (default 3, each
# after one untimed warm-up run, which also fills Mesa's shader cache); medians are reported.
# Times are wall clock of the whole process; luch's GPU time is the sum of its stage times
# and POV-Ray's trace time is from its statistics. PSNR is over 8-bit sRGB RGB, as is the share
# of pixels within 2 levels of POV-Ray's in every channel.
# Environment: LUCH (luch binary; default target/release/luch, built if missing), RUNS, AA.
# AA=N antialiases both: luch --samples N (N×N samples at the strata centres, box filter) and
# POV-Ray +A0.0 +AM1 +RN -J (every pixel supersampled, non-adaptive, no jitter). POV-Ray's
# pixel is not quite luch's: it averages its subsamples with the pixel's first sample, the
# centre, which so counts twice.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)

# The course's scenes that POV-Ray renders alike (no meshes): Whitted's, every object kind, CSG,
# blobs, a thousand spheres, and a closed room of boxes given as boxes and as lone triangles.
SCENES=(scenes/whitted.toml scenes/objects.toml scenes/csg.toml scenes/blobs.toml
    scenes/bench/spheres_1000.toml scenes/bench/room_boxes.toml scenes/bench/room_triangles.toml)

if [[ ${1:-} == --all ]]; then
    out=${2:-$root/target/povray}
    mkdir -p "$out"
    table=("$(printf '%-16s %10s %10s %6s %9s' scene 'luch s' 'POV-Ray s' ratio 'PSNR dB')")
    for s in "${SCENES[@]}"; do
        name=$(basename "$s" .toml)
        "$0" "$root/$s" "$out/$name" | tee "$out/$name.txt"
        [[ ${PIPESTATUS[0]} == 0 ]] || exit 1
        table+=("$(awk -v n="$name" '/^luch /{ l = $3 } /^POV-Ray /{ p = $3 } /^ratio /{ r = $6 }
            /^PSNR /{ q = $2 } END { printf "%-16s %10s %10s %6s %9s", n, l, p, r, q }' "$out/$name.txt")")
        echo
    done
    printf '%s\n' "${table[@]}"
    exit 0
fi
scene=$(realpath "${1:-$root/scenes/whitted.toml}")
out=${2:-$root/target/povray}
runs=${RUNS:-3}
aa=${AA:-}

die() { echo "compare.sh: $*" >&2; exit 1; }

[[ -f $scene ]] || die "no scene file $scene"
[[ $runs =~ ^[1-9][0-9]*$ ]] || die "RUNS must be a positive integer, got '$runs'"
[[ -z $aa || $aa =~ ^[1-9][0-9]*$ ]] || die "AA must be a positive integer, got '$aa'"
if [[ -n $aa ]]; then
    luch_aa=(--samples "$aa" --sampler grid --filter box)
    pov_aa=(+A0.0 +AM1 +R"$aa" -J)
    aa_text="antialiased: luch --samples $aa (grid, box), POV-Ray ${pov_aa[*]}"
else
    luch_aa=()
    pov_aa=(-A)
    aa_text="no antialiasing"
fi
command -v povray >/dev/null || die "POV-Ray not found: apt-get install -y povray"

# A Python 3.11+ (tomllib) with PIL and numpy; Debian's /usr/bin/python3 has them once
# python3-pil and python3-numpy are installed, even where another python3 comes first in PATH.
py=
for p in python3 /usr/bin/python3; do
    if command -v "$p" >/dev/null && "$p" -c 'import tomllib, numpy, PIL' 2>/dev/null; then py=$p; break; fi
done
[[ -n $py ]] || die "needs Python 3.11 with PIL and numpy: apt-get install -y python3-pil python3-numpy"

luch=${LUCH:-$root/target/release/luch}
if [[ ! -x $luch ]]; then
    [[ -z ${LUCH:-} ]] || die "LUCH=$LUCH is not an executable"
    echo "building luch (cargo build --release) ..."
    (cd "$root" && cargo build --release --quiet) || die "cargo build --release failed"
fi
luch=$(realpath "$luch")

mkdir -p "$out"
out=$(realpath "$out")
"$py" "$here/toml_to_pov.py" "$scene" -o "$out/scene.pov" || die "conversion failed"
read -r width height depth < <("$py" "$here/toml_to_pov.py" "$scene" --info)
threads=$(nproc)

median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.3f\n", b - a }'; }

run_luch() {  # prints wall seconds and GPU milliseconds
    local t0 t1
    t0=$EPOCHREALTIME
    "$luch" render "$scene" -o "$out/luch.png" ${luch_aa[@]+"${luch_aa[@]}"} > "$out/luch.log" 2>&1 \
        || { tail -n 5 "$out/luch.log" >&2; die "luch failed (log: $out/luch.log)"; }
    t1=$EPOCHREALTIME
    # The summary line reads "... | GPU camera_rays 60.33, ..., resolve_film 24.40 ms | ...".
    local gpu
    gpu=$(grep -o 'GPU [^|]* ms' "$out/luch.log" | grep -oE '[0-9]+(\.[0-9]+)?' | awk '{ s += $1 } END { if (NR) print s }')
    [[ -n $gpu ]] || die "no 'GPU ... ms' summary in $out/luch.log"
    echo "$(elapsed "$t0" "$t1") $gpu"
}

run_povray() {  # prints wall seconds and trace seconds
    local t0 t1
    t0=$EPOCHREALTIME
    # POV-Ray's default I/O policy (Debian's povray.conf) lets it write only in the current
    # directory or under /tmp, so it runs in the output directory with relative names.
    (cd "$out" && povray +Iscene.pov +Opovray.png +FN +W"$width" +H"$height" "${pov_aa[@]}" +WT"$threads" \
        -D -P File_Gamma=sRGB > povray.log 2>&1) \
        || { tail -n 5 "$out/povray.log" >&2; die "POV-Ray failed (log: $out/povray.log)"; }
    t1=$EPOCHREALTIME
    local trace
    trace=$(sed -n 's/.*Trace Time:.*(\([0-9.]*\) seconds).*/\1/p' "$out/povray.log" | head -n 1)
    echo "$(elapsed "$t0" "$t1") ${trace:-nan}"
}

name=$scene; [[ $scene == "$root"/* ]] && name=${scene#"$root"/}
echo "scene $name: ${width}x$height, max_depth $depth, $aa_text; median of $runs runs each after one warm-up"
run_luch > /dev/null
run_povray > /dev/null
luch_wall=() luch_gpu=() pov_wall=() pov_trace=()
for ((i = 0; i < runs; i++)); do
    r=$(run_luch) || exit 1  # (a failure inside $(...) has already printed why)
    read -r w g <<< "$r"; luch_wall+=("$w"); luch_gpu+=("$g")
    r=$(run_povray) || exit 1
    read -r w t <<< "$r"; pov_wall+=("$w"); pov_trace+=("$t")
done
lw=$(printf '%s\n' "${luch_wall[@]}" | median)
lg=$(printf '%s\n' "${luch_gpu[@]}" | median)
pw=$(printf '%s\n' "${pov_wall[@]}" | median)
pt=$(printf '%s\n' "${pov_trace[@]}" | median)

device=$(head -n 1 "$out/luch.log" | cut -d'|' -f1 | sed 's/ *$//')
case $device in
    *llvmpipe*) where="on $device: Mesa lavapipe, Vulkan on the CPU ($threads cores), no GPU" ;;
    *) where="on $device" ;;
esac
pov_version=$(povray --version 2>&1 | grep -m1 -oE 'POV-Ray [0-9]+(\.[0-9]+)*' || echo POV-Ray)
{ read -r psnr; read -r agreement; } < <("$py" "$here/psnr.py" "$out/luch.png" "$out/povray.png" \
    --stats --diff "$out/diff.png") || die "PSNR failed"
[[ -n ${agreement:-} ]] || die "PSNR failed"
if [[ -n $aa ]]; then
    # luch weighted as POV-Ray weighs its samples (the centre twice): renders of the centre
    # alone and of the N×N grid, linear, combined.
    "$luch" render "$scene" -o "$out/luch_centre.png" --linear > /dev/null 2>&1 || die "luch failed"
    "$luch" render "$scene" -o "$out/luch_grid.png" --linear "${luch_aa[@]}" > /dev/null 2>&1 \
        || die "luch failed"
    "$py" "$here/pov_aa_weights.py" "$out/luch_centre.png" "$out/luch_grid.png" \
        "$out/luch_povweights.png" "$aa" || die "weighting failed"
    { read -r psnr_w; read -r agreement_w; } < <("$py" "$here/psnr.py" "$out/luch_povweights.png" \
        "$out/povray.png" --stats) || die "PSNR failed"
fi

printf 'luch      wall %6.2f s   GPU   %6.2f s   %s\n' "$lw" "$(awk -v g="$lg" 'BEGIN { print g / 1000 }')" "$where"
printf 'POV-Ray   wall %6.2f s   trace %6.2f s   %s, +WT%s\n' "$pw" "$pt" "$pov_version" "$threads"
printf 'ratio     luch / POV-Ray wall %.2f\n' "$(awk -v a="$lw" -v b="$pw" 'BEGIN { print a / b }')"
printf 'PSNR      %s dB (8-bit sRGB RGB, luch vs POV-Ray)\n' "$psnr"
printf 'pixels    %s (levels of the largest channel difference)\n' "$agreement"
if [[ -n $aa ]]; then
    printf 'weighted  %s dB, pixels %s (luch with the centre counted twice, as POV-Ray does)\n' \
        "$psnr_w" "$agreement_w"
fi
printf 'runs      luch %s s; POV-Ray %s s\n' "${luch_wall[*]}" "${pov_wall[*]}"
echo "images    $out/luch.png $out/povray.png $out/diff.png (|luch - POV-Ray| x 8)"
