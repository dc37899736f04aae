//! The bench data of suite `kernels` and the CPU side of its checks. The data
//! (glsl/common/bench.glsl) holds three arrays one after another: boxes — the bunny's bounds,
//! then each triangle's —, each triangle's vertex triplet, and the rows of each one's Woop
//! transform; the checks
//! recompute the slab rungs on the CPU in the kernel's own f32 operations, and compare hit
//! records between rungs, exactly or, for the Woop test, to its rounding. Also the shade
//! rungs' ray sets: rows spread over the image, and the rays sorted by the object they hit.

use glam::{DMat3, DVec3, Vec3};

use crate::gpu::{HitItem, RayItem, BENCH_BOX_VEC4S, BENCH_TRIANGLE_VEC4S};
use crate::scene::Mesh;

/// No triangle (a hit record's `primitive` when nothing was hit).
const NONE: u32 = u32::MAX;

/// Wang's integer hash, the twin of glsl/common/bench.glsl's `bench_hash`.
pub(super) fn bench_hash(mut x: u32) -> u32 {
    x = (x ^ 61) ^ (x >> 16);
    x = x.wrapping_mul(9);
    x ^= x >> 4;
    x = x.wrapping_mul(0x27d4_eb2d);
    x ^= x >> 15;
    x
}

/// The bench data of `mesh`, in vec4: its bounds and its triangles' bounds, then their vertex
/// triplets, then their Woop rows.
pub(super) fn bench_data(mesh: &Mesh) -> Vec<[f32; 4]> {
    let per_triangle = (BENCH_BOX_VEC4S + 2 * BENCH_TRIANGLE_VEC4S) as usize;
    let mut data = Vec::with_capacity(per_triangle * (mesh.triangles.len() + 1));
    let vertices = |t: &[u32; 3]| t.map(|i| mesh.positions[i as usize]);
    let (lo, hi) = mesh.bounds();
    data.push(lo.extend(0.0).to_array());
    data.push(hi.extend(0.0).to_array());
    for t in &mesh.triangles {
        let [a, b, c] = vertices(t);
        data.push(a.min(b).min(c).extend(0.0).to_array());
        data.push(a.max(b).max(c).extend(0.0).to_array());
    }
    for t in &mesh.triangles {
        data.extend(vertices(t).map(|v| v.extend(1.0).to_array()));
    }
    for t in &mesh.triangles {
        let [a, b, c] = vertices(t);
        data.extend(woop_rows(a, b, c));
    }
    data
}

/// The rows of the affine map that takes the triangle (v0, v1, v2) to the unit triangle —
/// v0 to the origin, v1 to x = 1, v2 to y = 1, its normal to z — so that a point's x and y
/// are the barycentrics of v1 and v2 and z = 0 is the triangle's plane (Woop, Benthin &
/// Wald 2004). Computed in f64; a degenerate triangle gets rows that no ray hits.
fn woop_rows(v0: Vec3, v1: Vec3, v2: Vec3) -> [[f32; 4]; 3] {
    let [o, e1, e2] = [v0.as_dvec3(), (v1 - v0).as_dvec3(), (v2 - v0).as_dvec3()];
    let frame = DMat3::from_cols(e1, e2, e1.cross(e2));
    if frame.determinant() == 0.0 || !frame.determinant().is_finite() {
        // z = 1 everywhere and no direction changes it: the plane is never crossed.
        return [[0.0; 4], [0.0; 4], [0.0, 0.0, 0.0, 1.0]];
    }
    let inverse = frame.inverse();
    let row = |r: DVec3| [r.x as f32, r.y as f32, r.z as f32, -r.dot(o) as f32];
    [inverse.row(0), inverse.row(1), inverse.row(2)].map(row)
}

