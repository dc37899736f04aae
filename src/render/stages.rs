//! The wavefront stages, one host function each, recorded into a frame's command buffer.
//! Every stage is one kernel (`glsl/<stage>.comp`), separated from the next by a compute barrier
//! and bracketed by timestamp queries.

use std::sync::{Arc, OnceLock};

use ash::vk;

use crate::error::Result;
use crate::gpu::{self, PushConstants};
use crate::vk::{
    compute_barrier, ComputePipeline, Context, DescriptorSets, KernelLayout, Specialization,
    TimedSpans, TimestampPool,
};

/// A wavefront stage; its name is its kernel's file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Stage {
    CameraRays,
    AdaptiveRays,
    PrepareBounce,
    ClosestHit,
    Shade,
    PrepareShadows,
    ShadowTest,
    AccumulateFilm,
    ResolveFilm,
    AnyHit,
}

impl Stage {
    pub const ALL: [Stage; 10] = [
        Stage::CameraRays,
        Stage::AdaptiveRays,
        Stage::PrepareBounce,
        Stage::ClosestHit,
        Stage::Shade,
        Stage::PrepareShadows,
        Stage::ShadowTest,
        Stage::AccumulateFilm,
        Stage::ResolveFilm,
        Stage::AnyHit,
    ];

    /// The stages a frame records: all but any_hit, which only batch queries run. A
    /// renderer's kernels are built for these ([`Stage::frame`]); any_hit's on a query's first
    /// use.
    pub const FRAME: &'static [Stage] = Stage::ALL.split_at(Stage::ALL.len() - 1).0;

    /// The stages a renderer's frames record: [`Stage::FRAME`], less adaptive_rays where the
    /// sampler is not adaptive, so that its kernel is not compiled for nothing.
    pub fn frame(adaptive: bool) -> Vec<Stage> {
        Stage::FRAME
            .iter()
            .copied()
            .filter(|&s| adaptive || s != Stage::AdaptiveRays)
            .collect()
    }

    /// The stages of every bounce, in the order a wave records them (after its camera rays).
    pub const PER_BOUNCE: [Stage; 5] = [
        Stage::PrepareBounce,
        Stage::ClosestHit,
        Stage::Shade,
        Stage::PrepareShadows,
        Stage::ShadowTest,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Stage::CameraRays => "camera_rays",
            Stage::AdaptiveRays => "adaptive_rays",
            Stage::PrepareBounce => "prepare_bounce",
            Stage::ClosestHit => "closest_hit",
            Stage::Shade => "shade",
            Stage::PrepareShadows => "prepare_shadows",
            Stage::ShadowTest => "shadow_test",
            Stage::AccumulateFilm => "accumulate_film",
            Stage::ResolveFilm => "resolve_film",
            Stage::AnyHit => "any_hit",
        }
    }

    /// Whether the stage belongs to no bounce: camera rays start a wave, and the film stages
    /// run over a tile once its waves are traced.
    pub fn outside_bounces(self) -> bool {
        matches!(
            self,
            Stage::CameraRays | Stage::AdaptiveRays | Stage::AccumulateFilm | Stage::ResolveFilm
        )
    }

    /// Whether the kernel adds to the film, and so comes in a float-atomics variant.
    fn touches_film(self) -> bool {
        self.has_variant("_float_film")
    }

    /// Whether the kernel comes in a variant that records AOVs.
    fn records_aov(self) -> bool {
        self.has_variant("_aov")
    }

    /// Whether build.rs compiles the stage's kernel with this SPIR-V name suffix
    /// (`gpu::KERNEL_BUILDS`, the one list of variants).
    fn has_variant(self, suffix: &str) -> bool {
        gpu::KERNEL_BUILDS
            .iter()
            .any(|(stage, s, _)| *stage == self.name() && *s == suffix)
    }

    /// The SPIR-V name of the stage's kernel variant (see `gpu::KERNEL_BUILDS`).
    /// Whether the stage's kernel holds a scene query (closest hit, occlusion or
    /// transmittance), the kernels with the most code.
    fn runs_queries(self) -> bool {
        matches!(self, Stage::ClosestHit | Stage::ShadowTest | Stage::AnyHit)
    }

    fn kernel_name(self, variant: KernelVariant) -> String {
        let mut name = self.name().to_string();
        if variant.float_film && self.touches_film() {
            name += "_float_film";
        }
        if variant.aov && self.records_aov() {
            name += "_aov";
        }
        name
    }
}

