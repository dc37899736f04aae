#!/usr/bin/env python3
"""PSNR (dB) of two same-sized images over their 8-bit sRGB RGB values.

    psnr.py A.png B.png [--diff DIFF.png] [--stats]

--diff writes |A - B| scaled by 8 (clipped); --stats also prints the share of pixels within
2 levels in every channel, then the shares that differ by more than 2, 8 and 32 levels in some
channel.
"""
import argparse
import math
import sys

try:
    import numpy as np
    from PIL import Image
except ImportError:
    print("psnr.py: needs PIL and numpy: apt-get install -y python3-pil python3-numpy", file=sys.stderr)
    sys.exit(1)


def rgb(path):
    try:
        return np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)
    except OSError as e:
        print(f"psnr.py: {path}: {e}", file=sys.stderr)
        sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--diff")
    ap.add_argument("--stats", action="store_true")
    args = ap.parse_args()
    a, b = rgb(args.a), rgb(args.b)
    if a.shape != b.shape:
        print(f"psnr.py: sizes differ: {a.shape[1]}x{a.shape[0]} vs {b.shape[1]}x{b.shape[0]}", file=sys.stderr)
        sys.exit(1)
    d = np.abs(a - b)
    mse = float(np.mean(d.astype(np.float64) ** 2))
    print("inf" if mse == 0 else f"{10 * math.log10(255 ** 2 / mse):.2f}")
    if args.stats:
        m = d.max(axis=2)
        print(f"within 2: {100 * float(np.mean(m <= 2)):.2f} %  "
              + "  ".join(f">{t}: {100 * float(np.mean(m > t)):.2f} %" for t in (2, 8, 32)))
    if args.diff:
        Image.fromarray(np.clip(d * 8, 0, 255).astype(np.uint8)).save(args.diff)


if __name__ == "__main__":
    main()
