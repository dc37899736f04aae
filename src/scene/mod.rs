//! The scene: camera, lights, Phong materials and objects, validated and ready to upload.
//!
//! `file.rs` reads the TOML scene format (docs/scene-format.md) into these types; every value
//! here has been checked (finite, in range, non-degenerate), so later stages never re-check.

mod file;
pub mod mesh;

use std::path::Path;
use std::sync::Arc;

use glam::Vec3;

pub use crate::sampling::{Filter, Sampler, Sampling};
pub use crate::shape::{Object, Shape};
pub use mesh::Mesh;

use crate::Result;

/// The deepest ray tree the renderer supports (bounce 0 is the camera ray).
pub const MAX_DEPTH_LIMIT: u32 = crate::gpu::MAX_BOUNCES - 1;

/// A whole scene.
#[derive(Clone, Debug)]
pub struct Scene {
    pub camera: Camera,
    /// Radiance of rays that leave the scene, linear RGB.
    pub background: Vec3,
    /// Global ambient light `Ia`, linear RGB.
    pub ambient: Vec3,
    pub lights: Vec<Light>,
    /// Materials; an object refers to one by index.
    pub materials: Vec<Material>,
    /// `materials[i]` was declared as `[materials.<material_names[i]>]`.
    pub material_names: Vec<String>,
    pub objects: Vec<Object>,
    /// Triangle meshes, each stored once however many objects place it.
    pub meshes: Vec<Arc<Mesh>>,
    pub render: RenderSettings,
    /// Fog along every ray (not shadow rays); `None` for clear air.
    pub fog: Option<Fog>,
}

impl Fog {
    /// The share `T = exp(−τ)` of light that crosses the segment `origin + t·dir` (unit `dir`),
    /// t in [0, s], where `τ = ∫ exp(−h·y)/distance dt`:
    /// `τ = (exp(−h·y₀) − exp(−h·y₁)) / (h·dy·distance)` with y₀, y₁ the heights of the ends
    /// and dy the direction's height component, or `τ = exp(−h·y₀)·s·(1 − x/2)/distance` with
    /// `x = h·dy·s` when |x| is small. The twin of `fog_transmittance` in glsl/common/fog.glsl.
    pub fn transmittance(&self, origin: Vec3, dir: Vec3, s: f32) -> f32 {
        let (h, inv_distance) = (self.height_falloff, 1.0 / self.distance);
        let x = h * dir.y * s;
        let base = (-h * origin.y).exp();
        let tau = if x.abs() < 1e-3 {
            base * s * (1.0 - 0.5 * x) * inv_distance
        } else {
            (base - (-h * (origin.y + dir.y * s)).exp()) / (h * dir.y) * inv_distance
        };
        (-tau).exp()
    }
}

/// A look-at pinhole camera in a right-handed, y-up world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    /// Full opening angle in degrees along `fov_axis`.
    pub fov_degrees: f32,
    pub fov_axis: FovAxis,
    pub width: u32,
    pub height: u32,
    /// Lens radius of a thin-lens camera; 0 is a pinhole.
    pub aperture: f32,
    /// Distance from the camera, along the view direction, of the plane in focus; `None` for
    /// the distance to `look_at`.
    pub focus_distance: Option<f32>,
    /// `[open, close]`: the times the camera's samples span (objects move along their
    /// `motion` from time 0 to time 1).
    pub shutter: [f32; 2],
}

impl Camera {
    /// The distance of the plane in focus.
    pub fn focus(&self) -> f32 {
        self.focus_distance.unwrap_or_else(|| {
            let view = self.look_at - self.position;
            view.length()
        })
    }
}

/// Which image axis the field of view spans.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FovAxis {
    Vertical,
    Horizontal,
}

/// How shadow rays treat transparent occluders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowMode {
    /// Each transparent surface on the way filters the light by `kt·Ot` (as POV-Ray does).
    Filtered,
    /// Any surface on the way blocks the light.
    Opaque,
}