/// Dispatches (and timestamp spans) one wave records: its camera rays, then
/// [`Stage::PER_BOUNCE`] for each bounce 0 to `max_depth`.
pub fn dispatches_per_wave(max_depth: u32) -> u32 {
    1 + Stage::PER_BOUNCE.len() as u32 * (max_depth + 1)
}

/// Which build of the kernels a renderer runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KernelVariant {
    /// Film accumulated with float atomics instead of fixed point.
    pub float_film: bool,
    /// Costs and first-hit surfaces recorded per pixel.
    pub aov: bool,
    /// Invocations per workgroup of the ray kernels.
    pub workgroup_size: u32,
    /// `GEOMETRY_ARRAY_*` bits of the geometry arrays reached by device address.
    pub addressed_arrays: u32,
    /// `GEOMETRY_ARRAY_*` and `SCENE_ARRAY_*` bits of the arrays read through texel buffers.
    pub texel_arrays: u32,
    /// Statistics and queue slots counted per workgroup.
    pub workgroup_tallies: bool,
    /// The analytic kinds the scene holds (`SPEC_SCENE_KINDS` bits).
    pub scene_kinds: u32,
    /// The most blob leaves of one CSG in the scene (`SPEC_CSG_BLOB_LEAVES`).
    pub csg_blob_leaves: u32,
    /// The analytic kinds some object of which carries a transform (`SPEC_TRANSFORMED_KINDS`).
    pub transformed_kinds: u32,
    /// The acceleration structures of the two levels (`SPEC_ACCELS`).
    pub accels: u32,
}

/// One recorded dispatch and its timestamp span.
#[derive(Clone, Copy, Debug)]
pub struct StageSpan {
    pub stage: Stage,
    pub bounce: u32,
    /// The frame's wave index (see [`Recording::wave`]).
    pub wave: u32,
    /// The wave's statistics slot in its batch.
    pub slot: u32,
    pub pixel_count: u32,
    timestamp: Option<u32>,
}

/// Every pipeline of the wavefront and what recording a stage needs: one set a kernel variant
/// per context, kept in the context's cache ([`Context::cached`]) and shared by its renderers.
/// It holds the device, not the context, which drops its cache before its device.
pub struct Kernels {
    // Field order is drop order: the pipelines (in `Drop`) before their layout.
    /// By stage; each built once, when a renderer or a query first needs it
    /// ([`Kernels::prepare`]).
    pipelines: [OnceLock<vk::Pipeline>; Stage::ALL.len()],
    pub layout: KernelLayout,
    pub variant: KernelVariant,
    device: ash::Device,
}

impl Drop for Kernels {
    fn drop(&mut self) {
        // SAFETY: no submission using the pipelines is pending (their renderers are gone), and
        // the device outlives them (see the type).
        unsafe {
            for pipeline in self.pipelines.iter().filter_map(OnceLock::get) {
                self.device.destroy_pipeline(*pipeline, None);
            }
        }
    }
}

/// How many workgroups a dispatch runs.
pub(super) enum Groups {
    Direct(u32),
    /// Read from the counters buffer at this byte offset.
    Indirect(vk::Buffer, u64),
}

impl Kernels {
    /// The kernels of `variant` on `context` (those its cache holds, or new ones), with the
    /// pipelines of `stages` built.
    pub fn new(
        context: &Arc<Context>,
        variant: KernelVariant,
        stages: &[Stage],
    ) -> Result<Arc<Kernels>> {
        let kernels = context.cached(&format!("kernels {variant:?}"), || {
            Ok(Arc::new(Kernels {
                pipelines: Default::default(),
                layout: KernelLayout::new(context)?,
                variant,
                device: context.device.clone(),
            }))
        })?;
        kernels.prepare(context, stages)?;
        Ok(kernels)
    }

