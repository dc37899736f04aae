//! glsl/common/shapes/blob.glsl: the blob's field along a line, piece by piece as quartics in t,
//! and its crossings by derivative bracketing, operation for operation in f32 as lavapipe runs
//! them. The blob's record: a = (threshold, first component record, component count, 0) with
//! the two indices as bits; each component's: a = (center, radius), b = (strength, 1/radius²).

use super::math::*;
use crate::gpu::GpuObject;

/// p(x) = k[0] + k[1] x + k[2] x² + k[3] x³ + k4 x⁴ (`blob_poly`).
fn blob_poly(k: [f32; 4], k4: f32, x: f32) -> f32 {
    (((k4 * x + k[3]) * x + k[2]) * x + k[1]) * x + k[0]
}

/// `blob_poly_slope`: p'(x).
fn blob_poly_slope(k: [f32; 4], k4: f32, x: f32) -> f32 {
    ((4.0 * k4 * x + 3.0 * k[3]) * x + 2.0 * k[2]) * x + k[1]
}

/// `blob_poly_curvature`: p''(x).
fn blob_poly_curvature(k: [f32; 4], k4: f32, x: f32) -> f32 {
    (12.0 * k4 * x + 6.0 * k[3]) * x + 2.0 * k[2]
}

/// `blob_monotonic_root`: the root in [lo, hi] of p (or of p' with `slope`), whose sign at lo
/// is `positive_lo`: Newton steps kept inside the bracket by bisection.
fn blob_monotonic_root(
    k: [f32; 4],
    k4: f32,
    slope: bool,
    mut lo: f32,
    mut hi: f32,
    positive_lo: bool,
) -> f32 {
    let mut x = 0.5 * (lo + hi);
    for _ in 0..40 {
        let (f, df) = if slope {
            (blob_poly_slope(k, k4, x), blob_poly_curvature(k, k4, x))
        } else {
            (blob_poly(k, k4, x), blob_poly_slope(k, k4, x))
        };
        if f == 0.0 {
            break;
        }
        if (f > 0.0) == positive_lo {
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

/// `blob_poly_first_change`: the first x in (0, len] where p's sign differs from `positive`.
fn blob_poly_first_change(k: [f32; 4], k4: f32, len: f32, positive: bool) -> Option<f32> {
    // Critical points of p': the roots of p''.
    let mut ends1 = vec![0.0f32];
    let (qa, qb, qc) = (12.0 * k4, 6.0 * k[3], 2.0 * k[2]);
    if qa != 0.0 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc > 0.0 {
            let q = -0.5 * (qb + (if qb < 0.0 { -1.0 } else { 1.0 }) * disc.sqrt());
            let r0 = q / qa;
            let r1 = if q == 0.0 { r0 } else { qc / q };
            for r in [min(r0, r1), max(r0, r1)] {
                if r > 0.0 && r < len {
                    ends1.push(r);
                }
            }
        }
    } else if qb != 0.0 {
        let r = -qc / qb;
        if r > 0.0 && r < len {
            ends1.push(r);
        }
    }
    ends1.push(len);
    // Critical points of p: the roots of p' between consecutive ends.
    let mut ends2 = vec![0.0f32];
    for w in ends1.windows(2) {
        let fa = blob_poly_slope(k, k4, w[0]);
        let fb = blob_poly_slope(k, k4, w[1]);
        if (fa > 0.0) != (fb > 0.0) {
            ends2.push(blob_monotonic_root(k, k4, true, w[0], w[1], fa > 0.0));
        }
    }
    ends2.push(len);
    let mut sign_a = positive;
    for w in ends2.windows(2) {
        let sign_b = blob_poly(k, k4, w[1]) > 0.0;
        if sign_b != sign_a {
            let x = blob_monotonic_root(k, k4, false, w[0], w[1], sign_a);
            return (x > 0.0).then_some(x);
        }
        sign_a = sign_b;
    }
    None
}

/// The blob record's component records.
fn components<'a>(objects: &'a [GpuObject], blob: &GpuObject) -> &'a [GpuObject] {
    let first = blob.a[1].to_bits() as usize;
    let count = blob.a[2].to_bits() as usize;
    &objects[first..first + count]
}

/// `blob_field`: F at p (in the blob's frame).
fn blob_field(objects: &[GpuObject], blob: &GpuObject, p: V3) -> f32 {
    let mut f = 0.0f32;
    for c in components(objects, blob) {
        let v = sub(p, xyz(c.a));
        let q = 1.0 - dot(v, v) * c.b[1];
        if q > 0.0 {
            f += c.b[0] * q * q;
        }
    }
    f
}

/// `blob_inside`: F(p) > threshold.
pub(super) fn blob_inside(objects: &[GpuObject], blob: &GpuObject, p: V3) -> bool {
    blob_field(objects, blob, p) > blob.a[0]
}

