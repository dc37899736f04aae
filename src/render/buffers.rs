//! The buffers of a frame: scene data (uploaded once), the ray queues, counters, statistics,
//! film and pixels — sized from the scene, the wave size and the device's limits.

use std::sync::Arc;

use ash::vk;

use super::geometry::SceneGeometry;
use super::RenderOptions;
use crate::error::{Error, Result};
use crate::gpu::{
    self, AovPixel, BounceStats, GpuLight, HitItem, QueueCounters, RayItem, ShadowRay,
};
use crate::vk::{Buffer, BufferDesc, Context};

/// Sizes of the wavefront's queues.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QueueSizes {
    /// Pixels per wave.
    pub wave_size: u32,
    /// Rays each of the two ray queues holds.
    pub ray_capacity: u32,
    /// Shadow rays the shadow queue holds.
    pub shadow_capacity: u32,
}

/// Default pixels per wave: enough to fill a large GPU, small enough to keep queues in memory.
pub const DEFAULT_WAVE_SIZE: u32 = 1 << 18;

impl QueueSizes {
    /// Chooses queue sizes for `pixels` pixels and `lights` lights within the device's limits;
    /// explicit values in `options` win (clamped to those limits).
    pub fn new(
        context: &Context,
        pixels: u32,
        lights: u32,
        workgroup_size: u32,
        options: &RenderOptions,
    ) -> QueueSizes {
        let info = &context.info;
        let max_groups = info.max_compute_workgroup_count[0];
        let dispatch_limit = max_groups.saturating_mul(workgroup_size);
        let binding_limit = info.max_storage_buffer_range / std::mem::size_of::<RayItem>() as u32;
        let limit = dispatch_limit.min(binding_limit).min(1 << 22);
        let mut wave = options
            .wave_size
            .unwrap_or(DEFAULT_WAVE_SIZE)
            .min(pixels)
            .clamp(1, limit / 2);
        // Each ray spawns at most two: a wave's second bounce fits twice the wave.
        let ray_capacity = options
            .ray_capacity
            .unwrap_or((2 * wave).max(1 << 16))
            .clamp(1, limit);
        let shadow_capacity = options
            .shadow_capacity
            .unwrap_or(ray_capacity.saturating_mul(lights.max(1)).min(1 << 21))
            .clamp(1, limit);
        // Camera rays must fit their queue, and each one that hits queues a shadow ray per light.
        wave = wave.min(ray_capacity);
        if lights > 0 && options.wave_size.is_none() {
            wave = wave.min((shadow_capacity / lights).max(1));
        }
        QueueSizes {
            wave_size: wave,
            ray_capacity,
            shadow_capacity,
        }
    }
}

/// Every buffer a frame binds or addresses.
pub struct FrameBuffers {
    pub frame: Buffer,
    pub objects: Buffer,
    pub materials: Buffer,
    pub lights: Buffer,
    pub rays_a: Buffer,
    pub rays_b: Buffer,
    pub hits: Buffer,
    pub shadow_rays: Buffer,
    pub counters: Buffer,
    pub stats: Buffer,
    pub film: Buffer,
    pub pixels: Buffer,
    pub planes: Buffer,
    pub meshes: Buffer,
    pub instances: Buffer,
    /// Per-pixel AOVs; one element when the frame records none.
    pub aov: Buffer,
    /// Mesh positions, normals, triangles, grid cells and references: the kernels reach them
    /// by device address only.
    pub addressed: [Buffer; 5],
}

fn storage() -> vk::BufferUsageFlags {
    vk::BufferUsageFlags::STORAGE_BUFFER
        | vk::BufferUsageFlags::TRANSFER_DST
        | vk::BufferUsageFlags::TRANSFER_SRC
}

fn addressed() -> vk::BufferUsageFlags {
    vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS
}

fn bytes_of<T>(count: u32) -> u64 {
    count as u64 * std::mem::size_of::<T>() as u64
}

