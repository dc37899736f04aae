//! The buffers of a frame: scene data (uploaded once), the ray queues, counters, statistics,
//! film and pixels — sized from the scene, the wave size and the device's limits.

use std::sync::Arc;

use ash::vk;

use super::geometry::SceneGeometry;
use super::pack::FrameSetup;
use super::RenderOptions;
use crate::error::VkContext;
use crate::error::{Error, Result};
use crate::gpu::{self, AovPixel, BounceStats, HitItem, QueueCounters, RayItem, ShadowRay};
use crate::scene::Scene;
use crate::vk::{Buffer, BufferDesc, Context, BUFFER_BINDINGS};

/// Bytes per pixel of a tile's accumulation (four floats).
pub const ACCUM_BYTES_PER_PIXEL: u64 = 16;

/// The largest tile's sample slots (its pixels and filter margin) and pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileSizes {
    pub slots: u32,
    pub pixels: u32,
}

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
    /// Chooses queue sizes for `pixels` pixels whose hits each queue up to
    /// `shadow_rays_per_hit` shadow rays ([`Scene::shadow_rays_per_hit`]: one per light sample)
    /// within the device's limits; explicit values in `options` win (clamped to those limits).
    pub fn new(
        context: &Context,
        pixels: u32,
        shadow_rays_per_hit: u32,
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
        // Area lights make many shadow rays per hit: the queue grows with them up to the limit
        // (2^22 shadow rays, 192 MiB) and the wave shrinks to fit.
        let per_hit = shadow_rays_per_hit;
        let shadow_cap = if per_hit > 8 { limit } else { 1 << 21 };
        let shadow_capacity = options
            .shadow_capacity
            .unwrap_or(ray_capacity.saturating_mul(per_hit.max(1)).min(shadow_cap))
            .clamp(1, limit);
        // Camera rays must fit their queue, and each one that hits queues a shadow ray per light
        // sample.
        wave = wave.min(ray_capacity);
        if per_hit > 0 && options.wave_size.is_none() {
            wave = wave.min((shadow_capacity / per_hit).max(1));
        }
        QueueSizes {
            wave_size: wave,
            ray_capacity,
            shadow_capacity,
        }
    }
}

/// How the kernels reach the geometry and acceleration arrays (mesh positions, normals and
/// triangles, grid cells, references and tree nodes) and the scene's arrays (objects,
/// materials, lights, meshes and mesh instances).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GeometryAccess {
    /// On a CPU device, every array through a uniform texel buffer (as `texel`); on any other
    /// device as `descriptor` where an array fits `maxStorageBufferRange` and by device address
    /// where it does not.
    #[default]
    Auto,
    /// Every array that fits `maxTexelBufferElements` through a uniform texel buffer, on any
    /// device; the others as `auto` without it.
    Texel,
    /// Every array through its storage binding; an error when one does not fit.
    Descriptor,
    /// Every geometry array by device address (the path of arrays beyond one binding, forced).
    Address,
}

impl GeometryAccess {
    /// Every access, in the order the command line lists them.
    pub const ALL: [GeometryAccess; 4] = [
        GeometryAccess::Auto,
        GeometryAccess::Texel,
        GeometryAccess::Descriptor,
        GeometryAccess::Address,
    ];

    /// The command-line and profile name.
    pub fn name(self) -> &'static str {
        match self {
            GeometryAccess::Auto => "auto",
            GeometryAccess::Texel => "texel",
            GeometryAccess::Descriptor => "descriptor",
            GeometryAccess::Address => "address",
        }
    }

    /// Parses [`GeometryAccess::name`].
    pub fn parse(text: &str) -> Option<GeometryAccess> {
        Self::ALL.into_iter().find(|a| a.name() == text)
    }
}

/// One geometry or scene array as the kernels may read it through a texel buffer: its bit in
/// `SPEC_TEXEL_ARRAYS`, its texel binding, the format of its texels and its debug name.
struct TexelArray {
    bit: u32,
    texel_binding: u32,
    format: vk::Format,
    name: &'static str,
}

impl TexelArray {
    /// Bytes of one texel.
    fn texel_bytes(&self) -> u64 {
        match self.format {
            vk::Format::R32_UINT => 4,
            vk::Format::R32G32_UINT => 8,
            _ => 16,
        }
    }
}

