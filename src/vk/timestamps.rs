//! Timestamp queries around dispatches, turned into nanoseconds per labelled span.

use std::sync::Arc;

use ash::vk;

use super::Context;
use crate::error::{Result, VkContext};

/// A query pool whose queries pair up into (begin, end) spans.
pub struct TimestampPool {
    pool: vk::QueryPool,
    capacity: u32,
    used: u32,
    period_ns: f64,
    valid_mask: u64,
    context: Arc<Context>,
}

impl TimestampPool {
    /// A pool for `spans` spans; `None` when the queue cannot write timestamps.
    pub fn new(context: &Arc<Context>, spans: u32) -> Result<Option<TimestampPool>> {
        let Some(period) = context.info.timestamp_period_ns else {
            return Ok(None);
        };
        let bits = context.info.timestamp_valid_bits;
        if bits == 0 {
            return Ok(None);
        }
        let capacity = spans * 2;
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(capacity);
        // SAFETY: valid create info on a live device.
        let pool =
            unsafe { context.device.create_query_pool(&info, None) }.call("vkCreateQueryPool")?;
        context.set_name(pool, "stage timestamps");
        Ok(Some(TimestampPool {
            pool,
            capacity,
            used: 0,
            period_ns: period as f64,
            valid_mask: if bits >= 64 {
                u64::MAX
            } else {
                (1u64 << bits) - 1
            },
            context: context.clone(),
        }))
    }

    /// Resets every query; recorded before the first span.
    pub fn reset(&mut self, cmd: vk::CommandBuffer) {
        // SAFETY: cmd is recording; the pool is alive.
        unsafe {
            self.context
                .device
                .cmd_reset_query_pool(cmd, self.pool, 0, self.capacity)
        };
        self.used = 0;
    }

    /// Writes the begin timestamp of a new span; returns its index, or `None` when full.
    ///
    /// Both ends are written at the compute-shader stage: a timestamp there waits for earlier
    /// commands' compute work, so a span begins where the previous dispatch ended rather than
    /// when the command reached the top of the pipe (which on a GPU can be before that).
    pub fn begin(&mut self, cmd: vk::CommandBuffer) -> Option<u32> {
        if self.used + 2 > self.capacity {
            return None;
        }
        let span = self.used / 2;
        // SAFETY: cmd is recording; the query was reset.
        unsafe {
            self.context.device.cmd_write_timestamp(
                cmd,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                self.pool,
                self.used,
            )
        };
        self.used += 2;
        Some(span)
    }

    /// Writes the end timestamp of `span`.
    pub fn end(&mut self, cmd: vk::CommandBuffer, span: Option<u32>) {
        if let Some(span) = span {
            // SAFETY: as in begin.
            unsafe {
                self.context.device.cmd_write_timestamp(
                    cmd,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    self.pool,
                    span * 2 + 1,
                )
            };
        }
    }

    /// Every span written since the last reset (after the submission completed), as begin and
    /// end nanoseconds since the first span's begin, which is returned apart in device ticks
    /// (ticks are absolute on the device's clock, so spans of several submissions can be
    /// placed on one timeline).
    pub fn read(&self) -> Result<Option<TimedSpans>> {
        if self.used == 0 {
            return Ok(None);
        }
        let mut raw = vec![0u64; self.used as usize];
        // SAFETY: the submission that wrote these queries has completed.
        unsafe {
            self.context.device.get_query_pool_results(
                self.pool,
                0,
                &mut raw,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .call("vkGetQueryPoolResults")?;
        let epoch = raw[0] & self.valid_mask;
        let since_epoch = |tick: u64| {
            ((tick & self.valid_mask).wrapping_sub(epoch) & self.valid_mask) as f64 * self.period_ns
        };
        Ok(Some(TimedSpans {
            epoch_ticks: epoch,
            period_ns: self.period_ns,
            valid_mask: self.valid_mask,
            spans: raw
                .chunks_exact(2)
                .map(|pair| (since_epoch(pair[0]), since_epoch(pair[1])))
                .collect(),
        }))
    }
}

/// [`TimestampPool::read`] of a pool that may not exist (a device without timestamps).
pub fn read_spans(pool: Option<&TimestampPool>) -> Result<Option<TimedSpans>> {
    pool.map(TimestampPool::read)
        .transpose()
        .map(Option::flatten)
}

/// Spans read back from a [`TimestampPool`].
#[derive(Clone, Debug, Default)]
pub struct TimedSpans {
    /// Device tick of the first span's begin.
    pub epoch_ticks: u64,
    pub period_ns: f64,
    pub valid_mask: u64,
    /// (begin, end) nanoseconds since `epoch_ticks`, per span.
    pub spans: Vec<(f64, f64)>,
}

impl TimedSpans {
    /// Nanoseconds from device tick `earlier` to this pool's epoch.
    pub fn ns_since(&self, earlier: u64) -> f64 {
        self.ns_between(earlier, self.epoch_ticks)
    }

    /// Nanoseconds from device tick `from` to device tick `to` (on the same clock).
    pub fn ns_between(&self, from: u64, to: u64) -> f64 {
        ((to & self.valid_mask).wrapping_sub(from & self.valid_mask) & self.valid_mask) as f64
            * self.period_ns
    }
}

impl Drop for TimestampPool {
    fn drop(&mut self) {
        // SAFETY: no submission using the pool is pending.
        unsafe { self.context.device.destroy_query_pool(self.pool, None) };
    }
}
