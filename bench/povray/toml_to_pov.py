#!/usr/bin/env python3
"""Convert a luch scene (TOML, docs/scene-format.md) into an equivalent POV-Ray 3.7 scene.

    toml_to_pov.py SCENE.toml [-o SCENE.pov]    write the POV-Ray scene (stdout without -o)
    toml_to_pov.py SCENE.toml --info            print "WIDTH HEIGHT MAX_DEPTH" of the scene
    --blur-samples N                            POV-Ray lens samples per pixel (default 64)

Render the result without antialiasing at the scene's resolution, e.g.
    povray +Iscene.pov +Oout.png +W1920 +H1080 -A +FN File_Gamma=sRGB

Equivalence (see glsl/shade.comp and the POV-Ray 3.7 sources, source/backend/render/trace.cpp):
- luch is right-handed, POV-Ray left-handed: every z (points, normals, camera) is negated.
- Camera: luch traces pixel centres along F + sx*tan_x*R + sy*tan_y*U, sx, sy in [-1, 1];
  POV-Ray's perspective camera traces direction + x0*right + y0*up, x0, y0 in [-1/2, 1/2],
  also through pixel centres, so right = 2*tan_x*R and up = 2*tan_y*U.
- Depth of field: luch's lens radius `aperture` A is POV-Ray's aperture 4A (POV's lens is a
  disk of radius aperture/4; see focal_blur below for the source lines), its focus plane at
  `focus_distance` is focal_point = position + focus_distance * view direction, and every
  pixel takes blur_samples N, N lens samples (box-filtered over the pixel, as luch's box).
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
- Objects: box, disc, cylinder and cone (with `open` for luch's open ones), torus (sturm) and
  quadric (same coefficient order, clipped_by its bounds box) are POV-Ray's own primitives, with
  their fields mirrored like points. Solids get interior { ior }; thin sheets (plane, triangle,
  disk, open cylinder and cone) keep POV's ior 1, so rays pass straight through as in luch.
- Transforms: luch's M = T*R*S acts on the mirrored fields as Z*M*Z (Z = diag(1, 1, -1)):
  scale as it is, the rotation as a matrix, the translation mirrored; a luch matrix becomes
  POV-Ray's matrix (row vectors: the transposed 3x3, then the translation). They come before
  the texture, so the checker stays in world space as in luch.
- CSG: union becomes merge (no inner surfaces), intersection and difference (the first child
  minus the others) stay; nested CSGs nest. Each child's transform is written in its own block,
  so it acts before its parents'. Every leaf gets its own texture (its material, else the
  nearest ancestor's, else "default"), so a difference's cut face shows the subtracted child's
  material as in luch. A quadric child is intersection { quadric box } (the solid f < 0 within
  its bounds), a plane child POV's half-space. The interior is the CSG's alone, shared by all
  leaves: POV-Ray tells entering from leaving by the identity of the interior crossed.
- Blob: blob { threshold T sphere { c, r, strength s } ... sturm }, POV-Ray 3.7's field
  s (1 - (d/r)^2)^2, which is luch's.
- Area lights become area_light with the same total colour (POV-Ray, like luch, spreads it over
  the array) and an sx x sy array, luch's strata, with jitter. Caveats: POV-Ray's array puts its
  outer lights on the rectangle's edges (luch jitters each sample inside its stratum, so POV's
  penumbra is a little wider for a small array); a disk is a circular array spanning the
  diameter (POV squeezes the square grid into the disc, luch maps it area-preservingly); a
  sphere is circular orient, a disc of the sphere's radius turned to face each point, which
  luch's visible-cap sampling matches only where the light is far away compared to its radius;
  orient needs a square array, so a sphere's is n x n with n = round(sqrt(samples)); circular
  arrays are at least 2 x 2. Extra samples beyond luch's strata are dropped.
- Fog: uniform fog is POV-Ray's standard fog (fog_type 1, distance D), exact, the background
  included (a ray that hits nothing is fogged over an infinite length in both). Ground fog is
  approximate: luch's density exp(-h y)/D has no POV-Ray form; fog_type 2 with fog_offset 0 and
  fog_alt 2/h has the same density and slope at height 0 (POV's falls as 1/(1 + y/fog_alt)^2
  above fog_offset, and stays at 1/D below it where luch's grows).
Anything that cannot be made equivalent (meshes, a checker on a curved or transformed solid or
in a CSG, ...) is an error: exit 1 with one line.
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


# --- transforms -------------------------------------------------------------------------------

def rotation(axis, degrees):
    """luch's right-handed axis-angle rotation as a 3x3 matrix (rows), Rodrigues' formula."""
    k = norm(axis)
    a = math.radians(degrees)
    c, s, t = math.cos(a), math.sin(a), 1 - math.cos(a)
    x, y, z = k
    return [[c + t * x * x, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, c + t * z * z]]


def scale_of(o):
    s = o.get("scale", 1.0)
    return [float(s)] * 3 if isinstance(s, (int, float)) else [float(x) for x in s]


def object_matrix(o):
    """luch's object-to-world M = T*R*S as (3x3 rows, translation), or None without a transform."""
    if "matrix" in o:
        m = o["matrix"]
        return [row[:3] for row in m[:3]], [row[3] for row in m[:3]]
    if not any(k in o for k in ("translate", "rotate", "scale")):
        return None
    r = rotation(o["rotate"]["axis"], o["rotate"]["degrees"]) if "rotate" in o else \
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    s = scale_of(o)
    return [[r[i][j] * s[j] for j in range(3)] for i in range(3)], list(o.get("translate", [0.0, 0.0, 0.0]))


