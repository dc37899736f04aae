//! The wavefront renderer: per wave of sample slots, camera rays → (closest hit → shade →
//! shadow test) per bounce, chained on the GPU by indirect dispatch.
//!
//! A frame is rendered in passes, each adding one sample per pixel, and each pass tile by tile
//! (tiles.rs): a tile's waves trace its sample film (the tile and its filter margin), then
//! `accumulate_film` adds the filtered samples into the tile's accumulation. After the last
//! pass each tile is resolved to 8-bit pixels. With one tile the accumulation stays on the
//! device; with several, each tile's is kept on the host between its passes.
//!
//! A tile's pass is recorded as one command buffer per batch of waves (up to
//! MAX_WAVES_PER_SUBMIT), with no host round trip between bounces. A wave whose queues overflowed
//! is detected from its statistics, its film slots cleared, and it is traced again in two
//! halves, so no ray is lost; a single-slot wave that still overflows keeps its result and its
//! drops are reported.

mod buffers;
pub mod geometry;
mod pack;
mod queries;
mod stages;
mod stats;
pub mod tiles;

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use ash::vk;

pub use buffers::{
    array_names, array_paths, ArrayLimits, ArrayPaths, GeometryAccess, QueueSizes, TileSizes,
    DEFAULT_WAVE_SIZE,
};
pub use pack::{CameraBasis, RAY_EPSILON_SCALE};
pub use queries::{Probe, ProbeArrays, ProbeKernel};
pub use stages::{dispatches_per_wave, Stage};
pub use stats::{stage_items, CostTotals, DispatchRecord, FrameStats, WaveRecord};
pub use tiles::Tile;

use crate::accel::AccelChoice;
use crate::clock::{now_ns, HostSpan};
use crate::error::Result;
use crate::gpu::{self, AovPixel, BounceStats, PushConstants, QueueCounters};
use crate::scene::Scene;
use crate::vk::{
    host_read_barrier, read_spans, Buffer, BufferDesc, CommandRecorder, Context, DescriptorSets,
    TimestampPool,
};
use buffers::{FrameBuffers, ACCUM_BYTES_PER_PIXEL};
use stages::{KernelVariant, Kernels, Recording, StageSpan};

/// Most pixels an image may have: the frame is kept on the host (16 bytes a pixel, and the
/// encoded image) while its tiles stay within the device's limits.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 28;

/// How the film accumulates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FilmAtomics {
    /// Fixed-point integer atomics: any device, and the same bits for any order of adds.
    #[default]
    FixedPoint,
    /// Float atomics (VK_EXT_shader_atomic_float); an error on devices without them.
    Float,
}

/// How `shade` and `shadow_test` count their statistics and reserve queue slots. Either way
/// every count is exact and the picture is the same bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Atomics {
    /// One global atomic per event (a hit, a pushed ray): the faster choice on lavapipe.
    #[default]
    PerRay,
    /// Tallies in shared memory and one global atomic per workgroup and counter.
    PerWorkgroup,
}

impl Atomics {
    /// The command-line and profile name.
    pub fn name(self) -> &'static str {
        match self {
            Atomics::PerRay => "ray",
            Atomics::PerWorkgroup => "workgroup",
        }
    }

    /// Parses [`Atomics::name`].
    pub fn parse(text: &str) -> Option<Atomics> {
        [Atomics::PerRay, Atomics::PerWorkgroup]
            .into_iter()
            .find(|a| a.name() == text)
    }
}

/// How the linear film becomes 8-bit pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OutputEncoding {
    #[default]
    Srgb,
    Linear,
}

/// Renderer settings that are not part of the scene.
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderOptions {
    pub film: FilmAtomics,
    pub encoding: OutputEncoding,
    /// Pixels per wave; `None` chooses from the device's limits.
    pub wave_size: Option<u32>,
    /// Rays each ray queue holds; `None` chooses from the wave size.
    pub ray_capacity: Option<u32>,
    /// Shadow rays the shadow queue holds; `None` chooses from the ray capacity and lights.
    pub shadow_capacity: Option<u32>,
    /// The grids' density λ (Cleary–Wyvill); `None` for [`crate::accel::DEFAULT_DENSITY`].
    pub grid_density: Option<f32>,
    /// The acceleration structure of each level; `None` for the scene's `[render] accel`,
    /// which defaults to [`AccelChoice::default`].
    pub accel: Option<AccelChoice>,
    /// Invocations per workgroup of the ray kernels; `None` for [`gpu::WORKGROUP_SIZE`].
    pub workgroup_size: Option<u32>,
    /// Run the AOV kernel variants, which record per-pixel costs and first-hit surfaces
    /// ([`Frame::aov`]); the beauty image is the same either way.
    pub aov: bool,
    /// How the kernels reach the geometry arrays; the image is the same either way.
    pub geometry_access: GeometryAccess,
    /// Bytes above which [`GeometryAccess::Auto`] reaches an array by device address; `None`
    /// (and any larger value) is the device's `maxStorageBufferRange`. Lower values exercise
    /// the address path on small scenes.
    pub binding_limit: Option<u64>,
    /// How statistics and queue slots are counted.
    pub atomics: Atomics,
    /// Side of the square tiles the image is traced in; `None` for one tile when the image
    /// holds at most [`tiles::DEFAULT_TILE_PIXELS`] pixels, else the largest squares that do.
    pub tile_size: Option<u32>,
    /// The part of the image to render (a farm's tile, see [`tiles::band`]); `None` for the
    /// whole image. Its pixels are the same bits as in a render of the whole image.
    pub window: Option<Tile>,
    /// Renderers (devices) that share each frame's tiles ([`render_shared`]); tiles are then
    /// sized so that each gets several. 0 means 1.
    pub devices: u32,
}