impl FrameBuffers {
    /// Uploads the scene and creates the queues; fills `frame`'s geometry addresses.
    pub fn new(
        context: &Arc<Context>,
        frame: &mut gpu::FrameParams,
        geometry: &SceneGeometry,
        lights: &[GpuLight],
        sizes: QueueSizes,
        aov: bool,
    ) -> Result<FrameBuffers> {
        let pixels = frame.width as u64 * frame.height as u64;
        let film_bytes = pixels * 12;
        let aov_bytes = if aov { pixels } else { 1 } * std::mem::size_of::<AovPixel>() as u64;
        let limit = context.info.max_storage_buffer_range as u64;
        if aov_bytes > limit {
            return Err(Error::Unsupported {
                device: context.info.name.clone(),
                msg: format!(
                    "AOVs of a {}x{} image need {} MiB, above maxStorageBufferRange ({} MiB)",
                    frame.width,
                    frame.height,
                    aov_bytes.div_ceil(1 << 20),
                    limit >> 20
                ),
            });
        }
        for (what, bytes) in [
            (
                "objects",
                std::mem::size_of_val(geometry.objects.as_slice()),
            ),
            (
                "materials",
                std::mem::size_of_val(geometry.materials.as_slice()),
            ),
            ("lights", std::mem::size_of_val(lights)),
            (
                "mesh instances",
                std::mem::size_of_val(geometry.instances.as_slice()),
            ),
        ] {
            if bytes as u64 > limit {
                return Err(Error::Unsupported {
                    device: context.info.name.clone(),
                    msg: format!("{bytes} bytes of {what} exceed maxStorageBufferRange ({limit})"),
                });
            }
        }
        let positions = Buffer::with_data(
            context,
            bytemuck::cast_slice(&geometry.positions),
            addressed(),
            "mesh positions",
        )?;
        let normals = Buffer::with_data(
            context,
            bytemuck::cast_slice(&geometry.normals),
            addressed(),
            "mesh normals",
        )?;
        let triangles = Buffer::with_data(
            context,
            bytemuck::cast_slice(&geometry.triangles),
            addressed(),
            "mesh triangles",
        )?;
        let cells = Buffer::with_data(
            context,
            bytemuck::cast_slice(&geometry.cells),
            addressed(),
            "grid cells",
        )?;
        let references = Buffer::with_data(
            context,
            bytemuck::cast_slice(&geometry.references),
            addressed(),
            "grid references",
        )?;
        super::geometry::set_addresses(
            frame,
            positions.device_address(),
            normals.device_address(),
            triangles.device_address(),
            cells.device_address(),
            references.device_address(),
        );
        let uniform = vk::BufferUsageFlags::UNIFORM_BUFFER;
        let indirect = vk::BufferUsageFlags::INDIRECT_BUFFER;
        let queue = |bytes: u64, name: &str| {
            Buffer::new(context, BufferDesc::gpu_only(bytes, storage()), name)
        };
        Ok(FrameBuffers {
            frame: Buffer::with_data(context, bytemuck::bytes_of(frame), uniform, "frame params")?,
            objects: Buffer::with_data(
                context,
                bytemuck::cast_slice(&geometry.objects),
                storage(),
                "objects",
            )?,
            materials: Buffer::with_data(
                context,
                bytemuck::cast_slice(&geometry.materials),
                storage(),
                "materials",
            )?,
            lights: Buffer::with_data(context, bytemuck::cast_slice(lights), storage(), "lights")?,
            rays_a: queue(bytes_of::<RayItem>(sizes.ray_capacity), "ray queue A")?,
            rays_b: queue(bytes_of::<RayItem>(sizes.ray_capacity), "ray queue B")?,
            hits: queue(bytes_of::<HitItem>(sizes.ray_capacity), "hits")?,
            shadow_rays: queue(bytes_of::<ShadowRay>(sizes.shadow_capacity), "shadow queue")?,
            counters: Buffer::new(
                context,
                BufferDesc::gpu_only(bytes_of::<QueueCounters>(1), storage() | indirect),
                "queue counters",
            )?,
            stats: queue(
                bytes_of::<BounceStats>(gpu::MAX_WAVES_PER_SUBMIT * gpu::MAX_BOUNCES),
                "bounce stats",
            )?,
            film: queue(film_bytes, "film")?,
            pixels: queue(pixels * 4, "pixels")?,
            planes: Buffer::with_data(
                context,
                bytemuck::cast_slice(&geometry.planes),
                storage(),
                "planes",
            )?,
            meshes: Buffer::with_data(
                context,
                bytemuck::cast_slice(&geometry.meshes),
                storage(),
                "meshes",
            )?,
            instances: Buffer::with_data(
                context,
                bytemuck::cast_slice(&geometry.instances),
                storage(),
                "mesh instances",
            )?,
            aov: queue(aov_bytes, "aov")?,
            addressed: [positions, normals, triangles, cells, references],
        })
    }

    /// Bytes of every buffer, by debug name.
    pub fn sizes(&self) -> Vec<(String, u64)> {
        self.bindings()
            .into_iter()
            .chain(&self.addressed)
            .map(|b| (b.name.clone(), b.size))
            .collect()
    }

    /// The bound buffers in binding order (BINDING_* constants).
    pub fn bindings(&self) -> [&Buffer; gpu::BINDING_COUNT as usize] {
        [
            &self.frame,
            &self.objects,
            &self.materials,
            &self.lights,
            &self.rays_a,
            &self.rays_b,
            &self.hits,
            &self.shadow_rays,
            &self.counters,
            &self.stats,
            &self.film,
            &self.pixels,
            &self.planes,
            &self.meshes,
            &self.instances,
            &self.aov,
        ]
    }
}