def apply(mt, p):
    """World position of the object-space point p."""
    if mt is None:
        return list(p)
    a, t = mt
    return [dot(a[i], p) + t[i] for i in range(3)]


def apply_normal(mt, n):
    """World normal of the object-space normal n: (M^-1)^T n = cofactor(A) n (up to a scale)."""
    if mt is None:
        return norm(n)
    a = mt[0]
    cols = [[a[0][j], a[1][j], a[2][j]] for j in range(3)]
    cof = [cross(cols[1], cols[2]), cross(cols[2], cols[0]), cross(cols[0], cols[1])]  # rows of cof^T
    sign = 1.0 if dot(cols[0], cof[0]) > 0 else -1.0  # det A; cof = det * A^-1
    return norm([sign * sum(cof[j][i] * n[j] for j in range(3)) for i in range(3)])


def mirrored_matrix(a):
    """Z A Z with Z = diag(1, 1, -1): the same linear map in POV-Ray's mirrored coordinates."""
    z = [1, 1, -1]
    return [[z[i] * z[j] * a[i][j] for j in range(3)] for i in range(3)]


def pov_matrix(a, t=(0.0, 0.0, 0.0)):
    """POV-Ray's matrix keyword: row vectors, so the transpose of A, then the translation."""
    return "matrix <" + ", ".join(num(a[j][i]) for i in range(3) for j in range(3)) + \
        ", " + ", ".join(num(x) for x in t) + ">"


def transform_block(o):
    """POV-Ray transformations equal to the object's luch transform, in POV-Ray's coordinates.

    The object's own fields are written mirrored (z negated), so the luch map M becomes
    Z M Z: a scale stays as it is, a rotation becomes Z R Z (written as a matrix, since POV-Ray's
    rotate is Euler angles), a translation is mirrored. Applied in the order S, R, T like M."""
    if "matrix" in o:
        a, t = object_matrix(o)
        return f"  {pov_matrix(mirrored_matrix(a), mirror(t))}  // luch matrix\n"
    out = ""
    if "scale" in o:
        out += f"  scale {vec(scale_of(o))}\n"
    if "rotate" in o:
        r = o["rotate"]
        out += (f"  {pov_matrix(mirrored_matrix(rotation(r['axis'], r['degrees'])))}"
                f"  // luch rotate {num(r['degrees'])} deg about {vec(r['axis'])}\n")
    if "translate" in o:
        out += f"  translate {pvec(o['translate'])}\n"
    return out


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

def camera_block(scene, blur_samples=64):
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
        f"  right {pvec(scale(right, 2 * tan_x))}\n  up {pvec(scale(up, 2 * tan_y))}\n"
        + focal_blur(c, pos, look_at, forward, blur_samples) + "}\n"
    )


