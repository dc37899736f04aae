//! CSG scenes rendered on the GPU with analytic expectations and f64 references
//! (src/reference/, tests/common/optics.rs): a die with holes through it, opaque and in glass;
//! a cut face showing the subtracted child's material; a biconvex lens whose focal length the
//! thick-lens formula gives; and the filtered shadow of a glass union.

mod common;

use common::csg::*;
use common::geometry::{angle, ray_od};
use common::optics::{self, End};
use glam::{Affine3A, DVec3, Vec3};
use luch::gpu::RayItem;
use luch::reference;
use luch::render::{RenderOptions, Renderer};
use luch::rng::Rng;
use luch::scene::{Object, Scene};
use luch::shape::csg::FLIP;
use luch::shape::{Csg, Disk, Operation, Shape};

const DIE_HOLE: f32 = 0.5;
const DIE_SPHERE: f32 = 1.35;

/// (box ∩ sphere) − three cylinders along x, y and z: box material 1, sphere 2, the holes 3, 4
/// and 5.
fn die() -> Object {
    let v = Vec3::new;
    let id = Affine3A::IDENTITY;
    node(
        Operation::Difference,
        vec![
            node(
                Operation::Intersection,
                vec![
                    leaf(cuboid(Vec3::splat(-1.0), Vec3::splat(1.0)), id, 1),
                    leaf(sphere(Vec3::ZERO, DIE_SPHERE), id, 2),
                ],
                id,
            ),
            leaf(
                cylinder(v(-1.5, 0.0, 0.0), v(1.5, 0.0, 0.0), DIE_HOLE),
                id,
                3,
            ),
            leaf(
                cylinder(v(0.0, -1.5, 0.0), v(0.0, 1.5, 0.0), DIE_HOLE),
                id,
                4,
            ),
            leaf(
                cylinder(v(0.0, 0.0, -1.5), v(0.0, 0.0, 1.5), DIE_HOLE),
                id,
                5,
            ),
        ],
        id,
    )
}

/// An analytic hit: t, material, outward normal.
type Expected = (f32, u32, DVec3);

