//! The headless Vulkan context: instance (no surface), optional validation with a debug-utils
//! messenger that records every message, the chosen physical device, one compute queue and the
//! gpu-allocator instance all memory comes from. Destroyed last, after everything it created.

use std::any::Any;
use std::ffi::{c_void, CString};
use std::sync::{Arc, Mutex};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use super::device_info::{describe, has_device_extension, DeviceInfo};
use super::instance::{
    create_instance, instance_extension_available, layer_available, load_entry, VALIDATION_LAYER,
};
use crate::error::{Error, Result, VkContext};

/// Which device to use.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum DeviceSelector {
    /// The best usable device: discrete > integrated > virtual > CPU.
    #[default]
    Auto,
    /// By index in `luch devices`.
    Index(usize),
    /// The first usable device whose name contains this (case-insensitive).
    Name(String),
}

impl DeviceSelector {
    /// Parses `--device`: a number is an index, anything else a name substring.
    pub fn parse(text: &str) -> DeviceSelector {
        match text.parse::<usize>() {
            Ok(i) => DeviceSelector::Index(i),
            Err(_) => DeviceSelector::Name(text.to_string()),
        }
    }

    /// The device this selector picks among `devices`, or why none.
    pub fn choose<'a>(&self, devices: &'a [DeviceInfo]) -> Result<&'a DeviceInfo> {
        if devices.is_empty() {
            return Err(Error::NoDevice {
                msg: "no Vulkan device found; install a driver, e.g. `apt-get install mesa-vulkan-drivers` \
                      (lavapipe, a CPU implementation) on Debian/Ubuntu"
                    .into(),
            });
        }
        let chosen = match self {
            DeviceSelector::Auto => devices
                .iter()
                .filter(|d| d.unusable_reason().is_none())
                .min_by_key(|d| (d.rank(), d.index)),
            DeviceSelector::Index(i) => devices.get(*i),
            DeviceSelector::Name(name) => {
                let needle = name.to_lowercase();
                devices
                    .iter()
                    .filter(|d| d.name.to_lowercase().contains(&needle))
                    .min_by_key(|d| (d.unusable_reason().is_some(), d.index))
            }
        };
        let names = devices
            .iter()
            .map(|d| format!("{}: {}", d.index, d.name))
            .collect::<Vec<_>>()
            .join(", ");
        let chosen = chosen.ok_or_else(|| Error::NoDevice {
            msg: match self {
                DeviceSelector::Auto => format!("no usable Vulkan device (found {names})"),
                DeviceSelector::Index(i) => {
                    format!("no Vulkan device with index {i} (found {names})")
                }
                DeviceSelector::Name(n) => {
                    format!("no Vulkan device whose name contains {n:?} (found {names})")
                }
            },
        })?;
        if let Some(reason) = chosen.unusable_reason() {
            return Err(Error::Unsupported {
                device: chosen.name.clone(),
                msg: reason,
            });
        }
        Ok(chosen)
    }
}

