#!/usr/bin/env python3
"""Weight a luch N×N render as POV-Ray's +AM1 weighs its supersampled pixel.

    pov_aa_weights.py CENTRE.png GRID.png OUT.png N

CENTRE and GRID are luch renders written with --linear: one sample at the pixel centre, and
N×N grid samples. POV-Ray 3.7 averages a pixel's N×N subsamples together with its first sample
(the centre), so its pixel is (centre + N²·grid mean) / (N² + 1); OUT is that, sRGB-encoded.
The inputs are 8-bit, so OUT carries up to half a level of extra rounding.
"""
import sys

try:
    import numpy as np
    from PIL import Image
except ImportError:
    print("pov_aa_weights.py: needs PIL and numpy", file=sys.stderr)
    sys.exit(1)


def linear(path):
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.float64) / 255.0


def main():
    if len(sys.argv) != 5:
        print(__doc__, file=sys.stderr)
        sys.exit(1)
    centre, grid, out, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    c = np.clip((linear(centre) + n * n * linear(grid)) / (n * n + 1), 0.0, 1.0)
    s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    Image.fromarray(np.round(s * 255).astype(np.uint8)).save(out)


if __name__ == "__main__":
    main()
