//! The primitive kinds, one module each: the kind's parameters, its object-space bounds, its
//! exact (f64) surface crossings and normal, whether it is a solid, and how it is packed for the
//! GPU. glsl/common/shapes/<kind>.glsl is each module's kernel twin, and glsl/common/shapes.glsl
//! dispatches over them with one `switch`, as [`Shape`] does here with one `match`.
//!
//! Every kind is described in its own object space and placed by its object's transform
//! (`Object::transform`, object to world): a ray goes into object space by M⁻¹ with its direction
//! left unnormalised, so distances t are the same in both spaces, and normals come back by
//! (M⁻¹)ᵀ.
//!
//! A kind's crossings are every point where the whole line `o + t·d` (t of any sign) crosses its
//! surface, in increasing t, with the *part* of the surface crossed (a box face, a cylinder cap):
//! what the kernels store as a hit's primitive and use for its normal. For a solid, consecutive
//! crossings pair up into the intervals where the line is inside.

pub mod blob;
mod cone;
pub mod csg;
mod cuboid;
mod cylinder;
mod disk;
pub mod motion;
pub mod plane;
pub mod poly;
mod quadric;
pub mod sphere;
mod torus;
pub mod triangle;

use glam::{Affine3A, DVec3, Vec3};

pub use blob::{Blob, BlobComponent};
pub use cone::Cone;
pub use csg::{Csg, Operation};
pub use cuboid::Cuboid;
pub use cylinder::Cylinder;
pub use disk::Disk;
pub use motion::Motion;
pub use plane::Plane;
pub use quadric::Quadric;
pub use sphere::Sphere;
pub use torus::Torus;
pub use triangle::Triangle;

use crate::gpu;

/// Object geometry in its object space.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Sphere(Sphere),
    Plane(Plane),
    Triangle(Triangle),
    /// `Scene::meshes[mesh]`, stored once however many objects place it.
    Mesh {
        mesh: u32,
        /// Use the mesh's MTL materials (else the object's material overrides them).
        use_mesh_materials: bool,
    },
    Box(Cuboid),
    Disk(Disk),
    Cylinder(Cylinder),
    Cone(Cone),
    Torus(Torus),
    Quadric(Quadric),
    Csg(Csg),
    Blob(Blob),
}

/// One object of a scene, or one child of a CSG.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    /// Geometry in object space.
    pub shape: Shape,
    /// Object to world (M = T·R·S from the scene file, or its `matrix`), or for a CSG's child
    /// object to the CSG's object space; invertible.
    pub transform: Affine3A,
    /// Index into `Scene::materials`.
    pub material: u32,
    /// How a top-level object moves over the shutter ([`motion`]); `None` for a static object
    /// and for every CSG child, which moves with its CSG.
    pub motion: Option<Motion>,
}

impl Object {
    /// An object given in world space (the identity transform).
    pub fn new(shape: Shape, material: u32) -> Object {
        Object {
            shape,
            transform: Affine3A::IDENTITY,
            material,
            motion: None,
        }
    }

    /// The object's transform at time `t`: its own at time 0, moved by its motion.
    pub fn transform_at(&self, t: f32) -> Affine3A {
        match &self.motion {
            Some(m) => m.displacement(self.transform.translation.into(), t) * self.transform,
            None => self.transform,
        }
    }
}

/// The kinds of [`Shape`], with the codes the kernels know them by (`OBJECT_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    Sphere,
    Plane,
    Triangle,
    Mesh,
    Box,
    Disk,
    Cylinder,
    Cone,
    Torus,
    Quadric,
    Csg,
    Blob,
}

impl Kind {
    /// Every kind, in code order.
    pub const ALL: [Kind; 12] = [
        Kind::Sphere,
        Kind::Plane,
        Kind::Triangle,
        Kind::Mesh,
        Kind::Box,
        Kind::Disk,
        Kind::Cylinder,
        Kind::Cone,
        Kind::Torus,
        Kind::Quadric,
        Kind::Csg,
        Kind::Blob,
    ];

    /// The kernels' `OBJECT_*` code.
    pub const fn code(self) -> u32 {
        match self {
            Kind::Sphere => gpu::OBJECT_SPHERE,
            Kind::Plane => gpu::OBJECT_PLANE,
            Kind::Triangle => gpu::OBJECT_TRIANGLE,
            Kind::Mesh => gpu::OBJECT_MESH,
            Kind::Box => gpu::OBJECT_BOX,
            Kind::Disk => gpu::OBJECT_DISK,
            Kind::Cylinder => gpu::OBJECT_CYLINDER,
            Kind::Cone => gpu::OBJECT_CONE,
            Kind::Torus => gpu::OBJECT_TORUS,
            Kind::Quadric => gpu::OBJECT_QUADRIC,
            Kind::Csg => gpu::OBJECT_CSG,
            Kind::Blob => gpu::OBJECT_BLOB,
        }
    }

