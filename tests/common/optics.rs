//! Refracted paths in f64 for the tests that compare a render of clear glass with the path the
//! exact reference predicts (tests/refraction.rs, tests/csg.rs): Snell's law at every crossing,
//! reflection where it fails, every hit and normal from src/reference/.

use glam::DVec3;
use luch::reference;
use luch::scene::Scene;

/// GLSL's `refract` (None where Snell's law has no solution) for unit d and n facing d.
pub fn refract(d: DVec3, n: DVec3, eta: f64) -> Option<DVec3> {
    let cos = n.dot(d);
    let k = 1.0 - eta * eta * (1.0 - cos * cos);
    (k >= 0.0).then(|| eta * d - (eta * cos + k.sqrt()) * n)
}

/// Where a traced path ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum End {
    /// On the first object it meets that is not glass.
    Object(usize),
    /// It left the scene: the background's colour.
    Background,
    /// Still in the glass after the deepest bounce: black.
    Exhausted,
}

/// A traced path: where it ends, and how many times it was totally internally reflected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathEnd {
    pub end: End,
    pub total_reflections: u32,
}

/// The path of a ray through the analytic objects `glass` says are clear glass of index `ior`
/// (kt = 1, nothing else), for at most `max_depth` bounces; `None` when a hit lies too close to
/// another, grazes, or barely refracts, for f32 to be sure of it. A path still in the glass
/// after `max_depth` bounces is [`End::Exhausted`].
pub fn trace(
    scene: &Scene,
    mut o: DVec3,
    mut d: DVec3,
    ior: f64,
    max_depth: u32,
    glass: impl Fn(usize) -> bool,
) -> Option<PathEnd> {
    let eps = 1e-5 * scene.scale() as f64;
    let mut total_reflections = 0;
    for _ in 0..=max_depth {
        let mut hits: Vec<(f64, usize, u32)> = (0..scene.objects.len())
            .filter_map(|i| {
                reference::object_hit(&scene.objects[i], o, d, 0.0, f64::INFINITY)
                    .map(|(t, p)| (t, i, p))
            })
            .collect();
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        let Some(&(t, i, part)) = hits.first() else {
            return Some(PathEnd {
                end: End::Background,
                total_reflections,
            });
        };
        if hits.get(1).is_some_and(|h| h.0 - t < 1e-4 * t.max(1.0)) {
            return None;
        }
        if !glass(i) {
            return Some(PathEnd {
                end: End::Object(i),
                total_reflections,
            });
        }
        let p = o + t * d;
        let n = reference::world_normal(&scene.objects[i], p, part);
        let cos = n.dot(d);
        if cos.abs() < 1e-3 {
            return None;
        }
        let entering = cos < 0.0;
        let facing = if entering { n } else { -n };
        let eta = if entering { 1.0 / ior } else { ior };
        match refract(d, facing, eta) {
            Some(r) => {
                // A ray that barely refracts is as uncertain as one that barely fails to.
                if 1.0 - eta * eta * (1.0 - cos * cos) < 1e-3 {
                    return None;
                }
                d = r.normalize();
                o = p - eps * facing;
            }
            None => {
                total_reflections += 1;
                d = (d - 2.0 * d.dot(facing) * facing).normalize();
                o = p + eps * facing;
            }
        }
    }
    Some(PathEnd {
        end: End::Exhausted,
        total_reflections,
    })
}
