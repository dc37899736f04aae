//! The wavefront renderer: per wave of pixels, camera rays → (closest hit → shade → shadow
//! test) per bounce, chained on the GPU by indirect dispatch; then the film is resolved.
//!
//! A frame is recorded as one command buffer per batch of waves (up to MAX_WAVES_PER_SUBMIT),
//! with no host round trip between bounces. A wave whose queues overflowed is detected from its
//! statistics, its film pixels cleared, and it is traced again in two halves, so no ray is lost;
//! a single-pixel wave that still overflows keeps its result and its drops are reported.

mod buffers;
pub mod geometry;
mod pack;
mod queries;
mod stages;
mod stats;

use std::collections::VecDeque;
use std::sync::Arc;

use ash::vk;

pub use buffers::{
    addressed_arrays, geometry_array_names, GeometryAccess, QueueSizes, DEFAULT_WAVE_SIZE,
};
pub use pack::{CameraBasis, RAY_EPSILON_SCALE};
pub use queries::{Probe, ProbeKernel};
pub use stages::{dispatches_per_wave, Stage};
pub use stats::{stage_items, CostTotals, DispatchRecord, FrameStats, WaveRecord};

use crate::clock::{now_ns, HostSpan};
use crate::error::Result;
use crate::gpu::{self, AovPixel, BounceStats, PushConstants, QueueCounters};
use crate::scene::Scene;
use crate::vk::{
    host_read_barrier, read_spans, Buffer, BufferDesc, CommandRecorder, Context, DescriptorSets,
    TimestampPool,
};
use buffers::FrameBuffers;
use stages::{KernelVariant, Kernels, Recording, StageSpan};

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
}

/// A rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Row-major RGBA8, top row first.
    pub rgba8: Vec<u8>,
    /// The linear film, RGB per pixel.
    pub film: Vec<[f32; 3]>,
    /// Per-pixel costs and first-hit surfaces, row-major, when rendered with
    /// [`RenderOptions::aov`].
    pub aov: Option<Vec<AovPixel>>,
    pub stats: FrameStats,
}

