#!/usr/bin/env python3
"""Writes scenes/bench/room_boxes.toml and scenes/bench/room_triangles.toml: one closed room, its
walls, floor and ceiling thick slabs that overlap at every edge, furnished with shelves, crates,
a table and pillars, lit by three lights under the ceiling and seen from inside. The first file
gives every piece as a box object, the second as the box's twelve lone triangles, so the two
render the same picture through very different top-level structures: 114 boxes, or 1 368
triangles of which the walls' are large and overlap many others. A fixed seed makes the files
the same on every run; `luch bench` renders them beside the other scenes, and
bench/povray/compare.sh against POV-Ray."""

import random
import sys
from pathlib import Path

rng = random.Random(1_100)

# The room's inside: x in [-W, W], y in [0, H], z in [-D, D]; walls T thick.
W, H, D, T = 8.0, 6.0, 10.0, 0.4


def f(x):
    return f"{x:.4g}"


def v(a):
    return "[" + ", ".join(f(x) for x in a) + "]"


def pieces():
    """(min, max, material) of every box in the room."""
    out = []
    # Floor, ceiling and four walls, each spanning the whole outside so that they overlap.
    lo, hi = (-W - T, -T, -D - T), (W + T, H + T, D + T)
    out.append(((lo[0], lo[1], lo[2]), (hi[0], 0.0, hi[2]), "floor"))
    out.append(((lo[0], H, lo[2]), (hi[0], hi[1], hi[2]), "ceiling"))
    out.append(((lo[0], lo[1], lo[2]), (-W, hi[1], hi[2]), "wall"))
    out.append(((W, lo[1], lo[2]), (hi[0], hi[1], hi[2]), "wall"))
    out.append(((lo[0], lo[1], lo[2]), (hi[0], hi[1], -D), "wall"))
    out.append(((lo[0], lo[1], D), (hi[0], hi[1], hi[2]), "wall"))
    # Two shelving units along the back wall: uprights and boards.
    for x0 in (-6.5, 1.0):
        for dx in (0.0, 5.0):
            out.append(((x0 + dx, 0.0, -D), (x0 + dx + 0.15, 4.5, -D + 1.2), "wood"))
        for k in range(5):
            y = 0.3 + 1.0 * k
            out.append(((x0, y, -D), (x0 + 5.15, y + 0.08, -D + 1.2), "wood"))
            # Crates on the boards.
            x = x0 + 0.3
            while x < x0 + 4.6:
                w = rng.uniform(0.4, 0.9)
                h = rng.uniform(0.3, 0.8)
                if x + w > x0 + 4.9:
                    break
                mat = rng.choice(["crate", "crate", "red", "blue"])
                out.append(((x, y + 0.08, -D + 0.1), (x + w, y + 0.08 + h, -D + 1.05), mat))
                x += w + rng.uniform(0.1, 0.4)
    # A table in the middle: a top and four legs, with a mirror block and a glass block on it.
    tx, tz = -1.0, -1.0
    out.append(((tx - 2.0, 1.6, tz - 1.2), (tx + 2.0, 1.75, tz + 1.2), "wood"))
    for sx in (-1, 1):
        for sz in (-1, 1):
            x, z = tx + sx * 1.8, tz + sz * 1.0
            out.append(((x - 0.1, 0.0, z - 0.1), (x + 0.1, 1.6, z + 0.1), "wood"))
    # They stand a hair above the top: a face shared with it would make the first surface a
    # refracted ray meets a tie, which the structures break in different orders.
    lift = 1.75 + 0.002
    out.append(((tx - 1.4, lift, tz - 0.5), (tx - 0.4, lift + 1.0, tz + 0.5), "mirror"))
    out.append(((tx + 0.4, lift, tz - 0.4), (tx + 1.2, lift + 0.6, tz + 0.4), "glass"))
    # Pillars floor to ceiling.
    for x, z in ((-5.0, 3.0), (5.0, 3.0), (5.0, -4.0)):
        out.append(((x - 0.35, 0.0, z - 0.35), (x + 0.35, H, z + 0.35), "wall"))
    # Stacks of crates on the floor along the side walls.
    for side in (-1, 1):
        z = -6.0
        while z < 7.0:
            s = rng.uniform(0.6, 1.1)
            x = side * (W - 0.2) - (s if side > 0 else 0.0)
            y = 0.0
            for _ in range(rng.randint(1, 3)):
                mat = rng.choice(["crate", "crate", "red", "blue"])
                out.append(((x, y, z), (x + s, y + s, z + s), mat))
                y += s
            z += s + rng.uniform(0.3, 1.2)
    return out


