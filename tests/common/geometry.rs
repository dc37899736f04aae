//! Ray sets and checks shared by the tests that compare GPU closest hits with the exact f64
//! reference (tests/shapes.rs, tests/csg.rs, tests/blobs.rs): a non-uniform placement, random,
//! inside, axis-parallel and grazing rays, and the test for rays f32 cannot decide.

use glam::{Affine3A, DVec3, Quat, Vec3};
use luch::gpu::RayItem;
use luch::rng::Rng;

/// A non-uniform scale, a rotation about a skew axis and a translation (M = T·R·S).
pub fn warp() -> Affine3A {
    Affine3A::from_scale_rotation_translation(
        Vec3::new(1.7, 0.6, 1.2),
        Quat::from_axis_angle(Vec3::new(1.0, 2.0, -1.0).normalize(), 0.7),
        Vec3::new(0.3, -0.2, 0.4),
    )
}

/// The angle between two unit vectors, robust near 0.
pub fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// Random rays toward the box `(lo, hi)`; every 7th from inside it, every 5th axis-parallel,
/// every 11th grazing the surface at a hit point of `reference_hit` (world (t, unit normal)).
pub fn test_rays(
    rng: &mut Rng,
    n: usize,
    (lo, hi): (Vec3, Vec3),
    reference_hit: impl Fn(DVec3, DVec3) -> Option<(f64, DVec3)>,
) -> Vec<RayItem> {
    let center = (lo + hi) * 0.5;
    let size = (hi - lo).length();
    let mut rays = Vec::with_capacity(n);
    while rays.len() < n {
        let i = rays.len();
        let target = rng.in_box(lo - 0.1 * size, hi + 0.1 * size);
        let mut origin = if i % 7 == 0 {
            rng.in_box(lo, hi)
        } else {
            center + rng.direction() * size * rng.range(1.0, 2.5)
        };
        let mut d = (target - origin).normalize_or(Vec3::X);
        if i % 5 == 0 {
            d = Vec3::ZERO;
            d[rng.below(3)] = if rng.below(2) == 0 { 1.0 } else { -1.0 };
            origin = target - d * size * 2.0;
        }
        if i % 11 == 0 {
            let (o, dd) = (origin.as_dvec3(), d.as_dvec3());
            if let Some((t, normal)) = reference_hit(o, dd) {
                let p = o + t * dd;
                let tangent = normal.any_orthonormal_pair().0;
                let graze = (tangent + normal * rng.range(-0.02, 0.02) as f64).normalize();
                d = graze.as_vec3();
                origin = (p - graze * 1.5 * size as f64).as_vec3();
            }
        }
        rays.push(RayItem::new(origin.to_array(), d.to_array()));
    }
    rays
}

/// Whether f32 cannot decide the ray: nudging its origin by a tiny fraction of the object's size
/// changes hit versus miss or moves the hit by far more than the tolerance (grazing rays, rays
/// through a rim or a tangent point).
pub fn undecidable(
    reference_hit: impl Fn(DVec3, DVec3) -> Option<(f64, DVec3)>,
    o: DVec3,
    d: DVec3,
    size: f64,
) -> bool {
    let base = reference_hit(o, d);
    let (u, v) = d.normalize().any_orthonormal_pair();
    [u, -u, v, -v].into_iter().any(|n| {
        let nudged = reference_hit(o + 2e-5 * size * n, d);
        match (base, nudged) {
            (None, None) => false,
            (Some((a, _)), Some((b, _))) => (a - b).abs() > 1e-3 * a.max(size),
            _ => true,
        }
    })
}

/// A GPU ray's origin and direction in f64.
pub fn ray_od(ray: &RayItem) -> (DVec3, DVec3) {
    (
        Vec3::from(ray.origin).as_dvec3(),
        Vec3::from(ray.direction).as_dvec3(),
    )
}

/// `items.iter().map(f)` on every core: the f64 references of a 10 000-ray check take longer
/// than the GPU's answers.
pub fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let chunk = items.len().div_ceil(threads).max(1);
    std::thread::scope(|s| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|part| s.spawn(|| part.iter().map(&f).collect::<Vec<R>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("reference thread"))
            .collect()
    })
}
