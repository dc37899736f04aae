//! What a frame did: rays per bounce (from the kernels' counters), GPU time per stage (from
//! timestamp queries), a record of every dispatch and wave for profiles and timelines, and the
//! one-line summary printed after a render.

use std::collections::BTreeMap;

use super::stages::{Stage, StageSpan};
use crate::clock::HostSpan;
use crate::gpu::{self, BounceStats};
use crate::vk::TimedSpans;

/// One dispatched kernel.
#[derive(Clone, Debug, PartialEq)]
pub struct DispatchRecord {
    /// The renderer that ran it, by its place among those sharing the frame
    /// ([`crate::render::render_shared`]); 0 for a frame rendered on one device.
    pub device: u32,
    pub stage: Stage,
    /// The frame's wave index ([`WaveRecord::index`]); 0 for the resolve.
    pub wave: u32,
    pub bounce: u32,
    /// Index of the submission (command buffer) that ran it.
    pub batch: u32,
    /// GPU begin in nanoseconds since the frame's first timestamp; `None` when the device has
    /// no timestamps.
    pub gpu_start_ns: Option<f64>,
    /// GPU nanoseconds from begin to end; `None` without timestamps.
    pub gpu_ns: Option<f64>,
    /// Items the kernel read from its input queue (see [`stage_items`]).
    pub items_in: u64,
    /// Items it wrote to its output queues.
    pub items_out: u64,
}

/// One traced wave of pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct WaveRecord {
    /// The renderer that traced it (see [`DispatchRecord::device`]).
    pub device: u32,
    /// Order in which its renderer traced it in the frame, retraced halves included.
    pub index: u32,
    pub batch: u32,
    pub first_pixel: u32,
    pub pixel_count: u32,
    /// Whether a queue overflowed, so that the wave's result was discarded and its pixels
    /// traced again as two new waves.
    pub retraced: bool,
    /// Counts per bounce, 0 to max_depth.
    pub bounces: Vec<BounceStats>,
}

/// What a stage's dispatch reads and writes, from its wave's counters: `(in, out)`.
///
/// camera_rays: pixels → camera rays; prepare_bounce: queued rays → the same rays (clamped to
/// the queue); closest_hit, any_hit: rays → hit records; shade: rays → next-bounce rays +
/// shadow rays; prepare_shadows: shadow rays → the same; shadow_test: shadow rays → those that
/// reached their light; accumulate_film, resolve_film: the tile's pixels → pixels;
/// adaptive_rays: pixels → the camera rays of their new samples.
pub fn stage_items(
    stage: Stage,
    bounce: u32,
    pixel_count: u32,
    wave: &[BounceStats],
) -> (u64, u64) {
    let at = |b: u32| wave.get(b as usize).copied().unwrap_or_default();
    let here = at(bounce);
    let (rays, shadow) = (here.rays as u64, here.shadow_rays as u64);
    match stage {
        Stage::CameraRays | Stage::AccumulateFilm | Stage::ResolveFilm => {
            (pixel_count as u64, pixel_count as u64)
        }
        Stage::AdaptiveRays => (pixel_count as u64, rays),
        Stage::PrepareBounce | Stage::ClosestHit | Stage::AnyHit => (rays, rays),
        Stage::Shade => (rays, at(bounce + 1).rays as u64 + shadow),
        Stage::PrepareShadows => (shadow, shadow),
        Stage::ShadowTest => (shadow, here.shadow_unoccluded as u64),
    }
}

/// Traversal work of a frame, summed over its pixels' AOVs (only with the AOV kernels).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CostTotals {
    /// Grid cells visited by all rays and shadow rays.
    pub cells: u64,
    /// Primitive intersection tests.
    pub tests: u64,
    /// Leaf crossings taken by CSG sweeps.
    pub intervals: u64,
    pub rays: u64,
    pub shadow_rays: u64,
    /// `tests` by `OBJECT_*` code (mesh triangles under `OBJECT_MESH`).
    pub kind_tests: [u64; crate::gpu::OBJECT_KIND_COUNT as usize],
}

impl CostTotals {
    /// The totals of a frame's AOV pixels, with the tests by kind from its kept waves'
    /// statistics.
    pub fn of(pixels: &[crate::gpu::AovPixel], bounces: &[BounceStats]) -> CostTotals {
        let mut totals = pixels
            .iter()
            .fold(CostTotals::default(), |t, p| CostTotals {
                cells: t.cells + p.cells as u64,
                tests: t.tests + p.tests as u64,
                intervals: t.intervals + p.intervals as u64,
                rays: t.rays + p.rays as u64,
                shadow_rays: t.shadow_rays + p.shadow_rays as u64,
                kind_tests: t.kind_tests,
            });
        for b in bounces {
            for (total, n) in totals.kind_tests.iter_mut().zip(b.kind_tests) {
                *total += n as u64;
            }
        }
        totals
    }
}

