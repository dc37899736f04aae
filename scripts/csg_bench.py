#!/usr/bin/env python3
"""Writes scenes/bench/csg_1k.toml: 1 000 CSG objects (dies, glass lenses, three-level nested
differences and bowls cut by a plane) and 100 blobs of three to five components, some of them
negative, all under random rotations and scales, scattered over a checkered floor. A fixed seed
makes the file the same on every run; `luch bench` renders it beside the other scenes.

    scripts/csg_bench.py > scenes/bench/csg_1k.toml"""

import math
import random
import sys

rng = random.Random(1_000)
CSG_KINDS = ["die", "lens", "nested", "bowl"]
OPAQUE = ["red", "green", "blue", "gold", "white"]


def f(x, digits=3):
    return f"{x:.{digits}g}"


def v(a, digits=3):
    return "[" + ", ".join(f(x, digits) for x in a) + "]"


def die():
    """(box ∩ sphere) − three cylinders along the axes: the classic CSG tree."""
    e = rng.uniform(0.35, 0.5)
    r = e * rng.uniform(1.25, 1.4)  # between the half-edge and the half-diagonal of a face
    bore = e * rng.uniform(0.4, 0.6)
    cut = rng.choice(OPAQUE)
    cylinders = ", ".join(
        f'{{ type = "cylinder", base = {v([-1.3 * e if i == j else 0 for j in range(3)])}, '
        f'cap = {v([1.3 * e if i == j else 0 for j in range(3)])}, radius = {f(bore)}, '
        f'material = "{cut}" }}' for i in range(3))
    return (f'type = "csg", operation = "difference", material = "{rng.choice(OPAQUE)}", children = ['
            f'{{ type = "csg", operation = "intersection", children = ['
            f'{{ type = "box", min = {v([-e] * 3)}, max = {v([e] * 3)} }}, '
            f'{{ type = "sphere", center = [0, 0, 0], radius = {f(r)} }}] }}, {cylinders}]')


def lens():
    """Two spheres intersected: a biconvex glass lens along z."""
    r = rng.uniform(0.6, 0.9)
    h = r * rng.uniform(0.6, 0.85)  # the centres' distance from the middle plane
    return (f'type = "csg", operation = "intersection", material = "glass", children = ['
            f'{{ type = "sphere", center = [0, 0, {f(-h)}], radius = {f(r)} }}, '
            f'{{ type = "sphere", center = [0, 0, {f(h)}], radius = {f(r)} }}]')


def nested():
    """sphere − (a turned box ∪ (cylinder ∩ cone)): three levels, the inner children moved."""
    r = rng.uniform(0.4, 0.6)
    e = r * rng.uniform(0.45, 0.6)
    cut = rng.choice(OPAQUE)
    return (f'type = "csg", operation = "difference", material = "{rng.choice(OPAQUE)}", children = ['
            f'{{ type = "sphere", center = [0, 0, 0], radius = {f(r)} }}, '
            f'{{ type = "csg", operation = "union", material = "{cut}", children = ['
            f'{{ type = "box", min = {v([-e] * 3)}, max = {v([e] * 3)}, '
            f'rotate = {{ axis = [1, 1, 0], degrees = {f(rng.uniform(20, 70))} }}, '
            f'translate = {v([r * 0.7, r * 0.5, 0])} }}, '
            f'{{ type = "csg", operation = "intersection", translate = {v([0, 0, r * 0.2])}, children = ['
            f'{{ type = "cylinder", base = {v([0, 0, -1.5 * r])}, cap = {v([0, 0, 1.5 * r])}, radius = {f(0.35 * r)} }}, '
            f'{{ type = "cone", base = {v([0, 0, -1.4 * r])}, base_radius = {f(0.7 * r)}, '
            f'cap = {v([0, 0, 1.4 * r])}, cap_radius = {f(0.1 * r)} }}] }}] }}]')