/// `blob_piece_may_change`: whether p may take the sign other than `positive` in [0, len]
/// (false only where every Bernstein coefficient of p there has the sign `positive` with a
/// margin).
fn blob_piece_may_change(k: [f32; 4], k4: f32, len: f32, positive: bool) -> bool {
    let l2 = len * len;
    let c = [k[0], k[1] * len, k[2] * l2, k[3] * (l2 * len)];
    let c4 = k4 * l2 * l2;
    let b = [
        c[0],
        c[0] + 0.25 * c[1],
        c[0] + 0.5 * c[1] + c[2] * (1.0 / 6.0),
        c[0] + 0.75 * c[1] + 0.5 * c[2] + 0.25 * c[3],
        c[0] + c[1] + c[2] + c[3] + c4,
    ];
    let margin = 1e-4 * (c[0].abs() + c[1].abs() + c[2].abs() + c[3].abs() + c4.abs());
    // NaN may change, as in GLSL.
    if positive {
        !(b.iter().all(|&bj| bj > margin))
    } else {
        !(b.iter().all(|&bj| bj < -margin))
    }
}

/// `blob_next`: the first crossing with lo < t < hi of the line o + t·d (in the blob's frame),
/// given whether the line is inside at lo. The root search runs on the pieces that may hold a
/// crossing (`blob_piece_may_change`) only.
pub(super) fn blob_next(
    objects: &[GpuObject],
    blob: &GpuObject,
    o: V3,
    d: V3,
    lo: f32,
    hi: f32,
    inside: bool,
) -> Option<f32> {
    let threshold = blob.a[0];
    let components = components(objects, blob);
    let mut a = lo;
    let mut piece = 0;
    while piece <= 2 * components.len() && a < hi {
        piece += 1;
        let mut b = hi;
        let mut k = [-threshold, 0.0, 0.0, 0.0];
        let mut k4 = 0.0f32;
        let mut reached = false;
        for c in components {
            let Some((t0, t1)) = sphere_roots(o, d, c.a) else {
                continue;
            };
            if t1 <= a {
                continue;
            }
            if t0 > a {
                b = min(b, t0);
                continue;
            }
            b = min(b, t1);
            let (strength, inv_r2) = (c.b[0], c.b[1]);
            let oc = [
                o[0] + a * d[0] - c.a[0],
                o[1] + a * d[1] - c.a[1],
                o[2] + a * d[2] - c.a[2],
            ];
            let q0 = 1.0 - dot(oc, oc) * inv_r2;
            let q1 = -2.0 * dot(oc, d) * inv_r2;
            let q2 = -dot(d, d) * inv_r2;
            let terms = [
                q0 * q0,
                2.0 * q0 * q1,
                q1 * q1 + 2.0 * q0 * q2,
                2.0 * q1 * q2,
            ];
            for (ki, term) in k.iter_mut().zip(terms) {
                *ki += strength * term;
            }
            k4 += strength * q2 * q2;
            reached = true;
        }
        if reached && blob_piece_may_change(k, k4, b - a, inside) {
            if let Some(x) = blob_poly_first_change(k, k4, b - a, inside) {
                let t = a + x;
                return (t > lo && t < hi).then_some(t);
            }
        }
        a = b;
    }
    None
}

/// `blob_normal`: the outward normal −∇F (unnormalised) at p.
#[allow(dead_code)] // the mirror shades nothing; kept beside the field it differentiates
pub(super) fn blob_normal(objects: &[GpuObject], blob: &GpuObject, p: V3) -> V3 {
    let mut n = [0.0f32; 3];
    for c in components(objects, blob) {
        let v = sub(p, xyz(c.a));
        let q = 1.0 - dot(v, v) * c.b[1];
        if q > 0.0 {
            let s = 4.0 * c.b[0] * q * c.b[1];
            for (ni, vi) in n.iter_mut().zip(v) {
                *ni += s * vi;
            }
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// No piece passed over holds a sign change that the root search would find, and the
    /// pieces whose quartic stays clear of zero are passed over.
    #[test]
    fn pieces_passed_over_hold_no_crossing() {
        let mut rng = Rng::seeded(11);
        let mut passed = 0;
        let trials = 200_000;
        for _ in 0..trials {
            let k = [
                rng.range(-1.0, 1.0),
                rng.range(-2.0, 2.0),
                rng.range(-2.0, 2.0),
                rng.range(-2.0, 2.0),
            ];
            let k4 = rng.range(-1.0, 1.0);
            let len = rng.range(0.01, 1.5);
            let positive = rng.below(2) == 0;
            if !blob_piece_may_change(k, k4, len, positive) {
                passed += 1;
                assert_eq!(
                    blob_poly_first_change(k, k4, len, positive),
                    None,
                    "passed over: k {k:?}, k4 {k4}, len {len}, positive {positive}"
                );
            }
        }
        assert!(
            passed > trials / 10,
            "{passed} of {trials} pieces passed over"
        );
    }
}
