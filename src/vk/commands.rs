//! One-shot command buffers and the barrier every wavefront stage is separated by.

use std::sync::Arc;

use ash::vk;

use super::Context;
use crate::error::{Result, VkContext};

/// A command pool with one primary command buffer, recorded once and submitted once.
pub struct CommandRecorder {
    pub cmd: vk::CommandBuffer,
    pool: vk::CommandPool,
    context: Arc<Context>,
}

impl CommandRecorder {
    /// Creates the pool and buffer and begins recording.
    pub fn begin(context: &Arc<Context>, name: &str) -> Result<CommandRecorder> {
        let device = &context.device;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(context.queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: valid create info on a live device.
        let pool =
            unsafe { device.create_command_pool(&pool_info, None) }.call("vkCreateCommandPool")?;
        // Owned from here: dropping the recorder destroys the pool (and the buffer in it).
        let mut recorder = CommandRecorder {
            cmd: vk::CommandBuffer::null(),
            pool,
            context: context.clone(),
        };
        let alloc_info = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool is alive.
        let cmd = unsafe { device.allocate_command_buffers(&alloc_info) }
            .call("vkAllocateCommandBuffers")?[0];
        recorder.cmd = cmd;
        context.set_name(pool, name);
        context.set_name(cmd, name);
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: freshly allocated command buffer.
        unsafe { device.begin_command_buffer(cmd, &begin) }.call("vkBeginCommandBuffer")?;
        Ok(recorder)
    }

    /// Ends recording, submits and waits for completion.
    pub fn submit_and_wait(&self) -> Result<()> {
        let device = &self.context.device;
        // SAFETY: the buffer is recording; the fence is waited before this returns.
        unsafe {
            device
                .end_command_buffer(self.cmd)
                .call("vkEndCommandBuffer")?;
            let fence = device
                .create_fence(&vk::FenceCreateInfo::default(), None)
                .call("vkCreateFence")?;
            self.context.set_name(fence, "submission fence");
            let cmds = [self.cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            let result = device
                .queue_submit(self.context.queue, &submit, fence)
                .call("vkQueueSubmit")
                .and_then(|_| {
                    device
                        .wait_for_fences(&[fence], true, u64::MAX)
                        .call("vkWaitForFences")
                });
            device.destroy_fence(fence, None);
            result
        }
    }
}

impl Drop for CommandRecorder {
    fn drop(&mut self) {
        // SAFETY: submissions are waited in submit_and_wait; an unsubmitted buffer is unused.
        unsafe { self.context.device.destroy_command_pool(self.pool, None) };
    }
}

/// Makes every earlier compute or transfer write visible to later compute shaders, indirect
/// argument reads and transfers: the one dependency between consecutive wavefront stages.
pub fn compute_barrier(context: &Context, cmd: vk::CommandBuffer) {
    let barrier = [vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(
            vk::AccessFlags::SHADER_READ
                | vk::AccessFlags::SHADER_WRITE
                | vk::AccessFlags::INDIRECT_COMMAND_READ
                | vk::AccessFlags::TRANSFER_READ
                | vk::AccessFlags::TRANSFER_WRITE
                | vk::AccessFlags::UNIFORM_READ,
        )];
    // SAFETY: cmd is recording.
    unsafe {
        context.device.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::COMPUTE_SHADER
                | vk::PipelineStageFlags::DRAW_INDIRECT
                | vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &barrier,
            &[],
            &[],
        )
    };
}

/// Makes transfer writes (readback copies) visible to the host once the submission is waited.
pub fn host_read_barrier(context: &Context, cmd: vk::CommandBuffer) {
    let barrier = [vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::HOST_READ)];
    // SAFETY: cmd is recording.
    unsafe {
        context.device.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::HOST,
            vk::DependencyFlags::empty(),
            &barrier,
            &[],
            &[],
        )
    };
}