/// Where a progressive render stands after a pass.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Passes done, and how many the frame has.
    pub passes_done: u32,
    pub passes: u32,
    /// Rays (camera and secondary) and shadow rays traced so far.
    pub rays: u64,
    pub shadow_rays: u64,
    /// Seconds since the frame began.
    pub seconds: f64,
}

/// What a progressive render does after a pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    Continue,
    /// Resolve the passes done and return.
    Stop,
}

/// A rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The size of the pixel arrays: the window rendered ([`RenderOptions::window`]), the whole
    /// image unless a window was asked for.
    pub width: u32,
    pub height: u32,
    /// Where the arrays lie in the image, and the image's size.
    pub window: Tile,
    pub image_width: u32,
    pub image_height: u32,
    /// Row-major RGBA8, top row first.
    pub rgba8: Vec<u8>,
    /// The linear film, RGB per pixel: the filtered mean of its samples.
    pub film: Vec<[f32; 3]>,
    /// Passes accumulated (each one sample per pixel), and how many the settings ask for.
    pub passes: u32,
    pub passes_planned: u32,
    /// Whether the passes are adaptive levels rather than one sample per pixel each.
    pub adaptive: bool,
    /// Per-pixel costs and first-hit surfaces, row-major, when rendered with
    /// [`RenderOptions::aov`].
    pub aov: Option<Vec<AovPixel>>,
    pub stats: FrameStats,
}

/// A scene uploaded to a device, ready to render.
pub struct Renderer {
    // Field order is drop order: descriptor sets and pipelines before the buffers they use.
    sets: DescriptorSets,
    kernels: Arc<Kernels>,
    buffers: FrameBuffers,
    frame: gpu::FrameParams,
    sizes: QueueSizes,
    options: RenderOptions,
    geometry_stats: geometry::GeometryStats,
    geometry_bytes: usize,
    setup_spans: Vec<HostSpan>,
    tiles: Vec<Tile>,
    /// The part of the image its frames cover.
    window: Tile,
    /// The filter margin of every tile, in pixels.
    apron: u32,
    /// Whether the sampler is adaptive: a pass is a level, and the tile's film its lattice.
    adaptive: bool,
    context: Arc<Context>,
}

/// What one renderer counted over a frame it shares.
struct DeviceWork {
    stats: FrameStats,
    counters: Counters,
}

/// Renders one frame with several renderers of the same scene and settings, one per device:
/// each pass's tiles, and then their resolves, are taken from one queue by whichever renderer
/// is free, so a fast device takes more of them than a slow one. Passes stay in step (every
/// tile's pass k before any tile's pass k + 1), so `after_pass` sees whole passes, and the
/// tiles' accumulations wait on the host between passes. With devices that compute alike the
/// frame is the same bits as one renderer's: every pixel is accumulated from the same samples
/// in the same order, whichever device traced them.
///
/// The frame's statistics are the sum over the devices; each dispatch, wave and host span of
/// a device other than the first carries its index ([`DispatchRecord::device`]), GPU times
/// placed on the first device's timeline by each device's anchor.
pub fn render_shared(
    renderers: &[Renderer],
    after_pass: &mut dyn FnMut(&Progress) -> Flow,
) -> Result<Frame> {
    let Some(first) = renderers.first() else {
        return Err(crate::Error::InvalidArgument {
            what: "devices",
            msg: "no renderer to render with".into(),
        });
    };
    for r in &renderers[1..] {
        if r.tiles != first.tiles || r.passes() != first.passes() || r.apron != first.apron {
            return Err(crate::Error::InvalidArgument {
                what: "devices",
                msg: format!(
                    "{} and {} were set up for different frames (tiles or passes differ)",
                    first.context.info.name, r.context.info.name
                ),
            });
        }
    }
    let started = std::time::Instant::now();
    let tiles = &first.tiles;
    let passes = first.passes();
    // One renderer with one tile keeps the accumulation on the device.
    let on_host = renderers.len() > 1 || tiles.len() > 1;
    let states: Vec<Mutex<TileState>> = match on_host {
        true => tiles
            .iter()
            .map(|t| Mutex::new(first.tile_state(*t)))
            .collect(),
        false => Vec::new(),
    };
    let mut work: Vec<DeviceWork> = renderers
        .iter()
        .map(|r| DeviceWork {
            stats: FrameStats::new(r.frame.max_depth),
            counters: Counters::default(),
        })
        .collect();
    let lock = |t: usize| {
        states
            .get(t)
            .map(|m| m.lock().unwrap_or_else(|e| e.into_inner()))
    };
    let mut done = 0;
    for pass in 0..passes {
        take_in_turn(renderers, &mut work, tiles.len(), &|r, w, t| {
            let mut state = lock(t);
            r.trace_tile_pass(
                tiles[t],
                pass,
                state.as_deref_mut(),
                &mut w.stats,
                &mut w.counters,
            )
        })?;
        done += 1;
        let progress = Progress {
            passes_done: done,
            passes,
            rays: work.iter().map(|w| w.stats.rays()).sum(),
            shadow_rays: work.iter().map(|w| w.stats.shadow_rays()).sum(),
            seconds: started.elapsed().as_secs_f64(),
        };
        if after_pass(&progress) == Flow::Stop {
            break;
        }
    }
    let resolved: Vec<Mutex<Option<ResolvedTile>>> =
        tiles.iter().map(|_| Mutex::new(None)).collect();
    take_in_turn(renderers, &mut work, tiles.len(), &|r, w, t| {
        let state = lock(t);
        let tile = r.resolve_tile(tiles[t], state.as_deref(), &mut w.stats, &mut w.counters)?;
        *resolved[t].lock().unwrap_or_else(|e| e.into_inner()) = Some(tile);
        Ok(())
    })?;
    let window = first.window;
    let pixel_count = window.pixels() as usize;
    let mut rgba8 = vec![0u8; 4 * pixel_count];
    let mut film = vec![[0f32; 3]; pixel_count];
    let mut aov = first
        .options
        .aov
        .then(|| vec![AovPixel::default(); pixel_count]);
    for (tile, resolved) in tiles.iter().zip(resolved) {
        let resolved = resolved
            .into_inner()
            .unwrap_or_else(|e| e.into_inner())
            .expect("every tile is resolved once take_in_turn returns");
        let width = window.width as usize;
        for row in 0..tile.height as usize {
            let at =
                (tile.y - window.y) as usize * width + row * width + (tile.x - window.x) as usize;
            let n = tile.width as usize;
            let from = row * n;
            rgba8[4 * at..4 * (at + n)].copy_from_slice(&resolved.rgba8[4 * from..4 * (from + n)]);
            film[at..at + n].copy_from_slice(&resolved.film[from..from + n]);
            if let (Some(aov), Some(tile_aov)) = (aov.as_mut(), resolved.aov.as_ref()) {
                aov[at..at + n].copy_from_slice(&tile_aov[from..from + n]);
            }
        }
    }
    let mut stats = FrameStats::merge(work.into_iter().map(|w| w.stats).collect());
    stats.costs = aov
        .as_deref()
        .map(|pixels| CostTotals::of(pixels, &stats.bounces));
    stats.wall_seconds = started.elapsed().as_secs_f64();
    Ok(Frame {
        width: window.width,
        height: window.height,
        window,
        image_width: first.frame.width,
        image_height: first.frame.height,
        rgba8,
        film,
        passes: done,
        passes_planned: passes,
        adaptive: first.adaptive,
        aov,
        stats,
    })
}