    /// The kind of a kernel code, `None` for a code no kind has.
    pub fn from_code(code: u32) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.code() == code)
    }

    /// The scene file's `type`.
    pub const fn name(self) -> &'static str {
        match self {
            Kind::Sphere => "sphere",
            Kind::Plane => "plane",
            Kind::Triangle => "triangle",
            Kind::Mesh => "mesh",
            Kind::Box => "box",
            Kind::Disk => "disk",
            Kind::Cylinder => "cylinder",
            Kind::Cone => "cone",
            Kind::Torus => "torus",
            Kind::Quadric => "quadric",
            Kind::Csg => "csg",
            Kind::Blob => "blob",
        }
    }
}

/// One surface crossing of a line: its distance and the part of the surface it crosses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    pub t: f64,
    pub part: u32,
}

/// What the GPU stores for an analytic object: its kind, four vec4s of parameters (each kind's
/// layout is documented in its module and its GLSL twin), and the transform from the frame the
/// parameters are given in to world space, `None` when they are given in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Packed {
    pub kind: Kind,
    pub params: [[f32; 4]; 4],
    pub to_world: Option<Affine3A>,
}

impl Packed {
    fn new(kind: Kind, params: [[f32; 4]; 4], to_world: Option<Affine3A>) -> Packed {
        Packed {
            kind,
            params,
            to_world,
        }
    }
}

/// `transform` unless it is the identity.
fn non_identity(transform: Affine3A) -> Option<Affine3A> {
    (transform != Affine3A::IDENTITY).then_some(transform)
}

fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

/// An orthonormal frame (u, v) completing the unit vector `w` (Duff et al. 2017, "Building an
/// Orthonormal Basis, Revisited").
fn frame(w: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(w.z);
    let a = -1.0 / (sign + w.z);
    let b = w.x * w.y * a;
    (
        Vec3::new(1.0 + sign * w.x * w.x * a, sign * b, -sign * w.x),
        Vec3::new(b, sign + w.y * w.y * a, -w.y),
    )
}

/// The map from a canonical axis frame (z from 0 to 1 along `base → cap`, x and y unit vectors
/// across it) to object space: disks, cylinders and cones are intersected in it.
fn axis_frame(base: Vec3, cap: Vec3) -> Affine3A {
    let axis = cap - base;
    let (u, v) = frame(axis.normalize());
    Affine3A::from_cols(u.into(), v.into(), axis.into(), base.into())
}