/// The devices `--devices` names among `devices`, as indices, in the order named: `all` (every
/// usable device), or a comma-separated list of indices and case-insensitive name substrings
/// (a substring names every usable device whose name holds it). A device named twice, an index
/// that does not exist, a substring that names none and an unusable device are errors.
pub fn choose_devices(text: &str, devices: &[DeviceInfo]) -> Result<Vec<usize>> {
    let invalid = |msg: String| Error::InvalidArgument {
        what: "--devices",
        msg: format!("{text:?}: {msg}"),
    };
    let found = || {
        devices
            .iter()
            .map(|d| format!("{}: {}", d.index, d.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if devices.is_empty() {
        return DeviceSelector::Auto.choose(devices).map(|d| vec![d.index]);
    }
    let usable = |d: &&DeviceInfo| d.unusable_reason().is_none();
    let mut chosen: Vec<usize> = Vec::new();
    if text.trim().eq_ignore_ascii_case("all") {
        chosen.extend(devices.iter().filter(usable).map(|d| d.index));
        if chosen.is_empty() {
            return Err(invalid(format!("no usable device (found {})", found())));
        }
        return Ok(chosen);
    }
    for item in text.split(',').map(str::trim) {
        if item.is_empty() {
            return Err(invalid("an empty entry".into()));
        }
        let named: Vec<usize> = match DeviceSelector::parse(item) {
            DeviceSelector::Index(i) => {
                let d = devices.get(i).ok_or_else(|| {
                    invalid(format!(
                        "no Vulkan device with index {i} (found {})",
                        found()
                    ))
                })?;
                if let Some(reason) = d.unusable_reason() {
                    return Err(invalid(format!("device {i} ({}): {reason}", d.name)));
                }
                vec![i]
            }
            _ => {
                let needle = item.to_lowercase();
                let named: Vec<usize> = devices
                    .iter()
                    .filter(usable)
                    .filter(|d| d.name.to_lowercase().contains(&needle))
                    .map(|d| d.index)
                    .collect();
                if named.is_empty() {
                    return Err(invalid(format!(
                        "no usable Vulkan device whose name contains {item:?} (found {})",
                        found()
                    )));
                }
                named
            }
        };
        for i in named {
            if chosen.contains(&i) {
                return Err(invalid(format!(
                    "names device {i} ({}) twice",
                    devices[i].name
                )));
            }
            chosen.push(i);
        }
    }
    Ok(chosen)
}

/// Whether to run with the Khronos validation layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Validation {
    #[default]
    Off,
    /// On when the layer is installed.
    IfInstalled,
    /// On; an error when the layer is missing.
    Required,
}

/// How to create a [`Context`].
#[derive(Clone, Debug, Default)]
pub struct ContextDesc {
    pub device: DeviceSelector,
    pub validation: Validation,
}

/// Messages the validation layer reported, shared with its callback.
struct MessageLog {
    messages: Mutex<Vec<String>>,
}

unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data; `user` is the MessageLog the context owns,
    // which outlives the messenger.
    let message = unsafe {
        data.as_ref()
            .and_then(|d| d.message_as_c_str())
            .map(|m| m.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let line = format!("{severity:?} {kind:?}: {message}");
    log::warn!("vulkan: {line}");
    if let Some(log) = unsafe { (user as *const MessageLog).as_ref() } {
        if let Ok(mut messages) = log.messages.lock() {
            messages.push(line);
        }
    }
    vk::FALSE
}

/// A headless Vulkan device with one compute queue.
pub struct Context {
    pub info: DeviceInfo,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    /// Whether the device was created with float atomics (VK_EXT_shader_atomic_float) enabled.
    pub float_atomics: bool,
    pub validation: bool,
    pub(crate) allocator: Mutex<Option<Allocator>>,
    debug_utils: Option<ash::ext::debug_utils::Device>,
    debug_instance: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// VK_EXT_calibrated_timestamps, where the device can read its timestamp clock on demand.
    calibrated_timestamps: Option<ash::ext::calibrated_timestamps::Device>,
    message_log: Box<MessageLog>,
    /// Device objects kept for reuse by key, most recently used last ([`Context::cached`]).
    cache: Mutex<Vec<(String, Arc<dyn Any + Send + Sync>)>>,
    instance: ash::Instance,
    _entry: ash::Entry,
}

/// Most objects [`Context::cached`] keeps; the least recently used goes first.
const CACHE_ENTRIES: usize = 8;

impl Context {
    /// Opens the Vulkan loader, picks a device and creates the context.
    pub fn new(desc: &ContextDesc) -> Result<Context> {
        let entry = load_entry()?;
        let layer_present = layer_available(&entry, VALIDATION_LAYER);
        let validation = match desc.validation {
            Validation::Off => false,
            Validation::IfInstalled => layer_present,
            Validation::Required if layer_present => true,
            Validation::Required => {
                return Err(Error::NoDevice {
                    msg: "Vulkan validation layer VK_LAYER_KHRONOS_validation is not installed; \
                          install it, e.g. `apt-get install vulkan-validationlayers` on Debian/Ubuntu"
                        .into(),
                })
            }
        };
        let debug_utils_available =
            instance_extension_available(&entry, ash::ext::debug_utils::NAME);
        let instance = create_instance(&entry, validation, debug_utils_available)?;
        // From here on a failure must destroy what exists; `Partial` does that.
        let mut partial = Partial {
            instance: Some(instance.clone()),
            messenger: None,
        };
        let message_log = Box::new(MessageLog {
            messages: Mutex::new(Vec::new()),
        });
        let mut debug_instance = None;
        if debug_utils_available && validation {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(debug_callback))
                .user_data(&*message_log as *const MessageLog as *mut c_void);
            // SAFETY: the callback's user data (message_log) is kept alive by the context.
            let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) }
                .call("vkCreateDebugUtilsMessengerEXT")?;
            partial.messenger = Some((loader.clone(), messenger));
            debug_instance = Some((loader, messenger));
        }

        // SAFETY: the instance is alive.
        let handles =
            unsafe { instance.enumerate_physical_devices() }.call("vkEnumeratePhysicalDevices")?;
        let devices: Vec<DeviceInfo> = handles
            .iter()
            .enumerate()
            .map(|(i, &h)| describe(&instance, i, h))
            .collect();
        let info = desc.device.choose(&devices)?.clone();
        let queue_family = info
            .compute_queue_family
            .ok_or_else(|| Error::Unsupported {
                device: info.name.clone(),
                msg: "no compute queue".into(),
            })?;

        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let mut extensions = Vec::new();
        let float_atomics = info.float_atomics;
        let mut atomic_float = vk::PhysicalDeviceShaderAtomicFloatFeaturesEXT::default()
            .shader_buffer_float32_atomic_add(true);
        if float_atomics {
            extensions.push(ash::ext::shader_atomic_float::NAME.as_ptr());
        }
        if has_device_extension(&instance, info.handle, ash::khr::portability_subset::NAME) {
            extensions.push(ash::khr::portability_subset::NAME.as_ptr());
        }
        // The device's timestamp clock read on demand places GPU timelines on the host's.
        let calibrated = has_device_extension(
            &instance,
            info.handle,
            ash::ext::calibrated_timestamps::NAME,
        ) && {
            let loader = ash::ext::calibrated_timestamps::Instance::new(&entry, &instance);
            // SAFETY: the physical device belongs to this instance.
            unsafe { loader.get_physical_device_calibrateable_time_domains(info.handle) }
                .is_ok_and(|domains| domains.contains(&vk::TimeDomainEXT::DEVICE))
        };
        if calibrated {
            extensions.push(ash::ext::calibrated_timestamps::NAME.as_ptr());
        }
        // Geometry arrays beyond maxStorageBufferRange are reached by device address, which that
        // limit does not bound.
        let mut vulkan12 =
            vk::PhysicalDeviceVulkan12Features::default().buffer_device_address(true);
        let mut device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&extensions)
            .push_next(&mut vulkan12);
        if float_atomics {
            device_info = device_info.push_next(&mut atomic_float);
        }
        // SAFETY: the physical device belongs to this instance; pointers live through the call.
        let device = unsafe { instance.create_device(info.handle, &device_info, None) }
            .call("vkCreateDevice")?;
        // SAFETY: family and index exist, as requested above.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: info.handle,
            debug_settings: Default::default(),
            buffer_device_address: true,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| {
            // SAFETY: nothing was created from the device yet.
            unsafe { device.destroy_device(None) };
            Error::Allocation {
                name: "allocator".into(),
                size: 0,
                msg: e.to_string(),
            }
        })?;
        let debug_utils =
            debug_utils_available.then(|| ash::ext::debug_utils::Device::new(&instance, &device));
        let calibrated_timestamps =
            calibrated.then(|| ash::ext::calibrated_timestamps::Device::new(&instance, &device));
        partial.disarm();
        let context = Context {
            info,
            device,
            queue,
            queue_family,
            float_atomics,
            validation,
            allocator: Mutex::new(Some(allocator)),
            debug_utils,
            debug_instance,
            calibrated_timestamps,
            message_log,
            cache: Mutex::new(Vec::new()),
            instance,
            _entry: entry,
        };
        context.set_name(context.queue, "compute queue");
        Ok(context)
    }

    /// The object cached under `key`, or `build`'s, kept for the next call with that key: the
    /// same kernels for every renderer of one kernel variant, so that a process making many
    /// renderers (a test binary, a `luch bench` sweep) compiles each variant once. Holds the
    /// [`CACHE_ENTRIES`] most recently used.
    ///
    /// What is cached must not hold an `Arc` of this context (that would keep it alive forever);
    /// the context drops it before its device, so it may hold the device's handles.
    pub fn cached<T: Any + Send + Sync>(
        &self,
        key: &str,
        build: impl FnOnce() -> Result<Arc<T>>,
    ) -> Result<Arc<T>> {
        let hit = |cache: &mut Vec<(String, Arc<dyn Any + Send + Sync>)>| {
            let i = cache.iter().position(|(k, _)| k == key)?;
            let entry = cache.remove(i);
            let value = entry.1.clone().downcast::<T>().ok();
            cache.push(entry);
            value
        };
        if let Some(value) = self.cache.lock().ok().as_deref_mut().and_then(hit) {
            return Ok(value);
        }
        // Built outside the lock: two threads may both build a key, and the later one is kept.
        let value = build()?;
        if let Ok(mut cache) = self.cache.lock() {
            cache.retain(|(k, _)| k != key);
            if cache.len() == CACHE_ENTRIES {
                cache.remove(0);
            }
            cache.push((key.to_string(), value.clone()));
        }
        Ok(value)
    }

    /// The device's timestamp counter now, with the host time ([`crate::clock::now_ns`]) of
    /// the same instant: the middle of the call, good to half its duration. `None` without
    /// VK_EXT_calibrated_timestamps or when the call fails.
    pub fn sample_device_clock(&self) -> Option<(u64, f64)> {
        let loader = self.calibrated_timestamps.as_ref()?;
        let info =
            [vk::CalibratedTimestampInfoEXT::default().time_domain(vk::TimeDomainEXT::DEVICE)];
        let before = crate::clock::now_ns();
        // SAFETY: the extension is enabled on this device; `info` outlives the call.
        let (ticks, _) = unsafe { loader.get_calibrated_timestamps(&info) }.ok()?;
        let after = crate::clock::now_ns();
        ticks.first().map(|&t| (t, 0.5 * (before + after)))
    }

    /// Gives a Vulkan object a name that validation messages, RenderDoc and Nsight show.
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(utils) = &self.debug_utils {
            let name = CString::new(name.replace('\0', " ")).unwrap_or_default();
            let info = vk::DebugUtilsObjectNameInfoEXT::default()
                .object_handle(handle)
                .object_name(&name);
            // SAFETY: the handle belongs to this device; naming cannot fail in a way we act on.
            let _ = unsafe { utils.set_debug_utils_object_name(&info) };
        }
    }

    /// Opens a labelled region in a command buffer (shown by capture tools).
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        if let Some(utils) = &self.debug_utils {
            let name = CString::new(name.replace('\0', " ")).unwrap_or_default();
            let label = vk::DebugUtilsLabelEXT::default().label_name(&name);
            // SAFETY: cmd is in the recording state.
            unsafe { utils.cmd_begin_debug_utils_label(cmd, &label) };
        }
    }

    /// Closes the region opened by [`Context::begin_label`].
    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(utils) = &self.debug_utils {
            // SAFETY: matches a begin_label on the same command buffer.
            unsafe { utils.cmd_end_debug_utils_label(cmd) };
        }
    }

    /// Every validation message so far.
    pub fn validation_messages(&self) -> Vec<String> {
        self.message_log
            .messages
            .lock()
            .map(|m| m.clone())
            .unwrap_or_default()
    }

    /// Waits until the device has finished all work.
    pub fn wait_idle(&self) -> Result<()> {
        // SAFETY: the device is alive.
        unsafe { self.device.device_wait_idle() }.call("vkDeviceWaitIdle")
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: everything created from the device holds an Arc to this context, so it is gone,
        // but for what the cache holds, which is dropped here while the device lives.
        unsafe {
            let _ = self.device.device_wait_idle();
            if let Ok(mut cache) = self.cache.lock() {
                cache.clear();
            }
            if let Ok(mut allocator) = self.allocator.lock() {
                allocator.take();
            }
            self.device.destroy_device(None);
            if let Some((loader, messenger)) = self.debug_instance.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// Destroys the instance (and messenger) when context creation fails half-way.
struct Partial {
    instance: Option<ash::Instance>,
    messenger: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
}

impl Partial {
    fn disarm(&mut self) {
        self.instance = None;
        self.messenger = None;
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        // SAFETY: only reached on a failure path, before any device object exists.
        unsafe {
            if let Some((loader, messenger)) = self.messenger.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            if let Some(instance) = self.instance.take() {
                instance.destroy_instance(None);
            }
        }
    }
}