def focal_blur(c, pos, look_at, forward, blur_samples):
    """POV-Ray 3.7's focal blur for luch's thin lens ("" for a pinhole, aperture 0).

    luch (glsl/common/sampling.glsl, camera_ray): the ray starts at position + A*(dx R + dy U),
    (dx, dy) uniform on the unit disk (concentric map), A = `aperture`, and passes through the
    pinhole ray's point on the plane perpendicular to the view direction at `focus_distance`.
    POV-Ray 3.7.0.10, source/backend/render/tracepixel.cpp:
    - JitterCameraRay (lines 1041-1072): r = Aperture * 0.5 (line 1046); the eye moves by
      r * (Sample_Grid[i] + jitter) along the unit vectors XPerp, YPerp perpendicular to the view
      direction (lines 1052-1063), and the ray, direction*Focal_Distance/|direction| minus that
      move (lines 1069-1070), passes through the pinhole ray's point on the plane perpendicular
      to the view direction at Focal_Distance (`direction` + x0 right + y0 up is not normalised
      before, line 315, so its component along the view is |direction|).
    - FocalBlurData (lines 1076-1243): the lens samples Sample_Grid lie in a disk of radius 0.5,
      not 1: the 4-point grid at +-0.25, hexagonal grids of 7, 19 or 37 points out to 0.433,
      and beyond 37 samples points drawn on the disk of radius 0.5 (GetSubRandomOnDiscGenerator
      (0, 0.5, ...), line 1204, rejected where lengthSqr > 0.25, line 1213); each is jittered
      by up to +-Max_Jitter, half the hex spacing for exactly 7, 19 or 37 samples, else
      0.5/sqrt(N) (lines 1160-1174, 1048-1053). The lens is thus a disk of radius
      0.5 * Aperture/2, a quarter of POV-Ray's aperture: aperture = 4 A.
    - Focal_Distance is |focal_point - location| (source/backend/parser/parse.cpp, lines
      1952-1956); the point on the view axis at focus_distance F gives the plane at F.
    - blur_samples MIN, MAX (parse.cpp lines 2054-2068): at least MIN, at most MAX lens samples
      per pixel, each at a jittered point of the pixel (a box-filtered pixel, lines 971-985);
      after each batch the pixel stops once MIN are taken and the variance of their mean is
      below variance * chdtri(n, confidence) / chdtri(MAX - 1, confidence) (lines 1020-1036,
      1078-1084). MIN = MAX here: every pixel takes all MAX samples (confidence and variance
      are written but cannot stop a pixel early). The points are POV's own placement (a hex
      grid, then quasi-random), not luch's concentric map: both about uniform on the disk.
    Render without POV-Ray's antialiasing (-A): the focal-blur path already supersamples."""
    a = float(c.get("aperture", 0.0))
    if a <= 0.0:
        return ""
    focus = float(c.get("focus_distance", math.dist(pos, look_at)))
    point = add(pos, scale(forward, focus))
    return (
        f"  // luch aperture {num(a)} (lens radius), focus_distance {num(focus)}: POV-Ray's\n"
        "  // lens radius is aperture/4 (bench/povray/toml_to_pov.py, focal_blur)\n"
        f"  aperture {num(4.0 * a)}\n  focal_point {pvec(point)}\n"
        f"  blur_samples {blur_samples}, {blur_samples}\n  confidence 0.99\n  variance 0.0001\n"
    )


def compose(parent, child):
    """The map `parent` after `child` (either None for the identity), as (3x3 rows, translation)."""
    if parent is None or child is None:
        return parent or child
    (a, t), (b, u) = parent, child
    ab = [[dot(a[i], [b[0][j], b[1][j], b[2][j]]) for j in range(3)] for i in range(3)]
    return ab, add([dot(a[i], u) for i in range(3)], t)


def box_corners(mt, lo, hi):
    return [apply(mt, [(lo, hi)[(k >> j) & 1][j] for j in range(3)]) for k in range(8)]


