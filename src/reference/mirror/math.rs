//! The GLSL built-ins as lavapipe runs them, the sphere's roots (glsl/common/shapes/sphere.glsl)
//! and the watertight ray–triangle test (glsl/common/shapes/triangle.glsl; Woop, Benthin & Wald
//! 2013, "Watertight Ray/Triangle Intersection", JCGT 2(1)), operation for operation in f32.

/// A vec3.
pub(super) type V3 = [f32; 3];

// ---- GLSL built-ins, as lavapipe evaluates them ----

/// GLSL `min` (NIR `fmin`, LLVM `minnum`): `y < x ? y : x`, and the other operand of a NaN.
pub(super) fn min(x: f32, y: f32) -> f32 {
    if x.is_nan() || y < x {
        y
    } else {
        x
    }
}

/// GLSL `max`: `x < y ? y : x`, and the other operand of a NaN.
pub(super) fn max(x: f32, y: f32) -> f32 {
    if x.is_nan() || x < y {
        y
    } else {
        x
    }
}

/// GLSL `int(x)` as x86 `cvttps2dq` does it: truncation, `i32::MIN` when out of range or NaN.
pub(super) fn to_int(x: f32) -> i32 {
    if (-2_147_483_648.0..2_147_483_648.0).contains(&x) {
        x as i32
    } else {
        i32::MIN
    }
}

/// `a - b`.
pub(super) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// GLSL `dot` (x, y, z summed left to right).
pub(super) fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// GLSL `dot(row, vec4(p, 1.0))`: left to right, as `dot`.
pub(super) fn dot_point(row: [f32; 4], p: V3) -> f32 {
    row[0] * p[0] + row[1] * p[1] + row[2] * p[2] + row[3] * 1.0
}

/// GLSL `dot(row, vec4(v, 0.0))`. Mesa drops the zero term, and on lavapipe (Mesa 22.3) the
/// three products that remain are summed z first: `(z + y) + x` — found by comparing hits bit
/// for bit with the GPU's; any other order differs in the last bit for some rays.
pub(super) fn dot_vector(row: [f32; 4], v: V3) -> f32 {
    row[2] * v[2] + row[1] * v[1] + row[0] * v[0]
}

/// `v.xyz`.
pub(super) fn xyz(v: [f32; 4]) -> V3 {
    [v[0], v[1], v[2]]
}

/// GLSL `max(v.r, max(v.g, v.b)) <= 0`: light fully blocked.
pub(super) fn blocked(v: V3) -> bool {
    max(v[0], max(v[1], v[2])) <= 0.0
}

/// `a * b`, component by component.
pub(super) fn mul3(a: V3, b: V3) -> V3 {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

// ---- shapes/sphere.glsl ----

/// `sphere_roots`: both roots of |o + t·d − c|² = r², t0 ≤ t1.
pub(super) fn sphere_roots(o: V3, d: V3, sphere: [f32; 4]) -> Option<(f32, f32)> {
    let oc = sub(o, xyz(sphere));
    let a = dot(d, d);
    let b = dot(oc, d);
    let k = b / a;
    let perp = [oc[0] - k * d[0], oc[1] - k * d[1], oc[2] - k * d[2]];
    let disc = sphere[3] * sphere[3] - dot(perp, perp);
    if disc < 0.0 {
        return None;
    }
    let c = dot(oc, oc) - sphere[3] * sphere[3];
    let sign = if b > 0.0 {
        1.0
    } else if b < 0.0 {
        -1.0
    } else {
        0.0
    };
    let mut q = -b - sign * (a * disc).sqrt();
    if b == 0.0 {
        q = -(a * disc).sqrt();
    }
    let r0 = c / q;
    let r1 = q / a;
    Some((min(r0, r1), max(r0, r1)))
}

// ---- shapes/triangle.glsl: the watertight triangle test ----

/// `WatertightRay`: the shear onto +z; the axis permutation as one-hot vectors.
pub(super) struct WatertightRay {
    kx: V3,
    ky: V3,
    kz: V3,
    shear: V3,
}

/// The unit vector of axis `k`.
fn one_hot(k: usize) -> V3 {
    let mut v = [0.0; 3];
    v[k] = 1.0;
    v
}

/// `watertight_ray`: the per-ray constants (dominant axis kz, shear).
pub(super) fn watertight_ray(d: V3) -> WatertightRay {
    let ad = d.map(f32::abs);
    let kz = if ad[0] >= ad[1] && ad[0] >= ad[2] {
        0
    } else if ad[1] >= ad[2] {
        1
    } else {
        2
    };
    let mut kx = (kz + 1) % 3;
    let mut ky = (kx + 1) % 3;
    let dz = d[kz];
    if dz < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    let (kx, ky, kz) = (one_hot(kx), one_hot(ky), one_hot(kz));
    WatertightRay {
        shear: [dot(d, kx) / dz, dot(d, ky) / dz, 1.0 / dz],
        kx,
        ky,
        kz,
    }
}

/// `watertight_crossing`: t and the barycentrics of v1, v2 at any t; `None` on a miss.
pub(super) fn watertight_crossing(r: &WatertightRay, o: V3, v: [V3; 3]) -> Option<(f32, [f32; 2])> {
    let (a, b, c) = (sub(v[0], o), sub(v[1], o), sub(v[2], o));
    let (az, bz, cz) = (dot(a, r.kz), dot(b, r.kz), dot(c, r.kz));
    let ax = dot(a, r.kx) - r.shear[0] * az;
    let ay = dot(a, r.ky) - r.shear[1] * az;
    let bx = dot(b, r.kx) - r.shear[0] * bz;
    let by = dot(b, r.ky) - r.shear[1] * bz;
    let cx = dot(c, r.kx) - r.shear[0] * cz;
    let cy = dot(c, r.ky) - r.shear[1] * cz;
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let t = r.shear[2] * (u * az + v * bz + w * cz) / det;
    Some((t, [v / det, w / det]))
}

/// `intersect_watertight`: t in [tmin, tmax] and barycentrics of v1, v2; t = −1 on a miss.
pub(super) fn intersect_watertight(
    r: &WatertightRay,
    o: V3,
    v: [V3; 3],
    tmin: f32,
    tmax: f32,
) -> (f32, [f32; 2]) {
    match watertight_crossing(r, o, v) {
        Some((t, uv)) if t >= tmin && t <= tmax => (t, uv),
        _ => (-1.0, [0.0; 2]),
    }
}
