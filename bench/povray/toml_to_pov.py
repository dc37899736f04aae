#!/usr/bin/env python3
"""Convert a luch scene (TOML, docs/scene-format.md) into an equivalent POV-Ray 3.7 scene.

    toml_to_pov.py SCENE.toml [-o SCENE.pov]    write the POV-Ray scene (stdout without -o)
    toml_to_pov.py SCENE.toml --info            print "WIDTH HEIGHT MAX_DEPTH" of the scene

Render the result without antialiasing at the scene's resolution, e.g.
    povray +Iscene.pov +Oout.png +W1920 +H1080 -A +FN File_Gamma=sRGB

Equivalence (see glsl/shade.comp and the POV-Ray 3.7 sources, source/backend/render/trace.cpp):
- luch is right-handed, POV-Ray left-handed: every z (points, normals, camera) is negated.
- Camera: luch traces pixel centres along F + sx*tan_x*R + sy*tan_y*U, sx, sy in [-1, 1];
  POV-Ray's perspective camera traces direction + x0*right + y0*up, x0, y0 in [-1/2, 1/2],
  also through pixel centres, so right = 2*tan_x*R and up = 2*tan_y*U.
- Phong: ambient ka (times ambient_light Ia), diffuse kd with brilliance 1, phong ks with
  phong_size n (POV's phong is the R.V highlight times the light colour only, as long as
  metallic is off; a grey specular_color is folded into the amount), reflection kr with no
  fresnel or falloff, transmission as pigment filter kt with colour Ot (shadow rays are then
  filtered by kt*Ot per crossing, as in luch), interior ior.
- Depth: luch camera rays are bounce 0 and rays up to max_depth are traced; POV-Ray traces a
  ray while its level (camera ray = 1) is at most max_trace_level: max_trace_level = max_depth+1.
- min_contribution maps onto adc_bailout (both cut a ray whose weight is below the value).
- Light attenuation min(1, 1/(c0 + c1 d + c2 d^2)) is exact as a light colour scale and
  POV's 2/(1 + (d/fade_distance)^fade_power) where c0 >= 1 and c1 or c2 is 0; any other
  attenuation is fitted over the scene's distance range and a warning gives the error.
- Checker: both pick the colour by the parity of floor(x)+floor(y)+floor(z) in cell units; the
  pigment transform undoes the mirrored z and adds luch's half-cell offset beneath the surface
  (a translation on planes and triangles, a scaling about the centre on spheres).
Anything that cannot be made equivalent (meshes, ...) is an error: exit 1 with one line.
"""
import argparse
import math
import sys
import tomllib

def fail(msg):
    print(f"toml_to_pov: {msg}", file=sys.stderr)
    sys.exit(1)


def warn(msg):
    print(f"toml_to_pov: warning: {msg}", file=sys.stderr)


# --- small vector helpers --------------------------------------------------------------------

def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def add(a, b):
    return [a[i] + b[i] for i in range(3)]


def scale(a, s):
    return [x * s for x in a]


def dot(a, b):
    return sum(a[i] * b[i] for i in range(3))


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def norm(a):
    n = math.sqrt(dot(a, a))
    return [x / n for x in a]


def mirror(v):
    """luch (right-handed) to POV-Ray (left-handed) coordinates: negate z."""
    return [v[0], v[1], -v[2]]


def num(x):
    """Shortest text that reads back as the same double (+ 0.0 turns -0 into 0)."""
    return repr(float(x) + 0.0)


def vec(v):
    return "<" + ", ".join(num(x) for x in v) + ">"


def pvec(v):
    """A luch point or direction as a POV-Ray vector."""
    return vec(mirror(v))


# --- scene model with luch's defaults ---------------------------------------------------------

MATERIAL_DEFAULTS = {
    "ambient": 0.1, "diffuse": 0.9, "color": [1.0, 1.0, 1.0], "specular": 0.0,
    "specular_color": [1.0, 1.0, 1.0], "shininess": 32.0, "reflectivity": 0.0,
    "transmissivity": 0.0, "transmission_color": [1.0, 1.0, 1.0], "ior": 1.0, "checker": None,
}