def bound_points(o, mt):
    """World points around a bounded object (corners of object-space boxes); none for planes."""
    t = o.get("type")
    if t == "triangle":
        return [apply(mt, v) for v in o["vertices"]]
    if t == "csg":
        return [p for c in o.get("children", []) for p in bound_points(c, compose(mt, object_matrix(c)))]
    if t == "blob":
        return [p for c in o["components"]
                for p in box_corners(mt, sub(c["center"], [c["radius"]] * 3), add(c["center"], [c["radius"]] * 3))]
    if t == "sphere":
        r = o["radius"]
        lo, hi = sub(o["center"], [r] * 3), add(o["center"], [r] * 3)
    elif t == "box":
        lo, hi = o["min"], o["max"]
    elif t == "quadric":
        lo, hi = o["bounds"]["min"], o["bounds"]["max"]
    elif t == "torus":
        R = o["major_radius"] + o["minor_radius"]
        lo, hi = [-R, -o["minor_radius"], -R], [R, o["minor_radius"], R]
    elif t in ("disk", "cylinder", "cone"):
        ends = [o["center"]] if t == "disk" else [o["base"], o["cap"]]
        r = max(o.get(k, 0.0) for k in ("radius", "base_radius", "cap_radius"))
        lo = [min(e[j] for e in ends) - r for j in range(3)]
        hi = [max(e[j] for e in ends) + r for j in range(3)]
    else:
        return []
    return box_corners(mt, lo, hi)


def scene_distances(scene, light_pos):
    """Distances from a light to points that matter: object extents, plane feet, camera."""
    pts = [camera_of(scene)["position"], camera_of(scene)["look_at"]]
    ds = []
    for o in scene.get("objects", []):
        t = o.get("type")
        mt = object_matrix(o)
        if t == "sphere" and mt is None:
            d = math.dist(light_pos, o["center"])
            ds += [max(d - o["radius"], 1e-3), d + o["radius"]]
        elif t == "plane":
            n = apply_normal(mt, o["normal"])
            h = dot(sub(light_pos, apply(mt, o["point"])), n)
            pts.append(sub(light_pos, scale(n, h)))  # foot of the light on the plane
        else:
            pts += bound_points(o, mt)
    ds += [math.dist(light_pos, p) for p in pts]
    return max(min(ds), 1e-3), max(ds) * 1.5  # planes reach beyond every listed point


def strata(samples):
    """luch's sx x sy grid of a light's samples (src/sampling/light.rs)."""
    sx = max(1, math.isqrt(samples))
    return sx, max(1, samples // sx)


def perpendicular_pair(n):
    """Two unit vectors completing unit n to an orthonormal basis."""
    a = [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0]
    u = norm(cross(n, a))
    return u, cross(n, u)


def area_light(light):
    """The area_light modifier of a luch area light ("" for a point light)."""
    shape = light.get("shape", "point")
    if shape == "point":
        return ""
    samples = light.get("samples", 16)
    if shape == "rectangle":
        e1, e2 = light["edge1"], light["edge2"]
        (n1, n2), extra = strata(samples), ""
    else:
        r = light["radius"]
        u, v = perpendicular_pair(norm(light["normal"]) if shape == "disk" else [0.0, 1.0, 0.0])
        e1, e2 = scale(u, 2 * r), scale(v, 2 * r)
        # POV-Ray's circular arrays need at least 2 x 2 lights.
        if shape == "disk":
            (n1, n2), extra = [max(2, n) for n in strata(samples)], " circular"
        else:
            n1 = n2 = max(2, round(math.sqrt(samples)))
            extra = " circular orient"
    return (f"  area_light {pvec(e1)}, {pvec(e2)}, {n1}, {n2} jitter{extra}"
            f"  // luch {shape}, {samples} samples\n")


def light_block(scene, i, light):
    pos = light["position"]
    ip = scale(light.get("color", [1.0, 1.0, 1.0]), light.get("intensity", 1.0))
    c0, c1, c2 = light.get("attenuation", [1.0, 0.0, 0.0])
    area = area_light(light)
    if c1 == 0 and c2 == 0:  # constant: a scale of the light's colour
        if area:
            return f"light_source {{ {pvec(pos)}, rgb {vec(scale(ip, min(1, 1 / c0)))}\n{area}}}\n"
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
            f"  fade_distance {num(D)} fade_power {num(p)}  // luch attenuation {[c0, c1, c2]}\n"
            f"{area}}}\n")