/// What bench_slabs writes for each ray, in its f32 operations: `boxes` tests against the
/// bounds of pseudo-random triangles of the data, or, with `mesh_bounds`, one against the
/// mesh's bounds (the data's box 0).
pub(super) fn slab_hits(
    rays: &[RayItem],
    data: &[[f32; 4]],
    triangles: u32,
    boxes: u32,
    mesh_bounds: bool,
) -> Vec<HitItem> {
    let xyz = |v: [f32; 4]| Vec3::new(v[0], v[1], v[2]);
    rays.iter()
        .enumerate()
        .map(|(i, ray)| {
            let origin = Vec3::from(ray.origin);
            let inv_d = Vec3::ONE / Vec3::from(ray.direction);
            let (mut t_best, mut mask, mut best) = (-1.0f32, 0u32, NONE);
            let mut h = i as u32;
            for k in 0..boxes {
                h = bench_hash(h.wrapping_add(k));
                let (triangle, box_index) = if mesh_bounds {
                    (0, 0)
                } else {
                    let triangle = h % triangles.max(1);
                    (triangle, 1 + triangle)
                };
                let at = (BENCH_BOX_VEC4S * box_index) as usize;
                let (lo, hi) = (xyz(data[at]), xyz(data[at + 1]));
                let t0 = (lo - origin) * inv_d;
                let t1 = (hi - origin) * inv_d;
                let (near, far) = (t0.min(t1), t0.max(t1));
                let t_near = near.x.max(near.y).max(near.z.max(0.0));
                let t_far = far.x.min(far.y).min(far.z.min(ray.tmax));
                if t_near <= t_far {
                    mask |= 1 << k;
                    if t_best < 0.0 || t_near < t_best {
                        t_best = t_near;
                        best = triangle;
                    }
                }
            }
            HitItem {
                t: t_best,
                object: mask,
                primitive: best,
                ..Default::default()
            }
        })
        .collect()
}

/// Whole rows of a row-major image's camera rays, evenly spaced over it, at most `most` rays
/// (at least one row): coherent like a wave of camera rays, and covering the whole picture.
pub(super) fn spread_rows(rays: &[RayItem], width: usize, most: usize) -> Vec<RayItem> {
    let width = width.max(1);
    let rows = rays.len() / width;
    let take = (most / width).clamp(1, rows.max(1));
    (0..take)
        .flat_map(|k| {
            let row = k * rows / take;
            rays[row * width..((row + 1) * width).min(rays.len())]
                .iter()
                .copied()
        })
        .collect()
}

/// The rays and their hits reordered by the object hit (misses last), the order of each
/// object's rays kept: every SIMD batch of shade then meets one object and material.
pub(super) fn sorted_by_object(rays: &[RayItem], hits: &[HitItem]) -> (Vec<RayItem>, Vec<HitItem>) {
    let mut order: Vec<usize> = (0..rays.len().min(hits.len())).collect();
    order.sort_by_key(|&i| hits[i].object);
    (
        order.iter().map(|&i| rays[i]).collect(),
        order.iter().map(|&i| hits[i]).collect(),
    )
}

/// Rays whose hit records differ in any bit.
pub(super) fn exact_mismatches(records: &[HitItem], reference: &[HitItem]) -> usize {
    if records.len() != reference.len() {
        return records.len().max(reference.len());
    }
    records
        .iter()
        .zip(reference)
        .filter(|(a, b)| bytemuck::bytes_of(*a) != bytemuck::bytes_of(*b))
        .count()
}

/// Tolerances of the Woop test against the watertight one, which compute the same crossing by
/// different f32 operations: relative for t, absolute for the barycentrics. On lavapipe the
/// bunny's rays (524 288, primary and random) found the same triangles, with t within 3e-6 and
/// barycentrics within 2.1e-4 (at grazing incidence, where a barycentric moves fastest along
/// the ray).
pub(super) const WOOP_T_TOLERANCE: f32 = 1e-4;
pub(super) const WOOP_UV_TOLERANCE: f32 = 1e-3;

