//! The shape units of glsl/common/shapes/ and their dispatch (glsl/common/shapes.glsl), with
//! the crossings of glsl/common/crossings.glsl, operation for operation in f32 as lavapipe runs
//! them.

use super::math::*;
use crate::gpu::{GpuInstance, GpuObject, NO_INSTANCE, T_INFINITY};
use crate::shape::Kind;

/// `Crossings`: up to four crossings in increasing t, with their parts (unused slots hold
/// `T_INFINITY`), and a triangle's barycentrics.
#[derive(Clone, Copy, Debug)]
pub(super) struct Crossings {
    pub t: [f32; 4],
    pub part: [u32; 4],
    pub count: u32,
    pub uv: [f32; 2],
}

impl Crossings {
    /// `crossings_none`.
    fn none() -> Crossings {
        Crossings {
            t: [T_INFINITY; 4],
            part: [0; 4],
            count: 0,
            uv: [0.0; 2],
        }
    }

    /// `crossings_push`.
    fn push(&mut self, t: f32, part: u32) {
        if self.count < 4 {
            self.t[self.count as usize] = t;
            self.part[self.count as usize] = part;
        }
        self.count = (self.count + 1).min(4);
    }

    /// `crossings_first`: the first crossing with lo < t < hi, as (t, part).
    pub fn first(&self, lo: f32, hi: f32) -> Option<(f32, u32)> {
        (0..self.count as usize)
            .find(|&i| self.t[i] > lo && self.t[i] < hi)
            .map(|i| (self.t[i], self.part[i]))
    }

    /// `crossings_count`: how many lie in (lo, hi) and in [entry, exit).
    pub fn count_in(&self, lo: f32, hi: f32, entry: f32, exit: f32) -> u32 {
        (0..self.count as usize)
            .filter(|&i| {
                let t = self.t[i];
                t > lo && t < hi && t >= entry && t < exit
            })
            .count() as u32
    }
}

/// `instance_ray`: the object-space ray of a transformed object.
pub(super) fn instance_ray(inst: &GpuInstance, o: V3, d: V3) -> (V3, V3) {
    let m = &inst.world_to_object;
    (
        [dot_point(m[0], o), dot_point(m[1], o), dot_point(m[2], o)],
        [
            dot_vector(m[0], d),
            dot_vector(m[1], d),
            dot_vector(m[2], d),
        ],
    )
}

/// `object_line`: the world-space line o + t·d in the frame of the object's parameters.
pub(super) fn object_line(instances: &[GpuInstance], obj: &GpuObject, o: V3, d: V3) -> (V3, V3) {
    if obj.instance == NO_INSTANCE {
        return (o, d);
    }
    instance_ray(&instances[obj.instance as usize], o, d)
}

/// `object_crossings`: an analytic object's crossings with the world-space line.
pub(super) fn object_crossings(
    instances: &[GpuInstance],
    obj: &GpuObject,
    o: V3,
    d: V3,
    wr: &WatertightRay,
) -> Crossings {
    let (lo, ld) = object_line(instances, obj, o, d);
    // A moving triangle is crossed in its frame (a static one is always in world space).
    if obj.kind == Kind::Triangle.code() && obj.instance != NO_INSTANCE {
        return object_crossings_local(obj, lo, ld, &watertight_ray(ld));
    }
    object_crossings_local(obj, lo, ld, wr)
}