/// Counts and timings of one rendered frame.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    /// `bounces[d]`: the rays of bounce `d`, summed over all waves that were kept.
    pub bounces: Vec<BounceStats>,
    /// GPU nanoseconds per stage, over every dispatch (retried waves included); empty when the
    /// device has no timestamps.
    pub stage_ns: BTreeMap<Stage, f64>,
    /// GPU nanoseconds per bounce (all its stages, retraced waves included), same length as
    /// `bounces`.
    pub bounce_ns: Vec<f64>,
    /// Waves kept.
    pub waves: u32,
    /// Waves traced again (in halves) because a queue overflowed.
    pub retried_waves: u32,
    /// Host wall-clock seconds of the whole render.
    pub wall_seconds: f64,
    /// Every dispatch, in recording order.
    pub dispatch_log: Vec<DispatchRecord>,
    /// Every wave traced, in order.
    pub wave_log: Vec<WaveRecord>,
    /// Host-side work of the render (recording, submission and wait, readback).
    pub host_spans: Vec<HostSpan>,
    /// Host time ([`crate::clock::now_ns`]) of the frame's first timestamp (`gpu_start_ns`
    /// 0): from the device clock read against the host's ([`FrameStats::gpu_clock_calibrated`]),
    /// or else the time of the first submission.
    pub gpu_anchor_ns: Option<f64>,
    /// Whether `gpu_anchor_ns` comes from a calibrated device-clock reading.
    pub gpu_clock_calibrated: bool,
    /// Cells, tests and CSG intervals of the whole frame, when it ran the AOV kernels.
    pub costs: Option<CostTotals>,
    /// Device tick of the frame's first timestamp.
    gpu_epoch: Option<u64>,
}

impl FrameStats {
    pub(crate) fn new(max_depth: u32) -> FrameStats {
        FrameStats {
            bounces: vec![BounceStats::default(); max_depth as usize + 1],
            bounce_ns: vec![0.0; max_depth as usize + 1],
            ..Default::default()
        }
    }

    pub(crate) fn add_wave(&mut self, per_bounce: &[BounceStats]) {
        for (total, wave) in self.bounces.iter_mut().zip(per_bounce) {
            total.accumulate(wave);
        }
    }

    /// Adds a submission's dispatches; `wave_stats` is its statistics buffer (a slot per wave).
    pub(crate) fn add_spans(
        &mut self,
        spans: &[StageSpan],
        timed: Option<&TimedSpans>,
        batch: u32,
        wave_stats: &[BounceStats],
    ) {
        let offset = match (timed, self.gpu_epoch) {
            (Some(t), None) => {
                self.gpu_epoch = Some(t.epoch_ticks);
                0.0
            }
            (Some(t), Some(epoch)) => t.ns_since(epoch),
            (None, _) => 0.0,
        };
        let per_wave = gpu::MAX_BOUNCES as usize;
        for span in spans {
            let times = span.times(timed);
            if let Some((begin, end)) = times {
                let ns = end - begin;
                *self.stage_ns.entry(span.stage).or_default() += ns;
                if !span.stage.outside_bounces() {
                    if let Some(b) = self.bounce_ns.get_mut(span.bounce as usize) {
                        *b += ns;
                    }
                }
            }
            let wave = wave_stats
                .get(span.slot as usize * per_wave..)
                .map(|s| &s[..per_wave.min(s.len())])
                .unwrap_or(&[]);
            let (items_in, items_out) =
                stage_items(span.stage, span.bounce, span.pixel_count, wave);
            self.dispatch_log.push(DispatchRecord {
                device: 0,
                stage: span.stage,
                wave: span.wave,
                bounce: span.bounce,
                batch,
                gpu_start_ns: times.map(|(b, _)| offset + b),
                gpu_ns: times.map(|(b, e)| e - b),
                items_in,
                items_out,
            });
        }
    }