    /// Builds the pipelines of `stages` that are not built yet.
    pub fn prepare(&self, context: &Arc<Context>, stages: &[Stage]) -> Result<()> {
        let mut missing: Vec<Stage> = stages
            .iter()
            .copied()
            .filter(|&s| self.pipelines[s as usize].get().is_none())
            .collect();
        // The kernels that hold the scene's queries take the driver longest to compile: first,
        // so that the small ones fill the threads' ends instead of starting one last long one.
        missing.sort_by_key(|&s| !s.runs_queries());
        if missing.is_empty() {
            return Ok(());
        }
        let variant = self.variant;
        let specialization = Specialization {
            workgroup_size: variant.workgroup_size,
            addressed_arrays: variant.addressed_arrays,
            texel_arrays: variant.texel_arrays,
            workgroup_tallies: variant.workgroup_tallies,
            scene_kinds: variant.scene_kinds,
            csg_blob_leaves: variant.csg_blob_leaves,
            transformed_kinds: variant.transformed_kinds,
            accels: variant.accels,
        };
        // A CPU driver compiles each kernel in vkCreateComputePipelines on the calling thread,
        // for up to a second or more: the kernels are built on as many threads as there are
        // cores, each taking the next kernel not yet taken (pipeline creation needs no
        // external synchronization).
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let next = std::sync::atomic::AtomicUsize::new(0);
        let build = || {
            let mut built = Vec::new();
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&stage) = missing.get(i) else {
                    return built;
                };
                let name = stage.kernel_name(variant);
                built.push((
                    stage,
                    ComputePipeline::new(context, &self.layout, &name, specialization),
                ));
            }
        };
        let built: Vec<_> = std::thread::scope(|scope| {
            let workers: Vec<_> = (0..threads.min(missing.len()))
                .map(|_| scope.spawn(build))
                .collect();
            workers
                .into_iter()
                .flat_map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        });
        let mut result = Ok(());
        for (stage, pipeline) in built {
            match pipeline {
                // Another thread may have built the same stage meanwhile: the first one stays.
                Ok(p) => {
                    if let Err(p) = self.pipelines[stage as usize].set(p.into_raw()) {
                        // SAFETY: never handed out, so nothing uses it.
                        unsafe { self.device.destroy_pipeline(p, None) };
                    }
                }
                Err(e) => result = result.and(Err(e)),
            }
        }
        result
    }

    /// The pipeline of `stage`, which [`Kernels::prepare`] has built: a renderer's
    /// [`Stage::frame`] with its kernels, any_hit before a query records it.
    fn pipeline(&self, stage: Stage) -> vk::Pipeline {
        *self.pipelines[stage as usize]
            .get()
            .expect("a stage's pipeline is prepared before it is recorded")
    }

    #[allow(clippy::too_many_arguments)]
    fn dispatch(
        &self,
        context: &Context,
        cmd: vk::CommandBuffer,
        sets: &DescriptorSets,
        timestamps: &mut Option<TimestampPool>,
        spans: &mut Vec<StageSpan>,
        wave: u32,
        stage: Stage,
        push: PushConstants,
        groups: Groups,
    ) {
        let timestamp = self.record_dispatch(
            context,
            cmd,
            sets,
            self.pipeline(stage),
            &format!("{} wave {wave} bounce {}", stage.name(), push.bounce),
            push,
            groups,
            timestamps,
        );
        spans.push(StageSpan {
            stage,
            bounce: push.bounce,
            wave,
            slot: push.wave_slot,
            pixel_count: push.pixel_count,
            timestamp,
        });
    }

    /// Records one labelled dispatch of `pipeline` (a kernel over this layout) bracketed by
    /// timestamps and followed by a compute barrier; returns its timestamp span's index.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn record_dispatch(
        &self,
        context: &Context,
        cmd: vk::CommandBuffer,
        sets: &DescriptorSets,
        pipeline: vk::Pipeline,
        label: &str,
        push: PushConstants,
        groups: Groups,
        timestamps: &mut Option<TimestampPool>,
    ) -> Option<u32> {
        let device = &context.device;
        context.begin_label(cmd, label);
        let timestamp = timestamps.as_mut().and_then(|t| t.begin(cmd));
        // SAFETY: cmd is recording; pipeline, layout and sets are alive and compatible.
        unsafe {
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
            device.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.layout.pipeline_layout,
                0,
                &[sets.sets[(push.bounce & 1) as usize]],
                &[],
            );
            device.cmd_push_constants(
                cmd,
                self.layout.pipeline_layout,
                vk::ShaderStageFlags::COMPUTE,
                0,
                bytemuck::bytes_of(&push),
            );
            match groups {
                Groups::Direct(x) => device.cmd_dispatch(cmd, x, 1, 1),
                Groups::Indirect(buffer, offset) => {
                    device.cmd_dispatch_indirect(cmd, buffer, offset)
                }
            }
        }
        if let Some(t) = timestamps.as_mut() {
            t.end(cmd, timestamp);
        }
        context.end_label(cmd);
        compute_barrier(context, cmd);
        timestamp
    }
}