def load(path):
    try:
        with open(path, "rb") as f:
            scene = tomllib.load(f)
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    except tomllib.TOMLDecodeError as e:
        fail(f"{path}: invalid TOML: {e}")
    if "camera" not in scene:
        fail(f"{path}: no [camera]")
    return scene


def camera_of(scene):
    c = {"up": [0.0, 1.0, 0.0], "fov": 45.0, "fov_axis": "vertical", "width": 640, "height": 480}
    c.update(scene["camera"])
    return c


def material(scene, name):
    mats = scene.get("materials", {})
    if name not in mats and name != "default":
        fail(f"unknown material {name!r}")
    m = dict(MATERIAL_DEFAULTS)
    m.update(mats.get(name, {}))
    return m


# --- conversion -------------------------------------------------------------------------------

def camera_block(scene):
    c = camera_of(scene)
    pos, look_at, up = c["position"], c["look_at"], c["up"]
    forward = norm(sub(look_at, pos))
    right = norm(cross(forward, up))
    up = cross(right, forward)
    aspect = c["width"] / c["height"]
    tan_half = math.tan(math.radians(c["fov"]) / 2)
    if c["fov_axis"] == "vertical":
        tan_x, tan_y = tan_half * aspect, tan_half
    else:
        tan_x, tan_y = tan_half, tan_half / aspect
    hfov = math.degrees(2 * math.atan(tan_x))
    return (
        f"// luch fov {num(c['fov'])} ({c['fov_axis']}), {c['width']}x{c['height']}: POV-Ray's horizontal\n"
        f"// angle {hfov:.6f}; given as explicit vectors (right = 2 tan(h/2) R, up = 2 tan(v/2) U).\n"
        "camera {\n  perspective\n"
        f"  location {pvec(pos)}\n  direction {pvec(forward)}\n"
        f"  right {pvec(scale(right, 2 * tan_x))}\n  up {pvec(scale(up, 2 * tan_y))}\n}}\n"
    )


def scene_distances(scene, light_pos):
    """Distances from a light to points that matter: object extents, plane feet, camera."""
    pts = [camera_of(scene)["position"], camera_of(scene)["look_at"]]
    ds = []
    for o in scene.get("objects", []):
        t = o.get("type")
        if t == "sphere":
            d = math.dist(light_pos, o["center"])
            ds += [max(d - o["radius"], 1e-3), d + o["radius"]]
        elif t == "triangle":
            pts += o["vertices"]
        elif t == "plane":
            n = norm(o["normal"])
            h = dot(sub(light_pos, o["point"]), n)
            pts.append(sub(light_pos, scale(n, h)))  # foot of the light on the plane
    ds += [math.dist(light_pos, p) for p in pts]
    return max(min(ds), 1e-3), max(ds) * 1.5  # planes reach beyond every listed point