/// One geometry array: its storage binding (and bit in `SPEC_ADDRESSED_ARRAYS`) and its texel
/// path.
struct GeometryArray {
    binding: u32,
    texel: TexelArray,
}

const VEC4: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
const UVEC4: vk::Format = vk::Format::R32G32B32A32_UINT;

/// The geometry arrays, in the order of [`FrameBuffers::geometry`].
const GEOMETRY_ARRAYS: [GeometryArray; 6] = [
    GeometryArray {
        binding: gpu::BINDING_POSITIONS,
        texel: TexelArray {
            bit: gpu::GEOMETRY_ARRAY_POSITIONS,
            texel_binding: gpu::BINDING_TEXEL_POSITIONS,
            format: VEC4,
            name: "mesh positions",
        },
    },
    GeometryArray {
        binding: gpu::BINDING_NORMALS,
        texel: TexelArray {
            bit: gpu::GEOMETRY_ARRAY_NORMALS,
            texel_binding: gpu::BINDING_TEXEL_NORMALS,
            format: VEC4,
            name: "mesh normals",
        },
    },
    GeometryArray {
        binding: gpu::BINDING_TRIANGLES,
        texel: TexelArray {
            bit: gpu::GEOMETRY_ARRAY_TRIANGLES,
            texel_binding: gpu::BINDING_TEXEL_TRIANGLES,
            format: UVEC4,
            name: "mesh triangles",
        },
    },
    GeometryArray {
        binding: gpu::BINDING_CELLS,
        texel: TexelArray {
            bit: gpu::GEOMETRY_ARRAY_CELLS,
            texel_binding: gpu::BINDING_TEXEL_CELLS,
            format: vk::Format::R32G32_UINT,
            name: "grid cells",
        },
    },
    GeometryArray {
        binding: gpu::BINDING_REFERENCES,
        texel: TexelArray {
            bit: gpu::GEOMETRY_ARRAY_REFERENCES,
            texel_binding: gpu::BINDING_TEXEL_REFERENCES,
            format: vk::Format::R32_UINT,
            name: "references",
        },
    },
    GeometryArray {
        binding: gpu::BINDING_NODES,
        texel: TexelArray {
            bit: gpu::GEOMETRY_ARRAY_NODES,
            texel_binding: gpu::BINDING_TEXEL_NODES,
            format: UVEC4,
            name: "tree nodes",
        },
    },
];

/// The scene arrays, whose structs the kernels read as 16-byte words from a texel buffer: in
/// the order objects, materials, lights, meshes, mesh instances.
const SCENE_ARRAYS: [TexelArray; 5] = [
    TexelArray {
        bit: gpu::SCENE_ARRAY_OBJECTS,
        texel_binding: gpu::BINDING_TEXEL_OBJECTS,
        format: UVEC4,
        name: "objects",
    },
    TexelArray {
        bit: gpu::SCENE_ARRAY_MATERIALS,
        texel_binding: gpu::BINDING_TEXEL_MATERIALS,
        format: UVEC4,
        name: "materials",
    },
    TexelArray {
        bit: gpu::SCENE_ARRAY_LIGHTS,
        texel_binding: gpu::BINDING_TEXEL_LIGHTS,
        format: UVEC4,
        name: "lights",
    },
    TexelArray {
        bit: gpu::SCENE_ARRAY_MESHES,
        texel_binding: gpu::BINDING_TEXEL_MESHES,
        format: UVEC4,
        name: "meshes",
    },
    TexelArray {
        bit: gpu::SCENE_ARRAY_INSTANCES,
        texel_binding: gpu::BINDING_TEXEL_INSTANCES,
        format: UVEC4,
        name: "mesh instances",
    },
];

/// How the kernels read the arrays: the `GEOMETRY_ARRAY_*` bits of the geometry arrays reached
/// by device address ([`gpu::SPEC_ADDRESSED_ARRAYS`]), and the `GEOMETRY_ARRAY_*` and
/// `SCENE_ARRAY_*` bits of the arrays read through texel buffers ([`gpu::SPEC_TEXEL_ARRAYS`]);
/// every other array is read through its storage binding.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ArrayPaths {
    pub addressed: u32,
    pub texel: u32,
}