/// `object_crossings_local`: the one dispatch over the kinds.
fn object_crossings_local(obj: &GpuObject, o: V3, d: V3, wr: &WatertightRay) -> Crossings {
    let mut c = Crossings::none();
    let Some(kind) = Kind::from_code(obj.kind) else {
        return c;
    };
    match kind {
        Kind::Sphere => {
            if let Some((t0, t1)) = sphere_roots(o, d, obj.a) {
                c.push(t0, 0);
                c.push(t1, 0);
            }
        }
        Kind::Plane => {
            let denom = dot(xyz(obj.a), d);
            if denom != 0.0 {
                c.push((obj.a[3] - dot(xyz(obj.a), o)) / denom, 0);
            }
        }
        Kind::Triangle => {
            if let Some((t, uv)) = watertight_crossing(wr, o, [xyz(obj.a), xyz(obj.b), xyz(obj.c)])
            {
                c.push(t, 0);
                c.uv = uv;
            }
        }
        Kind::Mesh => {}
        Kind::Box => box_crossings(obj, o, d, &mut c),
        Kind::Disk => disk_crossings(obj, o, d, &mut c),
        Kind::Cylinder => cylinder_crossings(obj, o, d, &mut c),
        Kind::Cone => cone_crossings(obj, o, d, &mut c),
        Kind::Torus => torus_crossings(obj, o, d, &mut c),
        Kind::Quadric => quadric_crossings(obj, o, d, &mut c),
        // Swept in t order instead (`csg::csg_sweep`, `blob::blob_next`).
        Kind::Csg | Kind::Blob => {}
    }
    c
}

/// GLSL `b < 0.0 ? -1.0 : 1.0`.
fn sign_or_one(b: f32) -> f32 {
    if b < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// shapes/box.glsl
fn box_crossings(obj: &GpuObject, o: V3, d: V3, c: &mut Crossings) {
    let (mut t_near, mut t_far) = (-T_INFINITY, T_INFINITY);
    let (mut near_part, mut far_part) = (0u32, 0u32);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < obj.a[a] || o[a] > obj.b[a] {
                return;
            }
            continue;
        }
        let rising = d[a] > 0.0;
        let t_lo = (obj.a[a] - o[a]) / d[a];
        let t_hi = (obj.b[a] - o[a]) / d[a];
        let (enter, leave) = if rising { (t_lo, t_hi) } else { (t_hi, t_lo) };
        if enter > t_near {
            t_near = enter;
            near_part = 2 * a as u32 + if rising { 0 } else { 1 };
        }
        if leave < t_far {
            t_far = leave;
            far_part = 2 * a as u32 + if rising { 1 } else { 0 };
        }
    }
    if t_near <= t_far && t_near > -T_INFINITY && t_far < T_INFINITY {
        c.push(t_near, near_part);
        c.push(t_far, far_part);
    }
}

/// shapes/disk.glsl
fn disk_crossings(obj: &GpuObject, o: V3, d: V3, c: &mut Crossings) {
    if d[2] == 0.0 {
        return;
    }
    let t = -o[2] / d[2];
    let p = [o[0] + t * d[0], o[1] + t * d[1]];
    let r2 = p[0] * p[0] + p[1] * p[1];
    if r2 <= obj.a[0] * obj.a[0] && r2 >= obj.a[1] * obj.a[1] {
        c.push(t, 0);
    }
}

/// `dot(a.xy, b.xy)`.
fn dot2(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1]
}

/// `cylinder_side_roots`.
fn cylinder_side_roots(o: V3, d: V3, r: f32) -> Option<(f32, f32)> {
    let a = dot2(d, d);
    if a == 0.0 {
        return None;
    }
    let b = dot2(o, d);
    let cross_z = o[0] * d[1] - o[1] * d[0];
    let disc = a * r * r - cross_z * cross_z;
    if disc < 0.0 {
        return None;
    }
    let cc = dot2(o, o) - r * r;
    let q = -(b + sign_or_one(b) * disc.sqrt());
    let r0 = q / a;
    let r1 = if q == 0.0 { r0 } else { cc / q };
    Some((min(r0, r1), max(r0, r1)))
}

/// The slab 0 <= z <= 1 along the line: (entry, exit, entry part, exit part), or `None` when a
/// line parallel to it lies outside.
fn slab(o: V3, d: V3) -> Option<(f32, f32, u32, u32)> {
    if d[2] != 0.0 {
        let ta = -o[2] / d[2];
        let tb = (1.0 - o[2]) / d[2];
        Some(if d[2] > 0.0 {
            (ta, tb, 1, 2)
        } else {
            (tb, ta, 2, 1)
        })
    } else if o[2] < 0.0 || o[2] > 1.0 {
        None
    } else {
        Some((-T_INFINITY, T_INFINITY, 0, 0))
    }
}