/// Ray-tree limits and shadow behaviour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Deepest bounce traced; 0 traces camera rays only.
    pub max_depth: u32,
    /// A secondary ray whose weight (largest channel) is below this is not spawned.
    pub min_contribution: f32,
    pub shadows: ShadowMode,
    /// Samples per pixel, sampler, filter and seed.
    pub sampling: Sampling,
    /// The acceleration structure of each level (`accel`); `None` for the default. The
    /// command line's `--accel` takes precedence.
    pub accel: Option<crate::accel::AccelChoice>,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            max_depth: 5,
            min_contribution: 1.0 / 256.0,
            shadows: ShadowMode::Filtered,
            sampling: Sampling::default(),
            accel: None,
        }
    }
}

/// A light with distance attenuation `f_att = min(1, 1/(c0 + c1·d + c2·d²))`: a point, or an
/// area whose power is spread over `samples` points, each shining like a point light of
/// `color × intensity / samples` (POV-Ray's `area_light`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// The point light's position; the centre of an area light.
    pub position: Vec3,
    pub color: Vec3,
    pub intensity: f32,
    /// `[c0, c1, c2]`.
    pub attenuation: [f32; 3],
    pub shape: LightShape,
    /// Shadow rays per shading sample: 1 for a point light, 1 to
    /// [`MAX_LIGHT_SAMPLES`](crate::gpu::MAX_LIGHT_SAMPLES) for an area light.
    pub samples: u32,
}

impl Default for Light {
    fn default() -> Self {
        Light {
            position: Vec3::ZERO,
            color: Vec3::ONE,
            intensity: 1.0,
            attenuation: [1.0, 0.0, 0.0],
            shape: LightShape::Point,
            samples: 1,
        }
    }
}

/// Default shadow rays of an area light per shading sample.
pub const DEFAULT_AREA_LIGHT_SAMPLES: u32 = 16;

/// What a light's points fill, around its `position`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightShape {
    Point,
    /// The parallelogram `position + s·edge1 + t·edge2`, s and t in [−½, ½].
    Rectangle {
        edge1: Vec3,
        edge2: Vec3,
    },
    /// The disk of `radius` around `position` perpendicular to the unit `normal`.
    Disk {
        normal: Vec3,
        radius: f32,
    },
    /// The ball of `radius` around `position`; each shading point samples the cap it sees.
    Sphere {
        radius: f32,
    },
}

impl Light {
    /// Half the extent of the light's shape along each axis (zero for a point).
    pub fn half_extent(&self) -> Vec3 {
        match self.shape {
            LightShape::Point => Vec3::ZERO,
            LightShape::Rectangle { edge1, edge2 } => 0.5 * (edge1.abs() + edge2.abs()),
            LightShape::Disk { radius, .. } | LightShape::Sphere { radius } => Vec3::splat(radius),
        }
    }
}

/// Fog as POV-Ray's: a ray segment of length s keeps `T = exp(−τ)` of its light and takes
/// `(1 − T)·color` from the fog, with optical depth `τ = ∫ exp(−h·y) / distance` along it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fog {
    pub color: Vec3,
    /// Length over which uniform fog keeps 1/e of the light.
    pub distance: f32,
    /// h: density falls as `exp(−h·y)` with the world height y; 0 is uniform fog.
    pub height_falloff: f32,
}

/// The lecture's Phong material:
/// `I = Ia·ka·Od + Σ f_att·Ip·[kd·Od·(N·L) + ks·Os·(R·V)^n] + kr·I_r + kt·Ot·I_t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// `ka`
    pub ambient: f32,
    /// `kd`
    pub diffuse: f32,
    /// `Od`; replaced by the checker's colours when `checker` is set.
    pub color: Vec3,
    /// `ks`
    pub specular: f32,
    /// `Os`
    pub specular_color: Vec3,
    /// `n`
    pub shininess: f32,
    /// `kr`
    pub reflectivity: f32,
    /// `kt`
    pub transmissivity: f32,
    /// `Ot`
    pub transmission_color: Vec3,
    /// Index of refraction of the material's inside (outside is vacuum, 1.0).
    pub ior: f32,
    pub checker: Option<Checker>,
    /// Spread of the reflected ray around the mirror direction, in [0, 1]; 0 is a mirror
    /// (see [`crate::sampling::lobe`]).
    pub reflection_roughness: f32,
    /// Spread of the transmitted ray around the refracted direction, in [0, 1]; 0 is clear.
    pub transmission_roughness: f32,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            ambient: 0.1,
            diffuse: 0.9,
            color: Vec3::ONE,
            specular: 0.0,
            specular_color: Vec3::ONE,
            shininess: 32.0,
            reflectivity: 0.0,
            transmissivity: 0.0,
            transmission_color: Vec3::ONE,
            ior: 1.0,
            checker: None,
            reflection_roughness: 0.0,
            transmission_roughness: 0.0,
        }
    }
}