/// What limits the paths of [`array_paths`].
#[derive(Clone, Copy, Debug)]
pub struct ArrayLimits {
    /// The most bytes one storage binding holds.
    pub storage: u64,
    /// The most texels one texel buffer holds (maxTexelBufferElements).
    pub texels: u64,
    /// The most bytes one texel buffer may cover (no limit but the texels' unless a binding
    /// limit is imposed for testing).
    pub texel_bytes: u64,
    /// Whether `auto` reads the arrays through texel buffers (a CPU device).
    pub prefer_texel: bool,
}

/// The paths of geometry arrays of these byte sizes (in [`GEOMETRY_ARRAYS`] order), of the
/// scene arrays (objects, materials, lights, meshes, mesh instances), which are always bound
/// as storage buffers and may be read through texel buffers instead, and of the queues and
/// the film's buffers, whose largest view holds `queue_texels` texels
/// ([`gpu::TEXEL_QUEUES`]). `Err` names the first geometry array that
/// [`GeometryAccess::Descriptor`] cannot bind.
pub fn array_paths(
    access: GeometryAccess,
    bytes: [u64; 6],
    scene_bytes: [u64; 5],
    queue_texels: u64,
    limits: ArrayLimits,
) -> std::result::Result<ArrayPaths, (&'static str, u64)> {
    let texel_allowed = match access {
        GeometryAccess::Auto => limits.prefer_texel,
        GeometryAccess::Texel => true,
        GeometryAccess::Descriptor | GeometryAccess::Address => false,
    };
    let fits_texels = |a: &TexelArray, bytes: u64| {
        texel_allowed && bytes / a.texel_bytes() <= limits.texels && bytes <= limits.texel_bytes
    };
    let mut paths = ArrayPaths::default();
    if texel_allowed && queue_texels <= limits.texels {
        paths.texel |= gpu::TEXEL_QUEUES;
    }
    for (array, bytes) in SCENE_ARRAYS.iter().zip(scene_bytes) {
        if fits_texels(array, bytes) {
            paths.texel |= array.bit;
        }
    }
    for (array, bytes) in GEOMETRY_ARRAYS.iter().zip(bytes) {
        let texel = &array.texel;
        if fits_texels(texel, bytes) {
            paths.texel |= texel.bit;
            continue;
        }
        let addressed = match access {
            GeometryAccess::Address => true,
            GeometryAccess::Auto | GeometryAccess::Texel => bytes > limits.storage,
            GeometryAccess::Descriptor if bytes > limits.storage => {
                return Err((texel.name, bytes))
            }
            GeometryAccess::Descriptor => false,
        };
        if addressed {
            paths.addressed |= texel.bit;
        }
    }
    Ok(paths)
}

/// The debug names of the arrays whose `GEOMETRY_ARRAY_*` and `SCENE_ARRAY_*` bits are set:
/// the geometry arrays in binding order, then the scene arrays, then `queues` for
/// [`gpu::TEXEL_QUEUES`].
pub fn array_names(bits: u32) -> Vec<&'static str> {
    let geometry = GEOMETRY_ARRAYS.iter().map(|a| (a.texel.bit, a.texel.name));
    let scene = SCENE_ARRAYS.iter().map(|a| (a.bit, a.name));
    geometry
        .chain(scene)
        .chain([(gpu::TEXEL_QUEUES, "queues")])
        .filter(|(bit, _)| bits & bit != 0)
        .map(|(_, name)| name)
        .collect()
}

/// The uniform texel buffer views of the geometry and scene arrays and of the queues.
pub struct TexelViews {
    /// Set 0's views, in texel-binding order (its ray queue in is queue A).
    pub views: [vk::BufferView; gpu::TEXEL_BINDINGS as usize],
    /// Queue B's view, set 1's ray queue in.
    pub rays_b: vk::BufferView,
    context: Arc<Context>,
}

