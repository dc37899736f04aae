#!/usr/bin/env python3
"""Compares luch binaries side by side: runs `BIN bench ARGS --json F` for each binary in turn,
alternating the order round by round, and prints for every measured cell each binary's median
rate and the median and range of its paired ratio to the first binary (> 1: faster).

    scripts/bench_pair.py [--rounds N] [--threads N] [--statistic min|median] \\
        BIN_A BIN_B [BIN ...] -- BENCH_ARGS...

Cells are the grid suite's (accelerator, mesh, ray set) GPU rates, or the render suite's
(scene, setting) GPU frame rates. A cell's time in one run is the statistic of its repeats:
`min` (the default) is steadier than `median` on a shared machine, whose other load only ever
adds time. `--threads N` sets LP_NUM_THREADS for lavapipe: one thread spreads less than two on
a 2-core virtual machine (docs/BENCHMARKS.md, "Measuring on one thread"). The binaries run the
same bench arguments, so they must share the suite's options; the environment is passed on
(VK_ICD_FILENAMES picks the driver).

    scripts/bench_pair.py --threads 1 /tmp/luch-before target/release/luch -- \\
        --suite grid --max-triangles 8 --repeat 5 --sweep accel=bvh4
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


UNITS = {"grid": "GPU Mrays/s", "render": "frames/s of GPU time"}


def gpu_seconds(times, cell):
    """A cell's GPU time, which a device without timestamp queries does not give."""
    if times is None:
        sys.exit(f"bench_pair.py: no GPU time for {cell} (the device gives no timestamps)")
    return times


def cells(doc, statistic):
    """{cell name: rate} of one bench JSON document (grid or render suite)."""
    out = {}
    if doc["suite"] == "grid":
        for run in doc["runs"]:
            for mesh in run["meshes"]:
                for rays in ("primary_closest", "primary_any", "random_closest", "random_any"):
                    m = mesh[rays]
                    name = f"{run['accel']} {mesh['name']} {rays}"
                    out[name] = m["rays"] / gpu_seconds(m["gpu_seconds"], name)[statistic] / 1e6
    elif doc["suite"] == "render":
        for run in doc["runs"]:
            setting = ",".join(f"{k}={v}" for k, v in run["setting"].items() if v is not None)
            name = run["scene"] + (f" [{setting}]" if setting else "")
            out[name] = 1.0 / gpu_seconds(run["gpu_seconds"], name)[statistic]
    else:
        sys.exit(f"bench_pair.py: suite {doc['suite']!r} is not compared (grid and render are)")
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=4, help="rounds, each running every binary once (default 4)")
    parser.add_argument("--threads", type=int, help="LP_NUM_THREADS for lavapipe (default: the environment's)")
    parser.add_argument("--statistic", choices=["min", "median"], default="min",
                        help="a run's time of a cell, over its repeats (default min)")
    parser.add_argument("binaries", nargs="+", help="luch binaries, the first the reference")
    argv = sys.argv[1:]
    split = argv.index("--") if "--" in argv else len(argv)
    args = parser.parse_args(argv[:split])
    if split == len(argv):
        parser.error("give the bench arguments after --")
    bench = argv[split + 1:]
    if len(args.binaries) < 2 or args.rounds < 1:
        sys.exit("bench_pair.py: give at least two binaries and one round")
    env = dict(os.environ)
    if args.threads is not None:
        env["LP_NUM_THREADS"] = str(args.threads)
    rates = {b: [] for b in args.binaries}
    suite = None
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            order = args.binaries if r % 2 == 0 else args.binaries[::-1]
            for b in order:
                path = os.path.join(tmp, "bench.json")
                try:
                    run = subprocess.run([b, "bench", *bench, "--json", path], env=env,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                except OSError as e:
                    sys.exit(f"bench_pair.py: cannot run {b}: {e.strerror}")
                if run.returncode != 0:
                    last = (run.stderr.strip().splitlines() or ["no message"])[-1]
                    sys.exit(f"bench_pair.py: {b} bench failed: {last}")
                with open(path) as f:
                    doc = json.load(f)
                suite = doc["suite"]
                rates[b].append(cells(doc, args.statistic))
                if rates[b][-1].keys() != rates[args.binaries[0]][0].keys():
                    sys.exit(f"bench_pair.py: {b} measured other cells than {args.binaries[0]}")
    base = args.binaries[0]
    unit = UNITS[suite]
    print(f"{args.rounds} rounds, {args.statistic} of each run's repeats, "
          f"LP_NUM_THREADS={env.get('LP_NUM_THREADS', 'unset')}; rate in {unit}, "
          f"ratio to {base}: median (min–max) of the rounds")
    names = [os.path.basename(b) for b in args.binaries]
    if len(set(names)) < len(names):
        names = args.binaries
    print("| cell | " + " | ".join(names) + " |")
    print("|---|" + "---:|" * len(names))
    for cell in rates[base][0]:
        row = []
        for b in args.binaries:
            values = [run[cell] for run in rates[b]]
            ratios = [run[cell] / ref[cell] for run, ref in zip(rates[b], rates[base])]
            text = f"{statistics.median(values):.2f}"
            if b != base:
                text += f" ({statistics.median(ratios):.3f}, {min(ratios):.2f}–{max(ratios):.2f})"
            row.append(text)
        print(f"| {cell} | " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
