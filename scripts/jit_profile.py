#!/usr/bin/env python3
"""Where llvmpipe's JIT code spends its time: perf samples of a command, per JIT function.

    scripts/jit_profile.py [--out DIR] [--top N] [--hot N] [--context N] -- COMMAND [ARGS...]
    scripts/jit_profile.py --out DIR --again [--function HEXADDR]

Mesa's release builds (22.3 here) have no GALLIVM_DEBUG, LP_DEBUG or NIR_DEBUG dumps, and the
kernels' machine code lives in anonymous executable mappings that perf cannot name. This runs
COMMAND under `perf record`, copies those mappings out of the process (/proc/PID/mem) while it
runs, splits them into functions at LLVM's inter-function padding, and prints for each function
its share of the samples and what its code is made of — instructions, spills and reloads
(vector registers to and from the stack), per-lane loads and the loops over the 8 lanes that
llvmpipe makes of buffer accesses, gathers, atomics (lock-prefixed), divisions and square
roots, branches — with the share of its samples on each kind and inside lane loops, then the
hottest instructions of the top functions in context. DIR keeps perf.data, the raw code
(jit_<start>.bin) and its disassembly (jit_<start>.s); --again analyses them again. Run one
kernel at a time (`luch bench --suite kernels --rung NAME --repeat 30`) so that the function
with most samples is that kernel. Needs perf and objdump.
"""

import argparse
import collections
import os
import re
import subprocess
import sys
import time


def snapshot(pid, regions):
    """Copies every anonymous executable mapping of `pid` into `regions` (start -> bytes). A
    mapping replaces the earlier copies it overlaps (mappings grow and merge as kernels are
    compiled); copies of mappings since unmapped are kept."""
    fresh = {}
    try:
        with open(f"/proc/{pid}/maps") as maps, open(f"/proc/{pid}/mem", "rb") as mem:
            for line in maps:
                fields = line.split()
                if len(fields) != 5 or "x" not in fields[1]:
                    continue
                start, end = (int(x, 16) for x in fields[0].split("-"))
                mem.seek(start)
                fresh[start] = mem.read(end - start)
    except (OSError, ValueError):
        return
    for start, code in fresh.items():
        end = start + len(code)
        for old in [s for s, c in regions.items() if s < end and start < s + len(c)]:
            del regions[old]
        regions[start] = code


def children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(p) for p in f.read().split()]
    except OSError:
        return []


def record(command, out, frequency):
    perf = subprocess.Popen(
        ["perf", "record", "-F", str(frequency), "-o", os.path.join(out, "perf.data"), "--"]
        + command
    )
    regions = {}
    while perf.poll() is None:
        for child in children(perf.pid):
            snapshot(child, regions)
        time.sleep(0.2)
    return perf.returncode, regions


def disassemble(path, start):
    text = subprocess.run(
        ["objdump", "-D", "-b", "binary", "-mi386:x86-64", f"--adjust-vma={start:#x}",
         "--no-show-raw-insn", path],
        check=True, capture_output=True, text=True).stdout
    insns = []
    for line in text.splitlines():
        m = re.match(r"^\s*([0-9a-f]+):\s+(.*)$", line)
        if m:
            insns.append((int(m.group(1), 16), m.group(2).strip()))
    return insns


def is_padding(op):
    return op.startswith(("nop", "xchg   %ax,%ax", "data16", "cs nopw", "int3", "(bad)")) or op == ""


def functions(insns):
    """Splits at an unconditional ret/jmp followed by padding up to a 16-byte boundary where
    a prologue (push, sub rsp, endbr, mov rsp) begins: LLVM's layout between functions."""
    out, current = [], []
    i = 0
    while i < len(insns):
        addr, op = insns[i]
        current.append((addr, op))
        if op.startswith(("ret", "jmp")) and not op.startswith("jmp    *"):
            j = i + 1
            while j < len(insns) and is_padding(insns[j][1]):
                j += 1
            if j < len(insns) and j > i + 1 and insns[j][0] % 16 == 0 and \
                    insns[j][1].startswith(("push", "sub    $", "endbr", "mov    %rsp")):
                out.append(current)
                current = []
                i = j
                continue
        i += 1
    if current:
        out.append(current)
    return [f for f in out if not all(is_padding(op) for _, op in f)]