def triangles(lo, hi):
    """The twelve triangles of a box's faces, two per face."""
    c = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    for a, b, cc, d in faces:
        yield c[a], c[b], c[cc]
        yield c[a], c[cc], c[d]


HEADER = """\
background = [0.0, 0.0, 0.0]
ambient = [0.2, 0.2, 0.2]
"""

SETTINGS = """
[camera]
position = [6.8, 4.6, 9.2]
look_at = [-1.5, 1.6, -3.5]
fov = 62.0
width = 1280
height = 720

[render]
max_depth = 4

[[lights]]
position = [-4.0, 5.6, -3.0]
intensity = 0.45

[[lights]]
position = [3.5, 5.6, 2.0]
color = [1.0, 0.92, 0.8]
intensity = 0.4

[[lights]]
position = [0.0, 5.6, 7.5]
intensity = 0.3

[materials.floor]
ambient = 0.3
diffuse = 0.7
color = [0.55, 0.45, 0.35]

[materials.ceiling]
ambient = 0.4
diffuse = 0.6
color = [0.9, 0.9, 0.88]

[materials.wall]
ambient = 0.3
diffuse = 0.7
color = [0.8, 0.78, 0.7]

[materials.wood]
ambient = 0.3
diffuse = 0.7
color = [0.6, 0.4, 0.2]
specular = 0.2
shininess = 20.0

[materials.crate]
ambient = 0.3
diffuse = 0.7
color = [0.75, 0.6, 0.35]

[materials.red]
ambient = 0.3
diffuse = 0.7
color = [0.75, 0.15, 0.1]
specular = 0.3
shininess = 30.0

[materials.blue]
ambient = 0.3
diffuse = 0.7
color = [0.15, 0.3, 0.7]
specular = 0.3
shininess = 30.0

[materials.mirror]
ambient = 0.0
diffuse = 0.1
color = [0.9, 0.9, 0.95]
specular = 0.8
shininess = 150.0
reflectivity = 0.8

[materials.glass]
ambient = 0.0
diffuse = 0.0
specular = 0.8
shininess = 200.0
reflectivity = 0.08
transmissivity = 0.85
transmission_color = [0.9, 0.95, 1.0]
ior = 1.5
"""


def write(path, what, body, count):
    text = (f"# Benchmark: a closed room of {count} {what} (scripts/room_of_boxes.py; do not edit).\n"
            "# Walls, floor and ceiling are slabs that overlap at every edge; shelves, crates, a\n"
            "# table and pillars furnish it; three lights under the ceiling.\n\n"
            + HEADER + "\nobjects = [\n" + body + "]\n" + SETTINGS)
    Path(path).write_text(text)


def main():
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent
    out = root / "scenes" / "bench"
    boxes = pieces()
    body = "".join(f'  {{ type = "box", min = {v(lo)}, max = {v(hi)}, material = "{m}" }},\n'
                   for lo, hi, m in boxes)
    write(out / "room_boxes.toml", "boxes", body, len(boxes))
    tris = [(t, m) for lo, hi, m in boxes for t in triangles(lo, hi)]
    body = "".join(f'  {{ type = "triangle", vertices = [{v(a)}, {v(b)}, {v(c)}], material = "{m}" }},\n'
                   for (a, b, c), m in tris)
    write(out / "room_triangles.toml", "lone triangles (the boxes of room_boxes.toml)", body, len(tris))
    print(f"{len(boxes)} boxes, {len(tris)} triangles")


if __name__ == "__main__":
    main()