/// What the stage functions record into.
pub struct Recording<'a> {
    pub context: &'a Context,
    pub cmd: vk::CommandBuffer,
    pub kernels: &'a Kernels,
    pub sets: &'a DescriptorSets,
    pub counters: vk::Buffer,
    pub timestamps: &'a mut Option<TimestampPool>,
    pub spans: &'a mut Vec<StageSpan>,
    /// Index of the wave being recorded, counted over the frame (retraced halves get new ones).
    pub wave: u32,
}

pub(super) const RAY_DISPATCH_OFFSET: u64 =
    std::mem::offset_of!(gpu::QueueCounters, ray_dispatch) as u64;
const SHADOW_DISPATCH_OFFSET: u64 =
    std::mem::offset_of!(gpu::QueueCounters, shadow_dispatch) as u64;

impl Recording<'_> {
    fn run(&mut self, stage: Stage, push: PushConstants, groups: Groups) {
        self.kernels.dispatch(
            self.context,
            self.cmd,
            self.sets,
            self.timestamps,
            self.spans,
            self.wave,
            stage,
            push,
            groups,
        );
    }

    fn groups_for(&self, n: u32) -> u32 {
        n.div_ceil(self.kernels.variant.workgroup_size)
    }

    /// One camera ray per pixel of the wave into the bounce-0 queue.
    pub fn generate_camera_rays(&mut self, push: PushConstants) {
        let groups = Groups::Direct(self.groups_for(push.pixel_count));
        self.run(Stage::CameraRays, push, groups);
    }

    /// The camera rays one level of adaptive sampling adds, for each pixel of the wave.
    pub fn generate_adaptive_rays(&mut self, push: PushConstants) {
        let groups = Groups::Direct(self.groups_for(push.pixel_count));
        self.run(Stage::AdaptiveRays, push, groups);
    }

    /// Indirect arguments for the bounce's ray kernels; empties the queues the bounce fills.
    pub fn prepare_bounce(&mut self, push: PushConstants) {
        self.run(Stage::PrepareBounce, push, Groups::Direct(1));
    }

    /// Closest hit of every queued ray.
    pub fn intersect_closest(&mut self, push: PushConstants) {
        let groups = Groups::Indirect(self.counters, RAY_DISPATCH_OFFSET);
        self.run(Stage::ClosestHit, push, groups);
    }

    /// Whether each queued ray hits anything before its tmax (batch queries).
    pub fn intersect_any(&mut self, push: PushConstants) {
        let groups = Groups::Indirect(self.counters, RAY_DISPATCH_OFFSET);
        self.run(Stage::AnyHit, push, groups);
    }

    /// Phong shading, misses, shadow rays and secondary rays.
    pub fn shade(&mut self, push: PushConstants) {
        let groups = Groups::Indirect(self.counters, RAY_DISPATCH_OFFSET);
        self.run(Stage::Shade, push, groups);
    }

    /// Indirect arguments for the shadow test.
    pub fn prepare_shadows(&mut self, push: PushConstants) {
        self.run(Stage::PrepareShadows, push, Groups::Direct(1));
    }

    /// Visibility of every queued shadow ray; adds the unoccluded ones to the film.
    pub fn trace_shadow_rays(&mut self, push: PushConstants) {
        let groups = Groups::Indirect(self.counters, SHADOW_DISPATCH_OFFSET);
        self.run(Stage::ShadowTest, push, groups);
    }

    /// Records one of [`Stage::PER_BOUNCE`].
    pub fn bounce_stage(&mut self, stage: Stage, push: PushConstants) {
        match stage {
            Stage::PrepareBounce => self.prepare_bounce(push),
            Stage::ClosestHit => self.intersect_closest(push),
            Stage::Shade => self.shade(push),
            Stage::PrepareShadows => self.prepare_shadows(push),
            Stage::ShadowTest => self.trace_shadow_rays(push),
            Stage::CameraRays
            | Stage::AdaptiveRays
            | Stage::AccumulateFilm
            | Stage::ResolveFilm
            | Stage::AnyHit => {
                unreachable!("{} is not a stage of a bounce", stage.name())
            }
        }
    }

    /// The pass's samples into the tile's accumulation, over the tile.
    pub fn accumulate_film(&mut self, push: PushConstants, max_groups: u32) {
        let groups = self.groups_for(push.pixel_count).clamp(1, max_groups);
        self.run(Stage::AccumulateFilm, push, Groups::Direct(groups));
    }

    /// The tile's accumulation to 8-bit pixels, over the tile.
    pub fn resolve_film(&mut self, push: PushConstants, max_groups: u32) {
        let groups = self.groups_for(push.pixel_count).clamp(1, max_groups);
        self.run(Stage::ResolveFilm, push, Groups::Direct(groups));
    }
}