# What an instruction is, by the idioms LLVM 15 emits for llvmpipe's 8-wide code.
CLASSES = [
    # Whole vector registers to and from the stack frame: register spills and their reloads.
    ("spill store", re.compile(r"^vmov\w*\s+%[xyz]mm\d+,-?(0x[0-9a-f]+)?\(%r[sb]p\)")),
    ("spill reload", re.compile(r"^v\w+\s+-?(0x[0-9a-f]+)?\(%r[sb]p\),")),
    # One lane of a vector read from memory under a lane mask: a buffer load done lane by lane.
    ("lane load", re.compile(r"^vp?broadcast\w+\s+-?(0x[0-9a-f]+)?\(%r\w+(,%r\w+,\d)?\),%[xyz]mm\d+\{%k")),
    # One lane's index or value read back from a vector stored to the stack.
    ("lane extract", re.compile(r"^mov\w*\s+-?(0x[0-9a-f]+)?\(%rsp,%r\w+,\d\),%")),
    # The bound of a loop over the 8 lanes.
    ("lane loop", re.compile(r"^cmp\s+\$0x8,")),
    ("gather", re.compile(r"^v(p)?gather")),
    ("atomic", re.compile(r"^lock ")),
    ("div/sqrt", re.compile(r"^v(div|sqrt)[ps]")),
    ("branch", re.compile(r"^j")),
    ("call", re.compile(r"^call")),
    ("vector", re.compile(r"^v")),
]


def classify(op):
    return [name for name, pattern in CLASSES if pattern.search(op)]