/// Rays with analytic answers: down each hole's axis and parallel to it inside the hole (they
/// pass through), onto each face off the holes (the face, the box's material), onto a rounded
/// corner (the sphere), and from inside each hole out onto its wall (at the hole's radius, its
/// material, the normal pointing back into the hole).
#[test]
fn die_has_its_holes_faces_and_corners() {
    let Some(context) = common::context() else {
        return;
    };
    let object = die();
    let csg = csg_of(&object).clone();
    let scene = scene_with(vec![object.clone()]);
    let die_reference = Reference::new(&object, 3.5);
    let mut rng = Rng::seeded(0xd1e);
    let mut cases: Vec<(RayItem, Option<Expected>)> = Vec::new();
    for axis in 0..3 {
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        for sign in [1.0f32, -1.0] {
            let mut d = Vec3::ZERO;
            d[axis] = -sign;
            for _ in 0..50 {
                // Down the hole: on its axis, or anywhere well inside its radius.
                let mut o = Vec3::ZERO;
                o[axis] = 5.0 * sign;
                let r = rng.range(0.0, 0.8 * DIE_HOLE);
                let phi = rng.range(0.0, std::f32::consts::TAU);
                o[a1] = r * phi.cos();
                o[a2] = r * phi.sin();
                cases.push((RayItem::new(o.to_array(), d.to_array()), None));
                // Onto the face, off the hole and inside the sphere.
                let r = rng.range(
                    1.1 * DIE_HOLE,
                    0.95 * (DIE_SPHERE * DIE_SPHERE - 1.0).sqrt(),
                );
                o[a1] = r * phi.cos();
                o[a2] = r * phi.sin();
                let mut n = DVec3::ZERO;
                n[axis] = sign as f64;
                cases.push((RayItem::new(o.to_array(), d.to_array()), Some((4.0, 1, n))));
                // Onto the rounded corner: inside the box's outline, outside the sphere's.
                let c = rng.range(0.75, 0.93);
                let s = if rng.below(2) == 0 { 1.0 } else { -1.0 };
                let s2 = if rng.below(2) == 0 { 1.0 } else { -1.0 };
                o[a1] = s * c;
                o[a2] = s2 * c;
                let along = ((DIE_SPHERE as f64).powi(2) - 2.0 * (c as f64).powi(2)).sqrt();
                let mut p = o.as_dvec3();
                p[axis] = along * sign as f64;
                cases.push((
                    RayItem::new(o.to_array(), d.to_array()),
                    Some(((5.0 - along) as f32, 2, p / p.length())),
                ));
            }
        }
        // From inside the hole, across the axis, onto the wall: the hole's material and its
        // cylinder's normal flipped, toward the axis.
        for _ in 0..100 {
            let mut o = Vec3::ZERO;
            o[axis] = rng.range(0.6, 0.95) * if rng.below(2) == 0 { 1.0 } else { -1.0 };
            let phi = rng.range(0.0, std::f32::consts::TAU);
            let mut d = Vec3::ZERO;
            d[a1] = phi.cos();
            d[a2] = phi.sin();
            let mut inward = DVec3::ZERO;
            inward[a1] = -d[a1] as f64;
            inward[a2] = -d[a2] as f64;
            cases.push((
                RayItem::new(o.to_array(), d.to_array()),
                Some((DIE_HOLE, 3 + axis as u32, inward)),
            ));
        }
    }
    let rays: Vec<RayItem> = cases.iter().map(|c| c.0).collect();
    let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
    let hits = renderer.intersect(&rays, false).expect("intersect");
    common::assert_no_validation_messages(&context);
    let mut wrong = Vec::new();
    for ((ray, expected), hit) in cases.iter().zip(&hits) {
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        // The reference must give the analytic answer too, normal included.
        let reference = die_reference.hit(o, d);
        match (expected, reference) {
            (None, None) => {}
            (Some((t, material, n)), Some(h))
                if (h.t - *t as f64).abs() < 1e-6
                    && h.material == *material
                    && angle(die_reference.normal(o, d, &h), *n) < 1e-7 => {}
            _ => panic!("the reference gives {reference:?} for {ray:?}, expected {expected:?}"),
        }
        let got = (hit.t >= 0.0).then(|| (hit.t, gpu_material(&csg, hit)));
        let ok = match (expected, got) {
            (None, None) => true,
            (Some((t, material, _)), Some((gt, gm))) => {
                (gt - t).abs() < 1e-4 * t.max(1.0) && gm == Some(*material)
            }
            _ => false,
        };
        if !ok {
            wrong.push(format!(
                "{ray:?}: GPU (t, material) {got:?}, expected {expected:?}"
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "{} of {} die rays wrong, e.g.\n{}",
        wrong.len(),
        cases.len(),
        wrong[..wrong.len().min(6)].join("\n")
    );
}

/// A two-coloured wall behind the glass: red above y = 0, blue below, at z = −3.
const WALL: &str = r#"
    background = [0, 1, 0]
    ambient = [1, 1, 1]
    [render]
    max_depth = 10
    [camera]
    position = [2.6, 2.2, 5]
    look_at = [0, 0, 0]
    fov = 40
    width = 80
    height = 80
    [materials.glass]
    ambient = 0.0
    diffuse = 0.0
    transmissivity = 1.0
    ior = 1.5
    [materials.red]
    ambient = 1.0
    diffuse = 0.0
    color = [1, 0, 0]
    [materials.blue]
    ambient = 1.0
    diffuse = 0.0
    color = [0, 0, 1]
    [[objects]]
    type = "triangle"
    vertices = [[-8, 0, -3], [8, 0, -3], [8, 8, -3]]
    material = "red"
    [[objects]]
    type = "triangle"
    vertices = [[-8, 0, -3], [8, 8, -3], [-8, 8, -3]]
    material = "red"
    [[objects]]
    type = "triangle"
    vertices = [[-8, -8, -3], [8, -8, -3], [8, 0, -3]]
    material = "blue"
    [[objects]]
    type = "triangle"
    vertices = [[-8, -8, -3], [8, 0, -3], [-8, 0, -3]]
    material = "blue"
"#;

/// Compares each pixel of a render of `scene` (clear glass objects, the rest flat-coloured
/// ambient walls) with the f64 path of its camera ray; returns (pixels compared, pixels whose
/// camera ray first enters the last object through a flipped boundary part). Paths the
/// reference cannot decide, or that a tiny tilt ends elsewhere, are skipped.
fn compare_with_traced_paths(scene: &Scene, name: &str) -> (usize, usize) {
    let Some(context) = common::context() else {
        return (0, 0);
    };
    let renderer = Renderer::new(&context, scene, RenderOptions::default()).expect("renderer");
    let frame = renderer.render().expect("render");
    let rays = renderer.camera_rays().expect("camera rays");
    common::assert_no_validation_messages(&context);
    let depth = scene.render.max_depth;
    let last = scene.objects.len() - 1;
    let is_glass = |i: usize| i == last;
    let (mut compared, mut flipped, mut wrong) = (0, 0, Vec::new());
    for (ray, film) in rays.iter().zip(&frame.film) {
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        let Some(path) = optics::trace(scene, o, d, 1.5, depth, is_glass) else {
            continue;
        };
        let (u, w) = d.any_orthonormal_pair();
        if [u, -u, w, -w].iter().any(|n| {
            optics::trace(scene, o, (d + 2e-5 * *n).normalize(), 1.5, depth, is_glass) != Some(path)
        }) {
            continue;
        }
        compared += 1;
        if let Some((_, part)) =
            reference::object_hit(&scene.objects[last], o, d, 0.0, f64::INFINITY)
        {
            // A CSG's part: the first hit's is flipped where the ray enters a subtracted child.
            flipped +=
                (matches!(scene.objects[last].shape, Shape::Csg(_)) && part & FLIP != 0) as usize;
        }
        let expected = match path.end {
            End::Background => scene.background,
            End::Exhausted => Vec3::ZERO,
            End::Object(i) => scene.materials[scene.objects[i].material as usize].color,
        };
        if (Vec3::from(*film) - expected).abs().max_element() > 1e-3 {
            wrong.push(format!("{film:?} vs {expected} ({path:?}) for {ray:?}"));
        }
    }
    assert!(
        wrong.len() * 1000 <= compared,
        "{name}: {} of {compared} pixels differ from the traced path, e.g.\n{}",
        wrong.len(),
        wrong[..wrong.len().min(4)].join("\n")
    );
    (compared, flipped)
}

/// The die in clear glass before the two-coloured wall, pixel by pixel against the f64 path:
/// rays that enter the glass through a hole's wall refract by its flipped normal (with the
/// cylinder's own normal they would be taken as leaving the glass, and bend the other way: traced
/// so, 1145 of 6369 pixels differ).
#[test]
fn glass_die_refracts_as_snells_law_says() {
    let mut scene = common::scene(WALL);
    let glass = material_index(&scene, "glass");
    let die = die();
    let Shape::Csg(mut csg) = die.shape else {
        unreachable!()
    };
    fn set_material(csg: &mut Csg, material: u32) {
        for c in &mut csg.children {
            c.material = material;
            if let Shape::Csg(inner) = &mut c.shape {
                set_material(inner, material);
            }
        }
    }
    set_material(&mut csg, glass);
    scene.objects.push(Object {
        shape: Shape::Csg(csg),
        transform: place(Vec3::ONE, Vec3::new(1.0, -1.0, 0.0), 0.3, Vec3::ZERO),
        material: glass,
        motion: None,
    });
    let (compared, through_hole_walls) = compare_with_traced_paths(&scene, "glass die");
    if compared == 0 && !common::in_ci() {
        return;
    }
    assert!(compared > 3000, "only {compared} pixels compared");
    assert!(
        through_hole_walls > 100,
        "only {through_hole_walls} compared rays enter the glass through a hole's wall"
    );
}

// ---------------------------------------------------------------------------------------------
// A cut face

/// A box minus a sphere on its corner: the hollow the sphere leaves shows the sphere's
/// material, the rest the box's, pixel by pixel as the reference says, under a transform.
#[test]
fn cut_face_shows_the_subtracted_childs_material() {
    let Some(context) = common::context() else {
        return;
    };
    let id = Affine3A::IDENTITY;
    let object = node(
        Operation::Difference,
        vec![
            leaf(cuboid(Vec3::splat(-1.0), Vec3::splat(1.0)), id, 1),
            leaf(sphere(Vec3::new(0.7, 0.8, 0.9), 1.0), id, 2),
        ],
        place(Vec3::new(1.2, 1.0, 0.8), Vec3::Y, 0.3, Vec3::ZERO),
    );
    let mut scene = scene_with(vec![object.clone()]);
    scene.camera.position = Vec3::new(3.0, 3.5, 5.0);
    let renderer = Renderer::new(
        &context,
        &scene,
        RenderOptions {
            aov: true,
            ..Default::default()
        },
    )
    .expect("renderer");
    let frame = renderer.render().expect("render");
    let rays = renderer.camera_rays().expect("camera rays");
    common::assert_no_validation_messages(&context);
    let aov = frame.aov.expect("AOVs");
    let reference = Reference::new(&object, 3.0);
    let (mut box_pixels, mut cut_pixels, mut wrong) = (0, 0, Vec::new());
    for (ray, pixel) in rays.iter().zip(&aov) {
        let (o, d) = ray_od(ray);
        let Some(Some(h)) = reference.decide(o, d) else {
            continue;
        };
        let albedo = Vec3::new(pixel.albedo[0], pixel.albedo[1], pixel.albedo[2]);
        match h.material {
            1 => box_pixels += 1,
            _ => cut_pixels += 1,
        }
        if pixel.albedo[3] != 1.0 || (albedo - palette(h.material)).abs().max_element() > 1e-4 {
            wrong.push(format!(
                "albedo {albedo} vs material {}'s {}: {ray:?}",
                h.material,
                palette(h.material)
            ));
        }
    }
    assert!(
        box_pixels > 500 && cut_pixels > 300,
        "{box_pixels} box and {cut_pixels} cut-face pixels"
    );
    assert!(
        wrong.is_empty(),
        "{} pixels show the wrong material, e.g.\n{}",
        wrong.len(),
        wrong[..wrong.len().min(4)].join("\n")
    );
}

// ---------------------------------------------------------------------------------------------
// A lens

/// The biconvex lens: the intersection of two spheres of radius R whose surfaces meet the z axis
/// at ±d/2, so light travelling along −z meets R₁ = R, then R₂ = −R.
const LENS_R: f64 = 2.0;
const LENS_D: f64 = 0.5;
const LENS_IOR: f64 = 1.5;

fn lens(material: u32) -> Object {
    let c = (LENS_R - LENS_D / 2.0) as f32;
    let r = LENS_R as f32;
    node(
        Operation::Intersection,
        vec![
            leaf(
                sphere(Vec3::new(0.0, 0.0, -c), r),
                Affine3A::IDENTITY,
                material,
            ),
            leaf(
                sphere(Vec3::new(0.0, 0.0, c), r),
                Affine3A::IDENTITY,
                material,
            ),
        ],
        Affine3A::IDENTITY,
    )
}

/// Thick-lens focal length 1/f = (n−1)[1/R₁ − 1/R₂ + (n−1)d/(n R₁ R₂)], and the distance of
/// the principal planes inside the vertices, f(n−1)d/(n R) for this symmetric lens.
fn thick_lens() -> (f64, f64) {
    let (n, r1, r2, d) = (LENS_IOR, LENS_R, -LENS_R, LENS_D);
    let f = 1.0 / ((n - 1.0) * (1.0 / r1 - 1.0 / r2 + (n - 1.0) * d / (n * r1 * r2)));
    (f, f * (n - 1.0) * d / (n * LENS_R))
}

/// A paraxial ray parallel to the axis, traced through the lens in f64 with the reference's
/// hits and normals, crosses the axis at the back focal point the formula gives; with the index
/// 2 % higher it would miss it by 2 ‰ of f — far beyond the tolerance.
#[test]
fn lens_focuses_paraxial_rays_where_the_thick_lens_formula_says() {
    let object = lens(0);
    let (f, principal) = thick_lens();
    let back_focal_distance = f - principal;
    let crossing = |ior: f64| {
        let (mut o, mut d) = (DVec3::new(1e-3, 0.0, 5.0), DVec3::NEG_Z);
        for entering in [true, false] {
            let (t, part) =
                reference::object_hit(&object, o, d, 1e-9, f64::INFINITY).expect("lens hit");
            let p = o + t * d;
            let n = reference::world_normal(&object, p, part);
            let (facing, eta) = if entering { (n, 1.0 / ior) } else { (-n, ior) };
            d = optics::refract(d, facing, eta)
                .expect("refracts")
                .normalize();
            o = p;
        }
        // Where the emerging ray meets x = 0, measured from the back vertex at z = −d/2.
        let t = -o.x / d.x;
        -LENS_D / 2.0 - (o + t * d).z
    };
    let measured = crossing(LENS_IOR);
    assert!(
        (measured - back_focal_distance).abs() < 1e-5 * f,
        "back focal distance {measured}, thick-lens formula {back_focal_distance}"
    );
    let wrong_index = crossing(LENS_IOR * 1.02);
    assert!((wrong_index - back_focal_distance).abs() > 2e-2 * f);
}

/// The GPU's lens: with the camera at the front focal point the thick-lens formula gives, rays
/// leave the lens parallel, so a bright disk of radius ρ behind it looks the same size however
/// far away it is. Paraxially its angular radius is α = ρ / (u + L(1 − u/f)) for a camera u
/// before the front principal plane and the disk L behind the back one: renders at two L give
/// f = u / (1 − ρ·Δ(1/α)/ΔL). Every pixel is also compared with its f64 refracted path.
#[test]
fn lens_focal_length_measured_on_the_gpu_matches_the_formula() {
    let Some(context) = common::context() else {
        return;
    };
    const RHO: f64 = 0.12;
    const PIXELS: u32 = 96;
    const FOV: f64 = 10.0;
    let (f, principal) = thick_lens();
    // Camera to the front principal plane: f.
    let camera_z = LENS_D / 2.0 + f - principal;
    let mut inverse_alpha = Vec::new();
    let distances = [2.0, 20.0];
    for &l in &distances {
        let mut scene = common::scene(&format!(
            r#"
            background = [0, 0, 0]
            ambient = [1, 1, 1]
            [render]
            max_depth = 4
            [camera]
            position = [0, 0, {camera_z}]
            look_at = [0, 0, 0]
            fov = {FOV}
            width = {PIXELS}
            height = {PIXELS}
            [materials.glass]
            ambient = 0.0
            diffuse = 0.0
            transmissivity = 1.0
            ior = {LENS_IOR}
            [materials.spot]
            ambient = 1.0
            diffuse = 0.0
            color = [1, 1, 1]
            "#
        ));
        let glass = material_index(&scene, "glass");
        let spot = material_index(&scene, "spot");
        // L is measured from the back principal plane, `principal` inside the back vertex.
        let z = -(LENS_D / 2.0 - principal + l);
        scene.objects = vec![
            Object::new(
                Shape::Disk(Disk {
                    center: Vec3::new(0.0, 0.0, z as f32),
                    normal: Vec3::Z,
                    radius: RHO as f32,
                    hole_radius: 0.0,
                }),
                spot,
            ),
            Object {
                material: glass,
                ..lens(glass)
            },
        ];
        let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
        let frame = renderer.render().expect("render");
        let rays = renderer.camera_rays().expect("camera rays");
        common::assert_no_validation_messages(&context);
        let (mut lit, mut wrong, mut compared) = (0usize, Vec::new(), 0usize);
        for (ray, film) in rays.iter().zip(&frame.film) {
            let bright = film[0] > 0.5;
            lit += bright as usize;
            let o = Vec3::from(ray.origin).as_dvec3();
            let d = Vec3::from(ray.direction).as_dvec3();
            let Some(path) = optics::trace(&scene, o, d, LENS_IOR, 4, |i| i == 1) else {
                continue;
            };
            // The spot's edge may fall either way in f32.
            let (u, w) = d.any_orthonormal_pair();
            if [u, -u, w, -w].iter().any(|n| {
                optics::trace(&scene, o, (d + 2e-5 * *n).normalize(), LENS_IOR, 4, |i| {
                    i == 1
                }) != Some(path)
            }) {
                continue;
            }
            compared += 1;
            if bright != (path.end == End::Object(0)) {
                wrong.push(format!("{film:?} vs {path:?} for {ray:?}"));
            }
        }
        assert!(
            wrong.len() * 1000 <= compared,
            "disk at L = {l}: {} of {compared} pixels differ from the traced path, e.g.\n{}",
            wrong.len(),
            wrong[..wrong.len().min(4)].join("\n")
        );
        // The spot's image on the image plane (at distance 1) is a disk of radius tan α.
        let pixel = 2.0 * (FOV / 2.0).to_radians().tan() / PIXELS as f64;
        let tan_alpha = (lit as f64 / std::f64::consts::PI).sqrt() * pixel;
        assert!(lit > 1000, "the spot covers only {lit} pixels at L = {l}");
        inverse_alpha.push(1.0 / tan_alpha.atan());
    }
    let slope = (inverse_alpha[1] - inverse_alpha[0]) / (distances[1] - distances[0]);
    let measured = f / (1.0 - RHO * slope);
    eprintln!("focal length: measured {measured}, thick-lens formula {f}");
    // Set on lavapipe: pixel counting and the lens's spherical aberration at the spot's height
    // hold the measurement to about 0.5 %; rendered with an index of 1.47 instead of 1.5 the lens
    // measures 2.209 (its formula: 2.216), 6 % off.
    assert!(
        (measured - f).abs() < 1e-2 * f,
        "focal length measured {measured}, thick-lens formula {f} (1/α at L = {distances:?}: \
         {inverse_alpha:?})"
    );
}

// ---------------------------------------------------------------------------------------------
// Filtered shadows

/// A glass union of two overlapping spheres (kt·Ot = 0.5) over a lit floor: a shadow ray
/// through both spheres' overlap crosses the union's boundary twice, so the floor there gets
/// 0.5² of its light, not the 0.5⁴ that four sphere surfaces would give. Each floor pixel's
/// light is compared with the unshadowed render times 0.5ⁿ, n the shadow ray's crossings of
/// the union in the reference; the two spheres as separate objects give 0.5⁴ there instead.
#[test]
fn filtered_shadow_of_a_glass_union_counts_its_boundary_only() {
    let Some(context) = common::context() else {
        return;
    };
    let base = common::scene(
        r#"
        ambient = [0, 0, 0]
        [camera]
        position = [2.5, 1.2, 0]
        look_at = [0, 0, 0]
        fov = 30
        width = 96
        height = 64
        [materials.floor]
        ambient = 0.0
        diffuse = 1.0
        [materials.glass]
        ambient = 0.0
        diffuse = 0.0
        transmissivity = 0.5
        ior = 1.0
        [[lights]]
        position = [0, 10, 0]
        [[objects]]
        type = "box"
        min = [-6, -1, -6]
        max = [6, 0, 6]
        material = "floor"
        "#,
    );
    let glass = material_index(&base, "glass");
    let spheres = [
        sphere(Vec3::new(-0.35, 3.0, 0.0), 0.6),
        sphere(Vec3::new(0.35, 3.0, 0.0), 0.6),
    ];
    let union = node(
        Operation::Union,
        spheres
            .iter()
            .map(|s| leaf(s.clone(), Affine3A::IDENTITY, glass))
            .collect(),
        Affine3A::IDENTITY,
    );
    let mut rays = Vec::new();
    let mut with = |objects: Vec<Object>| {
        let mut scene = base.clone();
        scene.objects.extend(objects);
        let renderer = Renderer::new(&context, &scene, RenderOptions::default()).expect("renderer");
        let frame = renderer.render().expect("render");
        rays = renderer.camera_rays().expect("camera rays");
        common::assert_no_validation_messages(&context);
        frame.film
    };
    let unshadowed = with(vec![]);
    let shadowed = with(vec![Object {
        material: glass,
        ..union.clone()
    }]);
    let separate = with(
        spheres
            .iter()
            .map(|s| Object::new(s.clone(), glass))
            .collect(),
    );
    let light = base.lights[0].position.as_dvec3();
    let (mut overlap, mut wrong, mut separate_matches) = (0, Vec::new(), 0);
    for (i, ray) in rays.iter().enumerate() {
        let o = Vec3::from(ray.origin).as_dvec3();
        let d = Vec3::from(ray.direction).as_dvec3();
        let Some((t, _)) = reference::object_hit(&base.objects[0], o, d, 0.0, f64::INFINITY) else {
            continue;
        };
        let p = o + t * d;
        // Crossings of the shadow segment p → light (t in (0, 1)), and whether a nudge of the
        // floor point changes them (a shadow ray grazing a sphere).
        let count = |object: &Object, p: DVec3| {
            reference::object_crossings(object, p, light - p)
                .iter()
                .filter(|c| c.t > 0.0 && c.t < 1.0)
                .count()
        };
        let n = count(&union, p);
        if [DVec3::X, DVec3::Z, DVec3::NEG_X, DVec3::NEG_Z]
            .iter()
            .any(|&e| count(&union, p + 2e-4 * e) != n)
        {
            continue;
        }
        let through_both = spheres
            .iter()
            .all(|s| count(&Object::new(s.clone(), glass), p) == 2);
        overlap += through_both as usize;
        let lit = Vec3::from(unshadowed[i]);
        let expected = lit * 0.5f32.powi(n as i32);
        if (Vec3::from(shadowed[i]) - expected).abs().max_element()
            > 1e-4 + 1e-3 * lit.max_element()
        {
            wrong.push(format!(
                "{:?} vs {expected} ({n} crossings) for {ray:?}",
                shadowed[i]
            ));
        }
        if through_both {
            let fourth = lit * 0.5f32.powi(4);
            separate_matches += ((Vec3::from(separate[i]) - fourth).abs().max_element()
                <= 1e-4 + 1e-3 * lit.max_element()) as usize;
        }
    }
    assert!(
        overlap > 100,
        "only {overlap} floor pixels are shadowed through both spheres"
    );
    assert!(
        wrong.is_empty(),
        "{} floor pixels get the wrong light through the glass union, e.g.\n{}",
        wrong.len(),
        wrong[..wrong.len().min(4)].join("\n")
    );
    // The same pixels under two separate spheres are filtered four times: the check above
    // tells the two apart.
    assert_eq!(
        separate_matches, overlap,
        "separate spheres: only {separate_matches} of {overlap} overlap pixels filtered 0.5⁴"
    );
}