/// The queues' texel views: the ray queues (either one is a bounce's queue in), the hits and
/// the shadow queue.
const RAYS_A: TexelArray = TexelArray {
    bit: gpu::TEXEL_QUEUES,
    texel_binding: gpu::BINDING_TEXEL_RAYS_IN,
    format: UVEC4,
    name: "ray queue A",
};
const RAYS_B: TexelArray = TexelArray {
    name: "ray queue B",
    ..RAYS_A
};
const HITS: TexelArray = TexelArray {
    bit: gpu::TEXEL_QUEUES,
    texel_binding: gpu::BINDING_TEXEL_HITS,
    format: vk::Format::R32G32_UINT,
    name: "hits",
};
const SHADOW_RAYS: TexelArray = TexelArray {
    bit: gpu::TEXEL_QUEUES,
    texel_binding: gpu::BINDING_TEXEL_SHADOW_RAYS,
    format: UVEC4,
    name: "shadow queue",
};
/// The film stages' views: the sample film (one word per texel, of either film) and the
/// accumulation.
const FILM: TexelArray = TexelArray {
    bit: gpu::TEXEL_QUEUES,
    texel_binding: gpu::BINDING_TEXEL_FILM,
    format: vk::Format::R32_UINT,
    name: "sample film",
};
const ACCUM: TexelArray = TexelArray {
    bit: gpu::TEXEL_QUEUES,
    texel_binding: gpu::BINDING_TEXEL_ACCUM,
    format: VEC4,
    name: "accumulation",
};

impl TexelViews {
    /// One view of each array buffer in texel-binding order ([`GEOMETRY_ARRAYS`], then
    /// [`SCENE_ARRAYS`]), of each queue (ray queues A and B, hits, shadow rays) and of the film
    /// and the accumulation, over as many whole texels as it holds, at most
    /// maxTexelBufferElements.
    fn new(
        context: &Arc<Context>,
        arrays: [&Buffer; 11],
        queues: [&Buffer; 4],
        film: [&Buffer; 2],
    ) -> Result<Self> {
        let mut owned = TexelViews {
            views: [vk::BufferView::null(); gpu::TEXEL_BINDINGS as usize],
            rays_b: vk::BufferView::null(),
            context: context.clone(),
        };
        let kinds = GEOMETRY_ARRAYS
            .iter()
            .map(|a| &a.texel)
            .chain(&SCENE_ARRAYS)
            .zip(arrays);
        for (array, buffer) in kinds.chain(
            [&RAYS_A, &HITS, &SHADOW_RAYS, &FILM, &ACCUM]
                .into_iter()
                .zip([queues[0], queues[2], queues[3], film[0], film[1]]),
        ) {
            let slot = (array.texel_binding - gpu::BINDING_TEXEL_POSITIONS) as usize;
            owned.views[slot] = owned.view(array, buffer)?;
        }
        owned.rays_b = owned.view(&RAYS_B, queues[1])?;
        Ok(owned)
    }

    fn view(&self, array: &TexelArray, buffer: &Buffer) -> Result<vk::BufferView> {
        let context = &self.context;
        let texel = array.texel_bytes();
        let max_texels = context.info.max_texel_buffer_elements as u64;
        // Every texel-bound buffer holds at least one texel (`texel_data`, the queues' sizes).
        let range = (buffer.size / texel).min(max_texels) * texel;
        let info = vk::BufferViewCreateInfo::default()
            .buffer(buffer.handle)
            .format(array.format)
            .offset(0)
            .range(range);
        // SAFETY: the buffer is alive, was made with UNIFORM_TEXEL_BUFFER usage, and the range
        // lies within it.
        let view =
            unsafe { context.device.create_buffer_view(&info, None) }.call("vkCreateBufferView")?;
        context.set_name(view, &format!("{} texels", array.name));
        Ok(view)
    }

    /// The views of descriptor set `set`: set 1 reads queue B where set 0 reads queue A.
    pub fn for_set(&self, set: usize) -> [vk::BufferView; gpu::TEXEL_BINDINGS as usize] {
        let mut views = self.views;
        if set == 1 {
            views[(gpu::BINDING_TEXEL_RAYS_IN - gpu::BINDING_TEXEL_POSITIONS) as usize] =
                self.rays_b;
        }
        views
    }
}

impl Drop for TexelViews {
    fn drop(&mut self) {
        for &view in self.views.iter().chain([&self.rays_b]) {
            if view != vk::BufferView::null() {
                // SAFETY: no submission using the views is pending (their frame is done).
                unsafe { self.context.device.destroy_buffer_view(view, None) };
            }
        }
    }
}

