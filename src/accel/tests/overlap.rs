//! The exact overlap tests against the clipping oracle and hand-made touching cases.

use glam::{DVec3, Vec3};

use super::scenes::{clip_overlap, Rng};
use crate::accel::overlap::{box_box_overlap, sphere_box_overlap, triangle_box_overlap};

#[test]
fn triangle_box_agrees_with_clipping() {
    let mut rng = Rng::seeded(3);
    let (mut hits, mut trials) = (0, 0);
    for _ in 0..200_000 {
        let lo = rng.in_box(Vec3::splat(-1.0), Vec3::splat(1.0));
        let hi = lo + rng.in_box(Vec3::splat(0.0), Vec3::splat(1.0));
        let size = rng.range(0.05, 1.5);
        let c = rng.in_box(Vec3::splat(-1.5), Vec3::splat(2.0));
        let v = [0; 3].map(|_| c + rng.in_box(Vec3::splat(-size), Vec3::splat(size)));
        let sat = triangle_box_overlap(v.map(|p| p.as_dvec3()), lo.as_dvec3(), hi.as_dvec3());
        let (dlo, dhi) = (lo.as_dvec3(), hi.as_dvec3());
        // Oracle rounding is far below 1e-9; compare outside that band.
        let sure_in = clip_overlap(v, dlo + 1e-9, dhi - 1e-9);
        let sure_out = !clip_overlap(v, dlo - 1e-9, dhi + 1e-9);
        if sure_in {
            assert!(sat, "missed overlap {v:?} {lo} {hi}");
        }
        if sure_out {
            assert!(!sat, "false overlap {v:?} {lo} {hi}");
        }
        hits += usize::from(sat);
        trials += 1;
    }
    assert!(
        hits > trials / 100 && hits < trials * 99 / 100,
        "{hits} of {trials}"
    );
}

#[test]
fn touching_triangles_overlap() {
    let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
    let d = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    // In the face x = 1.
    assert!(triangle_box_overlap(
        [d(1.0, 0.2, 0.2), d(1.0, 0.8, 0.2), d(1.0, 0.2, 0.8)],
        lo,
        hi
    ));
    // Beyond it by a hair.
    let e = 1e-12;
    assert!(!triangle_box_overlap(
        [
            d(1.0 + e, 0.2, 0.2),
            d(1.0 + e, 0.8, 0.2),
            d(1.0 + e, 0.2, 0.8)
        ],
        lo,
        hi
    ));
    // Only a vertex on the corner (1, 1, 1).
    assert!(triangle_box_overlap(
        [d(1.0, 1.0, 1.0), d(2.0, 1.0, 3.0), d(3.0, 2.0, 1.0)],
        lo,
        hi
    ));
    // Only an edge along the box edge y = 1, z = 1.
    assert!(triangle_box_overlap(
        [d(0.2, 1.0, 1.0), d(0.8, 1.0, 1.0), d(0.5, 2.0, 2.0)],
        lo,
        hi
    ));
    // An edge crossing the corner region diagonally, just touching the edge x = 1, y = 1.
    assert!(triangle_box_overlap(
        [d(2.0, 0.0, 0.5), d(0.0, 2.0, 0.5), d(2.0, 2.0, 0.5)],
        lo,
        hi
    ));
    assert!(!triangle_box_overlap(
        [d(2.0, 0.01, 0.5), d(0.01, 2.0, 0.5), d(2.0, 2.0, 0.5)],
        lo,
        hi
    ));
    // A huge triangle whose plane cuts the box though no vertex or edge is near.
    assert!(triangle_box_overlap(
        [
            d(-100.0, -100.0, 0.5),
            d(100.0, -100.0, 0.5),
            d(0.0, 100.0, 0.5)
        ],
        lo,
        hi
    ));
    // A sliver: zero area along a line through the box; SAT keeps it.
    assert!(triangle_box_overlap(
        [d(-1.0, 0.5, 0.5), d(2.0, 0.5, 0.5), d(0.5, 0.5, 0.5)],
        lo,
        hi
    ));
}