/// Pushes the open side crossings (s0, s1) whose z lies in [0, 1].
fn push_open_side(o: V3, d: V3, roots: &[f32], c: &mut Crossings) {
    for &s in roots {
        let z = o[2] + s * d[2];
        if (0.0..=1.0).contains(&z) {
            c.push(s, 0);
        }
    }
}

/// shapes/cylinder.glsl
fn cylinder_crossings(obj: &GpuObject, o: V3, d: V3, c: &mut Crossings) {
    let r = obj.a[0];
    let open = obj.a[1] != 0.0;
    let side = cylinder_side_roots(o, d, r);
    if open {
        if let Some((s0, s1)) = side {
            push_open_side(o, d, &[s0, s1], c);
        }
        return;
    }
    let (s0, s1) = match side {
        Some(s) => s,
        None => {
            if dot2(d, d) != 0.0 || dot2(o, o) > r * r {
                return;
            }
            (-T_INFINITY, T_INFINITY)
        }
    };
    let Some((z_in, z_out, in_part, out_part)) = slab(o, d) else {
        return;
    };
    let t_in = max(s0, z_in);
    let t_out = min(s1, z_out);
    if t_in <= t_out && t_in > -T_INFINITY && t_out < T_INFINITY {
        c.push(t_in, if s0 >= z_in { 0 } else { in_part });
        c.push(t_out, if s1 <= z_out { 0 } else { out_part });
    }
}

/// shapes/cone.glsl
fn cone_crossings(obj: &GpuObject, o_far: V3, d: V3, c: &mut Crossings) {
    let t_shift = -dot(sub(o_far, [0.0, 0.0, 0.5]), d) / dot(d, d);
    let o = [
        o_far[0] + t_shift * d[0],
        o_far[1] + t_shift * d[1],
        o_far[2] + t_shift * d[2],
    ];
    let mut shifted = Crossings::none();
    cone_crossings_from(obj, o, d, &mut shifted);
    for i in 0..shifted.count as usize {
        c.push(shifted.t[i] + t_shift, shifted.part[i]);
    }
}

/// The cone's crossings from the shifted origin (t relative to it).
fn cone_crossings_from(obj: &GpuObject, o: V3, d: V3, c: &mut Crossings) {
    let r0 = obj.a[0];
    let k = obj.a[1] - obj.a[0];
    let open = obj.a[2] != 0.0;
    let rho = r0 + k * o[2];
    let a = dot2(d, d) - k * k * d[2] * d[2];
    let b = dot2(o, d) - rho * k * d[2];
    let cc = dot2(o, o) - rho * rho;
    let disc = b * b - a * cc;
    let roots = disc >= 0.0 && a != 0.0;
    let (mut s0, mut s1) = (0.0f32, 0.0f32);
    if roots {
        let q = -(b + sign_or_one(b) * disc.sqrt());
        let q0 = q / a;
        let q1 = if q == 0.0 { q0 } else { cc / q };
        s0 = min(q0, q1);
        s1 = max(q0, q1);
    }
    if open {
        if roots {
            push_open_side(o, d, &[s0, s1], c);
        } else if a == 0.0 && b != 0.0 {
            push_open_side(o, d, &[-0.5 * cc / b], c);
        }
        return;
    }
    let Some((z_in, z_out, in_part, out_part)) = slab(o, d) else {
        return;
    };
    let (mut lo, mut hi) = (-T_INFINITY, T_INFINITY);
    let mut outside_between = false;
    #[allow(clippy::if_same_then_else)]
    if a > 0.0 {
        if !roots {
            return;
        }
        (lo, hi) = (s0, s1);
    } else if a < 0.0 {
        if roots {
            (lo, hi) = (s0, s1);
            outside_between = true;
        }
    } else if b != 0.0 {
        let s = -0.5 * cc / b;
        (lo, hi) = if b > 0.0 {
            (-T_INFINITY, s)
        } else {
            (s, T_INFINITY)
        };
    } else if cc > 0.0 {
        return;
    }
    let (t_in, t_out, side_in, side_out);
    if outside_between {
        let (a_in, a_out) = (z_in, min(lo, z_out));
        let (b_in, b_out) = (max(hi, z_in), z_out);
        if a_out - a_in >= b_out - b_in {
            (t_in, t_out, side_in, side_out) = (a_in, a_out, false, lo <= z_out);
        } else {
            (t_in, t_out, side_in, side_out) = (b_in, b_out, hi >= z_in, false);
        }
    } else {
        t_in = max(lo, z_in);
        t_out = min(hi, z_out);
        side_in = lo >= z_in;
        side_out = hi <= z_out;
    }
    if t_in <= t_out && t_in > -T_INFINITY && t_out < T_INFINITY {
        c.push(t_in, if side_in { 0 } else { in_part });
        c.push(t_out, if side_out { 0 } else { out_part });
    }
}