def light_block(scene, i, light):
    pos = light["position"]
    ip = scale(light.get("color", [1.0, 1.0, 1.0]), light.get("intensity", 1.0))
    c0, c1, c2 = light.get("attenuation", [1.0, 0.0, 0.0])
    if c1 == 0 and c2 == 0:  # constant: a scale of the light's colour
        return f"light_source {{ {pvec(pos)}, rgb {vec(scale(ip, min(1, 1 / c0)))} }}\n"
    # POV: colour * 2 / (1 + (d/D)^p). With k = 1/(2 c0): k*2/(1+(d/D)^p) = 1/(c0 + c0 (d/D)^p),
    # which is luch's 1/(c0 + c1 d) for p = 1, D = c0/c1 and 1/(c0 + c2 d^2) for p = 2,
    # D = sqrt(c0/c2). luch clamps at 1, so this is exact only where c0 >= 1.
    lo, hi = scene_distances(scene, pos)
    samples = [lo * (hi / lo) ** (j / 199) for j in range(200)]
    f = [min(1.0, 1.0 / (c0 + c1 * d + c2 * d * d)) for d in samples]
    if c0 >= 1 and (c1 == 0 or c2 == 0):
        p = 1.0 if c2 == 0 else 2.0
        D = c0 / c1 if c2 == 0 else math.sqrt(c0 / c2)
        k = 1 / (2 * c0)
    else:
        # Fit k, D, p minimising the largest relative error over the scene's distances.
        best = None
        for pi in range(5, 81):
            p = pi / 10
            for Di in range(0, 121):
                D = lo * (100 * hi / lo) ** (Di / 120)
                h = [2 / (1 + (d / D) ** p) for d in samples]
                r = [h[j] / f[j] for j in range(len(f))]
                k = 2 / (max(r) + min(r))  # equalises the largest over- and under-shoot
                err = max(abs(k * x - 1) for x in r)
                if best is None or err < best[0]:
                    best = (err, k, D, p)
        err, k, D, p = best
        warn(f"lights[{i}].attenuation {[c0, c1, c2]} has no exact POV-Ray form; fitted "
             f"{num(k)}*2/(1+(d/{D:.4g})^{p:g}), largest error {100 * err:.2f} % for d in "
             f"[{lo:.3g}, {hi:.3g}]")
    return (f"light_source {{ {pvec(pos)}, rgb {vec(scale(ip, k))}\n"
            f"  fade_distance {num(D)} fade_power {num(p)}  // luch attenuation {[c0, c1, c2]}\n}}\n")


def proportional(a, b):
    """s with a = s*b, or None."""
    s = None
    for x, y in zip(a, b):
        if y == 0:
            if x != 0:
                return None
            continue
        if s is None:
            s = x / y
        elif abs(x / y - s) > 1e-9 * max(1, abs(s)):
            return None
    return 0.0 if s is None else s


def texture_block(name, m, obj, obj_index):
    """POV texture of material m on object obj; the checker transform depends on the object."""
    where = f"objects[{obj_index}] (material {name!r})"
    ka, kd, ks, kr, kt = m["ambient"], m["diffuse"], m["specular"], m["reflectivity"], m["transmissivity"]
    os_grey = proportional(m["specular_color"], [1.0, 1.0, 1.0])
    if os_grey is None and ks > 0:
        fail(f"{where}: specular_color {m['specular_color']} is not grey; POV-Ray's phong "
             "highlight has the light's colour")
    if kt > 0:
        # POV: ambient and diffuse are scaled by (1 - filter) and use the pigment colour, which
        # also filters the transmitted light; so Od must be proportional to Ot.
        if ka > 0 or kd > 0:
            s = None if m["checker"] else proportional(m["color"], m["transmission_color"])
            if s is None or kt >= 1:
                fail(f"{where}: transmissivity with ambient or diffuse needs color proportional "
                     "to transmission_color (no checker) and transmissivity < 1 in POV-Ray")
            ka, kd = ka * s / (1 - kt), kd * s / (1 - kt)
        pigment = f"rgbf <{', '.join(num(x) for x in m['transmission_color'])}, {num(kt)}>"
    elif m["checker"]:
        ch = m["checker"]
        size = ch.get("size", 1.0)
        c0, c1 = ch["colors"]
        # luch samples the cell at p - size/2 * N_outward (luch coordinates); POV evaluates the
        # pattern at the inverse of the listed transforms (applied in order to the pattern).
        if obj["type"] == "sphere":
            c, r = obj["center"], obj["radius"]
            k = 1 - size / (2 * r)  # p - size/2*N = c + (p - c) * k on the sphere
            if k <= 0:
                fail(f"{where}: checker size {size} >= sphere diameter {2 * r}")
            xf = f"scale {num(size)} translate {vec(scale(c, -1))} scale {num(1 / k)} translate {vec(c)}"
        else:
            if obj["type"] == "plane":
                n = norm(obj["normal"])
            else:
                a, b, cc = obj["vertices"]
                n = norm(cross(sub(b, a), sub(cc, a)))
            xf = f"scale {num(size)} translate {vec(scale(n, size / 2))}"
        pigment = f"checker rgb {vec(c0)}, rgb {vec(c1)} {xf} scale <1, 1, -1>"
    else:
        pigment = f"rgb {vec(m['color'])}"
    finish = (f"ambient {num(ka)} emission 0 diffuse {num(kd)} brilliance 1 "
              f"phong {num(ks * (os_grey or 0))} phong_size {num(m['shininess'])} specular 0 "
              f"reflection {{ {num(kr)} }}")
    return f"texture {{ pigment {{ {pigment} }} finish {{ {finish} }} }}"