    /// The statistics of a frame shared by several renderers, from each one's (in their order):
    /// counts and times summed, logs concatenated with each record's device set, and GPU start
    /// times moved onto the first renderer's timeline by the difference of their anchors.
    pub(crate) fn merge(devices: Vec<FrameStats>) -> FrameStats {
        let mut devices = devices.into_iter();
        let mut total = devices.next().unwrap_or_default();
        for (d, stats) in (1..).zip(devices) {
            for (t, b) in total.bounces.iter_mut().zip(&stats.bounces) {
                t.accumulate(b);
            }
            for (stage, ns) in stats.stage_ns {
                *total.stage_ns.entry(stage).or_default() += ns;
            }
            for (t, ns) in total.bounce_ns.iter_mut().zip(&stats.bounce_ns) {
                *t += ns;
            }
            total.waves += stats.waves;
            total.retried_waves += stats.retried_waves;
            let shift = match (total.gpu_anchor_ns, stats.gpu_anchor_ns) {
                (Some(base), Some(anchor)) => anchor - base,
                _ => 0.0,
            };
            total.gpu_clock_calibrated &= stats.gpu_clock_calibrated;
            total
                .dispatch_log
                .extend(stats.dispatch_log.into_iter().map(|r| DispatchRecord {
                    device: d,
                    gpu_start_ns: r.gpu_start_ns.map(|ns| ns + shift),
                    ..r
                }));
            total.wave_log.extend(
                stats
                    .wave_log
                    .into_iter()
                    .map(|w| WaveRecord { device: d, ..w }),
            );
            total.host_spans.extend(
                stats
                    .host_spans
                    .into_iter()
                    .map(|h| HostSpan { device: d, ..h }),
            );
        }
        total
            .host_spans
            .sort_by(|a, b| a.start_ns.total_cmp(&b.start_ns));
        total
    }

    /// Places the GPU timeline on the host clock from a reading of the device's clock
    /// (`device_ticks` at host time `host_ns`), once the frame's first timestamp is known.
    pub(crate) fn calibrate(&mut self, timed: &TimedSpans, device_ticks: u64, host_ns: f64) {
        if let Some(epoch) = self.gpu_epoch {
            self.gpu_anchor_ns = Some(host_ns - timed.ns_between(epoch, device_ticks));
            self.gpu_clock_calibrated = true;
        }
    }

    /// Rays traced, camera and secondary.
    pub fn rays(&self) -> u64 {
        self.bounces.iter().map(|b| b.rays as u64).sum()
    }

    /// Shadow rays traced.
    pub fn shadow_rays(&self) -> u64 {
        self.bounces.iter().map(|b| b.shadow_rays as u64).sum()
    }

    /// Rays and shadow rays lost to full queues (0 unless a single pixel overflowed a queue).
    pub fn dropped(&self) -> u64 {
        self.bounces
            .iter()
            .map(|b| b.dropped as u64 + b.shadow_dropped as u64)
            .sum()
    }

    /// Total GPU time of all stages, when timestamps exist.
    pub fn gpu_seconds(&self) -> Option<f64> {
        (!self.stage_ns.is_empty()).then(|| self.stage_ns.values().sum::<f64>() * 1e-9)
    }

    /// Million rays (all kinds) per second of GPU time, or of wall time without timestamps.
    pub fn mrays_per_second(&self) -> f64 {
        let seconds = self.gpu_seconds().unwrap_or(self.wall_seconds).max(1e-12);
        (self.rays() + self.shadow_rays()) as f64 / seconds * 1e-6
    }

    /// The summary line: resolution, rays per bounce, GPU time per stage, Mrays/s.
    pub fn summary(&self, device: &str, width: u32, height: u32) -> String {
        let last = self.bounces.iter().rposition(|b| b.rays > 0).unwrap_or(0);
        let per_bounce = self.bounces[..=last]
            .iter()
            .map(|b| b.rays.to_string())
            .collect::<Vec<_>>()
            .join("/");
        let stages = if self.stage_ns.is_empty() {
            "no timestamps".to_string()
        } else {
            self.stage_ns
                .iter()
                .map(|(s, ns)| format!("{} {:.2}", s.name(), ns * 1e-6))
                .collect::<Vec<_>>()
                .join(", ")
                + " ms"
        };
        let mut line = format!(
            "{device} | {width}x{height} | rays per bounce {per_bounce} + {} shadow | GPU {stages} | {:.2} Mrays/s",
            self.shadow_rays(),
            self.mrays_per_second()
        );
        if self.retried_waves > 0 {
            line += &format!(
                " | {} waves retraced after queue overflow",
                self.retried_waves
            );
        }
        if self.dropped() > 0 {
            line += &format!(" | {} rays DROPPED (queue overflow)", self.dropped());
        }
        line
    }
}