/// `data`, padded with zeros to one 16-byte texel where it is shorter, so that every array has
/// a texel to view (an empty array is never read).
fn texel_data(data: &[u8]) -> std::borrow::Cow<'_, [u8]> {
    if data.len() >= 16 {
        data.into()
    } else {
        let mut padded = data.to_vec();
        padded.resize(16, 0);
        padded.into()
    }
}

/// Every buffer a frame binds or addresses.
pub struct FrameBuffers {
    /// The views of the geometry and scene arrays (dropped before the buffers they view).
    pub texel_views: TexelViews,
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
    /// The pass's samples of a tile, one slot each (the tile and its filter margin).
    pub film: Buffer,
    /// The tile's 8-bit pixels.
    pub pixels: Buffer,
    /// The tile's accumulation over passes: (Σ w·L, Σ w) per pixel.
    pub accum: Buffer,
    /// The tile's AOVs summed over passes; one element when the frame records none.
    pub aov_total: Buffer,
    pub planes: Buffer,
    pub meshes: Buffer,
    pub instances: Buffer,
    /// The pass's AOVs per sample slot; one element when the frame records none.
    pub aov: Buffer,
    /// Mesh positions, normals, triangles, grid cells, references and tree nodes
    /// ([`GEOMETRY_ARRAYS`]), each read through its storage binding, its texel view or by device
    /// address as [`FrameBuffers::paths`] says.
    pub geometry: [Buffer; 6],
    /// Which arrays the kernels reach by device address or through texel buffers.
    pub paths: ArrayPaths,
    /// `GEOMETRY_ARRAY_*` and `SCENE_ARRAY_*` bits of the arrays whose texel views hold them
    /// whole on this device, whether or not the kernels read them there.
    pub texel_capable: u32,
}

fn storage() -> vk::BufferUsageFlags {
    vk::BufferUsageFlags::STORAGE_BUFFER
        | vk::BufferUsageFlags::TRANSFER_DST
        | vk::BufferUsageFlags::TRANSFER_SRC
}

/// A scene array's: a storage buffer that is viewed as a texel buffer too.
fn scene_usage() -> vk::BufferUsageFlags {
    storage() | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER
}

fn geometry_usage() -> vk::BufferUsageFlags {
    vk::BufferUsageFlags::STORAGE_BUFFER
        | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER
        | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS
}

fn bytes_of<T>(count: u32) -> u64 {
    count as u64 * std::mem::size_of::<T>() as u64
}