def lane_loops(fn):
    """The address ranges of the loops over the 8 lanes: from each `cmp $0x8, reg` to the
    exit its conditional jump takes (`inc reg; cmp $0x8, reg; jae exit; body; jmp back`)."""
    ranges = []
    for k, (a, op) in enumerate(fn[:-1]):
        if CLASSES[4][1].search(op):
            m = re.match(r"^j(ae|nb|e|ne|b)\s+0x([0-9a-f]+)", fn[k + 1][1])
            if m and 0 < int(m.group(2), 16) - a < 4096:
                ranges.append((a, int(m.group(2), 16)))
    return ranges


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="jit_profile")
    parser.add_argument("--top", type=int, default=4, help="functions to annotate")
    parser.add_argument("--hot", type=int, default=12, help="hottest spots per function")
    parser.add_argument("--context", type=int, default=6, help="instructions shown around each")
    parser.add_argument("--frequency", type=int, default=1999)
    parser.add_argument("--again", action="store_true",
                        help="analyse DIR's perf.data and code again instead of recording")
    parser.add_argument("--function", help="annotate the function starting at this hex address")
    parser.add_argument("command", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if args.again:
        regions = {}
        for name in os.listdir(args.out):
            m = re.fullmatch(r"jit_([0-9a-f]+)\.bin", name)
            if m:
                with open(os.path.join(args.out, name), "rb") as f:
                    regions[int(m.group(1), 16)] = f.read()
    else:
        if not command:
            parser.error("no command")
        os.makedirs(args.out, exist_ok=True)
        rc, regions = record(command, args.out, args.frequency)
        if rc != 0:
            print(f"command exited with {rc}", file=sys.stderr)

    samples = collections.Counter()
    total = 0
    script = subprocess.run(["perf", "script", "-i", os.path.join(args.out, "perf.data"),
                             "-F", "ip,dso"], capture_output=True, text=True).stdout
    by_dso = collections.Counter()
    for line in script.splitlines():
        parts = line.split(None, 1)
        if not parts:
            continue
        total += 1
        ip = int(parts[0], 16)
        dso = parts[1].strip() if len(parts) > 1 else "?"
        samples[ip] += 1
        by_dso["JIT" if "JIT" in dso or "anon" in dso or "unknown" in dso else dso] += 1

    funcs = []
    for start, code in sorted(regions.items()):
        path = os.path.join(args.out, f"jit_{start:x}.bin")
        with open(path, "wb") as f:
            f.write(code)
        insns = disassemble(path, start)
        with open(path[:-4] + ".s", "w") as f:
            f.write("\n".join(f"{a:x}: {op}" for a, op in insns))
        for fn in functions(insns):
            lo, hi = fn[0][0], fn[-1][0] + 16
            hits = sum(samples[a] for a, _ in fn)
            funcs.append((hits, lo, hi, fn))
    jit_total = sum(f[0] for f in funcs)
    print(f"{total} samples: " + ", ".join(f"{d} {n / max(total, 1):.1%}"
                                             for d, n in by_dso.most_common(6)))
    print(f"in the copied JIT code: {jit_total} ({jit_total / max(total, 1):.1%})\n")
    funcs.sort(key=lambda f: -f[0])
    shown = [n for n, _ in CLASSES if n not in ("call", "vector")]
    header = ["samples", "start", "bytes", "insns"] + shown + ["vector"] + \
        [f"% on {n}" for n in ("spill store", "spill reload", "lane load", "lane extract",
                                "atomic", "branch")] + ["% in lane loops"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---:|" * len(header))
    for hits, lo, hi, fn in funcs[:max(args.top * 3, 10)]:
        counts = collections.Counter()
        hot = collections.Counter()
        for k, (a, op) in enumerate(fn):
            classes = classify(op)
            for c in classes:
                counts[c] += 1
            # cpu-clock samples land on the instruction after the one executing (skid): the
            # sample at the next instruction is this one's.
            after = samples[fn[k + 1][0]] if k + 1 < len(fn) else 0
            for c in classes:
                hot[c] += after
        fields = [f"{hits} ({hits / max(jit_total, 1):.0%})", f"{lo:x}", str(hi - lo), str(len(fn))]
        fields += [str(counts[n]) for n in shown] + [str(counts["vector"])]
        fields += [f"{hot[n] / max(hits, 1):.0%}" for n in
                   ("spill store", "spill reload", "lane load", "lane extract", "atomic", "branch")]
        loops = lane_loops(fn)
        in_loops = sum(samples[a] for a, _ in fn if any(lo <= a < hi for lo, hi in loops))
        fields.append(f"{in_loops / max(hits, 1):.0%}")
        print("| " + " | ".join(fields) + " |")
    chosen = funcs[:args.top]
    if args.function:
        chosen = [f for f in funcs if f[1] == int(args.function, 16)]
    for hits, lo, hi, fn in chosen:
        print(f"\n## function at {lo:x}: {hits} samples, {len(fn)} instructions")
        # Each kind inside and outside the lane loops: a vector stored to the stack inside a
        # lane loop is mostly staging for the lanes' extraction, outside one a spill.
        loops = lane_loops(fn)
        where = collections.Counter()
        for k, (a, op) in enumerate(fn):
            inside = any(l <= a < h for l, h in loops)
            after = samples[fn[k + 1][0]] if k + 1 < len(fn) else 0
            for c in classify(op) + ["all"]:
                where[(c, inside, "n")] += 1
                where[(c, inside, "s")] += after
        print("\n| kind | in lane loops: instructions | samples | elsewhere: instructions | samples |")
        print("|---|---:|---:|---:|---:|")
        for name in [n for n, _ in CLASSES] + ["all"]:
            cells = [f"{where[(name, i, 'n')]} | {where[(name, i, 's')] / max(hits, 1):.0%}"
                     for i in (True, False)]
            print(f"| {name} | " + " | ".join(cells) + " |")
        index = {a: k for k, (a, _) in enumerate(fn)}
        # Hot spots: the instructions with most samples; perf's skid puts a sample on the
        # instruction after the one that stalled, so read each with the one before it.
        spots = sorted(((samples[a], a) for a, _ in fn if samples[a]), reverse=True)[:args.hot]
        for n, a in spots:
            k = index[a]
            print(f"\n{n} samples at {a:x}:")
            for j in range(max(0, k - args.context), min(len(fn), k + 2)):
                b, op = fn[j]
                mark = ">" if b == a else " "
                print(f" {mark}{samples[b]:5} {b:x}: {op}")


if __name__ == "__main__":
    main()
