//! The Vulkan instance: loading the loader, the instance's extensions and layers, and a bare
//! instance for listing devices. A leaf of the vk module: the context and the device queries
//! both build on it.

use std::ffi::{CStr, CString};

use ash::vk;

use crate::error::{Error, Result, VkContext};

pub(super) const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// An instance with nothing else, for listing devices.
pub(crate) struct InstanceOnly {
    _entry: ash::Entry,
    pub instance: ash::Instance,
}

impl InstanceOnly {
    pub fn new() -> Result<Self> {
        let entry = load_entry()?;
        let instance = create_instance(&entry, false, false)?;
        Ok(Self {
            _entry: entry,
            instance,
        })
    }
}

impl Drop for InstanceOnly {
    fn drop(&mut self) {
        // SAFETY: nothing created from this instance outlives it.
        unsafe { self.instance.destroy_instance(None) };
    }
}

pub(super) fn load_entry() -> Result<ash::Entry> {
    // SAFETY: loading the system Vulkan loader runs its initialisers; nothing else is assumed.
    unsafe { ash::Entry::load() }.map_err(|e| Error::NoLoader { msg: e.to_string() })
}

pub(super) fn instance_extension_available(entry: &ash::Entry, name: &CStr) -> bool {
    // SAFETY: plain query.
    unsafe { entry.enumerate_instance_extension_properties(None) }
        .map(|exts| exts.iter().any(|e| e.extension_name_as_c_str() == Ok(name)))
        .unwrap_or(false)
}

pub(super) fn layer_available(entry: &ash::Entry, name: &CStr) -> bool {
    // SAFETY: plain query.
    unsafe { entry.enumerate_instance_layer_properties() }
        .map(|layers| layers.iter().any(|l| l.layer_name_as_c_str() == Ok(name)))
        .unwrap_or(false)
}

pub(super) fn create_instance(
    entry: &ash::Entry,
    validation: bool,
    debug_utils: bool,
) -> Result<ash::Instance> {
    let app_name = CString::new("luch").unwrap_or_default();
    let app = vk::ApplicationInfo::default()
        .application_name(&app_name)
        .application_version(vk::make_api_version(0, 0, 1, 0))
        .engine_name(&app_name)
        .api_version(vk::API_VERSION_1_2);
    let mut extensions = Vec::new();
    if debug_utils {
        extensions.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    let mut flags = vk::InstanceCreateFlags::empty();
    if instance_extension_available(entry, ash::khr::portability_enumeration::NAME) {
        extensions.push(ash::khr::portability_enumeration::NAME.as_ptr());
        flags |= vk::InstanceCreateFlags::ENUMERATE_PORTABILITY_KHR;
    }
    let layers = if validation {
        vec![VALIDATION_LAYER.as_ptr()]
    } else {
        vec![]
    };
    let info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_extension_names(&extensions)
        .enabled_layer_names(&layers)
        .flags(flags);
    // SAFETY: all pointers in `info` live until the call returns.
    match unsafe { entry.create_instance(&info, None) } {
        Err(vk::Result::ERROR_INCOMPATIBLE_DRIVER) => Err(Error::NoDevice {
            msg: "no Vulkan driver found; install one, e.g. `apt-get install mesa-vulkan-drivers` \
                  (lavapipe, a CPU implementation) on Debian/Ubuntu"
                .into(),
        }),
        result => result.call("vkCreateInstance"),
    }
}