def object_block(scene, i, o):
    t = o.get("type")
    name = o.get("material", "default")
    m = material(scene, name)
    tex = texture_block(name, m, o, i)
    if t == "sphere":
        shape = f"sphere {{ {pvec(o['center'])}, {num(o['radius'])}"
        # Only spheres refract in luch; planes and triangles are thin sheets (ior 1 = straight).
        inner = f"  interior {{ ior {num(m['ior'])} }}\n"
    elif t == "plane":
        n = norm(o["normal"])
        shape = f"plane {{ {pvec(n)}, {num(dot(n, o['point']))}"
        inner = ""
    elif t == "triangle":
        shape = "triangle { " + ", ".join(pvec(v) for v in o["vertices"])
        inner = ""
    elif t == "mesh":
        fail(f"objects[{i}]: type \"mesh\" is not supported (OBJ meshes are not converted)")
    else:
        fail(f"objects[{i}]: unknown type {t!r}")
    shadows = scene.get("render", {}).get("shadows", "filtered")
    if shadows not in ("filtered", "opaque"):
        fail(f"render.shadows {shadows!r} is not supported")
    if shadows == "opaque" and m["transmissivity"] > 0:
        # POV-Ray always filters shadows through transparent objects. For luch's "opaque" mode
        # the object casts no shadow and an opaque twin, invisible otherwise, casts it instead.
        # (A twin alone would not do: POV skips a second hit at the same point of a shadow ray.)
        return (f"{shape}\n  {tex}\n{inner}  no_shadow\n}}\n"
                f"{shape}\n  pigment {{ rgb 0 }} no_image no_reflection\n}}\n")
    return f"{shape}\n  {tex}\n{inner}}}\n"


def convert(path, scene):
    render = {"max_depth": 5, "min_contribution": 0.00390625}
    render.update(scene.get("render", {}))
    ia = scene.get("ambient", [0.0, 0.0, 0.0])
    out = [
        f"// {path} converted by bench/povray/toml_to_pov.py for POV-Ray 3.7.\n"
        "// z is negated throughout (luch is right-handed, POV-Ray left-handed).\n",
        "#version 3.7;\n",
        "global_settings {\n"
        "  assumed_gamma 1.0  // linear internally; write sRGB files with File_Gamma=sRGB\n"
        f"  max_trace_level {render['max_depth'] + 1}  // luch max_depth {render['max_depth']}: camera rays are bounce 0\n"
        f"  adc_bailout {num(render['min_contribution'])}\n"
        f"  ambient_light rgb {vec(ia)}\n"
        "}\n",
        f"background {{ rgb {vec(scene.get('background', [0.0, 0.0, 0.0]))} }}\n",
        camera_block(scene),
    ]
    out += [light_block(scene, i, l) for i, l in enumerate(scene.get("lights", []))]
    out += [object_block(scene, i, o) for i, o in enumerate(scene.get("objects", []))]
    return "".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("-o", "--output")
    ap.add_argument("--info", action="store_true", help='print "WIDTH HEIGHT MAX_DEPTH" and exit')
    args = ap.parse_args()
    scene = load(args.scene)
    if args.info:
        c = camera_of(scene)
        print(c["width"], c["height"], scene.get("render", {}).get("max_depth", 5))
        return
    pov = convert(args.scene, scene)
    if args.output:
        with open(args.output, "w") as f:
            f.write(pov)
    else:
        sys.stdout.write(pov)


if __name__ == "__main__":
    main()