impl FrameBuffers {
    /// Uploads the scene and creates the queues; returns them with the frame constants, which
    /// are made here, once the geometry arrays' addresses are known.
    pub fn new(
        context: &Arc<Context>,
        scene: &Scene,
        geometry: &SceneGeometry,
        sizes: QueueSizes,
        tiles: TileSizes,
        options: &RenderOptions,
    ) -> Result<(FrameBuffers, gpu::FrameParams)> {
        let (aov, access, binding_limit) =
            (options.aov, options.geometry_access, options.binding_limit);
        let lights = &super::pack::lights(scene);
        let (slots, pixels) = (tiles.slots as u64, tiles.pixels as u64);
        let aov_size = std::mem::size_of::<AovPixel>() as u64;
        let (aov_bytes, aov_total_bytes) = if aov {
            (slots * aov_size, pixels * aov_size)
        } else {
            (aov_size, aov_size)
        };
        let limit = context.info.max_storage_buffer_range as u64;
        let unsupported = |msg: String| Error::Unsupported {
            device: context.info.name.clone(),
            msg,
        };
        for (what, bytes) in [
            ("the sample film", slots * gpu::FILM_BYTES_PER_PIXEL),
            ("the accumulation", pixels * ACCUM_BYTES_PER_PIXEL),
            ("the AOVs", aov_bytes),
        ] {
            if bytes > limit {
                return Err(unsupported(format!(
                    "{what} of a tile of {pixels} pixels needs {} MiB, above \
                     maxStorageBufferRange ({} MiB); give a smaller --tile-size",
                    bytes.div_ceil(1 << 20),
                    limit >> 20
                )));
            }
        }
        if let Some(msg) = geometry.tree_limit_error(scene.camera.position) {
            return Err(unsupported(msg));
        }
        let storage_bindings = BUFFER_BINDINGS as u32 - 1;
        if context.info.max_storage_buffers_per_stage < storage_bindings {
            return Err(unsupported(format!(
                "the kernels bind {storage_bindings} storage buffers, above \
                 maxPerStageDescriptorStorageBuffers ({})",
                context.info.max_storage_buffers_per_stage
            )));
        }
        let scene_bytes = [
            std::mem::size_of_val(geometry.objects.as_slice()),
            std::mem::size_of_val(geometry.materials.as_slice()),
            std::mem::size_of_val(lights),
            std::mem::size_of_val(geometry.meshes.as_slice()),
            std::mem::size_of_val(geometry.instances.as_slice()),
        ]
        .map(|b| b as u64);
        for (array, bytes) in SCENE_ARRAYS.iter().zip(scene_bytes) {
            let what = array.name;
            if bytes > limit {
                return Err(unsupported(format!(
                    "{bytes} bytes of {what} exceed maxStorageBufferRange ({limit})"
                )));
            }
        }
        let arrays: [&[u8]; 6] = [
            bytemuck::cast_slice(&geometry.positions),
            bytemuck::cast_slice(&geometry.normals),
            bytemuck::cast_slice(&geometry.triangles),
            bytemuck::cast_slice(&geometry.cells),
            bytemuck::cast_slice(&geometry.references),
            bytemuck::cast_slice(&geometry.nodes),
        ];
        let array_limit = binding_limit.map_or(limit, |l| l.min(limit));
        let info = &context.info;
        let limits = ArrayLimits {
            storage: array_limit,
            texels: info.max_texel_buffer_elements as u64,
            texel_bytes: binding_limit.unwrap_or(u64::MAX),
            prefer_texel: info.device_type == vk::PhysicalDeviceType::CPU,
        };
        // The arrays as their buffers hold them (at least one texel each).
        let array_bytes = arrays.map(|a| texel_data(a).len() as u64);
        // Three texels per queued ray, hit or shadow ray; one per film word and per pixel of
        // the accumulation.
        let queue_texels = (3 * sizes.ray_capacity.max(sizes.shadow_capacity) as u64)
            .max(slots * gpu::FILM_CHANNELS as u64)
            .max(pixels);
        let paths_of = |access| array_paths(access, array_bytes, scene_bytes, queue_texels, limits);
        let texel_capable = paths_of(GeometryAccess::Texel).map_or(0, |p| p.texel);
        let paths = paths_of(access).map_err(|(name, bytes)| {
            unsupported(format!(
                "{bytes} bytes of {name} exceed the binding limit ({array_limit} bytes); \
                 --geometry-access auto reaches them by device address"
            ))
        })?;
        let [positions, normals, triangles, cells, references, nodes] =
            [0, 1, 2, 3, 4, 5].map(|i| {
                Buffer::with_data(
                    context,
                    &texel_data(arrays[i]),
                    geometry_usage(),
                    GEOMETRY_ARRAYS[i].texel.name,
                )
            });
        let geometry_buffers = [
            positions?,
            normals?,
            triangles?,
            cells?,
            references?,
            nodes?,
        ];
        let frame = super::pack::frame_params(
            scene,
            &FrameSetup {
                sizes,
                encoding: options.encoding,
                top_grid: geometry.top_grid,
                top_tree: geometry.top_tree,
                one_mesh: geometry.one_mesh(),
                addresses: geometry_buffers.each_ref().map(|b| b.device_address()),
            },
        );
        let uniform = vk::BufferUsageFlags::UNIFORM_BUFFER;
        let indirect = vk::BufferUsageFlags::INDIRECT_BUFFER;
        let queue = |bytes: u64, name: &str| {
            Buffer::new(context, BufferDesc::gpu_only(bytes, storage()), name)
        };
        let texel_queue = |bytes: u64, name: &str| {
            let usage = storage() | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
            Buffer::new(context, BufferDesc::gpu_only(bytes, usage), name)
        };
        let rays_a = texel_queue(bytes_of::<RayItem>(sizes.ray_capacity), "ray queue A")?;
        let rays_b = texel_queue(bytes_of::<RayItem>(sizes.ray_capacity), "ray queue B")?;
        let hits = texel_queue(bytes_of::<HitItem>(sizes.ray_capacity), "hits")?;
        let shadow_rays =
            texel_queue(bytes_of::<ShadowRay>(sizes.shadow_capacity), "shadow queue")?;
        let objects = Buffer::with_data(
            context,
            &texel_data(bytemuck::cast_slice(&geometry.objects)),
            scene_usage(),
            "objects",
        )?;
        let materials = Buffer::with_data(
            context,
            &texel_data(bytemuck::cast_slice(&geometry.materials)),
            scene_usage(),
            "materials",
        )?;
        let lights = Buffer::with_data(
            context,
            &texel_data(bytemuck::cast_slice(lights)),
            scene_usage(),
            "lights",
        )?;
        let meshes = Buffer::with_data(
            context,
            &texel_data(bytemuck::cast_slice(&geometry.meshes)),
            scene_usage(),
            "meshes",
        )?;
        let instances = Buffer::with_data(
            context,
            &texel_data(bytemuck::cast_slice(&geometry.instances)),
            scene_usage(),
            "mesh instances",
        )?;
        let film = texel_queue(slots * gpu::FILM_BYTES_PER_PIXEL, "sample film")?;
        let accum = texel_queue(pixels * ACCUM_BYTES_PER_PIXEL, "accumulation")?;
        let texel_views = TexelViews::new(
            context,
            [
                &geometry_buffers[0],
                &geometry_buffers[1],
                &geometry_buffers[2],
                &geometry_buffers[3],
                &geometry_buffers[4],
                &geometry_buffers[5],
                &objects,
                &materials,
                &lights,
                &meshes,
                &instances,
            ],
            [&rays_a, &rays_b, &hits, &shadow_rays],
            [&film, &accum],
        )?;
        let buffers = FrameBuffers {
            texel_views,
            frame: Buffer::with_data(context, bytemuck::bytes_of(&frame), uniform, "frame params")?,
            objects,
            materials,
            lights,
            rays_a,
            rays_b,
            hits,
            shadow_rays,
            counters: Buffer::new(
                context,
                BufferDesc::gpu_only(bytes_of::<QueueCounters>(1), storage() | indirect),
                "queue counters",
            )?,
            stats: queue(
                bytes_of::<BounceStats>(gpu::MAX_WAVES_PER_SUBMIT * gpu::MAX_BOUNCES),
                "bounce stats",
            )?,
            film,
            pixels: queue(pixels * 4, "pixels")?,
            accum,
            aov_total: queue(aov_total_bytes, "aov totals")?,
            planes: Buffer::with_data(
                context,
                bytemuck::cast_slice(&geometry.planes),
                storage(),
                "planes",
            )?,
            meshes,
            instances,
            aov: queue(aov_bytes, "aov")?,
            geometry: geometry_buffers,
            paths,
            texel_capable,
        };
        Ok((buffers, frame))
    }