/// Rays whose Woop-test records differ from the watertight test's beyond rounding: another
/// count of triangles hit, another nearest triangle, or t or the barycentrics further apart
/// than [`WOOP_T_TOLERANCE`] and [`WOOP_UV_TOLERANCE`].
pub(super) fn woop_mismatches(records: &[HitItem], reference: &[HitItem]) -> usize {
    if records.len() != reference.len() {
        return records.len().max(reference.len());
    }
    records
        .iter()
        .zip(reference)
        .filter(|(w, r)| {
            w.object != r.object
                || w.primitive != r.primitive
                || (w.t < 0.0) != (r.t < 0.0)
                || (r.t >= 0.0
                    && ((w.t - r.t).abs() > WOOP_T_TOLERANCE * r.t.max(1.0)
                        || (w.u - r.u).abs() > WOOP_UV_TOLERANCE
                        || (w.v - r.v).abs() > WOOP_UV_TOLERANCE))
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_matches_known_values() {
        // Computed apart, from the five steps of Wang's hash.
        assert_eq!(bench_hash(0), 0xc0a9_496a);
        assert_eq!(bench_hash(1), 0x2792_2c9d);
        assert_eq!(bench_hash(12345), 0x0dde_ec13);
    }

    #[test]
    fn woop_rows_take_the_triangle_to_the_unit_triangle() {
        let (a, b, c) = (
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(4.0, 2.5, 3.0),
            Vec3::new(1.5, 5.0, 2.0),
        );
        let rows = woop_rows(a, b, c);
        let apply = |p: Vec3| rows.map(|r| Vec3::new(r[0], r[1], r[2]).dot(p) + r[3]);
        for (p, want) in [
            (a, [0.0, 0.0, 0.0]),
            (b, [1.0, 0.0, 0.0]),
            (c, [0.0, 1.0, 0.0]),
        ] {
            let got = apply(p);
            for k in 0..3 {
                assert!((got[k] - want[k]).abs() < 1e-5, "{p} -> {got:?}");
            }
        }
        let degenerate = woop_rows(a, b, a + 2.0 * (b - a));
        assert_eq!(degenerate[2], [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn slab_hits_find_the_box_in_front() {
        // Box 0 (the mesh's) and the one triangle's box are the same cube.
        let data = [[-1.0, -1.0, -1.0, 0.0], [1.0, 1.0, 1.0, 0.0]].repeat(2);
        let rays = [
            RayItem::new([0.0, 0.0, -5.0], [0.0, 0.0, 1.0]),
            RayItem::new([0.0, 0.0, -5.0], [0.0, 0.0, -1.0]),
            RayItem::new([0.5, 0.5, 0.5], [0.3, -0.2, 1.0]),
        ];
        let hits = slab_hits(&rays, &data, 1, 2, false);
        assert_eq!(
            (hits[0].t, hits[0].object, hits[0].primitive),
            (4.0, 0b11, 0)
        );
        assert_eq!(
            (hits[1].t, hits[1].object, hits[1].primitive),
            (-1.0, 0, NONE)
        );
        // From inside the box, the entry is clamped to 0.
        assert_eq!((hits[2].t, hits[2].object), (0.0, 0b11));
        assert_eq!(slab_hits(&rays, &data[..2], 1, 1, true)[0].object, 1);
    }

    #[test]
    fn ray_sets_keep_whole_rows_and_sort_by_object() {
        // A 4-wide image of 10 rows, pixel p's ray carrying p.
        let rays: Vec<RayItem> = (0..40)
            .map(|p| RayItem {
                pixel: p,
                ..RayItem::new([0.0; 3], [0.0, 0.0, 1.0])
            })
            .collect();
        let pixels = |rays: &[RayItem]| rays.iter().map(|r| r.pixel).collect::<Vec<_>>();
        assert_eq!(
            pixels(&spread_rows(&rays, 4, 8)),
            [0, 1, 2, 3, 20, 21, 22, 23]
        );
        assert_eq!(
            pixels(&spread_rows(&rays, 4, 1)),
            [0, 1, 2, 3],
            "at least one row"
        );
        assert_eq!(spread_rows(&rays, 4, 100).len(), 40);
        let hits: Vec<HitItem> = [2, NONE, 0, 2]
            .map(|object| HitItem {
                object,
                ..Default::default()
            })
            .to_vec();
        let (sorted, sorted_hits) = sorted_by_object(&rays[..4], &hits);
        assert_eq!(pixels(&sorted), [2, 0, 3, 1]);
        assert_eq!(
            sorted_hits.iter().map(|h| h.object).collect::<Vec<_>>(),
            [0, 2, 2, NONE]
        );
    }

    #[test]
    fn mismatches_count_rays() {
        let hit = HitItem {
            t: 2.0,
            object: 1,
            primitive: 7,
            u: 0.25,
            v: 0.5,
            pad0: 0,
        };
        let near = HitItem {
            t: 2.0 + 1e-6,
            ..hit
        };
        let other = HitItem {
            primitive: 8,
            ..hit
        };
        assert_eq!(exact_mismatches(&[hit, hit], &[hit, hit]), 0);
        assert_eq!(exact_mismatches(&[hit, near], &[hit, hit]), 1);
        assert_eq!(woop_mismatches(&[near, other], &[hit, hit]), 1);
    }
}