/// Runs `job(renderer, its work, i)` for every i in 0..count, each i on whichever renderer takes
/// it first: in order on this thread for one renderer, else on one thread per renderer, all
/// taking the next i from one counter. After an error no renderer takes another i, and the
/// first error is returned.
fn take_in_turn(
    renderers: &[Renderer],
    work: &mut [DeviceWork],
    count: usize,
    job: &(dyn Fn(&Renderer, &mut DeviceWork, usize) -> Result<()> + Sync),
) -> Result<()> {
    if let ([renderer], [w]) = (renderers, &mut *work) {
        return (0..count).try_for_each(|i| job(renderer, w, i));
    }
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Vec<Result<()>> = std::thread::scope(|scope| {
        let handles: Vec<_> = renderers
            .iter()
            .zip(work.iter_mut())
            .map(|(renderer, w)| {
                let (next, failed) = (&next, &failed);
                scope.spawn(move || {
                    while !failed.load(Ordering::Acquire) {
                        let i = next.fetch_add(1, Ordering::AcqRel);
                        if i >= count {
                            break;
                        }
                        if let Err(e) = job(renderer, w, i) {
                            failed.store(true, Ordering::Release);
                            return Err(e);
                        }
                    }
                    Ok(())
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    });
    results.into_iter().collect()
}

/// The `SCENE_KINDS_*` bits of the effects `scene` uses (see src/gpu/constants.rs);
/// `materials` are the packed ones, the meshes' MTL materials included.
fn effect_bits(scene: &Scene, materials: &[gpu::GpuMaterial]) -> u32 {
    let s = &scene.render.sampling;
    let c = &scene.camera;
    [
        (!scene.lights.is_empty(), gpu::SCENE_KINDS_LIGHTS),
        (
            materials.iter().any(|m| m.shininess_kr_kt_ior[1] > 0.0),
            gpu::SCENE_KINDS_REFLECTIONS,
        ),
        (
            materials.iter().any(|m| m.shininess_kr_kt_ior[2] > 0.0),
            gpu::SCENE_KINDS_TRANSMISSIONS,
        ),
        (
            scene
                .lights
                .iter()
                .any(|l| l.shape != crate::scene::LightShape::Point),
            gpu::SCENE_KINDS_AREA_LIGHTS,
        ),
        (
            scene
                .materials
                .iter()
                .any(|m| m.reflection_roughness > 0.0 || m.transmission_roughness > 0.0),
            gpu::SCENE_KINDS_ROUGH,
        ),
        (scene.fog.is_some(), gpu::SCENE_KINDS_FOG),
        (c.aperture > 0.0, gpu::SCENE_KINDS_LENS),
        (
            s.sampler != crate::sampling::Sampler::Grid,
            gpu::SCENE_KINDS_JITTER,
        ),
        (
            s.filter != crate::sampling::Filter::Box,
            gpu::SCENE_KINDS_FILTER,
        ),
        (
            s.sampler == crate::sampling::Sampler::Adaptive,
            gpu::SCENE_KINDS_ADAPTIVE,
        ),
        (
            s.sampler != crate::sampling::Sampler::Adaptive
                && (s.filter != crate::sampling::Filter::Box
                    || tiles::apron(s) != 0
                    || s.radius() < 0.5),
            gpu::SCENE_KINDS_GATHER,
        ),
    ]
    .into_iter()
    .filter(|(used, _)| *used)
    .fold(0, |bits, (_, bit)| bits | bit)
}

/// Submissions and waves counted over a frame.
#[derive(Default)]
struct Counters {
    batch: u32,
    wave: u32,
}

/// One tile's resolved pixels.
struct ResolvedTile {
    rgba8: Vec<u8>,
    film: Vec<[f32; 3]>,
    aov: Option<Vec<AovPixel>>,
}

/// A tile's accumulation kept on the host between its passes (frames of several tiles).
struct TileState {
    accum: Vec<u8>,
    aov_total: Vec<u8>,
    /// The adaptive sampler's lattice (the tile's film); empty for the other samplers.
    film: Vec<u8>,
}

impl Renderer {
    /// Uploads `scene` and builds the pipelines.
    pub fn new(context: &Arc<Context>, scene: &Scene, options: RenderOptions) -> Result<Renderer> {
        if options.film == FilmAtomics::Float && !context.float_atomics {
            return Err(crate::Error::Unsupported {
                device: context.info.name.clone(),
                msg: "no float atomics (VK_EXT_shader_atomic_float shaderBufferFloat32AtomicAdd); \
                      use the fixed-point film"
                    .into(),
            });
        }
        let c = &scene.camera;
        let pixels = c.width as u64 * c.height as u64;
        if pixels > MAX_IMAGE_PIXELS {
            return Err(crate::Error::InvalidArgument {
                what: "image size",
                msg: format!(
                    "{}x{} is {pixels} pixels, above the {MAX_IMAGE_PIXELS} (16384x16384) an image \
                     may have",
                    c.width, c.height
                ),
            });
        }
        if pixels == 0 {
            return Err(crate::Error::InvalidArgument {
                what: "image size",
                msg: format!("{}x{} has no pixels", c.width, c.height),
            });
        }
        for (what, value) in [
            ("wave size", options.wave_size),
            ("ray queue capacity", options.ray_capacity),
            ("shadow queue capacity", options.shadow_capacity),
        ] {
            if value == Some(0) {
                return Err(crate::Error::InvalidArgument {
                    what,
                    msg: "must be at least 1".into(),
                });
            }
        }
        let workgroup_size = options.workgroup_size.unwrap_or(gpu::WORKGROUP_SIZE);
        let info = &context.info;
        let max_workgroup =
            info.max_compute_workgroup_size[0].min(info.max_compute_workgroup_invocations);
        if !(1..=max_workgroup).contains(&workgroup_size) {
            return Err(crate::Error::InvalidArgument {
                what: "workgroup size",
                msg: format!(
                    "{workgroup_size}: must be 1 to {max_workgroup} on {} (maxComputeWorkGroupSize)",
                    info.name
                ),
            });
        }
        if let Some(msg) = scene.render.sampling.error() {
            return Err(crate::Error::InvalidArgument {
                what: "sampling",
                msg,
            });
        }
        if options.tile_size == Some(0) {
            return Err(crate::Error::InvalidArgument {
                what: "tile size",
                msg: "must be at least 1".into(),
            });
        }
        let window = options.window.unwrap_or(Tile::whole(c.width, c.height));
        if window.pixels() == 0
            || window.x as u64 + window.width as u64 > c.width as u64
            || window.y as u64 + window.height as u64 > c.height as u64
        {
            return Err(crate::Error::InvalidArgument {
                what: "window",
                msg: format!(
                    "{}x{} at ({}, {}) is not a non-empty part of the {}x{} image",
                    window.width, window.height, window.x, window.y, c.width, c.height
                ),
            });
        }
        let sampling = &scene.render.sampling;
        let adaptive = sampling.sampler == crate::sampling::Sampler::Adaptive;
        if adaptive && sampling.filter != crate::sampling::Filter::Box {
            return Err(crate::Error::InvalidArgument {
                what: "sampling",
                msg: format!(
                    "the adaptive sampler weighs its samples by area, within the pixel: it takes \
                     no filter ({} given); use grid, jittered or random with a filter",
                    sampling.filter.name()
                ),
            });
        }
        if adaptive && options.aov {
            return Err(crate::Error::InvalidArgument {
                what: "sampling",
                msg: "AOVs are recorded by the grid, jittered and random samplers, not by the \
                      adaptive one"
                    .into(),
            });
        }
        // The adaptive sampler keeps each pixel's lattice of samples in the tile's film.
        let slots_per_pixel = if adaptive {
            let side = (1u32 << sampling.aa_depth) + 1;
            side * side
        } else {
            1
        };
        let apron = if adaptive { 0 } else { tiles::apron(sampling) };
        let film_limit = context.info.max_storage_buffer_range as u64
            / (slots_per_pixel as u64 * gpu::FILM_BYTES_PER_PIXEL);
        let tiles = tiles::tiles(
            window,
            options.tile_size,
            tiles::DEFAULT_TILE_PIXELS.min(film_limit.max(1)),
            options.devices.max(1),
        );
        let tile_sizes = TileSizes {
            slots: tiles
                .iter()
                .map(|t| t.slots(apron) * slots_per_pixel)
                .max()
                .unwrap_or(1),
            pixels: tiles.iter().map(Tile::pixels).max().unwrap_or(1),
        };
        let sizes = QueueSizes::new(
            context,
            tile_sizes.slots,
            scene.shadow_rays_per_hit(),
            workgroup_size,
            &options,
        );
        let density = options
            .grid_density
            .unwrap_or(crate::accel::DEFAULT_DENSITY);
        if !(density.is_finite() && density > 0.0) {
            return Err(crate::Error::InvalidArgument {
                what: "grid density",
                msg: format!("{density}: must be a positive number"),
            });
        }
        // Scene files are checked when read; scenes built in code are checked here.
        for (i, object) in scene.objects.iter().enumerate() {
            if let crate::scene::Shape::Csg(csg) = &object.shape {
                if let Some(msg) = csg.limits_error() {
                    return Err(crate::Error::InvalidArgument {
                        what: "scene",
                        msg: format!("object {i}: {msg}"),
                    });
                }
            }
        }
        let mut setup_spans = Vec::new();
        let accels = options.accel.or(scene.render.accel).unwrap_or_default();
        let geometry = HostSpan::time(&mut setup_spans, "accel build", || {
            geometry::build(scene, density, accels)
        });
        let (buffers, frame) = HostSpan::time(&mut setup_spans, "upload", || {
            FrameBuffers::new(context, scene, &geometry, sizes, tile_sizes, &options)
        })?;
        let variant = KernelVariant {
            float_film: options.film == FilmAtomics::Float,
            aov: options.aov,
            workgroup_size,
            addressed_arrays: buffers.paths.addressed,
            texel_arrays: buffers.paths.texel,
            workgroup_tallies: options.atomics == Atomics::PerWorkgroup,
            scene_kinds: geometry.scene_kinds() | effect_bits(scene, &geometry.materials),
            csg_blob_leaves: geometry.csg_blob_leaves,
            transformed_kinds: geometry.transformed_kinds(),
            accels: accels.spec_bits(),
        };
        let kernels = HostSpan::time(&mut setup_spans, "pipelines", || {
            Kernels::new(context, variant, &Stage::frame(adaptive))
        })?;
        let sets = DescriptorSets::new(
            context,
            &kernels.layout,
            &buffers.bindings(),
            &[0, 1].map(|s| buffers.texel_views.for_set(s)),
        )?;
        Ok(Renderer {
            sets,
            kernels,
            buffers,
            frame,
            sizes,
            options,
            geometry_bytes: geometry.bytes(),
            geometry_stats: geometry.stats,
            setup_spans,
            tiles,
            window,
            apron,
            adaptive,
            context: context.clone(),
        })
    }

    /// The tiles a frame is traced in, row by row.
    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }

    /// Passes a frame takes: one sample per pixel each, or one adaptive level each.
    pub fn passes(&self) -> u32 {
        match self.adaptive {
            true => self.frame.sampling[1] + 1,
            false => self.frame.sampling[1] * self.frame.sampling[1],
        }
    }

    /// Most new samples one pixel takes at adaptive level `level`: the corners and the centre,
    /// then for each split square four edge midpoints and (above the deepest level) four
    /// centres.
    fn adaptive_samples_per_pixel(&self, level: u32) -> u32 {
        match level {
            0 => 5,
            k => 8 << (2 * (k - 1)),
        }
    }

    /// Host-side work of [`Renderer::new`]: accel build, upload, pipeline creation.
    pub fn setup_spans(&self) -> &[HostSpan] {
        &self.setup_spans
    }

    /// The settings this renderer was made with.
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    /// Invocations per workgroup of its ray kernels.
    pub fn workgroup_size(&self) -> u32 {
        self.kernels.variant.workgroup_size
    }

    /// `GEOMETRY_ARRAY_*` bits of the geometry arrays its kernels reach by device address (the
    /// others are descriptor-bound).
    pub fn addressed_arrays(&self) -> u32 {
        self.buffers.paths.addressed
    }

    /// `GEOMETRY_ARRAY_*` and `SCENE_ARRAY_*` bits of the arrays its kernels read through texel
    /// buffers.
    pub fn texel_arrays(&self) -> u32 {
        self.buffers.paths.texel
    }

    /// Bytes of every buffer it created, by debug name.
    pub fn buffer_bytes(&self) -> Vec<(String, u64)> {
        self.buffers.sizes()
    }

    /// What building the grids did.
    pub fn geometry_stats(&self) -> &geometry::GeometryStats {
        &self.geometry_stats
    }

    /// Bytes of scene geometry uploaded (objects, meshes, grids).
    pub fn geometry_bytes(&self) -> usize {
        self.geometry_bytes
    }

    /// The queue sizes chosen for this scene and device.
    pub fn queue_sizes(&self) -> QueueSizes {
        self.sizes
    }

    /// Renders the frame: every pass.
    pub fn render(&self) -> Result<Frame> {
        self.render_with(&mut |_| Flow::Continue)
    }

    /// Renders the frame pass by pass, calling `after_pass` after each; when it answers
    /// [`Flow::Stop`] the passes done so far are resolved and returned.
    pub fn render_with(&self, after_pass: &mut dyn FnMut(&Progress) -> Flow) -> Result<Frame> {
        render_shared(std::slice::from_ref(self), after_pass)
    }

    /// The window of the image this renderer traces.
    pub fn window(&self) -> Tile {
        self.window
    }

    /// The device it renders on.
    pub fn context(&self) -> &Arc<Context> {
        &self.context
    }

    /// Whether `other` runs the same compiled kernels: renderers of one kernel variant on one
    /// context share them through its cache.
    pub fn shares_kernels(&self, other: &Renderer) -> bool {
        Arc::ptr_eq(&self.kernels, &other.kernels)
    }

    /// The push constants every dispatch of this tile and pass starts from.
    fn tile_push(&self, tile: Tile, pass: u32) -> PushConstants {
        PushConstants {
            sample_index: pass,
            tile_x0: tile.x as i32 - self.apron as i32,
            tile_y0: tile.y as i32 - self.apron as i32,
            tile_stride: tile.width + 2 * self.apron,
            tile_width: tile.width,
            tile_height: tile.height,
            apron: self.apron,
            ..Default::default()
        }
    }

    /// Traces pass `pass` of `tile` and adds it into the tile's accumulation (which `state`
    /// holds between passes when the frame has several tiles).
    fn trace_tile_pass(
        &self,
        tile: Tile,
        pass: u32,
        state: Option<&mut TileState>,
        stats: &mut FrameStats,
        counters: &mut Counters,
    ) -> Result<()> {
        let base = self.tile_push(tile, pass);
        // Waves of sample slots, or for the adaptive sampler of pixels whose new samples at
        // this level fit the ray queue.
        let (items, wave_size) = match self.adaptive {
            false => (tile.slots(self.apron), self.sizes.wave_size),
            true => (
                tile.pixels(),
                (self.sizes.ray_capacity / self.adaptive_samples_per_pixel(pass))
                    .min(self.sizes.wave_size)
                    .max(1),
            ),
        };
        let mut pending: VecDeque<(u32, u32)> = (0..items)
            .step_by(wave_size as usize)
            .map(|first| (first, wave_size.min(items - first)))
            .collect();
        let mut to_clear: Vec<(u32, u32)> = Vec::new();
        let mut first_batch = true;
        let stats_bytes = (gpu::MAX_WAVES_PER_SUBMIT * gpu::MAX_BOUNCES) as u64
            * std::mem::size_of::<BounceStats>() as u64;
        let aov_bytes = std::mem::size_of::<AovPixel>() as u64;
        while !pending.is_empty() {
            let batch_index = counters.batch;
            let record_start = now_ns();
            let batch: Vec<(u32, u32, u32)> = (0..gpu::MAX_WAVES_PER_SUBMIT)
                .map_while(|_| pending.pop_front())
                .map(|(first, count)| {
                    counters.wave += 1;
                    (counters.wave - 1, first, count)
                })
                .collect();
            let spans_per_wave = stages::dispatches_per_wave(self.frame.max_depth);
            let mut timestamps =
                TimestampPool::new(&self.context, spans_per_wave * batch.len() as u32)?;
            let recorder = CommandRecorder::begin(&self.context, "wavefront batch")?;
            let cmd = recorder.cmd;
            let device = &self.context.device;
            if let Some(t) = timestamps.as_mut() {
                t.reset(cmd);
            }
            let mut staged = Vec::new();
            if first_batch {
                // The adaptive lattice persists over the levels (adaptive_rays zeroes the slots
                // it traces); every other film holds one pass.
                if !self.adaptive {
                    // SAFETY: cmd is recording; the buffers are alive.
                    unsafe {
                        device.cmd_fill_buffer(cmd, self.buffers.film.handle, 0, vk::WHOLE_SIZE, 0);
                        device.cmd_fill_buffer(cmd, self.buffers.aov.handle, 0, vk::WHOLE_SIZE, 0);
                    }
                }
                match state.as_deref() {
                    Some(state) => {
                        if self.adaptive {
                            staged.push(self.record_upload(
                                cmd,
                                &state.film,
                                &self.buffers.film,
                            )?);
                        }
                        staged.push(self.record_upload(cmd, &state.accum, &self.buffers.accum)?);
                        if self.options.aov {
                            staged.push(self.record_upload(
                                cmd,
                                &state.aov_total,
                                &self.buffers.aov_total,
                            )?);
                        }
                    }
                    None if pass == 0 => {
                        // SAFETY: as above.
                        unsafe {
                            device.cmd_fill_buffer(
                                cmd,
                                self.buffers.accum.handle,
                                0,
                                vk::WHOLE_SIZE,
                                0,
                            );
                            device.cmd_fill_buffer(
                                cmd,
                                self.buffers.aov_total.handle,
                                0,
                                vk::WHOLE_SIZE,
                                0,
                            );
                        }
                    }
                    None => {}
                }
            }
            // SAFETY: cmd is recording; the buffers are alive and sized for these ranges.
            unsafe {
                for &(first, count) in &to_clear {
                    device.cmd_fill_buffer(
                        cmd,
                        self.buffers.film.handle,
                        first as u64 * gpu::FILM_BYTES_PER_PIXEL,
                        count as u64 * gpu::FILM_BYTES_PER_PIXEL,
                        0,
                    );
                    if self.options.aov {
                        device.cmd_fill_buffer(
                            cmd,
                            self.buffers.aov.handle,
                            first as u64 * aov_bytes,
                            count as u64 * aov_bytes,
                            0,
                        );
                    }
                }
                device.cmd_fill_buffer(cmd, self.buffers.stats.handle, 0, vk::WHOLE_SIZE, 0);
            }
            to_clear.clear();
            first_batch = false;
            crate::vk::compute_barrier(&self.context, cmd);
            let mut spans = Vec::new();
            let mut rec = self.recording(cmd, &mut timestamps, &mut spans);
            for (slot, &(wave, first, count)) in batch.iter().enumerate() {
                rec.wave = wave;
                self.record_wave(&mut rec, base, slot as u32, first, count);
            }
            let stats_readback = self.record_readback(
                cmd,
                &self.buffers.stats,
                stats_bytes,
                "bounce stats readback",
            )?;
            host_read_barrier(&self.context, cmd);
            stats.host_spans.push(HostSpan::since(
                format!("record batch {batch_index}"),
                record_start,
            ));
            let submit_start = now_ns();
            stats.gpu_anchor_ns.get_or_insert(submit_start);
            recorder.submit_and_wait()?;
            drop(staged);
            stats.host_spans.push(HostSpan::since(
                format!("submit and wait batch {batch_index}"),
                submit_start,
            ));
            let read_start = now_ns();
            let timed = read_spans(timestamps.as_ref())?;
            let wave_stats: &[BounceStats] = bytemuck::cast_slice(stats_readback.read()?);
            stats.add_spans(&spans, timed.as_ref(), batch_index, wave_stats);
            if batch_index == 0 {
                if let (Some(t), Some((ticks, host_ns))) =
                    (timed.as_ref(), self.context.sample_device_clock())
                {
                    stats.calibrate(t, ticks, host_ns);
                }
            }
            let kept_depth = self.frame.max_depth as usize + 1;
            for (slot, &(wave, first, count)) in batch.iter().enumerate() {
                let per_bounce =
                    &wave_stats[slot * gpu::MAX_BOUNCES as usize..][..gpu::MAX_BOUNCES as usize];
                let overflowed = per_bounce
                    .iter()
                    .any(|b| b.dropped > 0 || b.shadow_dropped > 0);
                let retraced = overflowed && count > 1;
                stats.wave_log.push(WaveRecord {
                    device: 0,
                    index: wave,
                    batch: batch_index,
                    first_pixel: first,
                    pixel_count: count,
                    retraced,
                    bounces: per_bounce[..kept_depth].to_vec(),
                });
                if retraced {
                    // Trace the wave again in halves, after clearing what it added to the film
                    // (the adaptive lattice's new slots are zeroed by adaptive_rays itself).
                    stats.retried_waves += 1;
                    if !self.adaptive {
                        to_clear.push((first, count));
                    }
                    let half = count / 2;
                    pending.push_front((first + half, count - half));
                    pending.push_front((first, half));
                } else {
                    stats.waves += 1;
                    stats.add_wave(per_bounce);
                }
            }
            stats.host_spans.push(HostSpan::since(
                format!("read statistics batch {batch_index}"),
                read_start,
            ));
            counters.batch += 1;
        }
        self.accumulate(tile, base, state, stats, counters)
    }

    /// Adds the traced pass into the tile's accumulation, and takes that back to the host when
    /// the frame has several tiles.
    fn accumulate(
        &self,
        tile: Tile,
        base: PushConstants,
        state: Option<&mut TileState>,
        stats: &mut FrameStats,
        counters: &mut Counters,
    ) -> Result<()> {
        let start = now_ns();
        let recorder = CommandRecorder::begin(&self.context, "accumulate film")?;
        let mut timestamps = TimestampPool::new(&self.context, 1)?;
        if let Some(t) = timestamps.as_mut() {
            t.reset(recorder.cmd);
        }
        let mut spans: Vec<StageSpan> = Vec::new();
        let mut rec = self.recording(recorder.cmd, &mut timestamps, &mut spans);
        rec.wave = counters.wave.saturating_sub(1);
        rec.accumulate_film(
            PushConstants {
                pixel_count: tile.pixels(),
                ..base
            },
            self.context.info.max_compute_workgroup_count[0],
        );
        let readbacks = match state {
            Some(_) => {
                let (accum, aov_total) = self.record_tile_readback(recorder.cmd, tile)?;
                let film = match self.adaptive {
                    true => Some(self.record_readback(
                        recorder.cmd,
                        &self.buffers.film,
                        self.lattice_bytes(tile),
                        "adaptive lattice readback",
                    )?),
                    false => None,
                };
                Some((accum, aov_total, film))
            }
            None => None,
        };
        host_read_barrier(&self.context, recorder.cmd);
        recorder.submit_and_wait()?;
        let timed = read_spans(timestamps.as_ref())?;
        stats.add_spans(&spans, timed.as_ref(), counters.batch, &[]);
        counters.batch += 1;
        if let (Some(state), Some((accum, aov_total))) =
            (state, readbacks.as_ref().map(|r| (&r.0, &r.1)))
        {
            if let Some(film) = &readbacks.as_ref().and_then(|r| r.2.as_ref()) {
                let n = state.film.len();
                state.film.copy_from_slice(&film.read()?[..n]);
            }
            let n = state.accum.len();
            state.accum.copy_from_slice(&accum.read()?[..n]);
            if let Some(aov_total) = aov_total {
                let n = state.aov_total.len();
                state.aov_total.copy_from_slice(&aov_total.read()?[..n]);
            }
        }
        stats
            .host_spans
            .push(HostSpan::since("accumulate film", start));
        Ok(())
    }

    /// A tile's empty accumulation, for frames whose accumulations wait on the host.
    fn tile_state(&self, tile: Tile) -> TileState {
        let aov_pixels = if self.options.aov { tile.pixels() } else { 0 };
        TileState {
            accum: vec![0; tile.pixels() as usize * ACCUM_BYTES_PER_PIXEL as usize],
            aov_total: vec![0; aov_pixels as usize * std::mem::size_of::<AovPixel>()],
            film: match self.adaptive {
                true => vec![0; self.lattice_bytes(tile) as usize],
                false => Vec::new(),
            },
        }
    }

    /// Bytes of a tile's adaptive lattice.
    fn lattice_bytes(&self, tile: Tile) -> u64 {
        let side = (1u64 << self.frame.sampling[1]) + 1;
        tile.pixels() as u64 * side * side * gpu::FILM_BYTES_PER_PIXEL
    }

    /// Records copies of the tile's accumulation (and AOV totals) into new host-visible buffers.
    fn record_tile_readback(
        &self,
        cmd: vk::CommandBuffer,
        tile: Tile,
    ) -> Result<(Buffer, Option<Buffer>)> {
        let pixels = tile.pixels() as u64;
        let accum = self.record_readback(
            cmd,
            &self.buffers.accum,
            pixels * ACCUM_BYTES_PER_PIXEL,
            "accumulation readback",
        )?;
        let aov_total = if self.options.aov {
            Some(self.record_readback(
                cmd,
                &self.buffers.aov_total,
                pixels * std::mem::size_of::<AovPixel>() as u64,
                "aov totals readback",
            )?)
        } else {
            None
        };
        Ok((accum, aov_total))
    }

    fn record_wave(
        &self,
        rec: &mut Recording,
        base: PushConstants,
        slot: u32,
        first: u32,
        count: u32,
    ) {
        // adaptive_rays counts the camera rays it queues.
        let initial = QueueCounters {
            ray_count: [if self.adaptive { 0 } else { count }, 0],
            ..Default::default()
        };
        // SAFETY: cmd is recording; the counters buffer holds one QueueCounters.
        unsafe {
            self.context.device.cmd_update_buffer(
                rec.cmd,
                self.buffers.counters.handle,
                0,
                bytemuck::bytes_of(&initial),
            )
        };
        crate::vk::compute_barrier(&self.context, rec.cmd);
        let push = |bounce| PushConstants {
            bounce,
            wave_slot: slot,
            first_pixel: first,
            pixel_count: count,
            ..base
        };
        if self.adaptive {
            rec.generate_adaptive_rays(push(0));
        } else {
            rec.generate_camera_rays(push(0));
        }
        for bounce in 0..=self.frame.max_depth {
            for stage in Stage::PER_BOUNCE {
                rec.bounce_stage(stage, push(bounce));
            }
        }
    }

    /// Resolves a tile's accumulation (uploaded from `state` when the frame has several tiles)
    /// and reads back its pixels, linear film and AOVs.
    fn resolve_tile(
        &self,
        tile: Tile,
        state: Option<&TileState>,
        stats: &mut FrameStats,
        counters: &mut Counters,
    ) -> Result<ResolvedTile> {
        let start = now_ns();
        let pixel_count = tile.pixels();
        let pixel_bytes = pixel_count as u64 * 4;
        let recorder = CommandRecorder::begin(&self.context, "resolve film")?;
        let mut staged = Vec::new();
        if let Some(state) = state {
            staged.push(self.record_upload(recorder.cmd, &state.accum, &self.buffers.accum)?);
            crate::vk::compute_barrier(&self.context, recorder.cmd);
        }
        let mut timestamps = TimestampPool::new(&self.context, 1)?;
        if let Some(t) = timestamps.as_mut() {
            t.reset(recorder.cmd);
        }
        let mut spans: Vec<StageSpan> = Vec::new();
        let mut rec = self.recording(recorder.cmd, &mut timestamps, &mut spans);
        rec.resolve_film(
            PushConstants {
                pixel_count,
                ..self.tile_push(tile, 0)
            },
            self.context.info.max_compute_workgroup_count[0],
        );
        let pixels_readback = self.record_readback(
            recorder.cmd,
            &self.buffers.pixels,
            pixel_bytes,
            "pixels readback",
        )?;
        let tile_readback = match state {
            None => Some(self.record_tile_readback(recorder.cmd, tile)?),
            Some(_) => None,
        };
        host_read_barrier(&self.context, recorder.cmd);
        recorder.submit_and_wait()?;
        drop(staged);
        let timed = read_spans(timestamps.as_ref())?;
        stats.add_spans(&spans, timed.as_ref(), counters.batch, &[]);
        counters.batch += 1;
        let rgba8 = pixels_readback.read()?[..pixel_bytes as usize].to_vec();
        let (accum, aov_bytes): (Vec<u8>, Option<Vec<u8>>) = match (state, tile_readback) {
            (Some(state), _) => (
                state.accum.clone(),
                self.options.aov.then(|| state.aov_total.clone()),
            ),
            (None, Some((accum, aov_total))) => {
                let n = pixel_count as usize;
                (
                    accum.read()?[..n * ACCUM_BYTES_PER_PIXEL as usize].to_vec(),
                    match aov_total {
                        Some(b) => Some(b.read()?[..n * std::mem::size_of::<AovPixel>()].to_vec()),
                        None => None,
                    },
                )
            }
            (None, None) => unreachable!("a single tile's accumulation is read back"),
        };
        let film = bytemuck::cast_slice::<u8, [f32; 4]>(&accum)
            .iter()
            .map(|&[r, g, b, w]| {
                if w > 0.0 {
                    [r / w, g / w, b / w]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let aov = aov_bytes.map(|b| bytemuck::cast_slice::<u8, AovPixel>(&b).to_vec());
        stats
            .host_spans
            .push(HostSpan::since("resolve and readback", start));
        Ok(ResolvedTile { rgba8, film, aov })
    }

    /// Records a copy of `data` into `target` through a new staging buffer, which the caller
    /// keeps alive until the submission has completed.
    fn record_upload(
        &self,
        cmd: vk::CommandBuffer,
        data: &[u8],
        target: &Buffer,
    ) -> Result<Buffer> {
        let mut staging = Buffer::new(
            &self.context,
            BufferDesc::staging(data.len() as u64),
            &format!("{} upload", target.name),
        )?;
        staging.write(data)?;
        // SAFETY: cmd is recording; both buffers hold at least data.len() bytes.
        unsafe {
            self.context.device.cmd_copy_buffer(
                cmd,
                staging.handle,
                target.handle,
                &[vk::BufferCopy::default().size(data.len() as u64)],
            );
        }
        Ok(staging)
    }

    /// What the stage functions record into `cmd`.
    fn recording<'a>(
        &'a self,
        cmd: vk::CommandBuffer,
        timestamps: &'a mut Option<TimestampPool>,
        spans: &'a mut Vec<StageSpan>,
    ) -> Recording<'a> {
        Recording {
            context: &self.context,
            cmd,
            kernels: &self.kernels,
            sets: &self.sets,
            counters: self.buffers.counters.handle,
            timestamps,
            spans,
            wave: 0,
        }
    }

    /// Records a copy of the first `bytes` of `source` into a new host-visible buffer, to be
    /// read once the submission has completed (after a [`host_read_barrier`]).
    fn record_readback(
        &self,
        cmd: vk::CommandBuffer,
        source: &Buffer,
        bytes: u64,
        name: &str,
    ) -> Result<Buffer> {
        let readback = Buffer::new(&self.context, BufferDesc::readback(bytes), name)?;
        // SAFETY: cmd is recording; `source` holds at least `bytes` (callers size it), and so
        // does the new buffer.
        unsafe {
            self.context.device.cmd_copy_buffer(
                cmd,
                source.handle,
                readback.handle,
                &[vk::BufferCopy::default().size(bytes)],
            );
        }
        Ok(readback)
    }
}