/// `quadric_line`: f(o + t·d) = qa t² + 2 qb t + qc, as (qa, qb, qc).
fn quadric_line(obj: &GpuObject, o: V3, d: V3) -> (f32, f32, f32) {
    let [qa_, qb_, qc_, qd_] = obj.a;
    let [qe_, qf_, qg_, qh_] = obj.b;
    let (qi_, qj_) = (obj.c[0], obj.c[1]);
    let (ox, oy, oz) = (o[0], o[1], o[2]);
    let (dx, dy, dz) = (d[0], d[1], d[2]);
    let qa = qa_ * dx * dx
        + qb_ * dy * dy
        + qc_ * dz * dz
        + qd_ * dx * dy
        + qe_ * dx * dz
        + qf_ * dy * dz;
    let qb = qa_ * ox * dx
        + qb_ * oy * dy
        + qc_ * oz * dz
        + 0.5
            * (qd_ * (ox * dy + oy * dx)
                + qe_ * (ox * dz + oz * dx)
                + qf_ * (oy * dz + oz * dy)
                + qg_ * dx
                + qh_ * dy
                + qi_ * dz);
    let qc = qa_ * ox * ox
        + qb_ * oy * oy
        + qc_ * oz * oz
        + qd_ * ox * oy
        + qe_ * ox * oz
        + qf_ * oy * oz
        + qg_ * ox
        + qh_ * oy
        + qi_ * oz
        + qj_;
    (qa, qb, qc)
}

/// `quadric_inside_first`: whether f < 0 holds at the line's far negative end (t → −∞).
pub(super) fn quadric_inside_first(obj: &GpuObject, o: V3, d: V3) -> bool {
    let (qa, qb, qc) = quadric_line(obj, o, d);
    if qa != 0.0 {
        qa < 0.0
    } else if qb != 0.0 {
        qb > 0.0
    } else {
        qc < 0.0
    }
}

/// shapes/quadric.glsl
fn quadric_crossings(obj: &GpuObject, o: V3, d: V3, c: &mut Crossings) {
    let lo = [obj.c[2], obj.c[3], obj.d[0]];
    let hi = [obj.d[1], obj.d[2], obj.d[3]];
    let (qa, qb, qc) = quadric_line(obj, o, d);
    let (t0, t1, n);
    if qa == 0.0 {
        if qb == 0.0 {
            return;
        }
        t0 = -0.5 * qc / qb;
        t1 = t0;
        n = 1;
    } else {
        let disc = qb * qb - qa * qc;
        if disc < 0.0 {
            return;
        }
        let q = -(qb + sign_or_one(qb) * disc.sqrt());
        let r0 = q / qa;
        let r1 = if q == 0.0 { r0 } else { qc / q };
        t0 = min(r0, r1);
        t1 = max(r0, r1);
        n = 2;
    }
    let inside = |t: f32| (0..3).all(|k| o[k] + t * d[k] >= lo[k] && o[k] + t * d[k] <= hi[k]);
    if inside(t0) {
        c.push(t0, 0);
    }
    if n == 2 && inside(t1) {
        c.push(t1, 0);
    }
}

/// shapes/poly.glsl: p(x) = x⁴ + c3 x³ + c2 x² + c1 x + c0 with c = [c0, c1, c2, c3].
fn quartic(c: [f32; 4], x: f32) -> f32 {
    (((x + c[3]) * x + c[2]) * x + c[1]) * x + c[0]
}

