//! Buffers: a handle and its gpu-allocator allocation, freed together on drop.
//!
//! Scene data and queues live in GPU-only memory; the host reaches it through `upload` (a
//! staging buffer and a copy) and through readback buffers, so the same code is right on devices
//! with separate device-local memory and on lavapipe's single memory type.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::commands::CommandRecorder;
use super::Context;
use crate::error::{Error, Result, VkContext};

/// What a buffer is for and where it lives.
#[derive(Clone, Copy, Debug)]
pub struct BufferDesc {
    pub size: u64,
    pub usage: vk::BufferUsageFlags,
    pub location: MemoryLocation,
}

impl BufferDesc {
    /// Device-local storage the host never maps.
    pub fn gpu_only(size: u64, usage: vk::BufferUsageFlags) -> Self {
        Self {
            size,
            usage,
            location: MemoryLocation::GpuOnly,
        }
    }

    /// Host-visible memory the host writes and the device copies from.
    pub fn staging(size: u64) -> Self {
        Self {
            size,
            usage: vk::BufferUsageFlags::TRANSFER_SRC,
            location: MemoryLocation::CpuToGpu,
        }
    }

    /// Host-visible memory the device copies into and the host reads.
    pub fn readback(size: u64) -> Self {
        Self {
            size,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuToCpu,
        }
    }
}

/// A Vulkan buffer and its memory.
pub struct Buffer {
    pub handle: vk::Buffer,
    pub size: u64,
    pub name: String,
    allocation: Option<Allocation>,
    context: Arc<Context>,
}

impl Buffer {
    /// Creates a buffer; a zero size is rounded up to 4 bytes so every binding is valid.
    pub fn new(context: &Arc<Context>, desc: BufferDesc, name: &str) -> Result<Buffer> {
        let size = desc.size.max(4);
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid create info on a live device.
        let handle = unsafe { context.device.create_buffer(&info, None) }.call("vkCreateBuffer")?;
        // SAFETY: handle was just created on this device.
        let requirements = unsafe { context.device.get_buffer_memory_requirements(handle) };
        let allocation = {
            let mut guard = context.allocator.lock().map_err(|_| Error::Allocation {
                name: name.into(),
                size,
                msg: "allocator lock poisoned".into(),
            })?;
            let allocator = guard.as_mut().ok_or_else(|| Error::Allocation {
                name: name.into(),
                size,
                msg: "allocator already destroyed".into(),
            })?;
            allocator.allocate(&AllocationCreateDesc {
                name,
                requirements,
                location: desc.location,
                linear: true,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
        };
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: the buffer is unused.
                unsafe { context.device.destroy_buffer(handle, None) };
                return Err(Error::Allocation {
                    name: name.into(),
                    size,
                    msg: e.to_string(),
                });
            }
        };
        // SAFETY: memory and offset come from the allocator for these requirements.
        if let Err(result) = unsafe {
            context
                .device
                .bind_buffer_memory(handle, allocation.memory(), allocation.offset())
        } {
            // SAFETY: the buffer is unused.
            unsafe { context.device.destroy_buffer(handle, None) };
            if let Ok(mut guard) = context.allocator.lock() {
                if let Some(allocator) = guard.as_mut() {
                    let _ = allocator.free(allocation);
                }
            }
            return Err(Error::Vulkan {
                call: "vkBindBufferMemory",
                result,
            });
        }
        context.set_name(handle, name);
        Ok(Buffer {
            handle,
            size,
            name: name.into(),
            allocation: Some(allocation),
            context: context.clone(),
        })
    }

    /// A GPU-only buffer filled with `data` through a staging copy (waits for the copy).
    pub fn with_data(
        context: &Arc<Context>,
        data: &[u8],
        usage: vk::BufferUsageFlags,
        name: &str,
    ) -> Result<Buffer> {
        let buffer = Buffer::new(
            context,
            BufferDesc::gpu_only(
                data.len() as u64,
                usage | vk::BufferUsageFlags::TRANSFER_DST,
            ),
            name,
        )?;
        if !data.is_empty() {
            let mut staging = Buffer::new(
                context,
                BufferDesc::staging(data.len() as u64),
                &format!("{name} staging"),
            )?;
            staging.write(data)?;
            let recorder = CommandRecorder::begin(context, &format!("upload {name}"))?;
            let region = [vk::BufferCopy::default().size(data.len() as u64)];
            // SAFETY: both buffers are alive and large enough; recording state.
            unsafe {
                context
                    .device
                    .cmd_copy_buffer(recorder.cmd, staging.handle, buffer.handle, &region)
            };
            recorder.submit_and_wait()?;
        }
        Ok(buffer)
    }

    /// Writes into a host-visible buffer.
    pub fn write(&mut self, data: &[u8]) -> Result<()> {
        let name = self.name.clone();
        let slice = self
            .allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .ok_or_else(|| Error::Allocation {
                name: name.clone(),
                size: data.len() as u64,
                msg: "buffer is not host-visible".into(),
            })?;
        if data.len() > slice.len() {
            return Err(Error::Allocation {
                name,
                size: data.len() as u64,
                msg: format!("write of {} bytes into {} bytes", data.len(), slice.len()),
            });
        }
        slice[..data.len()].copy_from_slice(data);
        Ok(())
    }

    /// Contents of a host-visible buffer.
    pub fn read(&self) -> Result<&[u8]> {
        let size = self.size as usize;
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .map(|s| &s[..size.min(s.len())])
            .ok_or_else(|| Error::Allocation {
                name: self.name.clone(),
                size: self.size,
                msg: "buffer is not host-visible".into(),
            })
    }

    /// The buffer's device address (created with SHADER_DEVICE_ADDRESS usage), as (lo, hi).
    pub fn device_address(&self) -> [u32; 2] {
        let info = vk::BufferDeviceAddressInfo::default().buffer(self.handle);
        // SAFETY: the buffer is alive; the device has bufferDeviceAddress enabled.
        let address = unsafe { self.context.device.get_buffer_device_address(&info) };
        [address as u32, (address >> 32) as u32]
    }

    /// Descriptor info covering the whole buffer.
    pub fn descriptor(&self) -> vk::DescriptorBufferInfo {
        vk::DescriptorBufferInfo::default()
            .buffer(self.handle)
            .offset(0)
            .range(vk::WHOLE_SIZE)
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: the owner guarantees the GPU no longer uses the buffer (submissions are waited).
        unsafe { self.context.device.destroy_buffer(self.handle, None) };
        if let Some(allocation) = self.allocation.take() {
            if let Ok(mut guard) = self.context.allocator.lock() {
                if let Some(allocator) = guard.as_mut() {
                    let _ = allocator.free(allocation);
                }
            }
        }
    }
}
