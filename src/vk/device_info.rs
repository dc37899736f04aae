//! What luch knows of a physical device: identity, the limits that matter, and its rank when
//! choosing one (discrete > integrated > virtual > CPU).

use std::ffi::CStr;

use ash::vk;

use crate::error::{Result, VkContext};

/// Identity and limits of one Vulkan physical device.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub device_type: vk::PhysicalDeviceType,
    pub driver: String,
    pub api_version: u32,
    pub max_storage_buffer_range: u32,
    pub max_uniform_buffer_range: u32,
    pub max_texel_buffer_elements: u32,
    pub max_push_constants_size: u32,
    /// Storage-buffer descriptors one kernel may bind (maxPerStageDescriptorStorageBuffers).
    pub max_storage_buffers_per_stage: u32,
    pub max_compute_workgroup_count: [u32; 3],
    pub max_compute_workgroup_invocations: u32,
    pub max_compute_workgroup_size: [u32; 3],
    pub subgroup_size: u32,
    /// Nanoseconds per timestamp tick; `None` when the compute queue cannot write timestamps.
    pub timestamp_period_ns: Option<f32>,
    /// Valid bits of the compute queue's timestamps (0: none).
    pub timestamp_valid_bits: u32,
    pub float_atomics: bool,
    /// Whether buffers can be reached by device address (Vulkan 1.2 bufferDeviceAddress).
    pub buffer_device_address: bool,
    /// Index of a queue family with compute support, if any.
    pub compute_queue_family: Option<u32>,
    pub(crate) handle: vk::PhysicalDevice,
}

impl DeviceInfo {
    /// Lower is preferred.
    pub fn rank(&self) -> u32 {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        }
    }

    /// Why luch cannot use this device, if it cannot.
    pub fn unusable_reason(&self) -> Option<String> {
        if vk::api_version_major(self.api_version) == 1
            && vk::api_version_minor(self.api_version) < 2
        {
            return Some(format!("Vulkan {} < 1.2", version_string(self.api_version)));
        }
        if self.compute_queue_family.is_none() {
            return Some("no compute queue".into());
        }
        if !self.buffer_device_address {
            return Some("no bufferDeviceAddress".into());
        }
        None
    }

    pub fn type_name(&self) -> &'static str {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
            vk::PhysicalDeviceType::CPU => "CPU",
            _ => "other",
        }
    }
}

/// `major.minor.patch` of a packed Vulkan version.
pub fn version_string(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

pub(crate) fn describe(
    instance: &ash::Instance,
    index: usize,
    handle: vk::PhysicalDevice,
) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut driver)
        .push_next(&mut subgroup);
    // SAFETY: handle comes from this instance; the chained structs outlive the call.
    unsafe { instance.get_physical_device_properties2(handle, &mut props2) };
    let props = props2.properties;
    let mut atomic_float = vk::PhysicalDeviceShaderAtomicFloatFeaturesEXT::default();
    let mut vulkan12 = vk::PhysicalDeviceVulkan12Features::default();
    let has_atomic_float_ext =
        has_device_extension(instance, handle, ash::ext::shader_atomic_float::NAME);
    if props.api_version >= vk::API_VERSION_1_2 {
        let mut features2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut vulkan12);
        if has_atomic_float_ext {
            features2 = features2.push_next(&mut atomic_float);
        }
        // SAFETY: as above.
        unsafe { instance.get_physical_device_features2(handle, &mut features2) };
    }
    // SAFETY: as above.
    let families = unsafe { instance.get_physical_device_queue_family_properties(handle) };
    let compute = families
        .iter()
        .enumerate()
        .filter(|(_, f)| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
        // Prefer a family that also writes timestamps.
        .min_by_key(|(_, f)| (f.timestamp_valid_bits == 0) as u32);
    let timestamp_period_ns = compute
        .filter(|(_, f)| f.timestamp_valid_bits > 0 && props.limits.timestamp_period > 0.0)
        .map(|_| props.limits.timestamp_period);
    DeviceInfo {
        index,
        name: cstr_field(&props.device_name),
        device_type: props.device_type,
        driver: format!(
            "{} {}",
            cstr_field(&driver.driver_name),
            cstr_field(&driver.driver_info)
        )
        .trim()
        .to_string(),
        api_version: props.api_version,
        max_storage_buffer_range: props.limits.max_storage_buffer_range,
        max_uniform_buffer_range: props.limits.max_uniform_buffer_range,
        max_texel_buffer_elements: props.limits.max_texel_buffer_elements,
        max_push_constants_size: props.limits.max_push_constants_size,
        max_storage_buffers_per_stage: props.limits.max_per_stage_descriptor_storage_buffers,
        max_compute_workgroup_count: props.limits.max_compute_work_group_count,
        max_compute_workgroup_invocations: props.limits.max_compute_work_group_invocations,
        max_compute_workgroup_size: props.limits.max_compute_work_group_size,
        subgroup_size: subgroup.subgroup_size,
        timestamp_period_ns,
        timestamp_valid_bits: compute.map(|(_, f)| f.timestamp_valid_bits).unwrap_or(0),
        float_atomics: has_atomic_float_ext
            && atomic_float.shader_buffer_float32_atomic_add == vk::TRUE,
        buffer_device_address: vulkan12.buffer_device_address == vk::TRUE,
        compute_queue_family: compute.map(|(i, _)| i as u32),
        handle,
    }
}

pub(crate) fn has_device_extension(
    instance: &ash::Instance,
    handle: vk::PhysicalDevice,
    name: &CStr,
) -> bool {
    // SAFETY: handle comes from this instance.
    unsafe { instance.enumerate_device_extension_properties(handle) }
        .map(|exts| exts.iter().any(|e| e.extension_name_as_c_str() == Ok(name)))
        .unwrap_or(false)
}

fn cstr_field(chars: &[std::ffi::c_char]) -> String {
    // SAFETY: Vulkan fixed-size name arrays are NUL-terminated within their length.
    let bytes: Vec<u8> = chars
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| c as u8)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Every physical device the loader reports, described. Opens a bare instance of its own.
pub fn enumerate_devices() -> Result<Vec<DeviceInfo>> {
    let context = super::instance::InstanceOnly::new()?;
    // SAFETY: the instance is alive for the duration of the call.
    let handles = unsafe { context.instance.enumerate_physical_devices() }
        .call("vkEnumeratePhysicalDevices")?;
    Ok(handles
        .into_iter()
        .enumerate()
        .map(|(i, h)| describe(&context.instance, i, h))
        .collect())
}