fn quartic_slope(c: [f32; 4], x: f32) -> f32 {
    ((4.0 * x + 3.0 * c[3]) * x + 2.0 * c[2]) * x + c[1]
}

fn quartic_curvature(c: [f32; 4], x: f32) -> f32 {
    (12.0 * x + 6.0 * c[3]) * x + 2.0 * c[2]
}

/// `monotonic_root`.
fn monotonic_root(c: [f32; 4], slope: bool, mut lo: f32, mut hi: f32) -> f32 {
    let f_of = |x: f32| {
        if slope {
            quartic_slope(c, x)
        } else {
            quartic(c, x)
        }
    };
    let df_of = |x: f32| {
        if slope {
            quartic_curvature(c, x)
        } else {
            quartic_slope(c, x)
        }
    };
    let rising = f_of(lo) < 0.0;
    let mut x = 0.5 * (lo + hi);
    for _ in 0..32 {
        let f = f_of(x);
        let df = df_of(x);
        if f == 0.0 {
            break;
        }
        if (f < 0.0) == rising {
            lo = x;
        } else {
            hi = x;
        }
        let mut next = x - f / df;
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN bisects, as in GLSL
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if next == x || hi - lo <= 0.0 {
            break;
        }
        x = next;
    }
    x
}

/// `quartic_roots`.
fn quartic_roots(k: [f32; 4], lo: f32, hi: f32, c: &mut Crossings) {
    let mut ends1 = vec![lo];
    let disc = 36.0 * k[3] * k[3] - 96.0 * k[2];
    if disc > 0.0 {
        let s = disc.sqrt();
        let q = -0.5 * (6.0 * k[3] + if k[3] < 0.0 { -s } else { s });
        let x0 = q / 12.0;
        let x1 = if q == 0.0 { x0 } else { 2.0 * k[2] / q };
        let (a, b) = (min(x0, x1), max(x0, x1));
        for x in [a, b] {
            if x > lo && x < hi {
                ends1.push(x);
            }
        }
    }
    ends1.push(hi);
    let mut ends2 = vec![lo];
    for w in ends1.windows(2) {
        let (fa, fb) = (quartic_slope(k, w[0]), quartic_slope(k, w[1]));
        if (fa < 0.0) != (fb < 0.0) {
            ends2.push(monotonic_root(k, true, w[0], w[1]));
        }
    }
    ends2.push(hi);
    for w in ends2.windows(2) {
        let (fa, fb) = (quartic(k, w[0]), quartic(k, w[1]));
        if fa == 0.0 {
            c.push(w[0], 0);
        } else if (fa < 0.0) != (fb < 0.0) && fb != 0.0 {
            c.push(monotonic_root(k, false, w[0], w[1]), 0);
        }
    }
}

/// shapes/torus.glsl
fn torus_crossings(obj: &GpuObject, o: V3, d: V3, c: &mut Crossings) {
    let r = obj.a[0];
    let len = dot(d, d).sqrt();
    let u = d.map(|x| x / len);
    let bound = (1.0 + r) * 1.001;
    let mid = -dot(o, u);
    let closest = [o[0] + mid * u[0], o[1] + mid * u[1], o[2] + mid * u[2]];
    let perp2 = dot(closest, closest);
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN misses, as in GLSL
    if !(perp2 < bound * bound) {
        return;
    }
    let half_chord = (bound * bound - perp2).sqrt();
    let s0 = mid - half_chord;
    let p = [o[0] + s0 * u[0], o[1] + s0 * u[1], o[2] + s0 * u[2]];
    let m = dot(p, u);
    let k = dot(p, p) + 1.0 - r * r;
    let coefficients = [
        k * k - 4.0 * (p[0] * p[0] + p[2] * p[2]),
        4.0 * m * k - 8.0 * (p[0] * u[0] + p[2] * u[2]),
        4.0 * m * m + 2.0 * k - 4.0 * (u[0] * u[0] + u[2] * u[2]),
        4.0 * m,
    ];
    let mut s = Crossings::none();
    quartic_roots(coefficients, 0.0, 2.0 * half_chord, &mut s);
    c.count = s.count;
    for i in 0..s.count as usize {
        c.t[i] = (s0 + s.t[i]) / len;
    }
}