def bowl():
    """The lower half of a sphere (∩ the half-space beneath a plane) minus a smaller sphere."""
    r = rng.uniform(0.4, 0.6)
    return (f'type = "csg", operation = "difference", material = "{rng.choice(OPAQUE)}", children = ['
            f'{{ type = "csg", operation = "intersection", children = ['
            f'{{ type = "sphere", center = [0, 0, 0], radius = {f(r)} }}, '
            f'{{ type = "plane", point = [0, {f(r * rng.uniform(-0.1, 0.3))}, 0], normal = [0, 1, 0] }}] }}, '
            f'{{ type = "sphere", center = [0, 0, 0], radius = {f(r * rng.uniform(0.75, 0.9))}, '
            f'material = "{rng.choice(OPAQUE)}" }}]')


def blob():
    """Three to five components within half a unit of the centre; a quarter of the blobs have
    one negative component besides."""
    comps = [f'{{ center = {v([rng.uniform(-0.45, 0.45) for _ in range(3)])}, '
             f'radius = {f(rng.uniform(0.4, 0.65))}, strength = {f(rng.uniform(0.8, 1.2))} }}'
             for _ in range(rng.randint(3, 5))]
    if rng.random() < 0.25:
        comps.append(f'{{ center = {v([rng.uniform(-0.5, 0.5) for _ in range(3)])}, '
                     f'radius = {f(rng.uniform(0.3, 0.5))}, strength = {f(-rng.uniform(0.5, 1.0))} }}')
    material = "glass" if rng.random() < 0.2 else rng.choice(OPAQUE)
    return (f'type = "blob", threshold = {f(rng.uniform(0.4, 0.6))}, material = "{material}", '
            f'components = [{", ".join(comps)}]')


SHAPES = {"die": die, "lens": lens, "nested": nested, "bowl": bowl}


def placed(text):
    """The object on a disc of the floor, denser towards the middle, turned and scaled."""
    r, phi = 30 * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
    position = [r * math.cos(phi), rng.uniform(0.7, 2.5), r * math.sin(phi) - 8]
    axis = [rng.gauss(0, 1) for _ in range(3)]
    return (f"  {{ {text}, translate = {v(position)}, rotate = {{ axis = {v(axis, 2)}, "
            f"degrees = {f(rng.uniform(0, 360))} }}, scale = {f(rng.uniform(0.7, 1.5), 2)} }},")


def main():
    doc = __doc__.split("\n\n")[0]
    out = ["# " + doc.replace("\n", "\n# "), "# Generated by scripts/csg_bench.py; do not edit.", "",
           "background = [0.35, 0.45, 0.6]", "ambient = [0.25, 0.25, 0.25]", ""]
    objects = ['  { type = "plane", point = [0, 0, 0], normal = [0, 1, 0], material = "floor" },']
    for i in range(1_000):
        objects.append(placed(SHAPES[CSG_KINDS[i % len(CSG_KINDS)]]()))
    for _ in range(100):
        objects.append(placed(blob()))
    # One array of inline tables, one object per line; TOML wants it before the first table
    # header.
    out += ["objects = ["] + objects + ["]", ""]
    out += ["[camera]", "position = [0, 12, 32]", "look_at = [0, 0, -4]", "fov = 50",
            "width = 640", "height = 360", "", "[render]", "max_depth = 3", "",
            "[materials.floor]",
            "checker = { colors = [[0.85, 0.85, 0.85], [0.25, 0.25, 0.3]], size = 2 }",
            "[materials.red]", "color = [0.8, 0.15, 0.1]", "specular = 0.3",
            "[materials.green]", "color = [0.2, 0.7, 0.25]", "specular = 0.3",
            "[materials.blue]", "color = [0.15, 0.3, 0.85]", "specular = 0.3",
            "[materials.gold]", "color = [0.9, 0.7, 0.2]", "specular = 0.6", "shininess = 80",
            "reflectivity = 0.2",
            "[materials.white]", "color = [0.9, 0.9, 0.88]", "specular = 0.4",
            "[materials.glass]", "ambient = 0", "diffuse = 0", "reflectivity = 0.1",
            "transmissivity = 0.9", "ior = 1.5", "",
            "[[lights]]", "position = [20, 40, 30]", "intensity = 0.8",
            "[[lights]]", "position = [-30, 25, 10]", "intensity = 0.5"]
    sys.stdout.write("\n".join(out).rstrip() + "\n")


if __name__ == "__main__":
    main()
