//! What a renderer answers besides frames: batch ray queries through the intersection kernels,
//! the camera rays the GPU makes, and the AOV buffer.

use ash::vk;

use super::{Renderer, Stage};
use crate::error::Result;
use crate::gpu::{AovPixel, HitItem, PushConstants, QueueCounters, RayItem};
use crate::vk::{
    compute_barrier, host_read_barrier, read_spans, Buffer, BufferDesc, CommandRecorder,
    TimestampPool,
};

impl Renderer {
    /// The camera rays of every pixel, row-major, exactly as the camera_rays kernel makes them
    /// (for CPU references that must follow the GPU's rays bit for bit).
    pub fn camera_rays(&self) -> Result<Vec<RayItem>> {
        let pixel_count = self.frame.width * self.frame.height;
        let mut out = Vec::with_capacity(pixel_count as usize);
        for first in (0..pixel_count).step_by(self.sizes.wave_size as usize) {
            let count = self.sizes.wave_size.min(pixel_count - first);
            let bytes = count as u64 * std::mem::size_of::<RayItem>() as u64;
            let recorder = CommandRecorder::begin(&self.context, "camera rays")?;
            let (mut timestamps, mut spans) = (None, Vec::new());
            self.recording(recorder.cmd, &mut timestamps, &mut spans)
                .generate_camera_rays(PushConstants {
                    first_pixel: first,
                    pixel_count: count,
                    ..Default::default()
                });
            // The bounce-0 queue is ray queue A; it holds at least a wave.
            let readback = self.record_readback(
                recorder.cmd,
                &self.buffers.rays_a,
                bytes,
                "camera rays readback",
            )?;
            host_read_barrier(&self.context, recorder.cmd);
            recorder.submit_and_wait()?;
            out.extend_from_slice(bytemuck::cast_slice::<u8, RayItem>(
                &readback.read()?[..bytes as usize],
            ));
        }
        Ok(out)
    }

    /// Reads back the AOV buffer (all pixels).
    pub(super) fn read_aov(&self) -> Result<Vec<AovPixel>> {
        let bytes =
            (self.frame.width * self.frame.height) as u64 * std::mem::size_of::<AovPixel>() as u64;
        let recorder = CommandRecorder::begin(&self.context, "read aov")?;
        let readback =
            self.record_readback(recorder.cmd, &self.buffers.aov, bytes, "aov readback")?;
        host_read_barrier(&self.context, recorder.cmd);
        recorder.submit_and_wait()?;
        Ok(bytemuck::cast_slice::<u8, AovPixel>(&readback.read()?[..bytes as usize]).to_vec())
    }

    /// Closest hits of arbitrary rays (through the closest_hit kernel), in input order; with
    /// `any_hit`, only whether each ray hits anything before its tmax (`t = 1` or `t = -1`,
    /// through the any_hit kernel).
    pub fn intersect(&self, rays: &[RayItem], any_hit: bool) -> Result<Vec<HitItem>> {
        Ok(self.intersect_timed(rays, any_hit)?.0)
    }

    /// [`Renderer::intersect`], with the GPU seconds of the intersection kernel's dispatches
    /// (from timestamp queries; `None` on a device without them).
    pub fn intersect_timed(
        &self,
        rays: &[RayItem],
        any_hit: bool,
    ) -> Result<(Vec<HitItem>, Option<f64>)> {
        let mut out = Vec::with_capacity(rays.len());
        let mut kernel_ns: Option<f64> = None;
        for chunk in rays.chunks(self.sizes.ray_capacity as usize) {
            let bytes = bytemuck::cast_slice::<RayItem, u8>(chunk);
            let mut staging = Buffer::new(
                &self.context,
                BufferDesc::staging(bytes.len() as u64),
                "query rays staging",
            )?;
            staging.write(bytes)?;
            let recorder = CommandRecorder::begin(&self.context, "intersect rays")?;
            let cmd = recorder.cmd;
            let initial = QueueCounters {
                ray_count: [chunk.len() as u32, 0],
                ..Default::default()
            };
            // SAFETY: recording; the ray queue holds ray_capacity rays, at least the chunk.
            unsafe {
                let device = &self.context.device;
                device.cmd_copy_buffer(
                    cmd,
                    staging.handle,
                    self.buffers.rays_a.handle,
                    &[vk::BufferCopy::default().size(bytes.len() as u64)],
                );
                device.cmd_update_buffer(
                    cmd,
                    self.buffers.counters.handle,
                    0,
                    bytemuck::bytes_of(&initial),
                );
                device.cmd_fill_buffer(cmd, self.buffers.stats.handle, 0, vk::WHOLE_SIZE, 0);
            }
            compute_barrier(&self.context, cmd);
            let mut timestamps = TimestampPool::new(&self.context, 2)?;
            if let Some(t) = timestamps.as_mut() {
                t.reset(cmd);
            }
            let mut spans = Vec::new();
            let mut rec = self.recording(cmd, &mut timestamps, &mut spans);
            rec.prepare_bounce(PushConstants::default());
            if any_hit {
                rec.intersect_any(PushConstants::default());
            } else {
                rec.intersect_closest(PushConstants::default());
            }
            let hit_bytes = (chunk.len() * std::mem::size_of::<HitItem>()) as u64;
            let readback =
                self.record_readback(cmd, &self.buffers.hits, hit_bytes, "query hits readback")?;
            host_read_barrier(&self.context, cmd);
            recorder.submit_and_wait()?;
            if let Some(timed) = read_spans(timestamps.as_ref())? {
                let kernel: f64 = spans
                    .iter()
                    .filter(|s| matches!(s.stage, Stage::ClosestHit | Stage::AnyHit))
                    .filter_map(|s| s.times(Some(&timed)))
                    .map(|(b, e)| e - b)
                    .sum();
                *kernel_ns.get_or_insert(0.0) += kernel;
            }
            out.extend_from_slice(bytemuck::cast_slice::<u8, HitItem>(
                &readback.read()?[..hit_bytes as usize],
            ));
        }
        Ok((out, kernel_ns.map(|ns| ns * 1e-9)))
    }
}