def fog_block(scene):
    fog = scene.get("fog")
    if fog is None:
        return ""
    c, d, h = fog["color"], fog["distance"], fog.get("height_falloff", 0.0)
    if h == 0:
        return f"fog {{ fog_type 1 distance {num(d)} color rgb {vec(c)} }}\n"
    warn(f"fog.height_falloff {h}: luch's exponential ground fog is approximated by POV-Ray's "
         f"fog_type 2 (fog_offset 0, fog_alt {2 / h:.4g})")
    return (f"fog {{ fog_type 2 distance {num(d)} color rgb {vec(c)}\n"
            f"  fog_offset 0 fog_alt {num(2 / h)} up <0, 1, 0>  // luch height_falloff {num(h)}\n}}\n")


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


def texture_block(name, m, obj, at):
    """POV texture of material m on object obj (at: where it is in the scene file); the checker
    transform depends on the object."""
    where = f"{at} (material {name!r})"
    ka, kd, ks, kr, kt = m["ambient"], m["diffuse"], m["specular"], m["reflectivity"], m["transmissivity"]
    rough = [k for k in ("reflection_roughness", "transmission_roughness") if m.get(k, 0) > 0]
    if rough:
        warn(f"{where}: {' and '.join(rough)} dropped: POV-Ray has no sampled glossy lobe "
             "(its nearest is averaged micro-normals); converted as a perfect mirror / clear")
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
        mt = object_matrix(obj)
        if obj["type"] not in ("sphere", "plane", "triangle") or (obj["type"] == "sphere" and mt):
            fail(f"{where}: a checker is converted on planes, triangles and untransformed spheres "
                 f"only (luch samples it half a cell beneath the surface, along the normal)")
        if obj["type"] == "sphere":
            c, r = obj["center"], obj["radius"]
            k = 1 - size / (2 * r)  # p - size/2*N = c + (p - c) * k on the sphere
            if k <= 0:
                fail(f"{where}: checker size {size} >= sphere diameter {2 * r}")
            xf = f"scale {num(size)} translate {vec(scale(c, -1))} scale {num(1 / k)} translate {vec(c)}"
        else:
            # The pattern stays in world space (the texture follows the object's transform in
            # the POV-Ray block), so the offset is along the world normal.
            if obj["type"] == "plane":
                n = apply_normal(mt, obj["normal"])
            else:
                a, b, cc = (apply(mt, v) for v in obj["vertices"])
                n = norm(cross(sub(b, a), sub(cc, a)))
            xf = f"scale {num(size)} translate {vec(scale(n, size / 2))}"
        pigment = f"checker rgb {vec(c0)}, rgb {vec(c1)} {xf} scale <1, 1, -1>"
    else:
        pigment = f"rgb {vec(m['color'])}"
    finish = (f"ambient {num(ka)} emission 0 diffuse {num(kd)} brilliance 1 "
              f"phong {num(ks * (os_grey or 0))} phong_size {num(m['shininess'])} specular 0 "
              f"reflection {{ {num(kr)} }}")
    return f"texture {{ pigment {{ {pigment} }} finish {{ {finish} }} }}"


