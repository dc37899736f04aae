// GPU structs, mirrored in glsl/common/types.glsl (each GLSL struct names its twin here).
// Layouts follow std430 (std140 for FrameParams): no vec3 members, only vec4 or vec3 + scalar.
// tests/gpu_layout.rs checks every size and offset against the compiled SPIR-V.

use bytemuck::{Pod, Zeroable};

/// Per-frame constants (uniform buffer).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct FrameParams {
    /// xyz camera position; w ray offset epsilon in scene units.
    pub camera_origin: [f32; 4],
    /// xyz unit view direction; w tan(half horizontal fov).
    pub camera_forward: [f32; 4],
    /// xyz unit right; w tan(half vertical fov).
    pub camera_right: [f32; 4],
    /// xyz unit up of the image plane.
    pub camera_up: [f32; 4],
    pub background: [f32; 4],
    pub ambient: [f32; 4],
    pub width: u32,
    pub height: u32,
    pub object_count: u32,
    pub light_count: u32,
    pub max_depth: u32,
    pub shadow_mode: u32,
    pub ray_capacity: u32,
    pub shadow_capacity: u32,
    pub min_contribution: f32,
    pub output_encoding: u32,
    pub pixel_count: u32,
    pub pad0: u32,
}

/// One object: sphere (a = center, radius), plane (a = unit normal, offset) or triangle (a, b, c).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuObject {
    pub a: [f32; 4],
    pub b: [f32; 4],
    pub c: [f32; 4],
    pub kind: u32,
    pub material: u32,
    pub pad0: u32,
    pub pad1: u32,
}

/// A Phong material, packed by fours.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// Od, ka
    pub color_ambient: [f32; 4],
    /// Os, kd
    pub specular_color_diffuse: [f32; 4],
    /// Ot, ks
    pub transmission_color_specular: [f32; 4],
    /// Second checker colour, cell size (0 = no checker).
    pub checker_color_size: [f32; 4],
    /// n, kr, kt, ior
    pub shininess_kr_kt_ior: [f32; 4],
}

/// A point light.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    pub position: [f32; 4],
    /// Colour × intensity (Ip).
    pub intensity: [f32; 4],
    /// c0, c1, c2.
    pub attenuation: [f32; 4],
}

/// One ray of a bounce queue.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct RayItem {
    pub origin: [f32; 3],
    pub pixel: u32,
    pub direction: [f32; 3],
    pub depth: u32,
    pub weight: [f32; 3],
    pub pad0: u32,
}

/// The closest hit of the ray at the same queue index; `t < 0` is a miss.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct HitItem {
    pub t: f32,
    /// Object index; `u32::MAX` for a miss.
    pub object: u32,
    pub u: f32,
    pub v: f32,
}

/// A shadow ray with the contribution it adds when its light is visible.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ShadowRay {
    pub origin: [f32; 3],
    pub pixel: u32,
    pub to_light: [f32; 3],
    pub pad0: f32,
    pub contribution: [f32; 3],
    pub pad1: f32,
}

/// Queue sizes and the indirect dispatch arguments made from them.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct QueueCounters {
    pub ray_count: [u32; 2],
    pub shadow_count: u32,
    pub pad0: u32,
    pub ray_dispatch: [u32; 4],
    pub shadow_dispatch: [u32; 4],
}

/// Ray counts of one bounce of one wave.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct BounceStats {
    /// Rays traced at this bounce.
    pub rays: u32,
    pub hits: u32,
    pub misses: u32,
    /// Secondary rays the shading of this bounce asked for.
    pub spawned: u32,
    /// ... of which not traced because the next bounce is past max_depth.
    pub cut_depth: u32,
    /// ... of which not traced because their weight is below min_contribution.
    pub cut_contribution: u32,
    /// ... of which lost because the next ray queue was full.
    pub dropped: u32,
    pub shadow_rays: u32,
    pub shadow_unoccluded: u32,
    /// Shadow rays lost because the shadow queue was full.
    pub shadow_dropped: u32,
    pub pad0: u32,
    pub pad1: u32,
}

impl BounceStats {
    /// Adds another wave's counts to these.
    pub fn accumulate(&mut self, other: &BounceStats) {
        self.rays += other.rays;
        self.hits += other.hits;
        self.misses += other.misses;
        self.spawned += other.spawned;
        self.cut_depth += other.cut_depth;
        self.cut_contribution += other.cut_contribution;
        self.dropped += other.dropped;
        self.shadow_rays += other.shadow_rays;
        self.shadow_unoccluded += other.shadow_unoccluded;
        self.shadow_dropped += other.shadow_dropped;
    }
}

/// Push constants of every kernel.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct PushConstants {
    pub bounce: u32,
    pub wave_slot: u32,
    pub first_pixel: u32,
    pub pixel_count: u32,
}

const _: () = {
    assert!(std::mem::size_of::<FrameParams>() == 144);
    assert!(std::mem::size_of::<GpuObject>() == 64);
    assert!(std::mem::size_of::<GpuMaterial>() == 80);
    assert!(std::mem::size_of::<GpuLight>() == 48);
    assert!(std::mem::size_of::<RayItem>() == 48);
    assert!(std::mem::size_of::<HitItem>() == 16);
    assert!(std::mem::size_of::<ShadowRay>() == 48);
    assert!(std::mem::size_of::<QueueCounters>() == 48);
    assert!(std::mem::size_of::<BounceStats>() == 48);
    assert!(std::mem::size_of::<PushConstants>() == 16);
};