#[test]
fn sphere_and_box_tests() {
    let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
    assert!(sphere_box_overlap(DVec3::new(0.5, 0.5, 0.5), 0.1, lo, hi));
    assert!(sphere_box_overlap(DVec3::new(1.5, 0.5, 0.5), 0.5, lo, hi));
    assert!(!sphere_box_overlap(
        DVec3::new(1.5, 0.5, 0.5),
        0.499,
        lo,
        hi
    ));
    // Near a corner the bounds overlap but the ball does not (Arvo's point).
    let c = DVec3::splat(1.0 + 0.6 / 3f64.sqrt());
    assert!(!sphere_box_overlap(c, 0.59, lo, hi));
    assert!(sphere_box_overlap(c, 0.61, lo, hi));
    assert!(box_box_overlap(lo, hi, DVec3::ONE, DVec3::splat(2.0)));
    assert!(!box_box_overlap(
        lo,
        hi,
        DVec3::new(1.0 + 1e-12, 0.0, 0.0),
        DVec3::splat(2.0)
    ));
}

/// `Triangles::clipped_bounds`: within the box and the triangle's bounds, containing every
/// point of the triangle inside the box (sampled), tighter than the clipped bounds on a slanted
/// triangle, and `None` only where the bounds miss the box.
#[test]
fn clipped_triangle_bounds_are_conservative_and_tight() {
    use crate::accel::{Primitives, Triangles};
    let mut rng = Rng::seeded(5);
    let mut tighter = 0;
    for _ in 0..20_000 {
        let lo = rng.in_box(Vec3::splat(-1.0), Vec3::splat(1.0));
        let hi = lo + rng.in_box(Vec3::splat(0.0), Vec3::splat(1.0));
        let size = rng.range(0.05, 1.5);
        let c = rng.in_box(Vec3::splat(-1.5), Vec3::splat(2.0));
        let v = [0; 3].map(|_| c + rng.in_box(Vec3::splat(-size), Vec3::splat(size)));
        let tris = Triangles {
            positions: &v,
            triangles: &[[0, 1, 2]],
        };
        let Some((b_lo, b_hi)) = tris.bounds(0) else {
            continue;
        };
        let clipped = tris.clipped_bounds(0, lo, hi);
        let bounds_meet = b_lo.max(lo).cmple(b_hi.min(hi)).all();
        assert_eq!(clipped.is_some(), bounds_meet, "{v:?} {lo} {hi}");
        if !tris.overlaps(0, lo, hi) {
            continue;
        }
        let (c_lo, c_hi) = clipped.expect("overlapping bounds meet");
        assert!(c_lo.cmpge(lo.max(b_lo)).all() && c_hi.cmple(hi.min(b_hi)).all());
        for _ in 0..64 {
            let (s, t) = (rng.unit(), rng.unit());
            let (s, t) = if s + t > 1.0 {
                (1.0 - s, 1.0 - t)
            } else {
                (s, t)
            };
            let p = v[0] + (v[1] - v[0]) * s + (v[2] - v[0]) * t;
            if p.cmpge(lo).all() && p.cmple(hi).all() {
                // The sample's own rounding: a few ulps.
                let slack = Vec3::splat(4e-7) * (p.abs() + 1.0);
                assert!(
                    (c_lo - slack).cmple(p).all() && p.cmple(c_hi + slack).all(),
                    "{p} outside {c_lo} {c_hi} for {v:?} in {lo} {hi}"
                );
            }
        }
        tighter += usize::from((c_lo, c_hi) != (lo.max(b_lo), hi.min(b_hi)));
    }
    assert!(tighter > 200, "{tighter}");

    // A slanted triangle that meets the box only at its corner (1, 1, 0).
    let v = [
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    ];
    let tris = Triangles {
        positions: &v,
        triangles: &[[0, 1, 2]],
    };
    let (lo, hi) = (Vec3::new(1.0, 1.0, -1.0), Vec3::new(2.0, 2.0, 1.0));
    assert_eq!(
        tris.clipped_bounds(0, lo, hi),
        Some((Vec3::new(1.0, 1.0, 0.0), Vec3::new(1.0, 1.0, 0.0)))
    );
}