def primitive(o, at, in_csg):
    """The POV-Ray text opening primitive o (its closing brace left to the caller) and whether
    it is a closed solid. In a CSG every child is a solid: a quadric is {f < 0} within its
    bounds box, and open tubes and thin sheets are refused."""
    t = o.get("type")
    if in_csg and (t in ("triangle", "disk", "mesh") or (t in ("cylinder", "cone") and o.get("open", False))):
        fail(f"{at}: a {'open ' if t in ('cylinder', 'cone') else ''}{t} is not a solid and cannot "
             "be a CSG child")
    if t == "sphere":
        return f"sphere {{ {pvec(o['center'])}, {num(o['radius'])}", True
    if t == "plane":
        # A top-level plane is a thin sheet (ior 1); in a CSG it is the half-space opposite its
        # normal, POV-Ray's inside of a plane too.
        n = norm(o["normal"])
        return f"plane {{ {pvec(n)}, {num(dot(n, o['point']))}", in_csg
    if t == "triangle":
        return "triangle { " + ", ".join(pvec(v) for v in o["vertices"]), False
    if t == "box":
        return f"box {{ {pvec(o['min'])}, {pvec(o['max'])}", True  # POV-Ray sorts the corners
    if t == "disk":
        return (f"disc {{ {pvec(o['center'])}, {pvec(norm(o['normal']))}, {num(o['radius'])}, "
                f"{num(o.get('hole_radius', 0.0))}"), False
    if t == "cylinder":
        is_open = o.get("open", False)
        return (f"cylinder {{ {pvec(o['base'])}, {pvec(o['cap'])}, {num(o['radius'])}"
                + (" open" if is_open else "")), not is_open
    if t == "cone":
        is_open = o.get("open", False)
        return (f"cone {{ {pvec(o['base'])}, {num(o['base_radius'])}, {pvec(o['cap'])}, "
                f"{num(o['cap_radius'])}" + (" open" if is_open else "")), not is_open
    if t == "torus":
        # Both tori lie in the xz plane around y (mirroring z leaves them as they are); sturm
        # makes POV-Ray solve the quartic with Sturm sequences, its accurate solver.
        return f"torus {{ {num(o['major_radius'])}, {num(o['minor_radius'])} sturm", True
    if t == "quadric":
        # POV-Ray: quadric { <A,B,C>, <D,E,F>, <G,H,I>, J } is
        # A x^2 + B y^2 + C z^2 + D xy + E xz + F yz + G x + H y + I z + J = 0, luch's order;
        # mirroring z negates the terms odd in z (E, F, I). Inside is f < 0 in both. The bounds
        # box is in object space (listed before the transform). On its own the surface is cut
        # open by it (clipped_by) in both; as a CSG child it is the solid {f < 0} within the box,
        # capped by the box's faces.
        A, B, C, D, E, F, G, H, I, J = o["coefficients"]
        b = o["bounds"]
        quadric = f"quadric {{ {vec([A, B, C])}, {vec([D, -E, -F])}, {vec([G, H, -I])}, {num(J)}"
        box = f"box {{ {pvec(b['min'])}, {pvec(b['max'])} }}"
        if in_csg:
            return f"intersection {{ {quadric} }}\n  {box}", True
        return f"{quadric}\n  clipped_by {{ {box} }}", True
    if t == "blob":
        # POV-Ray 3.7's blob field is luch's: sum of s (1 - (d/r)^2)^2 inside each component's
        # radius, the surface where it equals the threshold; sturm for its accurate solver.
        comps = "\n".join(f"  sphere {{ {pvec(c['center'])}, {num(c['radius'])}, strength "
                          f"{num(c.get('strength', 1.0))} }}" for c in o["components"])
        return f"blob {{ threshold {num(o['threshold'])}\n{comps}\n  sturm", True
    if t == "mesh":
        fail(f"{at}: type \"mesh\" is not supported (OBJ meshes are not converted)")
    fail(f"{at}: unknown type {t!r}")


def indent(text, by="  "):
    return "".join(by + line if line.strip() else line for line in text.splitlines(True))


CSG_KEYWORDS = {"union": "merge", "intersection": "intersection", "difference": "difference"}


def csg_leaves(o, inherited, at):
    """(child, resolved material name, location) of every leaf of CSG o, depth first."""
    name = o.get("material", inherited)
    children = o.get("children") or fail(f"{at}: a csg needs children")
    for j, c in enumerate(children):
        where = f"{at}.children[{j}]"
        if c.get("type") == "csg":
            yield from csg_leaves(c, name, where)
        else:
            yield c, c.get("material", name), where


def csg_text(scene, o, inherited, at, textured):
    """POV-Ray CSG of luch CSG o without its closing brace: union as merge (no inner surfaces),
    intersection, difference (the first child minus the others). Every leaf carries its own
    texture (the material it names, else its nearest ancestor's, else "default"), so that a
    difference's cut face shows the subtracted child's material as in luch; `textured` False
    leaves them bare (the shadow twin below). Each child's transform comes inside its own
    block, so it acts before its parents' as in luch."""
    op = o.get("operation")
    if op not in CSG_KEYWORDS:
        fail(f"{at}: unknown csg operation {op!r}")
    name = o.get("material", inherited)
    parts = []
    for j, c in enumerate(o.get("children") or fail(f"{at}: a csg needs children")):
        where = f"{at}.children[{j}]"
        if c.get("type") == "csg":
            parts.append(csg_text(scene, c, name, where, textured) + "}\n")
            continue
        shape, _ = primitive(c, where, True)
        if object_matrix(c):
            shape += "\n" + transform_block(c).rstrip("\n")
        tex = ""
        if textured:
            cname = c.get("material", name)
            m = material(scene, cname)
            if m["checker"]:
                fail(f"{where}: a checker is not converted inside a csg")
            tex = f"  {texture_block(cname, m, c, where)}\n"
        parts.append(f"{shape}\n{tex}}}\n")
    text = f"{CSG_KEYWORDS[op]} {{  // luch csg {op}\n" + "".join(indent(p) for p in parts)
    if object_matrix(o):
        text += transform_block(o)
    return text