/// Roots of `a t² + b t + c` in increasing order (Numerical Recipes §5.6, which keeps its
/// precision when b² ≫ a c); a linear equation when `a` is 0.
pub(crate) fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    if a == 0.0 {
        return if b == 0.0 { vec![] } else { vec![-c / b] };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return vec![];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let (r0, r1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    if r0 <= r1 {
        vec![r0, r1]
    } else {
        vec![r1, r0]
    }
}

/// The axis-aligned bounds of a disk of `radius` around `center` across the unit `axis`.
fn disk_bounds(center: Vec3, axis: Vec3, radius: f32) -> (Vec3, Vec3) {
    let e = (Vec3::ONE - axis * axis)
        .max(Vec3::ZERO)
        .to_array()
        .map(f32::sqrt);
    let e = Vec3::from(e) * radius;
    (center - e, center + e)
}

impl Shape {
    pub fn kind(&self) -> Kind {
        match self {
            Shape::Sphere(_) => Kind::Sphere,
            Shape::Plane(_) => Kind::Plane,
            Shape::Triangle(_) => Kind::Triangle,
            Shape::Mesh { .. } => Kind::Mesh,
            Shape::Box(_) => Kind::Box,
            Shape::Disk(_) => Kind::Disk,
            Shape::Cylinder(_) => Kind::Cylinder,
            Shape::Cone(_) => Kind::Cone,
            Shape::Torus(_) => Kind::Torus,
            Shape::Quadric(_) => Kind::Quadric,
            Shape::Csg(_) => Kind::Csg,
            Shape::Blob(_) => Kind::Blob,
        }
    }

    /// Whether the shape encloses a volume: rays refract into and out of it as its normal says.
    /// Thin sheets (planes, triangles, disks, open cylinders and cones) pass transmitted rays
    /// straight through. Meshes are taken as closed.
    pub fn is_solid(&self) -> bool {
        match self {
            Shape::Sphere(_) | Shape::Box(_) | Shape::Torus(_) | Shape::Quadric(_) => true,
            Shape::Csg(_) | Shape::Blob(_) => true,
            Shape::Mesh { .. } => true,
            Shape::Cylinder(c) => !c.open,
            Shape::Cone(c) => !c.open,
            Shape::Plane(_) | Shape::Triangle(_) | Shape::Disk(_) => false,
        }
    }

    /// Object-space bounds; `None` for planes and unbounded CSGs, and for meshes (the mesh
    /// holds them).
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        match self {
            Shape::Sphere(s) => Some(s.bounds()),
            Shape::Plane(_) => None,
            Shape::Triangle(t) => Some(t.bounds()),
            Shape::Mesh { .. } => None,
            Shape::Box(b) => Some(b.bounds()),
            Shape::Disk(d) => Some(d.bounds()),
            Shape::Cylinder(c) => Some(c.bounds()),
            Shape::Cone(c) => Some(c.bounds()),
            Shape::Torus(t) => Some(t.bounds()),
            Shape::Quadric(q) => Some(q.bounds()),
            Shape::Csg(c) => c.bounds(),
            Shape::Blob(b) => Some(b.bounds()),
        }
    }

    /// Every crossing of the object-space line `o + t·d` with the surface, in increasing t,
    /// exactly (f64). Empty for meshes, whose triangles are crossed one by one.
    pub fn crossings(&self, o: DVec3, d: DVec3) -> Vec<Crossing> {
        match self {
            Shape::Sphere(s) => s.crossings(o, d),
            Shape::Plane(p) => p.crossings(o, d),
            Shape::Triangle(t) => t.crossings(o, d),
            Shape::Mesh { .. } => Vec::new(),
            Shape::Box(b) => b.crossings(o, d),
            Shape::Disk(k) => k.crossings(o, d),
            Shape::Cylinder(c) => c.crossings(o, d),
            Shape::Cone(c) => c.crossings(o, d),
            Shape::Torus(t) => t.crossings(o, d),
            Shape::Quadric(q) => q.crossings(o, d),
            Shape::Csg(c) => c.crossings(o, d),
            Shape::Blob(b) => b.crossings(o, d),
        }
    }

    /// The outward unit normal (object space) at point `p` of part `part` of the surface.
    pub fn normal(&self, p: DVec3, part: u32) -> DVec3 {
        let n = match self {
            Shape::Sphere(s) => s.normal(p),
            Shape::Plane(k) => k.normal.as_dvec3(),
            Shape::Triangle(t) => t.normal(),
            Shape::Mesh { .. } => DVec3::ZERO,
            Shape::Box(b) => b.normal(part),
            Shape::Disk(k) => k.normal.as_dvec3(),
            Shape::Cylinder(c) => c.normal(p, part),
            Shape::Cone(c) => c.normal(p, part),
            Shape::Torus(t) => t.normal(p),
            Shape::Quadric(q) => q.normal(p),
            Shape::Csg(c) => c.normal(p, part),
            Shape::Blob(b) => b.normal(p),
        };
        n.normalize_or_zero()
    }

    /// The implicit function whose zero set is the surface (negative inside), for the kinds
    /// that have one; used to check normals against finite differences.
    pub fn implicit(&self, p: DVec3) -> Option<f64> {
        match self {
            Shape::Sphere(s) => Some(s.implicit(p)),
            Shape::Torus(t) => Some(t.implicit(p)),
            Shape::Quadric(q) => Some(q.implicit(p)),
            Shape::Blob(b) => Some(b.implicit(p)),
            Shape::Cylinder(c) => Some(c.implicit_side(p)),
            Shape::Cone(c) => Some(c.implicit_side(p)),
            _ => None,
        }
    }

    /// The GPU record of an analytic object placed by `transform`; `None` for meshes, which the
    /// geometry builder packs as instances, and for CSGs and blobs, which take more than one
    /// record (render/geometry.rs). Planes and triangles are affine-invariant, so they
    /// are moved into world space here; the other kinds keep their transform.
    pub fn pack(&self, transform: Affine3A) -> Option<Packed> {
        Some(match self {
            Shape::Sphere(s) => s.pack(transform),
            Shape::Plane(p) => p.pack(transform),
            Shape::Triangle(t) => t.pack(transform),
            Shape::Mesh { .. } | Shape::Csg(_) | Shape::Blob(_) => return None,
            Shape::Box(b) => b.pack(transform),
            Shape::Disk(d) => d.pack(transform),
            Shape::Cylinder(c) => c.pack(transform),
            Shape::Cone(c) => c.pack(transform),
            Shape::Torus(t) => t.pack(transform),
            Shape::Quadric(q) => q.pack(transform),
        })
    }
}

/// World-space bounds of the object-space box `(lo, hi)` under `transform`: its 8 corners,
/// transformed.
pub fn transform_bounds(transform: Affine3A, (lo, hi): (Vec3, Vec3)) -> (Vec3, Vec3) {
    if transform == Affine3A::IDENTITY {
        return (lo, hi);
    }
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    for corner in 0..8 {
        let c = Vec3::new(
            if corner & 1 == 0 { lo.x } else { hi.x },
            if corner & 2 == 0 { lo.y } else { hi.y },
            if corner & 4 == 0 { lo.z } else { hi.z },
        );
        let w = transform.transform_point3(c);
        min = min.min(w);
        max = max.max(w);
    }
    (min, max)
}

#[cfg(test)]
mod tests;