/// A scene uploaded to a device, ready to render.
pub struct Renderer {
    // Field order is drop order: descriptor sets and pipelines before the buffers they use.
    sets: DescriptorSets,
    kernels: Kernels,
    buffers: FrameBuffers,
    frame: gpu::FrameParams,
    sizes: QueueSizes,
    options: RenderOptions,
    geometry_stats: geometry::GeometryStats,
    geometry_bytes: usize,
    setup_spans: Vec<HostSpan>,
    context: Arc<Context>,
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
        let film_bytes = pixels * gpu::FILM_BYTES_PER_PIXEL;
        let limit = context.info.max_storage_buffer_range as u64;
        if film_bytes > limit {
            return Err(crate::Error::Unsupported {
                device: context.info.name.clone(),
                msg: format!(
                    "a {}x{} image needs a {} MiB film, above the device's maxStorageBufferRange of {} MiB",
                    c.width,
                    c.height,
                    film_bytes.div_ceil(1 << 20),
                    limit >> 20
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
        let sizes = QueueSizes::new(
            context,
            pixels as u32,
            scene.lights.len() as u32,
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
        let geometry = HostSpan::time(&mut setup_spans, "grid build", || {
            geometry::build(scene, density)
        });
        let (buffers, frame) = HostSpan::time(&mut setup_spans, "upload", || {
            FrameBuffers::new(context, scene, &geometry, sizes, &options)
        })?;
        let variant = KernelVariant {
            float_film: options.film == FilmAtomics::Float,
            aov: options.aov,
            workgroup_size,
            addressed_arrays: buffers.addressed_arrays,
            workgroup_tallies: options.atomics == Atomics::PerWorkgroup,
            scene_kinds: geometry.scene_kinds(),
            csg_leaves: geometry.csg_leaves,
        };
        let kernels = HostSpan::time(&mut setup_spans, "pipelines", || {
            Kernels::new(context, variant)
        })?;
        let sets = DescriptorSets::new(context, &kernels.layout, &buffers.bindings())?;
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
            context: context.clone(),
        })
    }

    /// Host-side work of [`Renderer::new`]: grid build, upload, pipeline creation.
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
        self.buffers.addressed_arrays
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

    /// Renders the frame.
    pub fn render(&self) -> Result<Frame> {
        let started = std::time::Instant::now();
        let pixel_count = self.frame.width * self.frame.height;
        let mut pending: VecDeque<(u32, u32)> = (0..pixel_count)
            .step_by(self.sizes.wave_size as usize)
            .map(|first| (first, self.sizes.wave_size.min(pixel_count - first)))
            .collect();
        let mut stats = FrameStats::new(self.frame.max_depth);
        let mut to_clear: Vec<(u32, u32)> = Vec::new();
        let mut first_batch = true;
        let mut batch_index = 0u32;
        let mut next_wave = 0u32;
        let stats_bytes = (gpu::MAX_WAVES_PER_SUBMIT * gpu::MAX_BOUNCES) as u64
            * std::mem::size_of::<BounceStats>() as u64;
        while !pending.is_empty() {
            let record_start = now_ns();
            let batch: Vec<(u32, u32, u32)> = (0..gpu::MAX_WAVES_PER_SUBMIT)
                .map_while(|_| pending.pop_front())
                .map(|(first, count)| {
                    next_wave += 1;
                    (next_wave - 1, first, count)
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
            // SAFETY: cmd is recording; the buffers are alive and sized for these ranges.
            unsafe {
                if first_batch {
                    device.cmd_fill_buffer(cmd, self.buffers.film.handle, 0, vk::WHOLE_SIZE, 0);
                    device.cmd_fill_buffer(cmd, self.buffers.aov.handle, 0, vk::WHOLE_SIZE, 0);
                }
                for &(first, count) in &to_clear {
                    device.cmd_fill_buffer(
                        cmd,
                        self.buffers.film.handle,
                        first as u64 * gpu::FILM_BYTES_PER_PIXEL,
                        count as u64 * gpu::FILM_BYTES_PER_PIXEL,
                        0,
                    );
                    if self.options.aov {
                        let bytes = std::mem::size_of::<AovPixel>() as u64;
                        device.cmd_fill_buffer(
                            cmd,
                            self.buffers.aov.handle,
                            first as u64 * bytes,
                            count as u64 * bytes,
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
                self.record_wave(&mut rec, slot as u32, first, count);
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
                    index: wave,
                    batch: batch_index,
                    first_pixel: first,
                    pixel_count: count,
                    retraced,
                    bounces: per_bounce[..kept_depth].to_vec(),
                });
                if retraced {
                    // Trace the wave again in halves, after clearing what it added to the film.
                    stats.retried_waves += 1;
                    to_clear.push((first, count));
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
            batch_index += 1;
        }
        let (rgba8, film) = self.resolve(&mut stats, batch_index)?;
        let aov = if self.options.aov {
            Some(HostSpan::time(
                &mut stats.host_spans,
                "aov readback",
                || self.read_aov(),
            )?)
        } else {
            None
        };
        stats.costs = aov
            .as_deref()
            .map(|pixels| CostTotals::of(pixels, &stats.bounces));
        stats.wall_seconds = started.elapsed().as_secs_f64();
        Ok(Frame {
            width: self.frame.width,
            height: self.frame.height,
            rgba8,
            film,
            aov,
            stats,
        })
    }

    fn record_wave(&self, rec: &mut Recording, slot: u32, first: u32, count: u32) {
        let initial = QueueCounters {
            ray_count: [count, 0],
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
            tile_stride: self.frame.width,
            ..Default::default()
        };
        rec.generate_camera_rays(push(0));
        for bounce in 0..=self.frame.max_depth {
            for stage in Stage::PER_BOUNCE {
                rec.bounce_stage(stage, push(bounce));
            }
        }
    }

    /// Resolves the film and reads back pixels and film (submission `batch` of the frame).
    fn resolve(&self, stats: &mut FrameStats, batch: u32) -> Result<(Vec<u8>, Vec<[f32; 3]>)> {
        let start = now_ns();
        let pixel_count = self.frame.width * self.frame.height;
        let pixel_bytes = pixel_count as u64 * 4;
        let film_bytes = pixel_count as u64 * gpu::FILM_BYTES_PER_PIXEL;
        let recorder = CommandRecorder::begin(&self.context, "resolve film")?;
        let mut timestamps = TimestampPool::new(&self.context, 1)?;
        if let Some(t) = timestamps.as_mut() {
            t.reset(recorder.cmd);
        }
        let mut spans: Vec<StageSpan> = Vec::new();
        let mut rec = self.recording(recorder.cmd, &mut timestamps, &mut spans);
        rec.resolve_film(
            PushConstants {
                pixel_count,
                ..Default::default()
            },
            self.context.info.max_compute_workgroup_count[0],
        );
        let pixels_readback = self.record_readback(
            recorder.cmd,
            &self.buffers.pixels,
            pixel_bytes,
            "pixels readback",
        )?;
        let film_readback = self.record_readback(
            recorder.cmd,
            &self.buffers.film,
            film_bytes,
            "film readback",
        )?;
        host_read_barrier(&self.context, recorder.cmd);
        recorder.submit_and_wait()?;
        let timed = read_spans(timestamps.as_ref())?;
        stats.add_spans(&spans, timed.as_ref(), batch, &[]);
        let rgba8 = pixels_readback.read()?[..pixel_bytes as usize].to_vec();
        let raw = &film_readback.read()?[..film_bytes as usize];
        let film = match self.options.film {
            FilmAtomics::Float => bytemuck::cast_slice::<u8, [f32; 3]>(raw).to_vec(),
            FilmAtomics::FixedPoint => bytemuck::cast_slice::<u8, [u32; 3]>(raw)
                .iter()
                .map(|p| p.map(|v| v as f32 / gpu::FILM_FIXED_SCALE as f32))
                .collect(),
        };
        stats
            .host_spans
            .push(HostSpan::since("resolve and readback", start));
        Ok((rgba8, film))
    }

    /// What the stage functions record into `cmd`.
    fn recording<'a>(
        &'a self,
        cmd: vk::CommandBuffer,
        timestamps: &'a mut Option<TimestampPool>,
        spans: &'a mut Vec<StageSpan>,
    ) -> Recording<'a> {
        Recording {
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
