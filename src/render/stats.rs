//! What a frame did: rays per bounce (from the kernels' counters) and GPU time per stage (from
//! timestamp queries), and the one-line summary printed after a render.

use std::collections::BTreeMap;

use super::stages::{Stage, StageSpan};
use crate::gpu::BounceStats;

/// Counts and timings of one rendered frame.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    /// `bounces[d]`: the rays of bounce `d`, summed over all waves that were kept.
    pub bounces: Vec<BounceStats>,
    /// GPU nanoseconds per stage, over every dispatch (retried waves included); empty when the
    /// device has no timestamps.
    pub stage_ns: BTreeMap<Stage, f64>,
    /// GPU nanoseconds per bounce (all its stages), same length as `bounces`.
    pub bounce_ns: Vec<f64>,
    /// Dispatches recorded.
    pub dispatches: u32,
    /// Waves kept.
    pub waves: u32,
    /// Waves traced again (in halves) because a queue overflowed.
    pub retried_waves: u32,
    /// Host wall-clock seconds of the whole render.
    pub wall_seconds: f64,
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

    pub(crate) fn add_spans(&mut self, spans: &[StageSpan], times: &[f64]) {
        self.dispatches += spans.len() as u32;
        for span in spans {
            if let Some(ns) = span.nanoseconds(times) {
                *self.stage_ns.entry(span.stage).or_default() += ns;
                if span.stage != Stage::CameraRays && span.stage != Stage::ResolveFilm {
                    if let Some(b) = self.bounce_ns.get_mut(span.bounce as usize) {
                        *b += ns;
                    }
                }
            }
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