/// A solid 3D checker used as `Od`: cells of edge `size` alternate between the two colours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checker {
    pub colors: [Vec3; 2],
    pub size: f32,
}

impl Scene {
    /// World-space bounds of object `i` over the whole shutter: its object-space bounds' 8
    /// corners, transformed, and for a moving object swept along its motion
    /// ([`crate::shape::Motion::swept_bounds`]); `None` for planes.
    pub fn object_bounds(&self, i: usize) -> Option<(Vec3, Vec3)> {
        let object = self.objects.get(i)?;
        let local = match &object.shape {
            Shape::Mesh { mesh, .. } => self.meshes.get(*mesh as usize)?.bounds(),
            shape => shape.bounds()?,
        };
        let bounds = crate::shape::transform_bounds(object.transform, local);
        Some(match &object.motion {
            Some(m) => m.swept_bounds(
                object.transform.translation.into(),
                bounds,
                self.camera.shutter,
            ),
            None => bounds,
        })
    }

    /// The scene as it stands at time `t`: every moving object placed by its transform at `t`
    /// and no longer moving (for CPU references of motion blur).
    pub fn at_time(&self, t: f32) -> Scene {
        let mut scene = self.clone();
        for object in &mut scene.objects {
            object.transform = object.transform_at(t);
            object.motion = None;
        }
        scene
    }
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|source| crate::Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_toml(&text, path)
    }

    /// Reads a scene file, or a bare mesh (`.obj`, `.obj.gz`) as a scene whose object 0 is that
    /// mesh with the identity transform (for ray queries).
    pub fn load_any(path: &Path) -> Result<Scene> {
        let name = path.to_string_lossy().to_lowercase();
        if !(name.ends_with(".obj") || name.ends_with(".obj.gz")) {
            return Scene::load(path);
        }
        Ok(Scene::of_mesh(Mesh::load(path)?))
    }

    /// A scene holding one mesh as object 0 (identity transform, its own materials), with a
    /// camera on +z looking at its centre.
    pub fn of_mesh(mesh: Mesh) -> Scene {
        let (lo, hi) = mesh.bounds();
        let center = (lo + hi) * 0.5;
        let extent = (hi - lo).max_element().max(1e-6);
        Scene {
            camera: Camera {
                position: center + Vec3::new(0.0, 0.0, 2.0 * extent),
                look_at: center,
                up: Vec3::Y,
                fov_degrees: 45.0,
                fov_axis: FovAxis::Vertical,
                width: 640,
                height: 480,
                aperture: 0.0,
                focus_distance: None,
                shutter: [0.0, 1.0],
            },
            background: Vec3::ZERO,
            ambient: Vec3::ZERO,
            lights: Vec::new(),
            materials: vec![Material::default()],
            material_names: vec!["default".into()],
            objects: vec![Object::new(
                Shape::Mesh {
                    mesh: 0,
                    use_mesh_materials: true,
                },
                0,
            )],
            meshes: vec![Arc::new(mesh)],
            render: RenderSettings::default(),
            fog: None,
        }
    }

    /// Parses and validates scene text; `path` is only used in error messages.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scene> {
        file::parse(text, path)
    }

    /// The most shadow rays the shading of one hit queues: one per sample of each light.
    pub fn shadow_rays_per_hit(&self) -> u32 {
        self.lights.iter().map(|l| l.samples).sum()
    }

    /// Distance scale of the scene: the extent of the bounded objects, the camera and the lights.
    /// Ray offsets are taken relative to it so that tiny and huge scenes both work.
    pub fn scale(&self) -> f32 {
        let mut lo = self.camera.position;
        let mut hi = self.camera.position;
        for l in &self.lights {
            lo = lo.min(l.position - l.half_extent());
            hi = hi.max(l.position + l.half_extent());
        }
        for (a, b) in (0..self.objects.len()).filter_map(|i| self.object_bounds(i)) {
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (hi - lo).max_element().max(1e-6)
    }
}
