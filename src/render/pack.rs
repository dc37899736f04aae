//! Packs a validated [`Scene`] into the GPU structs of src/gpu/types.rs.

use glam::{Affine3A, Vec3};

use super::{OutputEncoding, QueueSizes};
use crate::gpu::{self, FrameParams, GpuGrid, GpuLight, GpuMaterial, GpuObject, GpuTree};
use crate::sampling::{light::strata, lobe::orthonormal_basis};
use crate::scene::{FovAxis, LightShape, Material, Object, Sampler, Scene, ShadowMode, Shape};

/// What the frame constants take besides the scene, decided while a renderer is made.
pub struct FrameSetup {
    pub sizes: QueueSizes,
    pub encoding: OutputEncoding,
    /// The top-level grid or tree over the scene's bounded objects.
    pub top_grid: GpuGrid,
    pub top_tree: GpuTree,
    /// The scene's one mesh instance, where it has one (`SceneGeometry::one_mesh`).
    pub one_mesh: Option<u32>,
    /// Device addresses (lo, hi) of the mesh positions, normals and triangles, the grid
    /// cells, the references and the tree nodes.
    pub addresses: [[u32; 2]; 6],
}

/// Ray origins are pushed off surfaces by this fraction of the scene's extent.
pub const RAY_EPSILON_SCALE: f32 = 1e-5;

/// The camera's orthonormal basis and the tangents of its half angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraBasis {
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub tan_half_x: f32,
    pub tan_half_y: f32,
}

impl CameraBasis {
    pub fn new(scene: &Scene) -> CameraBasis {
        let c = &scene.camera;
        let forward = (c.look_at - c.position).normalize();
        let right = forward.cross(c.up).normalize();
        let up = right.cross(forward);
        let aspect = c.width as f32 / c.height as f32;
        let tan_half = (c.fov_degrees.to_radians() * 0.5).tan();
        let (tan_half_x, tan_half_y) = match c.fov_axis {
            FovAxis::Vertical => (tan_half * aspect, tan_half),
            FovAxis::Horizontal => (tan_half, tan_half / aspect),
        };
        CameraBasis {
            forward,
            right,
            up,
            tan_half_x,
            tan_half_y,
        }
    }

    /// The unit direction of the camera ray through the centre of pixel (x, y), (0, 0) top-left;
    /// the same formula as glsl/camera_rays.comp.
    pub fn ray_direction(&self, x: u32, y: u32, width: u32, height: u32) -> Vec3 {
        let sx = (2.0 * (x as f32 + 0.5) / width as f32 - 1.0) * self.tan_half_x;
        let sy = (1.0 - 2.0 * (y as f32 + 0.5) / height as f32) * self.tan_half_y;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }
}

