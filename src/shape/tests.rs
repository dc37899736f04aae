//! The shape units' own checks: normals against finite differences of each implicit function,
//! crossings on their surfaces, bounds that hold them, and one GLSL `case` per kind in every
//! switch of glsl/common/shapes.glsl.

use glam::{Affine3A, DVec3, Vec3};

use super::*;
use crate::rng::Rng;

fn samples() -> Vec<Shape> {
    let v = Vec3::new;
    vec![
        Shape::Sphere(Sphere {
            center: v(0.2, -0.1, 0.3),
            radius: 0.9,
        }),
        Shape::Box(Cuboid {
            min: v(-0.8, -0.5, -0.6),
            max: v(0.7, 0.9, 0.5),
        }),
        Shape::Disk(Disk {
            center: v(0.1, 0.0, 0.0),
            normal: v(1.0, 2.0, 3.0).normalize(),
            radius: 1.0,
            hole_radius: 0.35,
        }),
        Shape::Cylinder(Cylinder {
            base: v(-0.5, -0.7, 0.1),
            cap: v(0.6, 0.8, -0.2),
            radius: 0.45,
            open: false,
        }),
        Shape::Cone(Cone {
            base: v(0.0, -0.8, 0.0),
            base_radius: 0.8,
            cap: v(0.2, 0.8, 0.1),
            cap_radius: 0.25,
            open: false,
        }),
        Shape::Torus(Torus {
            major_radius: 1.0,
            minor_radius: 0.35,
        }),
        Shape::Quadric(Quadric {
            coefficients: [1.0, -1.0, 1.0, 0.2, 0.0, 0.1, 0.0, 0.3, 0.0, -0.25],
            min: v(-1.2, -1.0, -1.2),
            max: v(1.2, 1.0, 1.2),
        }),
    ]
}

/// Crossings of random lines through the shape's bounds: (point, part) on the surface.
fn surface_points(shape: &Shape, rng: &mut Rng, n: usize) -> Vec<(DVec3, u32)> {
    let (lo, hi) = shape.bounds().expect("bounded");
    let mut points = Vec::new();
    while points.len() < n {
        let o = rng.in_box(lo * 3.0, hi * 3.0).as_dvec3();
        let d = (rng.in_box(lo, hi).as_dvec3() - o).normalize();
        for c in shape.crossings(o, d) {
            points.push((o + c.t * d, c.part));
        }
    }
    points
}

#[test]
fn normals_are_the_gradients_of_the_implicit_functions() {
    let mut rng = Rng::seeded(0x9ad);
    for shape in samples() {
        let mut checked = 0;
        for (p, part) in surface_points(&shape, &mut rng, 2000) {
            // Cap and face crossings have no implicit function of their own.
            let Some(f) = shape.implicit(p).filter(|_| part == 0) else {
                continue;
            };
            assert!(
                f.abs() < 1e-9,
                "{}: f = {f} at a crossing",
                shape.kind().name()
            );
            let h = 1e-6;
            let g = DVec3::new(
                shape.implicit(p + DVec3::X * h).unwrap()
                    - shape.implicit(p - DVec3::X * h).unwrap(),
                shape.implicit(p + DVec3::Y * h).unwrap()
                    - shape.implicit(p - DVec3::Y * h).unwrap(),
                shape.implicit(p + DVec3::Z * h).unwrap()
                    - shape.implicit(p - DVec3::Z * h).unwrap(),
            ) / (2.0 * h);
            if g.length() < 1e-4 {
                continue; // a singular point (a cone's apex)
            }
            let n = shape.normal(p, part);
            let angle = n.cross(g.normalize()).length().atan2(n.dot(g.normalize()));
            assert!(
                angle < 1e-5,
                "{}: normal {n} vs gradient {g} at {p}",
                shape.kind().name()
            );
            checked += 1;
        }
        assert!(
            shape.implicit(DVec3::ZERO).is_none() || checked > 500,
            "{}: only {checked} side points",
            shape.kind().name()
        );
    }
}

#[test]
fn crossings_lie_within_the_bounds_and_solids_cross_in_pairs() {
    let mut rng = Rng::seeded(0xb0b);
    for shape in samples() {
        let (lo, hi) = shape.bounds().expect("bounded");
        let (lo, hi) = (lo.as_dvec3() - 1e-5, hi.as_dvec3() + 1e-5);
        for _ in 0..2000 {
            let o = rng.in_box(Vec3::splat(-3.0), Vec3::splat(3.0)).as_dvec3();
            let d = rng.direction().as_dvec3();
            let c = shape.crossings(o, d);
            assert!(c.windows(2).all(|w| w[0].t <= w[1].t), "unsorted");
            for x in &c {
                let p = o + x.t * d;
                assert!(
                    p.cmpge(lo).all() && p.cmple(hi).all(),
                    "{}: {p} outside its bounds",
                    shape.kind().name()
                );
            }
            if shape.is_solid() && !matches!(shape, Shape::Quadric(_)) {
                assert!(
                    c.len() % 2 == 0,
                    "{}: {} crossings",
                    shape.kind().name(),
                    c.len()
                );
            }
        }
    }
}

#[test]
fn transformed_bounds_hold_the_transformed_corners() {
    let t = Affine3A::from_scale_rotation_translation(
        Vec3::new(1.7, 0.6, 1.2),
        glam::Quat::from_axis_angle(Vec3::new(1.0, 2.0, -1.0).normalize(), 0.7),
        Vec3::new(0.3, -0.2, 0.4),
    );
    let (lo, hi) = transform_bounds(t, (Vec3::splat(-1.0), Vec3::ONE));
    for corner in 0..8 {
        let c = Vec3::new(
            if corner & 1 == 0 { -1.0 } else { 1.0 },
            if corner & 2 == 0 { -1.0 } else { 1.0 },
            if corner & 4 == 0 { -1.0 } else { 1.0 },
        );
        let w = t.transform_point3(c);
        assert!(w.cmpge(lo - 1e-6).all() && w.cmple(hi + 1e-6).all());
    }
}

/// Each `switch` on the kind in the dispatch names every kind's `OBJECT_*` code once: a kind
/// added to [`Kind`] but not to a switch would silently do nothing on the GPU.
#[test]
fn every_kind_has_a_case_in_every_gpu_switch() {
    let source = include_str!("../../glsl/common/shapes.glsl");
    let switches: Vec<&str> = source.split("    switch (").skip(1).collect();
    assert_eq!(
        switches.len(),
        3,
        "object_crossings_local, object_normal_local, object_is_solid"
    );
    let codes = crate::gpu::SHADER_DEFINES;
    for (i, body) in switches.iter().enumerate() {
        let body = &body[..body.find("\n    }\n").expect("end of switch")];
        assert!(!body.contains("default:"), "switch {i} has a default case");
        for kind in Kind::ALL {
            let name = codes
                .iter()
                .find(|(n, v)| n.starts_with("OBJECT_") && *v == kind.code())
                .map(|(n, _)| *n)
                .expect("every kind's code is a shader define");
            assert_eq!(
                body.matches(&format!("case {name}:")).count(),
                1,
                "switch {i} of shapes.glsl: {name}"
            );
        }
    }
}

#[test]
fn kind_codes_round_trip() {
    for kind in Kind::ALL {
        assert_eq!(Kind::from_code(kind.code()), Some(kind));
    }
    assert_eq!(Kind::from_code(99), None);
}