impl StageSpan {
    /// The span's (begin, end) in nanoseconds since its pool's epoch.
    pub fn times(&self, timed: Option<&TimedSpans>) -> Option<(f64, f64)> {
        let (t, timed) = (self.timestamp?, timed?);
        timed.spans.get(t as usize).map(|&(b, e)| (b, e.max(b)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every stage finds its kernel in every build a renderer can ask for: float film or not,
    /// AOVs or not (a variant missing from `gpu::KERNEL_BUILDS` fails here, not at run time).
    #[test]
    fn every_variant_of_every_stage_is_compiled() {
        for float_film in [false, true] {
            for aov in [false, true] {
                let variant = KernelVariant {
                    float_film,
                    aov,
                    workgroup_size: gpu::WORKGROUP_SIZE,
                    addressed_arrays: 0,
                    texel_arrays: 0,
                    workgroup_tallies: false,
                    scene_kinds: 0,
                    csg_blob_leaves: 1,
                    transformed_kinds: 0,
                    accels: 0,
                };
                for stage in Stage::ALL {
                    let name = stage.kernel_name(variant);
                    assert!(gpu::kernels::spirv(&name).is_some(), "no kernel {name}");
                }
            }
        }
        assert_eq!(Stage::PER_BOUNCE.len() as u32 + 1, dispatches_per_wave(0));
        let frame_and_queries: Vec<Stage> = Stage::FRAME
            .iter()
            .copied()
            .chain([Stage::AnyHit])
            .collect();
        assert_eq!(frame_and_queries, Stage::ALL);
        assert_eq!(Stage::frame(true), Stage::FRAME);
        assert!(!Stage::frame(false).contains(&Stage::AdaptiveRays));
        assert_eq!(Stage::frame(false).len() + 1, Stage::FRAME.len());
        for (i, stage) in Stage::ALL.into_iter().enumerate() {
            assert_eq!(stage as usize, i, "{stage:?} indexes the pipelines");
        }
        assert!(Stage::Shade.touches_film() && Stage::Shade.records_aov());
        assert!(!Stage::CameraRays.touches_film() && !Stage::AnyHit.records_aov());
        assert!(Stage::AccumulateFilm.touches_film() && Stage::AccumulateFilm.records_aov());
    }
}