fn v4(v: Vec3, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

/// An object's GPU record without its instance index (which the geometry builder assigns to
/// meshes and to transformed objects), and the transform of its parameters' frame to world
/// space when it has one.
pub fn object(o: &Object) -> (GpuObject, Option<Affine3A>) {
    let mut g = GpuObject {
        material: o.material,
        instance: gpu::NO_INSTANCE,
        ..Default::default()
    };
    match o.shape.pack(o.transform) {
        Some(packed) => {
            g.kind = packed.kind.code();
            [g.a, g.b, g.c, g.d] = packed.params;
            (g, packed.to_world)
        }
        None => {
            g.kind = o.shape.kind().code();
            (g, Some(o.transform))
        }
    }
}

pub fn materials(materials: &[Material]) -> Vec<GpuMaterial> {
    materials
        .iter()
        .map(|m| {
            let (color, checker) = match m.checker {
                Some(c) => (c.colors[0], v4(c.colors[1], c.size)),
                None => (m.color, [0.0; 4]),
            };
            GpuMaterial {
                color_ambient: v4(color, m.ambient),
                specular_color_diffuse: v4(m.specular_color, m.diffuse),
                transmission_color_specular: v4(m.transmission_color, m.specular),
                checker_color_size: checker,
                shininess_kr_kt_ior: [m.shininess, m.reflectivity, m.transmissivity, m.ior],
                roughness: [m.reflection_roughness, m.transmission_roughness, 0.0, 0.0],
            }
        })
        .collect()
}

pub fn lights(scene: &Scene) -> Vec<GpuLight> {
    scene
        .lights
        .iter()
        .map(|l| {
            let (shape, axis_u, axis_v) = match l.shape {
                LightShape::Point => (gpu::LIGHT_POINT, [0.0; 4], [0.0; 4]),
                LightShape::Rectangle { edge1, edge2 } => {
                    (gpu::LIGHT_RECTANGLE, v4(edge1, 0.0), v4(edge2, 0.0))
                }
                LightShape::Disk { normal, radius } => {
                    let (u, v) = orthonormal_basis(normal);
                    (gpu::LIGHT_DISK, v4(radius * u, 0.0), v4(radius * v, 0.0))
                }
                LightShape::Sphere { radius } => {
                    (gpu::LIGHT_SPHERE, [0.0, 0.0, 0.0, radius], [0.0; 4])
                }
            };
            let samples = l.samples.max(1);
            let (strata_x, strata_y) = strata(samples);
            // Each of the samples shines with its share of the light: dividing by 1 keeps a
            // point light's contribution exact.
            GpuLight {
                position: v4(l.position, 1.0),
                intensity: v4(l.color * l.intensity / samples as f32, 0.0),
                attenuation: [l.attenuation[0], l.attenuation[1], l.attenuation[2], 0.0],
                axis_u,
                axis_v,
                shape,
                samples,
                strata_x,
                strata_y,
            }
        })
        .collect()
}

/// The `EFFECT_*` bits of the distribution effects the scene uses.
pub fn effects(scene: &Scene) -> u32 {
    let rough = scene
        .materials
        .iter()
        .any(|m| m.reflection_roughness > 0.0 || m.transmission_roughness > 0.0);
    let mut bits = 0;
    if rough {
        bits |= gpu::EFFECT_ROUGH;
    }
    if scene.fog.is_some() {
        bits |= gpu::EFFECT_FOG;
    }
    bits
}

/// Frame constants; queue capacities and the output encoding are filled in by the renderer.
pub fn frame_params(scene: &Scene, setup: &FrameSetup) -> FrameParams {
    let basis = CameraBasis::new(scene);
    let c = &scene.camera;
    let [positions, normals, triangles, cells, references, nodes] = setup.addresses;
    let sampling = &scene.render.sampling;
    FrameParams {
        camera_origin: v4(c.position, RAY_EPSILON_SCALE * scene.scale()),
        camera_forward: v4(basis.forward, basis.tan_half_x),
        camera_right: v4(basis.right, basis.tan_half_y),
        camera_up: v4(basis.up, 0.0),
        background: v4(scene.background, 0.0),
        ambient: v4(scene.ambient, 0.0),
        width: c.width,
        height: c.height,
        object_count: scene.objects.len() as u32,
        light_count: scene.lights.len() as u32,
        max_depth: scene.render.max_depth,
        shadow_mode: match scene.render.shadows {
            ShadowMode::Filtered => gpu::SHADOWS_FILTERED,
            ShadowMode::Opaque => gpu::SHADOWS_OPAQUE,
        },
        min_contribution: scene.render.min_contribution,
        pixel_count: c.width * c.height,
        plane_count: scene
            .objects
            .iter()
            .filter(|o| matches!(o.shape, Shape::Plane { .. }))
            .count() as u32,
        ray_capacity: setup.sizes.ray_capacity,
        shadow_capacity: setup.sizes.shadow_capacity,
        output_encoding: match setup.encoding {
            OutputEncoding::Srgb => gpu::OUTPUT_SRGB,
            OutputEncoding::Linear => gpu::OUTPUT_LINEAR,
        },
        top_grid: setup.top_grid,
        top_tree: setup.top_tree,
        positions_normals_address: [positions[0], positions[1], normals[0], normals[1]],
        triangles_cells_address: [triangles[0], triangles[1], cells[0], cells[1]],
        references_nodes_address: [references[0], references[1], nodes[0], nodes[1]],
        sampling: [
            sampling.seed,
            match sampling.sampler {
                Sampler::Adaptive => sampling.aa_depth,
                _ => sampling.samples,
            },
            sampling.sampler.code(),
            sampling.filter.code(),
        ],
        lens_filter: [
            c.aperture,
            c.focus(),
            sampling.radius(),
            sampling.aa_threshold,
        ],
        shutter: [c.shutter[0], c.shutter[1], 0.0, 0.0],
        effects: [effects(scene), scene.shadow_rays_per_hit(), 0, 0],
        fog: scene
            .fog
            .map_or([0.0; 4], |f| v4(f.color, 1.0 / f.distance)),
        fog_height: [scene.fog.map_or(0.0, |f| f.height_falloff), 0.0, 0.0, 0.0],
        one_mesh: [setup.one_mesh.unwrap_or(0), 0, 0, 0],
    }
}