    /// Bytes of every buffer, by debug name.
    pub fn sizes(&self) -> Vec<(String, u64)> {
        self.bound()
            .into_iter()
            .chain(&self.geometry)
            .chain([&self.accum, &self.aov_total])
            .map(|b| (b.name.clone(), b.size))
            .collect()
    }

    /// The buffers bound whole, in binding order (BINDING_* constants up to BINDING_AOV).
    fn bound(&self) -> [&Buffer; gpu::BINDING_AOV as usize + 1] {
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

    /// What every buffer binding holds, in binding order (the texel bindings hold
    /// [`FrameBuffers::texel_views`]). An addressed geometry array keeps its storage binding
    /// with a range of one element, which the kernels never read (they use its address).
    pub fn bindings(&self) -> [vk::DescriptorBufferInfo; BUFFER_BINDINGS] {
        let mut infos = [vk::DescriptorBufferInfo::default(); BUFFER_BINDINGS];
        for (info, buffer) in infos.iter_mut().zip(self.bound()) {
            *info = buffer.descriptor();
        }
        for (array, buffer) in GEOMETRY_ARRAYS.iter().zip(&self.geometry) {
            let mut info = buffer.descriptor();
            if self.paths.addressed & array.texel.bit != 0 {
                info = info.range(buffer.size.min(16));
            }
            infos[array.binding as usize] = info;
        }
        infos[gpu::BINDING_ACCUM as usize] = self.accum.descriptor();
        infos[gpu::BINDING_AOV_TOTAL as usize] = self.aov_total.descriptor();
        infos
    }
}