def object_block(scene, i, o):
    t = o.get("type")
    at = f"objects[{i}]"
    name = o.get("material", "default")
    shadows = scene.get("render", {}).get("shadows", "filtered")
    if shadows not in ("filtered", "opaque"):
        fail(f"render.shadows {shadows!r} is not supported")
    if t == "csg":
        leaves = list(csg_leaves(o, "default", at))
        mats = [material(scene, n) for _, n, _ in leaves]
        # POV-Ray decides whether a ray enters or leaves by the identity of the interior it
        # crosses: one interior on the whole CSG is shared by every leaf (as luch, which goes
        # from vacuum into the material's ior through any face of the solid and back). Leaves
        # of one CSG are therefore given one ior, that of its transparent materials.
        iors = sorted({m["ior"] for m in mats if m["transmissivity"] > 0})
        if len(iors) > 1:
            warn(f"{at}: transparent leaves of different ior {iors}; POV-Ray gets {iors[0]} "
                 "for the whole csg")
        ior = iors[0] if iors else mats[0]["ior"]
        body = csg_text(scene, o, "default", at, True)
        inner = f"  interior {{ ior {num(ior)} }}\n"
        if shadows == "opaque" and any(m["transmissivity"] > 0 for m in mats):
            twin = csg_text(scene, o, "default", at, False)
            return (f"{body}{inner}  no_shadow\n}}\n"
                    f"{twin}  pigment {{ rgb 0 }} no_image no_reflection\n}}\n")
        return f"{body}{inner}}}\n"
    m = material(scene, name)
    tex = texture_block(name, m, o, at)
    shape, solid = primitive(o, at, False)
    # Thin sheets (planes, triangles, disks, open tubes) keep POV's ior 1 as in luch, where
    # transmitted light passes straight through them.
    inner = f"  interior {{ ior {num(m['ior'])} }}\n" if solid else ""
    # The transform comes before the texture, so that the (world-space) checker stays put.
    if object_matrix(o):
        shape += "\n" + transform_block(o).rstrip("\n")
    if shadows == "opaque" and m["transmissivity"] > 0:
        # POV-Ray always filters shadows through transparent objects. For luch's "opaque" mode
        # the object casts no shadow and an opaque twin, invisible otherwise, casts it instead.
        # (A twin alone would not do: POV skips a second hit at the same point of a shadow ray.)
        return (f"{shape}\n  {tex}\n{inner}  no_shadow\n}}\n"
                f"{shape}\n  pigment {{ rgb 0 }} no_image no_reflection\n}}\n")
    return f"{shape}\n  {tex}\n{inner}}}\n"


def convert(path, scene, blur_samples=64):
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
        camera_block(scene, blur_samples),
        fog_block(scene),
    ]
    out += [light_block(scene, i, l) for i, l in enumerate(scene.get("lights", []))]
    out += [object_block(scene, i, o) for i, o in enumerate(scene.get("objects", []))]
    return "".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("-o", "--output")
    ap.add_argument("--info", action="store_true", help='print "WIDTH HEIGHT MAX_DEPTH" and exit')
    ap.add_argument("--blur-samples", type=int, default=64, metavar="N",
                    help="lens samples per pixel of POV-Ray's focal blur (camera aperture > 0; default 64)")
    args = ap.parse_args()
    scene = load(args.scene)
    if args.info:
        c = camera_of(scene)
        print(c["width"], c["height"], scene.get("render", {}).get("max_depth", 5))
        return
    if args.blur_samples < 1:
        fail(f"--blur-samples must be at least 1, got {args.blur_samples}")
    pov = convert(args.scene, scene, args.blur_samples)
    if args.output:
        with open(args.output, "w") as f:
            f.write(pov)
    else:
        sys.stdout.write(pov)


if __name__ == "__main__":
    main()
